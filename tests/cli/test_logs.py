"""The log commands: parsing, exit codes, one-line errors and the shape of the output.

What the numbers mean is tested on the library in tests/logs/.
"""

from __future__ import annotations

import errno
import json
import shutil

import pytest

pytest.importorskip("pyulog")
pytest.importorskip("rosbags")

from logsynth import (  # noqa: E402
    EVENTS,
    FILL,
    NO_LOGS,
    OLD,
    ULOG_DIR,
    damaged,
    push,
    quiet_log,
    strict_json,
    ulog_with_push,
)

from pushsafe.logs.geometry import fill_placeholders, identify_geometry  # noqa: E402
from pushsafe.logs.writers import (  # noqa: E402
    write_attitude_csv,
    write_episode_mcap,
    write_motors_csv,
    write_wrench_csv,
)
from pushsafe.platform import load_platform  # noqa: E402

needs_logs = pytest.mark.skipif(not ULOG_DIR.is_dir(), reason=NO_LOGS)


@needs_logs
def test_hover_cli_json(cli):
    rc, out, err = cli(
        "identify", "hover", EVENTS, "--mass", "1.5", "--g", "9.8", "--format", "json"
    )
    assert rc == 0, err
    d = json.loads(out)
    for k in ("hover_ratio", "max_per_rotor", "source", "samples"):
        assert k in d
    assert d["max_per_rotor"] == pytest.approx(1.5 * 9.8 / d["hover_ratio"] / 4)
    rc, out, _ = cli("identify", "hover", EVENTS, "--mass", "1.5")
    assert rc == 0 and "hover_ratio C_h" in out


@needs_logs
def test_hover_last_resort_is_the_parameter_with_a_warning(cli):
    rc, out, err = cli("identify", "hover", OLD, "--mass", "2", "--format", "json")
    assert rc == 0
    d = json.loads(out)
    assert d["source"] == "MPC_THR_HOVER" and d["samples"] == 0
    assert d["hover_ratio"] == pytest.approx(0.5) and d["hover_ratio_std"] is None
    assert "warning" in err and "MPC_THR_HOVER" in err and "Traceback" not in err


@needs_logs
def test_geometry_toml_loads_once_filled(tmp_path, cli):
    out = tmp_path / "p.toml"
    rc, stdout, err = cli("identify", "geometry", EVENTS, "--out", out)
    assert rc == 0, err
    assert "fill in" in err and "vehicle.mass" in err and "manipulator.b1" in err
    text = out.read_text()
    with pytest.raises(Exception, match="missing key"):
        load_platform(out)  # placeholders are not values
    filled = tmp_path / "filled.toml"
    filled.write_text(fill_placeholders(text, FILL))
    g = identify_geometry(quiet_log(EVENTS))
    assert load_platform(filled).rotors == g.rotors or len(load_platform(filled).rotors) == 4
    # refuses to overwrite, and --set fills values directly
    rc, _, err = cli("identify", "geometry", EVENTS, "--out", out)
    assert rc == 2 and "already exists" in err
    sets = [x for k, v in FILL.items() for x in ("--set", f"{k}={v}")]
    rc, _, err = cli("identify", "geometry", EVENTS, "--out", out, "--force", *sets)
    assert rc == 0 and "fill in" not in err
    assert len(load_platform(out).rotors) == len(g.rotors) == 4


@needs_logs
def test_geometry_json_and_missing_parameters(cli):
    rc, out, _ = cli("identify", "geometry", EVENTS, "--format", "json")
    d = json.loads(out)
    assert d["n_rotors"] == 4 and "vehicle.mass" in d["placeholders"]
    rc, _, err = cli("identify", "geometry", OLD)
    assert rc == 2 and len(err.strip().splitlines()) == 1
    assert str(OLD) in err and "CA_ROTOR_COUNT" in err


