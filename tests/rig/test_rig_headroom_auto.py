"""``pushsafe rig --headroom auto``: the headroom measured in the simulator per case (cached)."""

from __future__ import annotations

import pytest

pytest.importorskip("starlette", reason="the rig console needs pushsafe[rig]")
pytest.importorskip("uvicorn", reason="the rig console needs pushsafe[rig]")
pytest.importorskip("mujoco", reason="--headroom auto measures in the simulator (pushsafe[sim])")

from rigserver import RigProcess, call  # noqa: E402

LEARNS = 180  # s: a request that learns (seconds; more on a loaded test machine)


def test_headroom_auto_starts_and_learns(tmp_path):
    """F1: ``rig --headroom auto`` measured the headroom with Case objects (TypeError)."""
    cases = tmp_path / "cases.csv"
    cases.write_text("beta_deg,phi_deg\n90,5\n")
    cache = tmp_path / "cache"
    rig = RigProcess(
        "--cases", str(cases), "--db", str(tmp_path / "c.sqlite"), "--headroom", "auto",
        env={"PUSHSAFE_CACHE_DIR": str(cache)},
    )  # fmt: skip
    try:
        s = call(rig.url, "GET", "/api/state", timeout=LEARNS)[1]
        assert s["learning"]["on"], s["learning"]
        assert "1 measured case(s)" in s["learning"]["headroom"], s["learning"]
        assert [p.name for p in cache.glob("headroom-*.json")]  # measured once, cached
    finally:
        rig.stop()
