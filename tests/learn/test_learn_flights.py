"""What ``pushsafe learn`` reads: a flight listed twice is refused; an offset per flight or for all."""

from __future__ import annotations

import csv

import numpy as np
import pytest

pytest.importorskip("pyulog")

from learnsynth import BELIEF, truth, write_flight  # noqa: E402

from pushsafe.learn import read_flights, read_windows  # noqa: E402
from pushsafe.logs.ulog_writer import write_px4_flight  # noqa: E402


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    root = tmp_path_factory.mktemp("fl")
    logs = write_flight(root / "f", truth(), 60, 10, seed=1)
    return root, logs


def test_a_flight_listed_twice_is_refused(flight, one_line_error):
    root, logs = flight
    m = root / "dup.csv"
    row = f"60,10,success,{logs.wrench},{logs.attitude},{logs.motors}\n"
    m.write_text("beta_deg,phi_deg,outcome,wrench,attitude,motors\n" + row + row)
    one_line_error(["learn", m, "--headroom", "0.05"], "row 2", "the same flight as", "row 1")


def test_a_ulog_on_its_own_clock_takes_the_manifest_s_offset(flight, one_line_error):
    """F12: a ULog whose clock starts 5 s later than the wrench's."""
    root, logs = flight
    rows = list(csv.reader(logs.attitude.open()))[1:]
    t = np.array([float(r[0]) for r in rows])
    q = np.array([[float(x) for x in r[1:5]] for r in rows])
    mrows = list(csv.reader(logs.motors.open()))[1:]
    u = np.array([[float(x) for x in r[1:]] for r in mrows])
    ulg = root / "late.ulg"
    if not ulg.exists():
        write_px4_flight(ulg, t, q, u, thrust_model_factor=0.3, rotors_px_py=[(r.px, r.py)
                         for r in BELIEF.rotors], hover_ratio=0.6, start_us=5_000_000)  # fmt: skip
    m = root / "late.csv"
    m.write_text(f"beta_deg,phi_deg,outcome,offset,logs\n60,10,success,-5,{ulg};{logs.wrench}\n")
    (fl,) = read_flights(m)
    assert fl.offset == -5.0
    got = read_windows(fl, BELIEF)
    assert any(w.kind == "contact" for w in got.windows), got.notes
    m.write_text(f"beta_deg,phi_deg,outcome,offset,logs\n60,10,success,soon,{ulg};{logs.wrench}\n")
    one_line_error(["learn", m], "row 1", "offset 'soon'")
    one_line_error(["learn", m, "--offset", "x"], "--offset 'x'")


def test_a_case_folder_in_the_logs_column_is_read(flight, tmp_path):
    """F15: a folder of a case's logs in ``logs`` was silently outcome-only."""
    root, logs = flight
    m = root / "folder.csv"
    m.write_text(f"beta_deg,phi_deg,outcome,logs\n60,10,success,{logs.wrench.parent}\n")
    (fl,) = read_flights(m)
    assert fl.logs is not None and fl.logs.wrench == logs.wrench
    assert any(w.kind == "contact" for w in read_windows(fl, BELIEF).windows)
    empty = tmp_path / "empty"
    empty.mkdir()
    m.write_text(f"beta_deg,phi_deg,outcome,logs\n60,10,success,{empty}\n")
    with pytest.raises(Exception, match="a folder with no log the readers take"):
        read_flights(m)
