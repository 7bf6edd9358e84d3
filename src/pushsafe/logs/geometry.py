"""The rotor layout of a PX4 vehicle from its ULog's ``CA_ROTOR*`` parameters, as a platform TOML.

Geometry
--------
PX4 stores the layout as ``CA_ROTOR_COUNT`` and ``CA_ROTOR{i}_PX/_PY/_KM`` in
its FRD body frame. pushsafe's body frame is FLU with the surface on the
vehicle's left (``x`` forward, ``y`` towards the surface, ``z`` up): ``z`` and
``y`` flip, so ``px = PX``, ``py = -PY``; a yaw moment about ``z_FRD`` (down)
is minus the same moment about ``z_FLU`` (up), so ``km = -KM`` (PX4: ``KM > 0``
for a counter-clockwise rotor, whose drag turns the frame clockwise seen from
above, i.e. about ``+z_FRD``). A link on another side rotates the layout about
``z`` (``link_side``).

The log cannot give the masses, the link geometry and the thrust limit: they are
written as ``# FILL IN:`` placeholders (:data:`PLACEHOLDERS`), or filled from
``values`` checked by the platform loader.
"""

from __future__ import annotations

import json
import re
import tomllib
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from .._util import atomic_write, check_out_file, json_ready
from ..errors import PlatformError, PushsafeError
from ..platform import Rotor, platform_from_dict
from .report import geometry_table
from .series import LogWarning
from .ulog import FlightLog, open_log

__all__ = [
    "LINK_SIDES",
    "PLACEHOLDERS",
    "GeometryIdentification",
    "fill_placeholders",
    "identify_geometry",
    "parse_values",
]

LINK_SIDES = ("left", "right", "front", "back")

#: Keys the log cannot give, written as placeholders: (TOML path, unit and meaning).
PLACEHOLDERS = (
    ("vehicle.mass", "kg, vehicle mass m_b without the link"),
    ("manipulator.mass", "kg, link mass m_e"),
    ("manipulator.b1", "m, vehicle CoM to the joint along z_B"),
    ("manipulator.b2", "m, joint to the link CoM along the link"),
    (
        "thrust.hover_ratio",
        "C_h in (0, 1), e.g. from `pushsafe identify hover`; "
        "or give thrust.max_per_rotor (N) instead",
    ),
)
_FILL = "# FILL IN: "


def parse_values(items: tuple[str, ...] | list[str] | dict[str, float] = ()) -> dict[str, float]:
    """``("vehicle.mass=2.0", ...)`` -> ``{"vehicle.mass": 2.0}``; a dict is checked as is.

    Raises
    ------
    PushsafeError
        Not ``KEY=NUMBER`` or an unknown key (``param="values"``).
    """
    allowed = [k for k, _ in PLACEHOLDERS] + ["thrust.max_per_rotor"]
    if isinstance(items, dict):
        raw = [(f"{k}={v}", str(k), v) for k, v in items.items()]
    else:
        raw = [(i, *i.partition("=")[::2]) for i in items]
    out: dict[str, float] = {}
    for item, key, value in raw:
        key = key.strip()
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise PushsafeError(f"values {item!r}: expected KEY=NUMBER", param="values") from None
        if key not in allowed:
            raise PushsafeError(
                f"values {item!r}: unknown key {key!r}; allowed: {', '.join(allowed)}",
                param="values",
            )
        out[key] = v
    return out


