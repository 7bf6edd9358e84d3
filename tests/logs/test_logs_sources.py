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


# -- the one table of what a log file is (issue 21, item 3) --------------------------------------
def test_log_role_tells_each_kind_and_a_csv_by_its_name(tmp_path):
    from pushsafe.logs.sources import log_kind, log_role

    bag_dir = tmp_path / "run_mcap"
    bag_dir.mkdir()
    names = {
        "flight.ULG": "ulog",
        "push.mcap": "bag",
        "push.bag": "bag",
        "motors.csv": "motors",
        "push.ft.csv": "wrench",
        "my_wrench.txt": "wrench",
        "attitude.csv": "attitude",
        "timeseries.csv": None,
        "episode.json": None,
    }
    for name, role in names.items():
        assert log_role(tmp_path / name) == role, name
    assert log_role(bag_dir) == "bag" and log_kind(bag_dir).source == "file"
    assert log_kind("x.ulg").source == "ulog" and log_kind("x.png") is None


def _touch(folder, *names):
    folder.mkdir(parents=True, exist_ok=True)
    for n in names:
        if n.endswith("/"):
            (folder / n).mkdir()
            (folder / n / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
        else:
            (folder / n).write_text("x\n")
    return folder


def test_sort_logs_fills_the_roles_and_refuses_what_it_cannot_tell(tmp_path):
    from pushsafe.errors import InputFileError
    from pushsafe.logs.sources import sort_logs

    f = _touch(
        tmp_path / "a", "wrench.csv", "attitude.csv", "motors.csv", "f.ulg", "p.mcap", "t.csv"
    )
    got = sort_logs([f / "p.mcap", f / "motors.csv"], "row 1")
    assert got == {"wrench": f / "p.mcap", "attitude": f / "p.mcap", "motors": f / "motors.csv"}
    got = sort_logs([f / "p.mcap", f / "f.ulg"], "row 1")
    assert got["attitude"] == f / "f.ulg" and got["wrench"] == f / "p.mcap"
    for paths, words in (
        ([f / "t.csv"], "cannot tell its role"),
        ([f / "f.ulg", f / "attitude.csv"], "two attitude logs"),
        ([f / "gone.csv"], "no such file"),
    ):
        with pytest.raises(InputFileError, match=words) as info:
            sort_logs(paths, "row 1")
        assert str(info.value).startswith("row 1: ")


def test_folder_logs_takes_what_a_case_folder_holds(tmp_path):
    from pushsafe.logs.sources import folder_logs

    # the simulator's exports: the ROS 2 mcap folder is the bag; the CSVs their roles
    a = _touch(tmp_path / "a", "episode.bag", "episode_sqlite3/", "episode_mcap/", "timeseries.csv",
               "episode.json", "plots.png")  # fmt: skip
    assert folder_logs(a) == {"wrench": a / "episode_mcap", "attitude": a / "episode_mcap",
                              "motors": None}  # fmt: skip
    _touch(a, "wrench.csv", "attitude.csv", "motors.csv")
    assert folder_logs(a) == {"wrench": a / "wrench.csv", "attitude": a / "attitude.csv",
                              "motors": a / "motors.csv"}  # fmt: skip
    # a ULog is the attitude and carries its commands: a motors CSV beside it is not used
    b = _touch(tmp_path / "b", "wrench.csv", "motors.csv", "flight.ulg")
    assert folder_logs(b) == {"wrench": b / "wrench.csv", "attitude": b / "flight.ulg",
                              "motors": None}  # fmt: skip
    # no log at all (an episode without --truth), a plain subfolder, a hidden staging folder
    c = _touch(tmp_path / "c", "episode.json", "timeseries.csv")
    (c / "notes").mkdir()
    _touch(c / ".pushsafe-staging-x", "wrench.csv")
    assert folder_logs(c) is None and folder_logs(tmp_path / "none") is None


def test_learn_and_validate_ask_the_one_table(tmp_path, monkeypatch):
    """A suffix added to the table reaches learn's manifests, a campaign's case folders and
    validate's source; a role decided anywhere else would not see it."""
    import dataclasses

    from pushsafe.errors import InputFileError
    from pushsafe.learn.flights import FlightLogs, read_flights
    from pushsafe.logs import sources

    csv_kind = dataclasses.replace(sources.LOG_KINDS["csv"], suffixes=(".csv", ".txt", ".tsv"))
    monkeypatch.setitem(sources.LOG_KINDS, "csv", csv_kind)
    ulog_kind = dataclasses.replace(sources.LOG_KINDS["ulog"], suffixes=(".ulg", ".px4log"))
    monkeypatch.setitem(sources.LOG_KINDS, "ulog", ulog_kind)
    f = _touch(tmp_path / "camp" / "case-01_beta80_phi15", "wrench.tsv", "attitude.tsv",
               "motors.tsv")  # fmt: skip
    logs = FlightLogs.from_paths([f / "wrench.tsv", f / "attitude.tsv", f / "motors.tsv"], "r")
    assert logs == FlightLogs(f / "wrench.tsv", f / "attitude.tsv", f / "motors.tsv")
    (tmp_path / "camp" / "campaign.csv").write_text(
        "beta_deg,phi_deg,zone,risk,order,status,outcome,note\n"
        "80,15,safe,,1,done: success,success,\n"
    )
    assert read_flights(tmp_path / "camp")[0].logs == logs
    u = _touch(tmp_path / "u", "flight.px4log", "push.mcap") / "flight.px4log"
    assert FlightLogs.from_paths([u, u.parent / "push.mcap"], "r").attitude == u
    with pytest.raises(InputFileError, match="flight.px4log"):  # opened as a ULog, not a CSV
        sources.open_source(u)


def test_the_bag_readers_take_every_suffix_the_table_names(tmp_path):
    """``wrench.file_kind`` (the bag / CSV readers' own check of a file's content) accepts
    every suffix :data:`LOG_KINDS` sends to it, so the table and the readers agree."""
    from pushsafe.logs.sources import LOG_KINDS
    from pushsafe.logs.wrench import file_kind

    magic = {".bag": b"#ROSBAG V2.0\n", ".mcap": b"\x89MCAP0\r\n"}
    for kind in ("bag", "csv"):
        assert LOG_KINDS[kind].source == "file"
        for suffix in LOG_KINDS[kind].suffixes:
            p = tmp_path / f"log{suffix}"
            p.write_bytes(magic.get(suffix, b"time_s,qw,qx,qy,qz\n"))
            assert file_kind(p) in ("ros1", "mcap", "csv"), suffix
