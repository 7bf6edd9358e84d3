"""The log-source interface (:mod:`pushsafe.logs.sources`) and the shared thrust curve."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("rosbags")

from logsynth import EVENTS, PLATFORM, ULOG_DIR, push  # noqa: E402

from pushsafe.errors import PushsafeError  # noqa: E402
from pushsafe.logs.sources import FileSource, LogSource, ULogSource, open_source  # noqa: E402
from pushsafe.logs.validate import validate, validate_logs  # noqa: E402
from pushsafe.logs.wrench import read_attitude, read_wrench  # noqa: E402
from pushsafe.logs.writers import (  # noqa: E402
    write_attitude_csv,
    write_wrench_csv,
)
from pushsafe.platform import ThrustCurve  # noqa: E402


@pytest.mark.parametrize("k", [0.0, 0.2, 0.5, 1.0])
def test_thrust_curve_inverse_round_trips(k):
    c = ThrustCurve(k)
    u = np.linspace(0, 1, 101)
    r = c.ratio(u)
    assert r[0] == 0 and r[-1] == pytest.approx(1.0)
    assert np.all(np.diff(r) > 0)  # monotone on [0, 1]
    assert np.allclose(c.command(r), u, atol=1e-12)


@pytest.mark.parametrize("k", [-0.1, 1.5, float("nan")])
def test_thrust_curve_refuses_out_of_range(k):
    with pytest.raises(PushsafeError, match="^thrust_curve = ") as info:
        ThrustCurve(k)
    assert info.value.param == "thrust_curve"


def test_open_source_picks_the_reader_by_kind(tmp_path):
    t, w, q = push(dt=0.01)
    a = write_attitude_csv(tmp_path / "a.csv", t, q)
    src = open_source(a)
    assert isinstance(src, FileSource) and isinstance(src, LogSource)
    assert src.motors(4) is None and src.utc_offset() is None and src.health() == {}
    if ULOG_DIR.is_dir():
        u = open_source(EVENTS)
        assert isinstance(u, ULogSource) and isinstance(u, LogSource)
        assert set(u.health()) >= {"file_corruption", "truncated", "dropouts"}
    with pytest.raises(PushsafeError, match="^kind") as info:
        open_source(a, kind="parquet")
    assert info.value.param == "kind"


def test_validate_logs_equals_validate_on_the_series(tmp_path):
    t, w, q = push(dt=0.005)
    wr = write_wrench_csv(tmp_path / "w.csv", t, w)
    at = write_attitude_csv(tmp_path / "a.csv", t, q)
    one = validate_logs(wr, at, "x500-paper", 60.0)
    two = validate(read_wrench(wr), read_attitude(at), PLATFORM, 60.0)
    assert [x.to_dict() for x in one.windows] == [x.to_dict() for x in two.windows]
