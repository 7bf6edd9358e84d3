"""``pushsafe learn`` on PX4 ULogs: PX4's own command semantics, and logs that cannot have flown.

The sample logs are pyulog's test data in ../shared/data/ulog/ (skipped where absent); the
simulated ones are written by :mod:`pushsafe.logs.ulog_writer`.
"""

from __future__ import annotations

import numpy as np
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


@pytest.mark.slow
def test_learn_gives_the_same_posterior_from_the_ulog_as_from_the_csv(tmp_path, cli):
    """The simulator's flights exported both ways: PX4's format (float32, thrust set-points
    through THR_MDL_FAC) carries the same windows, and so the same posterior up to the
    sampler's Monte Carlo error."""
    pytest.importorskip("mujoco")
    import json

    rows_csv, rows_ulg = [], []
    for b, f in ((90, 5), (60, 10), (80, 15)):
        out = tmp_path / f"b{b}f{f}"
        rc, _, err = cli("simulate", "--beta", b, "--phi", f, "--export", "csv,ulog",
                         "--no-render", "--out", out)  # fmt: skip
        assert rc == 0, err
        rows_csv.append(f"{b},{f},success,{out}/wrench.csv,{out}/attitude.csv,{out}/motors.csv")
        rows_ulg.append(f"{b},{f},success,{out}/flight.ulg;{out}/wrench.csv")
    a, u = tmp_path / "a.csv", tmp_path / "u.csv"
    a.write_text("beta_deg,phi_deg,outcome,wrench,attitude,motors\n" + "\n".join(rows_csv) + "\n")
    u.write_text("beta_deg,phi_deg,outcome,logs\n" + "\n".join(rows_ulg) + "\n")
    got = []
    for m in (a, u):
        rc, out, err = cli("learn", m, "--headroom", "0.05", "--format", "json")
        assert rc == 0, err
        got.append(json.loads(out))
    ca, cu = got
    for fa, fu in zip(ca["flights"], cu["flights"], strict=True):
        assert len(fa["windows"]) == len(fu["windows"]) > 0
        for wa, wu in zip(fa["windows"], fu["windows"], strict=True):
            np.testing.assert_allclose(wa["u"], wu["u"], atol=1e-4)
    for q in ("max_per_rotor", "thrust_curve", "com_offset_y", "max_rotor_2"):
        qa, qu = ca["learned"][q], cu["learned"][q]
        assert abs(qa["mean"] - qu["mean"]) < 0.35 * max(qa["std"], qu["std"]), (q, qa, qu)
        assert qa["low"] < qu["high"] and qu["low"] < qa["high"]
