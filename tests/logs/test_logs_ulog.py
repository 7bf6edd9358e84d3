"""PX4 ULog reading (:mod:`pushsafe.logs.ulog`), on the real sample logs.

The logs are pyulog's own test data in ../shared/data/ulog/; every test here
skips with a reason where that folder is absent.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("pyulog")

from logsynth import (  # noqa: E402
    ALL_LOGS,
    EVENTS,
    NO_LOGS,
    OLD,
    ULOG_DIR,
    quiet_log,
)

from pushsafe.errors import InputFileError, PushsafeError  # noqa: E402
from pushsafe.logs.ulog import ULogNames  # noqa: E402

pytestmark = [pytest.mark.shared, pytest.mark.skipif(not ULOG_DIR.is_dir(), reason=NO_LOGS)]


# -- reading ----------------------------------------------------------------------------
@pytest.mark.parametrize("path", ALL_LOGS, ids=lambda p: p.name)
def test_every_sample_log_reads(path):
    log = quiet_log(path)
    att = log.attitude()
    assert att.t.size > 100 and np.all(np.diff(att.t) >= 0)
    roll = att.roll
    assert np.all(np.isfinite(roll)) and np.all(np.abs(roll) <= math.pi)
    h = log.health()
    assert h["truncated"] is False and h["file_corruption"] is False


def test_motor_commands_new_and_old():
    m = quiet_log(EVENTS).motors(4)
    assert m.u.shape[1] == 4 and "actuator_motors" in m.source
    flying = m.u[np.all(np.isfinite(m.u), axis=1)]
    assert flying.size and np.all((flying >= -1e-6) & (flying <= 1 + 1e-6))
    old = quiet_log(OLD).motors(4)
    assert "actuator_outputs" in old.source and "PWM" in old.source


def test_px4_s_two_motor_topics_agree_on_its_own_log():
    """On PX4's own log, actuator_motors through THR_MDL_FAC and actuator_outputs' PWM
    through the output functions and PWM limits give one signal (1 us of PWM apart)."""
    from pyulog import ULog

    a = quiet_log(EVENTS).motors(4)
    assert "THR_MDL_FAC = 0 (from the log)" in a.source
    raw = ULog(str(EVENTS)).get_dataset("actuator_motors").data
    order = np.argsort(raw["timestamp"], kind="stable")
    np.testing.assert_array_equal(a.u[:, 0], raw["control[0]"][order])  # f = 0: u is the share
    b = quiet_log(EVENTS, names=ULogNames(motors="absent_topic")).motors(4)
    assert "output functions" in b.source and "1000/2000" in b.source
    flying = np.min(a.u, axis=1) > 0.1
    assert flying.sum() > 100
    ub = np.column_stack([np.interp(a.t, b.t, b.u[:, i]) for i in range(4)])
    assert np.max(np.abs(a.u[flying] - ub[flying])) < 1e-3


@pytest.mark.parametrize("name", ["sample.ulg", "sample_log_small.ulg"])
def test_old_pwm_outputs_are_scaled_by_the_limits_and_disarmed_reads_zero(name):
    from pyulog import ULog

    m = quiet_log(ULOG_DIR / name).motors(4)
    assert "limits PX4's default 1000/2000 us" in m.source  # -1: unset, no global limits
    raw = ULog(str(ULOG_DIR / name)).get_dataset("actuator_outputs").data
    order = np.argsort(raw["timestamp"], kind="stable")
    for i in range(4):
        pwm = raw[f"output[{i}]"][order]
        np.testing.assert_allclose(m.u[:, i], np.clip((pwm - 1000.0) / 1000.0, 0, None))
    assert m.u.min() == 0.0  # 900 / 950 us (below PWM_MIN) is a stopped motor, not < 0
    assert m.u.max() > (0.7 if name == "sample_log_small.ulg" else -1)


def test_missing_topic_and_field_name_the_alternatives():
    log = quiet_log(EVENTS)
    with pytest.raises(
        InputFileError, match=r"topic 'nope' is not in the log; topics present: .*vehicle_attitude"
    ):
        log.dataset("nope", ["x"])
    with pytest.raises(InputFileError, match=r"no field 'qq'; fields: .*\bq\b"):
        log.dataset("vehicle_attitude", ["qq"])
    with pytest.raises(PushsafeError, match="unknown key 'atitude'"):
        ULogNames.with_overrides(["atitude=x"])
