"""The control headroom: how far below its ceiling a rotor's static thrust must stay to hold a push.

A push whose static demand is below the ceiling can still fail: the attitude
loop needs room above the quasi-static command for its transients (the
impact, the roll ramp). The simulator measures that room for a platform and
its controller, per case: the nominal push is flown with the rotor ceiling
lowered until it saturates, by bisection on the largest rotor's static share
``s = max_i t_i / T_max`` (the thrusts of the statics, consistent model),
between a share of 0.8 that holds and 1.0 that does not. The headroom is
``h = 1 - s*``, with ``s*`` the middle of the last bracket: a push holds when
its static share stays below ``1 - h``. The ceiling is the only thing
changed (the controller never reads it), so this is the vehicle whose real
ceiling is lower than believed; the thrust curve does not enter (the
simulator's rotors make the thrust asked of them, clipped at the ceiling).

Measured once per platform, controller, episode timing and judge (their
hash is the cache key), for each case asked, and kept in a JSON file in the
user's cache folder (``$PUSHSAFE_CACHE_DIR``, else ``$XDG_CACHE_HOME/pushsafe``,
else ``~/.cache/pushsafe``). A case not measured takes the largest headroom
measured (the cautious choice), and says so.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from .._util import atomic_write, json_ready
from ..errors import PushsafeError
from ..platform import Platform

__all__ = [
    "HEADROOM_STD",
    "Headroom",
    "cache_dir",
    "headroom_key",
    "measure_headroom",
]

#: Standard deviation given to a measured headroom, share of ``T_max``. It stands for what the
#: measurement did not vary: the CoM offset and the initial perturbation change the transient by
#: about a percent of the ceiling; the bisection's own resolution (0.2 %) is smaller.
HEADROOM_STD = 0.01

#: Bracket of the bisection, largest rotor's static share of the ceiling.
SHARE_BRACKET = (0.8, 1.0)


@dataclass(frozen=True)
class Headroom:
    """Control headroom per case, share of ``T_max``.

    Attributes
    ----------
    cases : tuple of (float, float, float)
        ``(beta_deg, phi_deg, h)`` for each case measured (magnitudes).
    default : float
        ``h`` of a case not measured.
    std : float
        Its standard deviation (share of ``T_max``).
    method : str
        How it was found, in words.
    key : str
        The cache key (platform + controller hash); empty for a given value.
    notes : tuple of str
        Cases whose headroom could not be measured, and why.
    """

    cases: tuple[tuple[float, float, float], ...] = ()
    default: float = 0.05
    std: float = HEADROOM_STD
    method: str = ""
    key: str = ""
    notes: tuple[str, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        for name, v in (("headroom", self.default), ("headroom_std", self.std)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and 0 <= v < 0.5):
                raise PushsafeError(f"{name} = {v!r}: must be in [0, 0.5)", param=name)

    @classmethod
    def given(cls, h: float, std: float = HEADROOM_STD) -> Headroom:
        """One headroom for every case, as given (not measured)."""
        return cls((), float(h), float(std), f"given: h = {h:g} for every case")

    def at(self, beta_deg: float, phi_deg: float) -> tuple[float, bool]:
        """``(h, measured)`` for the case ``(|beta|, |phi|)``."""
        b, f = abs(beta_deg), abs(phi_deg)
        for cb, cf, h in self.cases:
            if abs(cb - b) < 1e-9 and abs(cf - f) < 1e-9:
                return h, True
        return self.default, False

    def describe(self) -> str:
        """One line for the output."""
        if not self.cases:
            return f"control headroom h = {self.default:.3f} +- {self.std:.3f} ({self.method})"
        hs = [h for *_, h in self.cases]
        return (
            f"control headroom h = {min(hs):.3f} .. {max(hs):.3f} over {len(hs)} measured "
            f"case(s) (+- {self.std:.3f}; {self.default:.3f} where not measured): {self.method}"
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (reads back with :meth:`from_dict`)."""
        return json_ready(
            {
                "cases": [{"beta_deg": b, "phi_deg": f, "h": h} for b, f, h in self.cases],
                "default": self.default,
                "std": self.std,
                "method": self.method,
                "key": self.key,
                "notes": list(self.notes),
            }
        )

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Headroom:
        """The inverse of :meth:`to_dict`."""
        cases = tuple((float(c["beta_deg"]), float(c["phi_deg"]), float(c["h"])) for c in d["cases"])
        return cls(
            cases,
            float(d["default"]),
            float(d["std"]),
            str(d.get("method", "")),
            str(d.get("key", "")),
            tuple(d.get("notes", ())),
        )


def cache_dir() -> Path:
    """The folder of cached measurements (see the module docstring)."""
    env = os.environ.get("PUSHSAFE_CACHE_DIR")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "pushsafe"