@needs_logs
@pytest.mark.parametrize("kind", ["empty", "random", "truncated", "half", "header"])
@pytest.mark.parametrize("src", [EVENTS, OLD], ids=["events", "old"])
@pytest.mark.parametrize("command", ["hover", "geometry", "validate"])
def test_damaged_ulog_one_line(tmp_path, kind, src, command, cli):
    p = damaged(tmp_path, src, kind)
    if command == "hover":
        args = ["identify", "hover", p, "--mass", "2"]
    elif command == "geometry":
        args = ["identify", "geometry", p]
    else:
        w = tmp_path / "w.csv"
        w.write_text("time_s,fx,fy,fz\n0,0,0,0\n1,0,0,0\n")
        args = ["validate", "--ulog", p, "--wrench", w, "--beta", "60"]
    rc, out, err = cli(*args)
    assert rc == 2, (out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert str(p) in lines[0] or (command == "validate" and str(tmp_path) in lines[0])
    assert out == ""


@needs_logs
def test_validate_with_a_ulog(tmp_path, cli):
    """The sample log with a 10 deg roll and a matching wrench CSV, as JSON and files."""
    log_path, w = ulog_with_push(tmp_path)
    rc, out, err = cli(
        "validate",
        "--ulog",
        log_path,
        "--wrench",
        w,
        "--beta",
        "60",
        "--format",
        "json",
        "--out",
        tmp_path / "rep",
    )
    assert rc == 0, err
    d = json.loads(out)
    assert d["stats"]["n_windows"] == 1
    win = d["windows"][0]
    assert win["roll_deg"] == pytest.approx(-10, abs=1e-3)
    assert abs(win["f_rel_error"]) < 1e-3
    assert len(win["u_logged"]) == 4 and all(0 <= x <= 1 for x in win["u_logged"])
    assert d["stats"]["u_error_rms"] is not None
    assert d["health"]["truncated"] is False and "actuator_motors" in d["sources"]["motors"]
    assert (tmp_path / "rep" / "validation.png").is_file()
    # cut the ULog before the push: the attitude no longer covers the window
    cut = tmp_path / "cut.ulg"
    shutil.copy(log_path, cut)
    data = cut.read_bytes()
    cut.write_bytes(data[: int(0.4 * len(data))])
    rc, _, err = cli("validate", "--ulog", cut, "--wrench", w, "--beta", "60", "--allow-damaged")
    assert rc == 2 and str(cut) in err and "covers" in err, err


@pytest.fixture(scope="module")
def episode(tmp_path_factory):
    d = tmp_path_factory.mktemp("episode")
    t, w, q = push(dt=0.005)
    return {
        "bag": write_episode_mcap(d / "ep", t, w, q),
        "wcsv": write_wrench_csv(d / "w.csv", t, w),
        "acsv": write_attitude_csv(d / "a.csv", t, q),
        "dir": d,
    }


def test_cli_json_from_one_bag(episode, cli):
    rc, out, err = cli(
        "validate",
        "--wrench",
        str(episode["bag"]),
        "--attitude",
        str(episode["bag"]),
        "--beta",
        "60",
        "--format",
        "json",
    )
    assert rc == 0, err
    d = strict_json(out)
    assert d["stats"]["n_windows"] == 1
    assert abs(d["windows"][0]["f_rel_error"]) < 0.005
    assert d["offset_method"].startswith("auto")


def test_cli_table_and_report_from_csv(episode, tmp_path, cli):
    out_dir = tmp_path / "rep"
    rc, out, err = cli(
        "validate",
        "--wrench",
        str(episode["wcsv"]),
        "--attitude",
        str(episode["acsv"]),
        "--beta",
        "60",
        "--out",
        str(out_dir),
    )
    assert rc == 0, err
    assert "f_pred (N)" in out and "error over 1 window" in out
    png = out_dir / "validation.png"
    assert png.stat().st_size > 10_000 and png.read_bytes()[:4] == b"\x89PNG"
    md = (out_dir / "report.md").read_text()
    assert "](validation.png)" in md and "| 1 |" in md
    strict_json((out_dir / "validation.json").read_text())


def test_cli_argument_errors(episode, cli):
    bag = str(episode["bag"])
    for args, needle in [
        (["--wrench", bag, "--beta", "60"], "exactly one of --ulog"),
        (["--wrench", bag, "--attitude", bag, "--beta", "0"], "--beta"),
        (["--wrench", bag, "--attitude", bag, "--beta", "60", "--sensor-rpy", "1,2"], "three"),
        (["--wrench", bag, "--attitude", bag, "--beta", "60", "--column", "q=w"], "--column"),
    ]:
        rc, _, err = cli("validate", *args)
        assert rc == 2 and len(err.strip().splitlines()) == 1 and needle in err, err


def test_motor_order_and_motor_file_errors_name_the_right_input(episode, tmp_path, one_line_error):
    base = ["validate", "--wrench", episode["bag"], "--attitude", episode["bag"], "--beta", "60"]
    t, _, _ = push(dt=0.005)
    line = one_line_error([*base, "--motor-order", "0,0,1,2"], "--motor-order 0,0,1,2: channel 0")
    assert "motor_order" not in line
    three = write_motors_csv(tmp_path / "m3.csv", t, 0.5 + 0 * t[:, None].repeat(3, 1))
    line = one_line_error([*base, "--motors", three], str(three), "3 motor channel")
    assert "--motor-order" not in line
    five = write_motors_csv(tmp_path / "m5.csv", t, 5 + 0 * t[:, None].repeat(4, 1))
    one_line_error([*base, "--motors", five], str(five), "column u1", "value 5 ")
    one_line_error([*base, "--sensor-rpy", "1,2"], "--sensor-rpy", "three")


def test_offset_is_printed_in_full(episode, tmp_path, cli):
    t, w, q = push(dt=0.005)
    big = 1710773360.0
    wr = write_wrench_csv(tmp_path / "w.csv", t + big, w)
    at = write_attitude_csv(tmp_path / "a.csv", t, q)
    rc, out, err = cli(
        "validate", "--wrench", wr, "--attitude", at, "--beta", "60", "--offset", str(big)
    )
    assert rc == 0, err
    assert "time offset: 1710773360.000 s (given)" in out


@needs_logs
def test_validate_prints_the_log_health_in_words(tmp_path, cli):
    log_path, w = ulog_with_push(tmp_path)
    rc, out, err = cli("validate", "--ulog", log_path, "--wrench", w, "--beta", "60")
    assert rc == 0, err
    assert "log health: intact" in out and "{" not in out


@needs_logs
def test_hover_fallbacks_are_said_once_on_stderr(cli):
    rc, out, err = cli("identify", "hover", OLD, "--mass", "2")
    assert rc == 0, err
    assert err.count("MPC_THR_HOVER") == 1
    assert not [ln for ln in out.splitlines() if ln.startswith("note:") and "MPC_THR" in ln]
    rc, out, err = cli("identify", "hover", EVENTS, "--mass", "2", "--name", "hover=nosuch")
    assert rc == 0, err
    assert "pushsafe: warning:" in err and "hover=nosuch" in err
    assert "thrust_setpoint" in out


@needs_logs
def test_geometry_set_is_checked_and_rotors_count_from_one(tmp_path, cli, one_line_error):
    one_line_error(
        ["identify", "geometry", EVENTS, "--set", "vehicle.mass=-2"], "--set vehicle.mass"
    )
    rc, out, _ = cli("identify", "geometry", EVENTS, "--format", "table")
    assert rc == 0
    assert [ln.split()[0] for ln in out.splitlines()[4:8]] == ["1", "2", "3", "4"]


@needs_logs
def test_hover_window_outside_the_log(tmp_path, one_line_error):
    line = one_line_error(["identify", "hover", EVENTS, "--mass", "2", "--window", "0:10"])
    assert "outside the log" in line and "damaged" not in line
    one_line_error(["identify", "hover", EVENTS, "--mass", "2", "--window", "5"], "--window")
    one_line_error(["identify", "hover", EVENTS, "--mass", "-2"], "--mass -2 kg")


def test_validate_out_on_a_read_only_folder(episode, tmpfs, one_line_error, tmpfs_mounts):
    (tmpfs / "keep.txt").write_text("before")
    tmpfs_mounts.make_read_only(tmpfs)
    args = ["validate", "--wrench", episode["bag"], "--attitude", episode["bag"], "--beta", "60"]
    line = one_line_error([*args, "--out", tmpfs], str(tmpfs), "Read-only file system")
    assert line.startswith("pushsafe validate: error: --out")
    assert sorted(p.name for p in tmpfs.iterdir()) == ["keep.txt"]
    geo = ["identify", "geometry", EVENTS, "--out", tmpfs / "p.toml"]
    if ULOG_DIR.is_dir():
        one_line_error(geo, str(tmpfs), "Read-only file system")


def test_validate_out_on_a_full_disk_keeps_the_previous_report(episode, tmpfs, cli, one_line_error):
    args = ["validate", "--wrench", episode["wcsv"], "--attitude", episode["acsv"], "--beta", "60"]
    rc, _, err = cli(*args, "--format", "json", "--out", tmpfs / "rep")
    if rc != 0:
        pytest.skip(f"the first report does not fit a 1 MiB tmpfs: {err.strip()}")
    before = {p.name: p.read_bytes() for p in (tmpfs / "rep").iterdir()}
    free = shutil.disk_usage(tmpfs).free
    with open(tmpfs / "filler", "wb") as fh:
        try:
            fh.write(b"x" * free)
        except OSError as exc:
            assert exc.errno == errno.ENOSPC
    one_line_error([*args, "--model", "paper", "--out", tmpfs / "rep"], "No space left")
    after = {p.name: p.read_bytes() for p in (tmpfs / "rep").iterdir()}
    assert after == before  # nothing half-written, no temporary file left
