"""Geometry identification (:mod:`pushsafe.logs.geometry`) on the real sample logs.

The logs are pyulog's own test data in ../shared/data/ulog/; every test here
skips with a reason where that folder is absent.
"""

from __future__ import annotations

import pytest

pytest.importorskip("pyulog")

from logsynth import EVENTS, FILL, NO_LOGS, ULOG_DIR, quiet_log  # noqa: E402

from pushsafe.errors import PushsafeError  # noqa: E402
from pushsafe.logs.geometry import identify_geometry  # noqa: E402
from pushsafe.platform import load_platform  # noqa: E402

pytestmark = [pytest.mark.shared, pytest.mark.skipif(not ULOG_DIR.is_dir(), reason=NO_LOGS)]


def test_geometry_conversion_from_frd():
    log = quiet_log(EVENTS)
    g = identify_geometry(log)
    p = log.parameters
    assert len(g.rotors) == int(p["CA_ROTOR_COUNT"]) == 4
    for i, r in enumerate(g.rotors):
        assert r.px == pytest.approx(p[f"CA_ROTOR{i}_PX"])
        assert r.py == pytest.approx(-p[f"CA_ROTOR{i}_PY"])
        assert r.km == pytest.approx(-p[f"CA_ROTOR{i}_KM"])
    # 'right' turns the layout by 180 deg about z; 'front' by -90 deg
    right = identify_geometry(log, link_side="right")
    front = identify_geometry(log, link_side="front")
    for a, b, c in zip(g.rotors, right.rotors, front.rotors, strict=True):
        assert (b.px, b.py, b.km) == pytest.approx((-a.px, -a.py, a.km))
        assert (c.px, c.py) == pytest.approx((-a.py, a.px))


def test_geometry_values_are_checked_by_the_platform_loader():
    with pytest.raises(PushsafeError, match=r"^values vehicle.mass: .*vehicle.mass = -2") as info:
        identify_geometry(quiet_log(EVENTS), values=("vehicle.mass=-2",))
    assert info.value.param == "values"
    with pytest.raises(PushsafeError, match="unknown key"):
        identify_geometry(quiet_log(EVENTS), values={"vehicle.colour": 1.0})
    # a partial, valid set is accepted; a full one loads
    g = identify_geometry(quiet_log(EVENTS), values={"vehicle.mass": 2.0})
    assert g.missing() == [k for k in FILL if k != "vehicle.mass"]
    g = identify_geometry(quiet_log(EVENTS), values=FILL)
    assert g.missing() == []


def test_geometry_numbers_rotors_from_one():
    g = identify_geometry(quiet_log(EVENTS))
    rows = [ln.split()[0] for ln in g.to_table().splitlines()[4:]]
    assert rows == ["1", "2", "3", "4"]
    assert "# rotor 1 = CA_ROTOR0" in g.to_toml()


def test_geometry_out_is_checked_before_the_log_is_read(tmp_path):
    out = tmp_path / "p.toml"
    out.write_text("old")
    with pytest.raises(PushsafeError, match="already exists") as info:
        identify_geometry(tmp_path / "no-such.ulg", out=out)  # the log is never opened
    assert info.value.param == "out" and out.read_text() == "old"
    g = identify_geometry(EVENTS, out=out, force=True, values=FILL)
    assert g.files == (str(out),) and load_platform(out).mass == 2.0
