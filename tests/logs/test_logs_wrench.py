"""Readers (:mod:`pushsafe.logs.wrench`) and writers (:mod:`pushsafe.logs.writers`) of
force/torque and attitude records (bags, CSV), and damaged files.

Every bag here is written by the test itself with rosbags; nothing needs ../shared.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rosbags")

from logsynth import push  # noqa: E402

from pushsafe.errors import InputFileError, PushsafeError  # noqa: E402
from pushsafe.geometry import quat_to_roll, roll_to_quat  # noqa: E402
from pushsafe.logs.validate import validate_logs  # noqa: E402
from pushsafe.logs.wrench import (  # noqa: E402
    file_kind,
    read_attitude,
    read_motors_csv,
    read_wrench,
)
from pushsafe.logs.writers import (  # noqa: E402
    STORAGES,
    write_attitude_csv,
    write_episode_bag,
    write_episode_mcap,
    write_motors_csv,
    write_wrench_csv,
)


def synthetic(n: int = 600, dt: float = 0.01, force: float = 5.0, roll_deg: float = -10.0):
    """A push: constant force along the sensor z axis in the middle third, a roll step."""
    t = np.arange(n) * dt + 100.0
    w = np.zeros((n, 6))
    on = (t > t[0] + n * dt / 3) & (t < t[0] + 2 * n * dt / 3)
    w[on, 2] = force
    w[:, 3] = 0.01  # a torque, to check it travels
    roll = np.where(t > t[0] + n * dt / 4, np.radians(roll_deg), 0.0)
    return t, w, roll_to_quat(roll)


def assert_one_line_error(wrench: Path, attitude: Path, path: Path, *needles: str, **kw) -> str:
    """validate_logs on these files raises one InputFileError line naming ``path``."""
    with pytest.raises(InputFileError) as info:
        validate_logs(wrench, attitude, "x500-paper", 60.0, **kw)
    line = str(info.value)
    assert "\n" not in line and str(path) in line, line
    for n in needles:
        assert n in line, line
    return line


# -- roll convention ----------------------------------------------------------------
def _quat_mul(a, b):
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


def _euler_quat(roll, pitch, yaw):
    def ax(k, a):
        q = np.zeros(4)
        q[0], q[k] = np.cos(a / 2), np.sin(a / 2)
        return q

    return _quat_mul(_quat_mul(ax(3, yaw), ax(2, pitch)), ax(1, roll))


def test_roll_round_trip():
    r = np.radians(np.linspace(-80, 80, 33))
    assert np.allclose(quat_to_roll(roll_to_quat(r)), r, atol=1e-12)


@pytest.mark.parametrize("roll,pitch,yaw", [(0.2, 0.1, 1.0), (-0.3, -0.05, -2.5), (0.17, 0.0, 0.0)])
def test_roll_is_the_same_in_frd_ned_and_flu_zup(roll, pitch, yaw):
    # q_FLU->up = Rx(pi) q_FRD->NED Rx(pi)^-1: both frames turned by 180 deg about x
    q_frd = _euler_quat(roll, pitch, yaw)
    rx = np.array([0.0, 1.0, 0.0, 0.0])
    q_flu = _quat_mul(_quat_mul(rx, q_frd), rx * np.array([1, -1, -1, -1]))
    assert quat_to_roll(q_frd) == pytest.approx(roll, abs=1e-12)
    assert quat_to_roll(q_flu) == pytest.approx(roll, abs=1e-12)
    # independent of heading
    assert quat_to_roll(_euler_quat(roll, pitch, yaw + 1.0)) == pytest.approx(roll, abs=1e-12)


# -- round trips ----------------------------------------------------------------------
@pytest.mark.parametrize("storage", STORAGES)
def test_bag_round_trip(tmp_path, storage):
    t, w, q = synthetic()
    p = tmp_path / ("ep.bag" if storage == "ros1" else "ep")
    write_episode_bag(p, t, w, q, storage=storage)
    ws = read_wrench(p)
    assert np.allclose(ws.t, t, atol=1e-9)
    assert np.allclose(ws.force, w[:, :3]) and np.allclose(ws.torque, w[:, 3:])
    assert ws.frame_id == "ft_sensor" and "/ft_sensor/wrench" in ws.source
    at = read_attitude(p)
    assert np.allclose(at.t, t, atol=1e-9)
    assert np.allclose(at.roll, quat_to_roll(q), atol=1e-12)


def test_bare_mcap_file_is_read(tmp_path):
    t, w, q = synthetic(n=50)
    p = write_episode_mcap(tmp_path / "ep", t, w, q)
    mcap = next(p.glob("*.mcap"))
    assert np.allclose(read_wrench(mcap).force, w[:, :3])


def test_csv_round_trip(tmp_path):
    t, w, q = synthetic(n=80)
    ws = read_wrench(write_wrench_csv(tmp_path / "w.csv", t, w))
    assert np.array_equal(ws.t, t) and np.array_equal(ws.force, w[:, :3])
    at = read_attitude(write_attitude_csv(tmp_path / "a.csv", t, q))
    assert np.allclose(at.roll, quat_to_roll(q), atol=1e-12)


def test_csv_roll_column_overrides_and_comments(tmp_path):
    p = tmp_path / "a.csv"
    p.write_text("# roll log\nT,phi\n0.0,0\n0.5,-10\n1.0,-10\n")
    at = read_attitude(p, columns={"time_s": "T", "roll_deg": "phi"})
    assert np.allclose(np.degrees(at.roll), [0, -10, -10])
    p2 = tmp_path / "w.csv"
    p2.write_text("t,Fx,Fy,Fz\n0,1,2,3\n1,1,2,4\n")
    ws = read_wrench(p2, columns={"time_s": "t", "fx": "Fx", "fy": "Fy", "fz": "Fz"})
    assert np.allclose(ws.force[:, 2], [3, 4]) and np.all(np.isnan(ws.torque))


def test_writers_refuse_bad_input(tmp_path):
    t, w, q = synthetic(n=10)
    with pytest.raises(PushsafeError, match="wrench must have shape"):
        write_wrench_csv(tmp_path / "w.csv", t, w[:, :2])
    with pytest.raises(PushsafeError, match="quat must have shape"):
        write_episode_mcap(tmp_path / "b", t, w, q[:5])
    write_wrench_csv(tmp_path / "x.csv", t, w)
    with pytest.raises(PushsafeError, match="already exists"):
        write_wrench_csv(tmp_path / "x.csv", t, w)


def test_topic_choice_and_errors(tmp_path):
    t, w, q = synthetic(n=30)
    p = write_episode_mcap(tmp_path / "ep", t, w, q)
    with pytest.raises(
        InputFileError,
        match=r"topic '/nope' is not in the bag; topics present: "
        r".*/ft_sensor/wrench \(geometry_msgs/msg/WrenchStamped\)",
    ):
        read_wrench(p, topic="/nope")
    with pytest.raises(
        InputFileError,
        match="has type geometry_msgs/msg/QuaternionStamped, "
        "expected geometry_msgs/msg/WrenchStamped",
    ):
        read_wrench(p, topic="/vehicle/attitude")
    # a bag with only the wrench: no attitude topic to choose
    p2 = write_episode_mcap(tmp_path / "w_only", t, w, None)
    with pytest.raises(InputFileError, match="cannot choose the attitude topic"):
        read_attitude(p2)


def test_zero_header_stamps_fall_back_to_record_time(tmp_path):
    t, w, q = synthetic(n=20)
    p = write_episode_mcap(tmp_path / "ep", np.zeros_like(t), w, q)  # every stamp 0
    with pytest.warns(UserWarning, match="header.stamp"):
        ws = read_wrench(p)
    assert ws.t.size == 20


# -- damaged files, through the library's one call ---------------------------------------
@pytest.fixture
def good_pair(tmp_path):
    t, w, q = synthetic()
    bag = write_episode_mcap(tmp_path / "good", t, w, q)
    return tmp_path, bag, t, w, q


def test_missing_metadata(good_pair):
    tmp, bag, *_ = good_pair
    (bag / "metadata.yaml").unlink()
    assert_one_line_error(bag, bag, bag, "metadata.yaml")


def test_wrong_type_on_wrench_topic(good_pair):
    tmp, bag, *_ = good_pair
    assert_one_line_error(
        bag, bag, bag, "expected geometry_msgs/msg/WrenchStamped", wrench_topic="/vehicle/attitude"
    )


def test_missing_topic_lists_topics(good_pair):
    tmp, bag, *_ = good_pair
    line = assert_one_line_error(bag, bag, bag, "'/force'", wrench_topic="/force")
    assert "/ft_sensor/wrench" in line and "/vehicle/attitude" in line


@pytest.mark.parametrize("storage", STORAGES)
@pytest.mark.parametrize("damage", ["empty", "random", "truncated", "half"])
def test_damaged_bags(tmp_path, storage, damage):
    t, w, q = synthetic()
    p = tmp_path / ("ep.bag" if storage == "ros1" else "ep")
    write_episode_bag(p, t, w, q, storage=storage)
    if storage == "ros1":
        target = p
    else:
        target = next(x for x in p.iterdir() if x.suffix in (".mcap", ".db3"))
    data = target.read_bytes()
    rng = np.random.default_rng(7)
    if damage == "empty":
        new = b""
    elif damage == "random":
        new = rng.bytes(len(data))
    elif damage == "truncated":
        new = data[: int(0.6 * len(data))]
    else:
        new = data[: len(data) // 2] + rng.bytes(len(data) - len(data) // 2)
    target.write_bytes(new)
    assert_one_line_error(p, p, p)


@pytest.mark.parametrize(
    "content,needle",
    [
        ("", "empty"),
        ("time_s,fx,fy\n0,1,2\n", "missing column(s) fz"),
        ("time_s,fx,fy,fz,tx,ty,tz\n0,0,0,1,0,0,0\n0.01,0,0,1,0,0", "line 3 has 6 fields"),
        ("time_s,fx,fy,fz\n0,0,0,abc\n", "line 2: a value is not a number"),
        ("time_s,fx,fy,fz\n0,0,0,nan\n", "not finite"),
        ("time_s,fx,fy,fz\n1,0,0,1\n0,0,0,1\n", "decreases"),
        ("time_s,fx,fy,fz\n", "no data rows"),
    ],
)
def test_damaged_csv(tmp_path, content, needle):
    t, w, q = synthetic()
    att = write_attitude_csv(tmp_path / "a.csv", t, q)
    p = tmp_path / "w.csv"
    p.write_text(content)
    assert_one_line_error(p, att, p, needle)


def test_random_and_half_overwritten_csv(tmp_path):
    t, w, q = synthetic()
    att = write_attitude_csv(tmp_path / "a.csv", t, q)
    good = write_wrench_csv(tmp_path / "w.csv", t, w).read_bytes()
    rng = np.random.default_rng(3)
    for name, data in [
        ("rand.csv", rng.bytes(4000)),
        ("half.csv", good[: len(good) // 2] + rng.bytes(len(good) - len(good) // 2)),
    ]:
        p = tmp_path / name
        p.write_bytes(data)
        assert_one_line_error(p, att, p)


def test_file_kind_rejects(tmp_path):
    with pytest.raises(InputFileError, match="no such file"):
        file_kind(tmp_path / "nothing.bag")
    (tmp_path / "x.json").write_text("{}")
    with pytest.raises(InputFileError, match="unknown kind of file"):
        file_kind(tmp_path / "x.json")
    t, w, q = synthetic(n=10)
    bag = write_episode_bag(tmp_path / "sq", t, w, q, storage="sqlite3")
    db3 = next(bag.glob("*.db3"))
    shutil.copy(db3, tmp_path / "loose.db3")
    with pytest.raises(InputFileError, match="give the ROS 2 bag folder"):
        file_kind(tmp_path / "loose.db3")


def test_motors_csv_round_trip_and_errors(tmp_path):
    t = np.linspace(0, 1, 11)
    u = np.random.default_rng(0).uniform(0, 1, (11, 4))
    m = read_motors_csv(write_motors_csv(tmp_path / "m.csv", t, u))
    assert np.array_equal(m.u, u) and np.array_equal(m.t, t)
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,a,b\n0,1,2\n")
    with pytest.raises(InputFileError, match="no motor columns u1"):
        read_motors_csv(bad)


@pytest.mark.parametrize("kind", ["wrench", "attitude", "motors"])
def test_csv_readers_accept_a_byte_order_mark(tmp_path, kind):
    t, w, q = push(dt=0.05)
    if kind == "wrench":
        p, read = write_wrench_csv(tmp_path / "x.csv", t, w), read_wrench
    elif kind == "attitude":
        p, read = write_attitude_csv(tmp_path / "x.csv", t, q), read_attitude
    else:
        p, read = write_motors_csv(tmp_path / "x.csv", t, 0.5 + 0 * w[:, :4]), read_motors_csv
    plain = read(p)
    p.write_bytes(b"\xef\xbb\xbf" + p.read_bytes())
    bom = read(p)
    assert np.array_equal(plain.t, bom.t)
