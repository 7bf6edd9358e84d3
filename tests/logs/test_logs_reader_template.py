"""The log-reader template (:mod:`pushsafe.logs.reader_template`) works as a source."""

from __future__ import annotations

import numpy as np
import pytest
from logsynth import PLATFORM, push

from pushsafe.errors import InputFileError
from pushsafe.logs.reader_template import NpzSource
from pushsafe.logs.sources import LogSource, open_source
from pushsafe.logs.validate import validate_logs
from pushsafe.logs.windows import find_flight_windows
from pushsafe.logs.wrench import read_wrench
from pushsafe.logs.writers import write_attitude_csv, write_motors_csv, write_wrench_csv


def test_the_template_is_a_log_source_that_validates_like_a_csv(tmp_path):
    t, w, q = push(dt=0.005)
    u = np.full((t.size, 4), 0.45)
    np.savez(tmp_path / "flight.npz", t=t, quat=q, u=u)
    src = NpzSource(tmp_path / "flight.npz")
    assert isinstance(src, LogSource)
    assert src.utc_offset() is None and src.health() == {}
    wr = write_wrench_csv(tmp_path / "w.csv", t, w)
    csv = open_source(
        write_attitude_csv(tmp_path / "a.csv", t, q),
        motors=write_motors_csv(tmp_path / "m.csv", t, u),
    )
    one = validate_logs(wr, src, "x500-paper", 60.0)
    two = validate_logs(wr, csv, "x500-paper", 60.0)
    assert len(one.windows) == 1
    assert [x.to_dict() for x in one.windows] == [x.to_dict() for x in two.windows]
    fw = find_flight_windows(read_wrench(wr), src, PLATFORM)
    assert fw.quasi_static[0].u_median == pytest.approx((0.45,) * 4)


@pytest.mark.parametrize(
    "arrays,needle",
    [
        ({"t": np.arange(3.0)}, "no array 'quat' (found: t)"),
        (
            {"t": np.arange(3.0), "quat": np.ones((2, 4))},
            "'quat' has shape (2, 4), expected (3, 4)",
        ),
        (
            {"t": np.arange(3.0), "quat": np.ones((3, 3))},
            "'quat' has shape (3, 3), expected (3, 4)",
        ),
        ({"t": np.array([0.0, 2, 1]), "quat": np.ones((3, 4))}, "'t' goes backwards"),
        ({"t": np.array([0.0, np.nan, 1]), "quat": np.ones((3, 4))}, "'t' holds a non-finite"),
        ({"t": np.arange(3.0), "quat": np.ones((3, 4)), "u": np.ones(3)}, "'u' has shape (3,)"),
        ({"t": np.array(["a", "b"]), "quat": np.ones((2, 4))}, "'t' is not numeric"),
    ],
)
def test_the_template_refuses_a_bad_file_in_one_line(tmp_path, arrays, needle):
    p = tmp_path / "bad.npz"
    np.savez(p, **arrays)
    with pytest.raises(InputFileError) as info:
        NpzSource(p)
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith(str(p)) and needle in msg, msg


def test_the_template_refuses_a_missing_or_foreign_file_and_too_few_channels(tmp_path):
    with pytest.raises(InputFileError, match="not a readable .npz"):
        NpzSource(tmp_path / "missing.npz")
    (tmp_path / "x.npz").write_text("time,roll\n")
    with pytest.raises(InputFileError, match="not a readable .npz"):
        NpzSource(tmp_path / "x.npz")
    np.savez(tmp_path / "f.npz", t=np.arange(3.0), quat=np.ones((3, 4)), u=np.ones((3, 2)))
    with pytest.raises(InputFileError, match="'u' has 2 channel"):
        NpzSource(tmp_path / "f.npz").motors(4)