@dataclass(frozen=True)
class GeometryIdentification:
    """Rotor layout read from ``CA_ROTOR*`` parameters.

    Attributes
    ----------
    rotors : tuple of Rotor
        Layout in pushsafe's body frame (FLU, surface on ``link_side``), m and N*m/N.
    rotors_px4 : tuple of tuple
        ``(PX, PY, KM)`` as logged (FRD).
    ct : tuple of float
        ``CA_ROTOR{i}_CT`` (PX4's thrust coefficient, N at full signal; a
        configured value, reported only).
    link_side : str
        Side of the vehicle the link and the surface are on.
    placeholders : tuple of str
        TOML keys the log cannot give.
    name : str
        Platform name written into the TOML.
    log : str
        The log file.
    notes : tuple of str
        Warnings.
    values : dict
        Values given for placeholders (``{"vehicle.mass": 2.1}``), checked.
    files : tuple of str
        Files written (the TOML), if any.
    """

    rotors: tuple[Rotor, ...]
    rotors_px4: tuple[tuple[float, float, float], ...]
    ct: tuple[float, ...]
    link_side: str
    placeholders: tuple[str, ...]
    name: str
    log: str
    notes: tuple[str, ...] = ()
    values: dict[str, float] = field(default_factory=dict)
    files: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return json_ready(
            {
                "log": self.log,
                "name": self.name,
                "link_side": self.link_side,
                "n_rotors": len(self.rotors),
                "rotors": [{"px": r.px, "py": r.py, "km": r.km} for r in self.rotors],
                "rotors_px4_frd": [{"PX": a, "PY": b, "KM": c} for a, b, c in self.rotors_px4],
                "ct": list(self.ct),
                "conversion": "px = PX, py = -PY, km = -KM (FRD -> FLU), then turned for link_side",
                "placeholders": list(self.placeholders),
                "values": dict(self.values),
                "missing": self.missing(),
                "notes": list(self.notes),
                "files": list(self.files),
            }
        )

    def to_table(self) -> str:
        """Human-readable rotor layout (see :func:`.report.geometry_table`)."""
        return geometry_table(self)

    def write(self, out: str | Path, *, force: bool = False) -> GeometryIdentification:
        """Write the platform TOML to ``out`` atomically (replace a file only with ``force``).

        Returns
        -------
        GeometryIdentification
            This result with :attr:`files` set.

        Raises
        ------
        OutputError
            One line naming the path and the reason; an existing file is intact.
        """
        p = check_out_file(out, force=force)
        atomic_write(p, self.to_toml())
        return replace(self, files=(str(p),))

    def to_toml(self, values: dict[str, float] | None = None) -> str:
        """Platform TOML text; keys not given are ``# FILL IN:`` placeholders.

        ``values`` maps TOML paths (``"vehicle.mass"``) to numbers; None uses
        :attr:`values`.
        """
        vals = parse_values(self.values if values is None else values)
        meaning = dict(PLACEHOLDERS)

        def line(key: str) -> str:
            short = key.split(".")[1]
            if key in vals:
                return f"{short} = {float(vals[key])!r}  # {meaning.get(key, 'N')}"
            return f"{_FILL}{short} = ?  # {meaning[key]}"

        out = [
            f"# Platform identified by `pushsafe identify geometry` from {self.log}.",
            "# Rotor layout: PX4's CA_ROTOR{i}_PX/_PY/_KM are in the FRD body frame; pushsafe's",
            "# body frame is FLU with the surface on the vehicle's left (x forward, y towards the",
            "# surface, z up): px = PX, py = -PY, km = -KM (a yaw moment about z down is minus",
            f"# the same moment about z up). Link side: {self.link_side}"
            + (" (no rotation)." if self.link_side == "left" else " (layout rotated about z)."),
            "# Lines starting with '# FILL IN:' are values the log cannot give: replace each",
            "# with `key = value` before loading this file.",
            f"name = {json.dumps(self.name)}",  # a JSON string is a valid TOML basic string
            "g = 9.81  # m/s^2",
            "",
            "[vehicle]",
            line("vehicle.mass"),
        ]
        for i, r in enumerate(self.rotors):
            px4 = self.rotors_px4[i]
            out += [
                "",
                "[[vehicle.rotors]]",
                f"# rotor {i + 1} = CA_ROTOR{i}: PX = {px4[0]:.6g}, PY = {px4[1]:.6g}, "
                f"KM = {px4[2]:.6g} (FRD)",
                # PX4 stores float32: 7 significant digits carry all of it
                f"px = {r.px:.7g}  # m",
                f"py = {r.py:.7g}  # m",
                f"km = {r.km:.7g}  # N*m/N, yaw moment about z up per newton",
            ]
        out += [
            "",
            "[manipulator]",
            line("manipulator.mass"),
            line("manipulator.b1"),
            line("manipulator.b2"),
            "",
            "[thrust]",
        ]
        if "thrust.max_per_rotor" in vals:
            out.append(line("thrust.max_per_rotor"))
        else:
            out.append(line("thrust.hover_ratio"))
        if any(self.ct):
            out.append(
                f"# (PX4's CA_ROTOR*_CT = {', '.join(f'{c:g}' for c in self.ct)} N: a configured "
                "thrust coefficient, not a measurement)"
            )
        out.append("min_per_rotor = 0.0  # N")
        return "\n".join(out) + "\n"

    def missing(self, values: dict[str, float] | None = None) -> list[str]:
        """TOML keys still to fill in once ``values`` (default :attr:`values`) are given."""
        vals = self.values if values is None else values
        miss = [k for k in self.placeholders if k not in vals]
        if "thrust.max_per_rotor" in vals and "thrust.hover_ratio" in miss:
            miss.remove("thrust.hover_ratio")
        return miss


def fill_placeholders(text: str, values: dict[str, float]) -> str:
    """Replace ``# FILL IN: key = ?`` lines of a TOML from :meth:`GeometryIdentification.to_toml`.

    Parameters
    ----------
    text
        The TOML text.
    values
        TOML paths (``"manipulator.b1"``) to numbers.
    """
    section = ""
    out = []
    for ln in text.splitlines():
        m = re.match(r"^\[+([A-Za-z_.]+)\]+", ln)
        if m:
            section = m.group(1)
        if ln.startswith(_FILL):
            key = ln[len(_FILL) :].split("=")[0].strip()
            path = f"{section}.{key}"
            if path in values:
                ln = f"{key} = {float(values[path])!r}"
        out.append(ln)
    return "\n".join(out) + "\n"


def _rotate(px: float, py: float, side: str) -> tuple[float, float]:
    # Rotation about z taking FLU (surface on the left) to a frame with y towards the surface.
    if side == "left":
        return px, py
    if side == "right":
        return -px, -py
    if side == "front":  # new y = old x, new x = -old y
        return -py, px
    return py, -px  # back: new y = -old x, new x = old y


