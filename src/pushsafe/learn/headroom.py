"""The control headroom: how far below its ceiling a rotor's static thrust must stay to hold a push.

A push whose static demand is below the ceiling can still fail: the attitude
loop needs room above the quasi-static command for its transients (the
impact, the roll ramp), and not the same room on every rotor. The simulator
measures that room for a platform and its controller, per case and rotor,
from the nominal push: rotor ``i``'s room ``o_i`` is the largest excess of
its commanded thrust over its quasi-static value (the median over the hold
window) that lasts the judge's ``saturation_sustain`` (0.25 s) after the
switch to attitude control, in shares of the platform's ``T_max``. The push
is flown with the ceiling raised to twice the largest static thrust, so that
nothing saturates (the controller never reads the ceiling: its commands are
the ones a vehicle with any ceiling is asked for, until one saturates).

A push then saturates when some rotor's static share plus its room reaches
full thrust: ``max_i (t_i / T_max + o_i T_max0 / T_max) >= 1``. Checked on the
paper's platform against flying the push with the ceiling lowered until it
saturates (bisection to 0.4 % of ``T_max``), with CoM offsets of -15, 0 and
+15 mm: the two agree to 0.01 of ``T_max`` (docs/learning.md), hence
:data:`HEADROOM_STD`. The thrust curve does not enter (the simulator's rotors
make the thrust asked, clipped at the ceiling).

Measured once per platform, controller, episode timing and judge (their
hash is the cache key), for each case asked, and kept in a JSON file in the
user's cache folder (``$PUSHSAFE_CACHE_DIR``, else ``$XDG_CACHE_HOME/pushsafe``,
else ``~/.cache/pushsafe``). A case not measured takes, per rotor, the largest
room measured (the cautious choice), and says so.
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
from ..statics import domain, equilibrium

__all__ = [
    "HEADROOM_STD",
    "Headroom",
    "cache_dir",
    "headroom_key",
    "measure_headroom",
    "transient_room",
]

#: Standard deviation of a measured room, share of ``T_max``: the per-rotor room of the nominal
#: push predicts where the ceiling-lowered push saturates to within 0.01 of ``T_max`` at CoM
#: offsets of -15 to +15 mm (docs/learning.md).
HEADROOM_STD = 0.01


@dataclass(frozen=True)
class Headroom:
    """Control headroom per case and rotor, shares of the belief's ``T_max``.

    Attributes
    ----------
    cases : tuple of (float, float, tuple of float)
        ``(beta_deg, phi_deg, room)`` for each case measured (magnitudes), ``room``
        one value per rotor.
    default : float or tuple of float
        The room of a case not measured (one value, or one per rotor).
    std : float
        Its standard deviation (share of ``T_max``).
    method : str
        How it was found, in words.
    key : str
        The cache key (platform + controller hash); empty for a given value.
    notes : tuple of str
        Cases whose room could not be measured, and why.
    """

    cases: tuple[tuple[float, float, tuple[float, ...]], ...] = ()
    default: float | tuple[float, ...] = 0.05
    std: float = HEADROOM_STD
    method: str = ""
    key: str = ""
    notes: tuple[str, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        vals = [self.default] if isinstance(self.default, (int, float)) else list(self.default)
        for v in vals:
            if not (isinstance(v, (int, float)) and math.isfinite(v) and 0 <= v < 0.5):
                raise PushsafeError(f"headroom = {v!r}: must be in [0, 0.5)", param="headroom")
        s = self.std
        if not (isinstance(s, (int, float)) and math.isfinite(s) and 0 <= s < 0.5):
            raise PushsafeError(f"headroom_std = {s!r}: must be in [0, 0.5)", param="headroom")

    @classmethod
    def given(cls, h: float, std: float = HEADROOM_STD) -> Headroom:
        """One room ``h`` (share of ``T_max``) for every case and rotor, as given."""
        return cls((), float(h), float(std), f"given: h = {h:g} of T_max for every case and rotor")

    def at(self, beta_deg: float, phi_deg: float, n_rotors: int) -> tuple[np.ndarray, bool]:
        """``(room per rotor, measured)`` at the case ``(|beta|, |phi|)``."""
        b, f = abs(beta_deg), abs(phi_deg)
        for cb, cf, room in self.cases:
            if abs(cb - b) < 1e-9 and abs(cf - f) < 1e-9:
                return np.asarray(room, float), True
        return np.broadcast_to(np.asarray(self.default, float), (n_rotors,)).copy(), False

    def describe(self) -> str:
        """One line for the output."""
        if not self.cases:
            return f"control headroom {self.method} (+- {self.std:.3f})"
        hs = [max(room) for *_, room in self.cases]
        return (
            f"control headroom: largest rotor room {min(hs):.3f} .. {max(hs):.3f} of T_max over "
            f"{len(hs)} measured case(s) (+- {self.std:.3f}); {self.method}"
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (reads back with :meth:`from_dict`)."""
        return json_ready(
            {
                "cases": [
                    {"beta_deg": b, "phi_deg": f, "room": list(room)} for b, f, room in self.cases
                ],
                "default": self.default
                if isinstance(self.default, (int, float))
                else list(self.default),
                "std": self.std,
                "method": self.method,
                "key": self.key,
                "notes": list(self.notes),
            }
        )

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Headroom:
        """The inverse of :meth:`to_dict`."""
        cases = tuple(
            (float(c["beta_deg"]), float(c["phi_deg"]), tuple(float(v) for v in c["room"]))
            for c in d["cases"]
        )
        default = d["default"]
        default = float(default) if isinstance(default, (int, float)) else tuple(default)
        return cls(
            cases,
            default,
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
    from .._version import __version__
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
            "room-v1",
        ]
    )
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def transient_room(
    time: np.ndarray,
    command: np.ndarray,
    *,
    t_switch: float,
    hold_window: float,
    sustain: float,
) -> np.ndarray:
    """Each rotor's largest sustained excess of its command over the hold window's median.

    Parameters
    ----------
    time : ndarray, shape ``(k,)``
        s, uniform steps.
    command : ndarray, shape ``(k, n)``
        Commanded thrusts before saturation, N.
    t_switch
        Start of attitude control, s (before it the judge counts no saturation).
    hold_window
        The last seconds whose median is the quasi-static command.
    sustain
        How long an excess must last, s (the judge's ``saturation_sustain``).

    Returns
    -------
    ndarray, shape ``(n,)``
        N, at least 0.

    Examples
    --------
    >>> t = np.arange(0, 5, 0.01)
    >>> u = np.where((t > 2) & (t < 2.5), 7.0, 5.0)[:, None]
    >>> [round(float(x), 6) for x in transient_room(t, u, t_switch=1, hold_window=1, sustain=0.25)]
    [2.0]
    """
    from numpy.lib.stride_tricks import sliding_window_view

    hold = time >= time[-1] - hold_window
    med = np.median(command[hold], axis=0)
    d = command[time >= t_switch] - med
    dt = float(time[1] - time[0])
    k = max(1, int(math.ceil(sustain / dt - 1e-9)))
    if d.shape[0] < k:
        return np.zeros(command.shape[1])
    lasting = sliding_window_view(d, k, axis=0).min(axis=-1)
    return np.maximum(lasting.max(axis=0), 0.0)


