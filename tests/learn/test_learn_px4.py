"""``pushsafe learn`` on PX4 ULogs: PX4's own command semantics, and logs that cannot have flown.

The sample logs are pyulog's test data in ../shared/data/ulog/ (skipped where absent); the
simulated ones are written by :mod:`pushsafe.logs.ulog_writer`.
"""

from __future__ import annotations

import pytest

pytest.importorskip("pyulog")

from logsynth import NO_LOGS, ULOG_DIR, ulog_with_push  # noqa: E402


@pytest.mark.shared
@pytest.mark.skipif(not ULOG_DIR.is_dir(), reason=NO_LOGS)
def test_a_ulog_whose_commands_cannot_have_flown_is_refused_not_fitted(
    tmp_path, one_line_error
):
    """The shipped events log with a push drawn into its attitude: its motors are off
    (0.000-0.002) through the contact window, where carrying the vehicle needs > 0.4."""
    ulg, w = ulog_with_push(tmp_path)
    wrench = w.rename(tmp_path / "wrench.csv")
    (tmp_path / "m.csv").write_text(
        f"beta_deg,phi_deg,outcome,logs\n60,10,success,{ulg.name};{wrench.name}\n"
    )
    line = one_line_error(
        ["learn", tmp_path / "m.csv", "--headroom", "0.06"],
        "push.ulg:actuator_motors.control",
        "not fitted",
    )
    assert "mean rotor command of 0.00" in line and "at least 0.408" in line