#: Stand-in values used only to check a partly filled platform with the platform loader.
_STAND_INS = {
    "vehicle.mass": 1e-3,
    "manipulator.mass": 0.0,
    "manipulator.b1": 0.0,
    "manipulator.b2": 0.0,
    "thrust.hover_ratio": 0.5,
}


def _check_values(g: GeometryIdentification) -> None:
    """Load the TOML with the platform loader's checks, gaps filled with harmless stand-ins.

    With every value given, any failure is reported; with gaps, only failures
    that name a given key (a stand-in must not be blamed on the user).
    """
    if not g.values:
        return
    missing = g.missing()
    filled = {**{k: v for k, v in _STAND_INS.items() if k in missing}, **g.values}
    text = fill_placeholders(g.to_toml(), filled)
    try:
        platform_from_dict(tomllib.loads(text), source=g.log)
    except PlatformError as exc:
        given = [k for k in g.values if k in str(exc)]
        if missing and not given:
            return
        raise PushsafeError(
            f"values {', '.join(given) or 'given'}: the platform does not pass its checks: {exc}",
            param="values",
        ) from None


def identify_geometry(
    log: FlightLog | str | Path,
    *,
    link_side: str = "left",
    values: tuple[str, ...] | list[str] | dict[str, float] = (),
    allow_damaged: bool = False,
    out: str | Path | None = None,
    force: bool = False,
) -> GeometryIdentification:
    """Rotor layout from ``CA_ROTOR_COUNT`` and ``CA_ROTOR{i}_PX/_PY/_KM``.

    Parameters
    ----------
    log
        The flight log, or the path of a ``.ulg`` file.
    link_side
        Side of the vehicle the link (and the surface) is on: ``left``
        (pushsafe's FLU frame as is), ``right``, ``front`` or ``back``.
    values
        Values the log cannot give (``"vehicle.mass=2.1"`` strings or a dict),
        checked by the platform loader (:func:`pushsafe.platform.platform_from_dict`).
    allow_damaged
        Use a truncated or corrupt-flagged log (when ``log`` is a path).
    out
        Write the platform TOML here (checked before the log is read; atomic).
    force
        Replace an existing ``out``.

    Raises
    ------
    InputFileError
        If the parameters are missing (logs before PX4's control allocation).
    PushsafeError
        A bad ``link_side`` or ``values``; :class:`~pushsafe.errors.OutputError`
        when ``out`` cannot be written.
    """
    if link_side not in LINK_SIDES:
        raise PushsafeError(
            f"link_side {link_side!r}: allowed {', '.join(LINK_SIDES)}", param="link_side"
        )
    vals = parse_values(values)
    if out is not None:
        check_out_file(out, force=force)
    log = open_log(log, allow_damaged=allow_damaged)
    p = log.parameters
    if "CA_ROTOR_COUNT" not in p:
        ca = sorted(k for k in p if k.startswith("CA_"))
        raise log._fail(
            "no CA_ROTOR_COUNT parameter: the log predates PX4's control allocation "
            f"(v1.13) or is not a multirotor; CA_ parameters present: {', '.join(ca) or 'none'}"
        )
    n = int(p["CA_ROTOR_COUNT"])
    if n < 4:
        raise log._fail(f"CA_ROTOR_COUNT = {n}: pushsafe needs at least 4 rotors")
    notes = []
    frd, flu, ct = [], [], []
    for i in range(n):
        keys = [f"CA_ROTOR{i}_{s}" for s in ("PX", "PY", "KM")]
        missing = [k for k in keys if k not in p]
        if missing:
            raise log._fail(f"CA_ROTOR_COUNT = {n} but parameter {missing[0]} is missing")
        px4 = tuple(float(p[k]) for k in keys)
        frd.append(px4)
        ax, ay = float(p.get(f"CA_ROTOR{i}_AX", 0.0)), float(p.get(f"CA_ROTOR{i}_AY", 0.0))
        if abs(ax) > 1e-3 or abs(ay) > 1e-3:
            msg = f"CA_ROTOR{i} axis is tilted (AX = {ax:g}, AY = {ay:g}); taken as vertical"
            warnings.warn(f"{log.path}: {msg}", LogWarning, stacklevel=2)
            notes.append(msg)
        x, y = _rotate(px4[0], -px4[1], link_side)
        flu.append(Rotor(x, y, -px4[2]))
        ct.append(float(p.get(f"CA_ROTOR{i}_CT", 0.0)))
    info = log.ulog.msg_info_dict
    hw = str(info.get("ver_hw", "")).strip()
    name = f"{hw or 'vehicle'} ({log.path.stem})"
    g = GeometryIdentification(
        rotors=tuple(flu),
        rotors_px4=tuple(frd),
        ct=tuple(ct),
        link_side=link_side,
        placeholders=tuple(k for k, _ in PLACEHOLDERS),
        name=name,
        log=str(log.path),
        notes=tuple(notes),
        values=vals,
    )
    _check_values(g)
    return g if out is None else g.write(out, force=force)