def _measure(platform: Platform, beta: float, phi: float) -> dict[str, Any]:
    from ..sim.episode import EpisodeConfig, run_episode
    from ..sim.judge import LIMITS

    b, f = math.radians(beta), math.radians(phi)
    if not bool(domain(b, f)[3]):
        return {"room": None, "note": "outside the model's domain"}
    tm = float(np.max(equilibrium(platform, b, f, "consistent").thrust))
    # the ceiling out of reach: the transient as asked, whatever the real ceiling
    high = replace(platform, t_max=max(2.0 * tm, platform.t_max))
    cfg = EpisodeConfig.for_case(phi)
    ep = run_episode(high, beta, phi, cfg)
    if ep.outcome.value not in ("success",):
        return {
            "room": None,
            "note": f"the nominal push fails ({ep.outcome.value}) with the ceiling out of reach",
        }
    s = ep.series
    room = transient_room(
        s.time,
        s.command,
        t_switch=cfg.t_switch,
        hold_window=LIMITS.hold_window,
        sustain=LIMITS.saturation_sustain,
    )
    return {"room": [float(v) / platform.t_max for v in room], "note": ""}


def measure_headroom(
    platform: Platform,
    cases: Iterable[tuple[float, float]],
    *,
    cache: Path | str | None | bool = None,
    on_case: Callable[[float, float, bool], None] | None = None,
) -> Headroom:
    """The control headroom of ``platform`` and the default controller at each case, measured.

    Parameters
    ----------
    platform
        The vehicle as believed.
    cases
        ``(beta_deg, phi_deg)`` magnitudes.
    cache
        Folder of the cache file (None: :func:`cache_dir`; False: no cache).
    on_case
        Called ``(beta_deg, phi_deg, from_cache)`` per case (progress).

    Returns
    -------
    Headroom
        Measured cases; ``default`` is the largest room measured, per rotor.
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
    values: list[tuple[float, float, tuple[float, ...]]] = []
    notes = []
    seen = set()
    for beta, phi in cases:
        b, f = abs(float(beta)), abs(float(phi))
        name = f"{b:g},{f:g}"
        if name in seen:
            continue
        seen.add(name)
        hit = name in stored
        if not hit:
            stored[name] = _measure(platform, b, f)
            new = True
        if on_case is not None:
            on_case(b, f, hit)
        rec = stored[name]
        if rec.get("room") is None:
            notes.append(f"({b:g}, {f:g}): not measured ({rec.get('note')})")
        else:
            values.append((b, f, tuple(float(v) for v in rec["room"])))
    if new and path is not None:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            doc = {"key": key, "platform": platform.name, "cases": stored}
            atomic_write(path, json.dumps(json_ready(doc), indent=2))
        except (OSError, PushsafeError):
            notes.append(f"cache {path} could not be written; measured again next time")
    if values:
        default: float | tuple[float, ...] = tuple(
            float(v) for v in np.max(np.array([room for *_, room in values]), axis=0)
        )
    else:
        default = 0.05
        notes.append("no case measured: a room of 0.05 of T_max on every rotor is assumed")
    where = f"cached in {path}" if path is not None else "not cached"
    method = (
        "simulated: each rotor's largest excess over its quasi-static command lasting 0.25 s "
        f"in the nominal push; {where}"
    )
    return Headroom(tuple(values), default, HEADROOM_STD, method, key, tuple(notes))
