"""The varied keys of :func:`~pushsafe.optimize.optimize`: ``SECTION.KEY=LOW:HIGH``, checked
against the platform file.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from ..errors import PlatformError, PushsafeError
from ..platform import platform_from_dict

__all__ = ["MAX_KEYS", "Vary", "parse_vary"]

#: At most this many keys are varied at once (the grid grows as points ** keys).
MAX_KEYS = 4

_KEY_RE = re.compile(r"[A-Za-z_]\w*(\[\d+\])?(\.[A-Za-z_]\w*(\[\d+\])?)*")
_NUMBER_RE = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?")


# -- the varied keys -----------------------------------------------------------
@dataclass(frozen=True)
class Vary:
    """One varied key of the platform file and its bounds.

    Attributes
    ----------
    key : str
        Dotted path in the platform file, e.g. ``manipulator.b1`` or
        ``vehicle.rotors[0].px``.
    low, high : float
        Bounds, in the key's unit (``low < high``).
    """

    key: str
    low: float
    high: float

    @property
    def path(self) -> tuple[str | int, ...]:
        """The key as dictionary keys and list indices."""
        out: list[str | int] = []
        for part in self.key.split("."):
            m = re.fullmatch(r"(\w+)\[(\d+)\]", part)
            out += [m.group(1), int(m.group(2))] if m else [part]
        return tuple(out)

    def text(self) -> str:
        """``KEY=LOW:HIGH`` as given on the command line."""
        return f"{self.key}={self.low:g}:{self.high:g}"


def parse_vary(text: str) -> Vary:
    """``"manipulator.b1=0.05:0.3"`` -> :class:`Vary`; one line naming it if malformed.

    Examples
    --------
    >>> parse_vary("manipulator.b1=0.05:0.3")
    Vary(key='manipulator.b1', low=0.05, high=0.3)
    """
    key, sep, rng = str(text).partition("=")
    key = key.strip()
    lo_s, sep2, hi_s = rng.partition(":")
    if not sep or not sep2 or not _KEY_RE.fullmatch(key):
        raise PushsafeError(
            f"vary {text!r}: expected SECTION.KEY=LOW:HIGH, e.g. manipulator.b1=0.05:0.3",
            param="vary",
        )
    vals = []
    for part in (lo_s.strip(), hi_s.strip()):
        try:
            v = float(part)
        except ValueError:
            raise PushsafeError(f"vary {text!r}: {part!r} is not a number", param="vary") from None
        if not math.isfinite(v):
            raise PushsafeError(f"vary {text!r}: {part!r} is not a finite number", param="vary")
        vals.append(v)
    if not vals[0] < vals[1]:
        raise PushsafeError(
            f"vary {key}={lo_s.strip()}:{hi_s.strip()}: LOW = {vals[0]:g} must be below "
            f"HIGH = {vals[1]:g}",
            param="vary",
        )
    return Vary(key, vals[0], vals[1])


_MISSING = object()


def _get(data: Any, path: Sequence[str | int]) -> Any:
    node = data
    for part in path:
        if isinstance(part, int):
            if not isinstance(node, list) or part >= len(node):
                return _MISSING
        elif not isinstance(node, dict) or part not in node:
            return _MISSING
        node = node[part]
    return node


def _with_values(base: dict, paths: Sequence[tuple], values: Sequence[float]) -> dict:
    """A copy of ``base`` with each path set (only the containers on the paths are copied)."""
    out = dict(base)
    for path, value in zip(paths, values, strict=True):
        node: Any = out
        for part in path[:-1]:
            child = node[part] if isinstance(node, list) or part in node else {}
            child = list(child) if isinstance(child, list) else dict(child)
            node[part] = child
            node = child
        node[path[-1]] = float(value)
    return out


def _reason_kind(message: str) -> str:
    """A check's message without its numbers: candidates skipped for one reason count as one."""
    return _NUMBER_RE.sub("#", message)


def _is_range_error(message: str, key: str) -> bool:
    """Whether a platform error is about ``key``'s own value (outside its allowed range).

    The platform's checks word a value outside a key's range as ``KEY = V UNIT is out of
    range; allowed ...`` and a non-number as ``KEY = V is not a number``; other errors
    (cannot hover, a layout check) depend on the combination and only skip a candidate.
    """
    return message.startswith(f"{key} ") and (
        "out of range" in message or "not a number" in message
    )


#: Keys of a platform file that describe the world or the file, not what a team builds.
NOT_DESIGN = {
    "g": "gravity",
    "thrust.hover_ratio": "a measurement of the vehicle (vary thrust.max_per_rotor instead)",
    "vehicle.com_offset": "where the CoM is found to be",
    "simulation.log_noise": "the logs' noise",
}


def _check_vary(data: dict, source: str, vary: Sequence[Vary]) -> None:
    """Refuse an unknown key, a non-numeric key, a duplicate, or a bound outside a key's range."""
    if not vary:
        raise PushsafeError("vary: give at least one SECTION.KEY=LOW:HIGH", param="vary")
    if len(vary) > MAX_KEYS:
        raise PushsafeError(
            f"vary: {len(vary)} keys given; at most {MAX_KEYS} can be varied at once", param="vary"
        )
    seen = set()
    for v in vary:
        if v.key in seen:
            raise PushsafeError(f"vary {v.text()}: {v.key} is varied twice", param="vary")
        seen.add(v.key)
        if v.key in NOT_DESIGN:
            raise PushsafeError(
                f"vary {v.text()}: {v.key} is {NOT_DESIGN[v.key]}, not a design choice",
                param="vary",
            )
        have = _get(data, v.path)
        if have is not _MISSING and (isinstance(have, bool) or not isinstance(have, (int, float))):
            kind = {dict: "a table", list: "an array", str: "a string", bool: "a boolean"}.get(
                type(have), type(have).__name__
            )
            raise PushsafeError(
                f"vary {v.text()}: {v.key} is not a numeric key (it holds {kind})", param="vary"
            )
        if have is _MISSING and _get(data, v.path[:-1]) is not _MISSING:
            parent = _get(data, v.path[:-1])
            if not isinstance(parent, dict) and not isinstance(v.path[-1], int):
                raise PushsafeError(f"vary {v.text()}: unknown key {v.key}", param="vary")
        for name, bound in (("LOW", v.low), ("HIGH", v.high)):
            try:
                platform_from_dict(_with_values(data, [v.path], [bound]), source)
            except PlatformError as exc:
                msg = str(exc)
                if msg.startswith("unknown key"):
                    raise PushsafeError(f"vary {v.text()}: {msg}", param="vary") from None
                if _is_range_error(msg, v.key):
                    raise PushsafeError(
                        f"vary {v.text()}: {name} = {bound:g} is outside what {v.key} allows "
                        f"({msg})",
                        param="vary",
                    ) from None
            except (TypeError, IndexError, KeyError):
                raise PushsafeError(f"vary {v.text()}: unknown key {v.key}", param="vary") from None
