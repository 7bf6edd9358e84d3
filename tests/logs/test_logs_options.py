"""The option values and their text parsers (:mod:`pushsafe.logs.options`)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from logsynth import PLATFORM, push

from pushsafe.errors import PushsafeError
from pushsafe.logs.options import (
    HoverWindowOptions,
    SensorMapping,
    WindowOptions,
    parse_motor_order,
    parse_rpy,
    parse_window,
    sensor_rotation,
)
from pushsafe.logs.series import Attitude, WrenchSeries
from pushsafe.logs.validate import validate


@pytest.mark.parametrize(
    "rpy,axis",
    [((0, 0, 0), "-z"), ((30.0, 0, 0), "z"), ((0, 90.0, 0), "z"), ((10.0, -20.0, 45.0), "z")],
)
def test_sensor_mapping(rpy, axis):
    t, w, q = push()
    f_surface = w[:, :3].copy()
    if axis.startswith("-"):
        f_surface[:, 2] *= -1
    # the sensor sees the surface-frame force through R^T (f_surface = R f_sensor)
    f_sensor = f_surface @ sensor_rotation(rpy)
    ws = WrenchSeries(t, f_sensor, np.zeros_like(f_sensor), "s")
    v = validate(ws, Attitude(t, q, "a"), PLATFORM, 60.0, mapping=SensorMapping(rpy, axis))
    assert len(v.windows) == 1 and abs(v.windows[0].f_rel_error) < 0.005


@pytest.mark.parametrize("rpy", [(0.0, 0.0, 0.0), (30.0, 0.0, 0.0), (10.0, -20.0, 45.0)])
def test_sensor_rotation_is_a_rotation_in_z_y_x_order(rpy):
    r = sensor_rotation(rpy)
    assert np.allclose(r @ r.T, np.eye(3), atol=1e-12) and np.linalg.det(r) == pytest.approx(1)
    a, b, c = np.radians(rpy)
    rx = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    ry = np.array([[math.cos(b), 0, math.sin(b)], [0, 1, 0], [-math.sin(b), 0, math.cos(b)]])
    rz = np.array([[math.cos(c), -math.sin(c), 0], [math.sin(c), math.cos(c), 0], [0, 0, 1]])
    assert np.allclose(r, rz @ ry @ rx, atol=1e-12)


def test_window_options_checked():
    with pytest.raises(PushsafeError, match="^min_force = -1 N") as info:
        WindowOptions(min_force=-1)
    assert info.value.param == "min_force"
    with pytest.raises(PushsafeError, match="^normal_axis 'w'") as info:
        SensorMapping((0, 0, 0), "w")
    assert info.value.param == "normal_axis"


@pytest.mark.parametrize(
    "kw,param",
    [
        ({"max_roll_deg": 0.0}, "max_roll_deg"),
        ({"min_command": -0.1}, "min_command"),
        ({"min_command": 1.0}, "min_command"),
        ({"min_duration_s": float("nan")}, "min_duration_s"),
        ({"max_spread": -1}, "max_spread"),
    ],
)
def test_hover_window_options_checked(kw, param):
    with pytest.raises(PushsafeError, match=f"^{param} = ") as info:
        HoverWindowOptions(**kw)
    assert info.value.param == param


@pytest.mark.parametrize("text", ["1,2", "a,b,c", "1,2,inf", ""])
def test_parse_rpy_refuses(text):
    with pytest.raises(PushsafeError, match="^sensor_rpy") as info:
        parse_rpy(text)
    assert info.value.param == "sensor_rpy"


@pytest.mark.parametrize(
    "text,why",
    [("a", "integers"), ("0,1", "lists 2 channels"), ("0,-1,2,3", "from 0"), ("1,1,2,3", "twice")],
)
def test_parse_motor_order_refuses(text, why):
    why = "more than one rotor" if why == "twice" else why
    with pytest.raises(PushsafeError, match=f"^motor_order = {text}: .*{why}") as info:
        parse_motor_order(text, 4)
    assert info.value.param == "motor_order"
    assert parse_motor_order(None, 4) is None and parse_motor_order([3, 2, 1, 0], 4) == (3, 2, 1, 0)


@pytest.mark.parametrize("text", ["5:5", "10:5", "1", "a:b", "nan:3"])
def test_parse_window_refuses(text):
    with pytest.raises(PushsafeError, match="^window") as info:
        parse_window(text)
    assert info.value.param == "window"
    assert parse_window((1, 2.5)) == (1.0, 2.5)