def headroom_key(platform: Platform) -> str:
    """Hash of what the headroom depends on: the platform, the controller, timing and judge."""
    from .. import __version__
    from ..sim import episode, judge
    from ..sim.control import Gains

    plat = replace(platform, name="", source="")
    text = "|".join(
        [
            repr(plat),
            "InteractionController",
            repr(Gains()),
            repr(judge.LIMITS),
            f"{episode.RAMP_RATE}:{episode.MIN_RAMP}:{episode.SETTLE_TIME}:{episode.CONTROL_DT}",
            __version__,
        ]
    )
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _static_max(platform: Platform, beta_deg: float, phi_deg: float) -> float | None:
    from ..statics import domain, equilibrium

    b, f = math.radians(beta_deg), math.radians(phi_deg)
    if not bool(domain(b, f)[3]):
        return None
    return float(np.max(equilibrium(platform, b, f, "consistent").thrust))


def _bisect(platform: Platform, beta: float, phi: float, resolution: float) -> dict[str, Any]:
    from ..sim.episode import run_episode

    tm = _static_max(platform, beta, phi)
    if tm is None:
        return {"h": None, "episodes": 0, "note": "outside the model's domain"}

    def holds(share: float) -> tuple[bool, str]:
        p = replace(platform, t_max=tm / share)
        ep = run_episode(p, beta, phi)
        return ep.outcome.ok, ep.outcome.value

    lo, hi = SHARE_BRACKET
    ok_lo, why_lo = holds(lo)
    n = 1
    if not ok_lo:
        return {
            "h": None,
            "episodes": n,
            "note": f"the push fails ({why_lo}) even at a static share of {lo:g}",
        }
    ok_hi, _ = holds(hi)
    n += 1
    if ok_hi:
        return {"h": 0.0, "episodes": n, "share_holds": hi, "share_fails": None, "note": ""}
    while hi - lo > resolution:
        mid = 0.5 * (lo + hi)
        ok, _ = holds(mid)
        n += 1
        lo, hi = (mid, hi) if ok else (lo, mid)
    return {
        "h": 1.0 - 0.5 * (lo + hi),
        "episodes": n,
        "share_holds": lo,
        "share_fails": hi,
        "note": "",
    }


def measure_headroom(
    platform: Platform,
    cases: Iterable[tuple[float, float]],
    *,
    cache: Path | str | None | bool = None,
    resolution: float = 0.002,
    on_case: Callable[[float, float, bool], None] | None = None,
) -> Headroom:
    """The control headroom of ``platform`` and the default controller at each case, measured.

    Parameters
    ----------
    platform
        The vehicle as believed (the ceiling is lowered from it).
    cases
        ``(beta_deg, phi_deg)`` magnitudes.
    cache
        Folder of the cache file (None: :func:`cache_dir`; False: no cache).
    resolution
        Width of the last bisection bracket, share of ``T_max``.
    on_case
        Called ``(beta_deg, phi_deg, from_cache)`` per case (progress).

    Returns
    -------
    Headroom
        Measured cases; ``default`` is the largest measured headroom.
    """
    key = headroom_key(platform)
    path = None
    stored: dict[str, Any] = {}
    if cache is not False:
        folder = cache_dir() if cache in (None, True) else Path(cache)
        path = folder / f"headroom-{key}.json"
        if path.is_file():
            try:
                stored = json.loads(path.read_text(encoding="utf-8")).get("cases", {})
            except (OSError, ValueError):
                stored = {}  # a damaged cache is measured again
    new = False
    values, notes = [], []
    seen = set()
    for beta, phi in cases:
        b, f = abs(float(beta)), abs(float(phi))
        name = f"{b:g},{f:g}"
        if name in seen:
            continue
        seen.add(name)
        hit = name in stored
        if not hit:
            stored[name] = _bisect(platform, b, f, resolution)
            new = True
        if on_case is not None:
            on_case(b, f, hit)
        rec = stored[name]
        if rec.get("h") is None:
            notes.append(f"({b:g}, {f:g}): not measured ({rec.get('note')})")
        else:
            values.append((b, f, float(rec["h"])))
    if new and path is not None:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            doc = {"key": key, "platform": platform.name, "cases": stored}
            atomic_write(path, json.dumps(json_ready(doc), indent=2))
        except (OSError, PushsafeError):
            notes.append(f"cache {path} could not be written; measured again next time")
    default = max((h for *_, h in values), default=0.05)
    where = f"cached in {path}" if path is not None else "not cached"
    method = (
        f"simulated, nominal push with the ceiling lowered until it saturates (bisection to "
        f"{resolution:g} of T_max); {where}"
    )
    return Headroom(tuple(values), default, HEADROOM_STD, method, key, tuple(notes))
