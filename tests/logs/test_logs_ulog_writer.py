"""The ULog writer: pyulog reads what it writes, and PX4's meanings survive the round trip."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("pyulog")

from pushsafe.errors import PushsafeError  # noqa: E402
from pushsafe.geometry import quat_to_roll, roll_to_quat  # noqa: E402
from pushsafe.logs.ulog import FlightLog, ULogNames  # noqa: E402
from pushsafe.logs.ulog_writer import (  # noqa: E402
    PWM_RANGE,
    ULogTopic,
    frd_ned_quaternion,
    write_px4_flight,
    write_ulog,
)


def _flight(n=4, size=400, seed=1):
    rng = np.random.default_rng(seed)
    t = np.arange(size) * 0.01
    roll = np.radians(12.0) * np.sin(t)
    quat = np.array([roll_to_quat(r) for r in roll])
    u = np.clip(0.5 + 0.3 * rng.standard_normal((size, n)) * 0.3, 0.0, 1.0)
    return t, quat, u, roll


def test_pyulog_reads_every_field_and_parameter(tmp_path):
    from pyulog import ULog

    t, quat, u, _ = _flight()
    p = write_px4_flight(
        tmp_path / "f.ulg", t, quat, u, thrust_model_factor=0.35,
        rotors_px_py=[(0.1, 0.2), (-0.1, -0.2), (0.1, -0.2), (-0.1, 0.2)], hover_ratio=0.61,
        hover=(t[::10], np.full(40, 0.55), np.full(40, 1e-4), t[::10] > 1.0),
    )  # fmt: skip
    log = ULog(str(p))
    names = {d.name for d in log.data_list}
    assert names == {"vehicle_attitude", "actuator_motors", "actuator_outputs",
                     "hover_thrust_estimate"}  # fmt: skip
    prm = log.initial_parameters
    assert prm["THR_MDL_FAC"] == pytest.approx(0.35) and prm["CA_ROTOR_COUNT"] == 4
    assert prm["CA_ROTOR0_PY"] == pytest.approx(-0.2)  # FRD: y to the right
    assert prm["PWM_MAIN_FUNC3"] == 103 and prm["PWM_MAIN_MAX1"] == PWM_RANGE[1]
    att = log.get_dataset("vehicle_attitude").data
    assert att["timestamp"].size == t.size and np.all(np.diff(att["timestamp"]) == 10_000)
    hte = log.get_dataset("hover_thrust_estimate").data
    assert hte["valid"].sum() == int(np.sum(t[::10] > 1.0))
    assert not log.file_corruption and log.msg_info_dict["sys_name"] == "pushsafe simulator"


@pytest.mark.parametrize("f", [0.0, 0.35, 1.0])
def test_both_px4_topics_read_back_as_the_motor_signal(tmp_path, f):
    """actuator_motors (thrust set-points, through THR_MDL_FAC) and actuator_outputs (PWM)
    give the same signal u that was written, to float32 precision."""
    t, quat, u, roll = _flight()
    p = write_px4_flight(
        tmp_path / "f.ulg", t, quat, u, thrust_model_factor=f,
        rotors_px_py=[(0, 0)] * 4, hover_ratio=0.6,
    )  # fmt: skip
    via_motors = FlightLog(p).motors(4)
    assert "THR_MDL_FAC" in via_motors.source
    np.testing.assert_allclose(via_motors.u, u, atol=2e-6)
    with pytest.warns(UserWarning, match="no such topic"):
        log = FlightLog(p, ULogNames(motors="no_such_topic"))
    via_pwm = log.motors(4)
    assert "PWM" in via_pwm.source and "output functions" in via_pwm.source
    np.testing.assert_allclose(via_pwm.u, u, atol=1e-6)
    att = FlightLog(p).attitude()
    np.testing.assert_allclose(quat_to_roll(att.quat), roll, atol=1e-6)


def test_the_thrust_set_point_is_not_the_signal_when_the_model_is_curved(tmp_path):
    """Reading actuator_motors as the command (the old reading) is off by the curve."""
    t, quat, u, _ = _flight()
    p = write_px4_flight(
        tmp_path / "f.ulg", t, quat, u, thrust_model_factor=0.5,
        rotors_px_py=[(0, 0)] * 4, hover_ratio=0.6,
    )  # fmt: skip
    from pyulog import ULog

    raw = ULog(str(p)).get_dataset("actuator_motors").data["control[0]"]
    assert np.max(np.abs(raw - u[:, 0])) > 0.05
    np.testing.assert_allclose(FlightLog(p).motors(4).u[:, 0], u[:, 0], atol=2e-6)


def test_frd_ned_keeps_the_roll_and_turns_yaw():
    q = np.array([roll_to_quat(math.radians(20))])
    assert float(quat_to_roll(frd_ned_quaternion(q))[0]) == pytest.approx(math.radians(20))
    yaw = np.array([[math.cos(0.2), 0, 0, math.sin(0.2)]])
    w, x, y, z = frd_ned_quaternion(yaw)[0]
    assert z == pytest.approx(-math.sin(0.2)) and w == pytest.approx(math.cos(0.2))


def test_the_writer_refuses_what_ulog_cannot_hold(tmp_path):
    top = ULogTopic("x", [("float", "v", 1)], np.array([2, 1]), {"v": [0.0, 1.0]})
    with pytest.raises(PushsafeError, match="must not decrease"):
        write_ulog(tmp_path / "a.ulg", [top])
    with pytest.raises(PushsafeError, match="unknown field type"):
        write_ulog(tmp_path / "b.ulg", [ULogTopic("x", [("float16", "v", 1)], np.array([1]))])
    (tmp_path / "c.ulg").write_bytes(b"")
    with pytest.raises(PushsafeError, match="already exists"):
        write_ulog(tmp_path / "c.ulg", [])
