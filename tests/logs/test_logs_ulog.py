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
