"""Where a plan's zones come from (:class:`ZoneSource`): the model, or a table like Table 1.

:class:`ModelZones` gives the model's exact intervals (cached per ``beta0``)
judged by a :class:`~pushsafe.zones.ZoneSettings`; :class:`TableZones` reads
them from a zone table such as the paper's Table 1 (:func:`read_zone_table`,
``"paper"`` for the shipped one).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

from .._util import csv_records
from ..errors import InputFileError
from ..platform import Platform
from .intervals import ZoneIntervals, zone_intervals
from .pointwise import Zone, ZoneSettings, zone_settings

__all__ = [
    "ModelZones",
    "PAPER_TABLE",
    "read_zone_table",
    "TABLE_COLUMNS",
    "TableRow",
    "TableZones",
    "ZoneSource",
]


class ZoneSource(Protocol):
    """Anything that classifies a case and gives the critical upper bound."""

    description: str

    def zone_of(self, beta_deg: float, phi_deg: float) -> Zone:
        """Zone of the case (magnitudes, degrees)."""

    def phi_upper_deg(self, beta_deg: float, phi_deg: float) -> float | None:
        """``phi_u`` (deg) of the critical interval holding the case, or None."""

    def safe_upper_deg(self, beta_deg: float, phi_deg: float) -> float | None:
        """Upper end (deg) of the safe interval holding the case, or None."""

    def note(self, beta_deg: float, phi_deg: float) -> str:
        """An extra remark on the case ('' if none)."""


@dataclass
class ModelZones:
    """Zones computed from the model (exact intervals) by ``settings`` (``None``: the
    defaults), cached per ``beta0``."""

    platform: Platform
    settings: ZoneSettings = ZoneSettings()
    _cache: dict = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        self.settings = zone_settings(self.settings)

    @property
    def description(self) -> str:
        s = self.settings
        return (
            f"model zones ({self.platform.name}; eta = {s.eta:g}, "
            f"model = {s.model}, rotors = {s.rotors})"
        )

    def intervals(self, beta_deg: float) -> ZoneIntervals:
        if beta_deg not in self._cache:
            self._cache[beta_deg] = zone_intervals(
                self.platform, math.radians(beta_deg), self.settings
            )
        return self._cache[beta_deg]

    def zone_of(self, beta_deg: float, phi_deg: float) -> Zone:
        if not (0 < beta_deg <= 90 and 0 <= phi_deg < beta_deg):
            return Zone.OUT_OF_DOMAIN
        return self.intervals(beta_deg).zone_of(math.radians(phi_deg))

    def phi_upper_deg(self, beta_deg: float, phi_deg: float) -> float | None:
        if self.zone_of(beta_deg, phi_deg) is not Zone.CRITICAL:
            return None
        return math.degrees(self.intervals(beta_deg).phi_upper(math.radians(phi_deg)))

    def safe_upper_deg(self, beta_deg: float, phi_deg: float) -> float | None:
        if self.zone_of(beta_deg, phi_deg) is not Zone.SAFE:
            return None
        phi = math.radians(phi_deg)
        return next(math.degrees(hi) for lo, hi in self.intervals(beta_deg).safe if lo <= phi < hi)

    def note(self, beta_deg: float, phi_deg: float) -> str:
        return ""


@dataclass(frozen=True)
class TableRow:
    """One row of a zone table, integer degrees of ``phi0`` (inclusive)."""

    beta_deg: float
    safe_from_deg: float
    safe_to_deg: float
    critical_from_deg: float
    critical_to_deg: float


TABLE_COLUMNS = ("beta_deg", "safe_from_deg", "safe_to_deg", "critical_from_deg", "critical_to_deg")


@dataclass(frozen=True)
class TableZones:
    """Zones read from a table such as the paper's Table 1.

    ``phi0`` in ``[safe_from, safe_to]`` is safe, in ``(safe_to, critical_to]``
    critical and above ``critical_to`` failure. A case with ``phi0 >= beta0``
    is classified by the table too, with a note that it lies outside the model's
    domain.
    """

    rows: tuple[TableRow, ...]
    source: str = "<table>"

    @property
    def description(self) -> str:
        return f"zone table {self.source}"

    def row(self, beta_deg: float) -> TableRow:
        for r in self.rows:
            if abs(r.beta_deg - beta_deg) < 1e-9:
                return r
        have = ", ".join(f"{r.beta_deg:g}" for r in self.rows)
        raise InputFileError(
            f"zone table {self.source} has no row for beta = {beta_deg:g} deg (rows: {have})"
        )

    def zone_of(self, beta_deg: float, phi_deg: float) -> Zone:
        r = self.row(beta_deg)
        if r.safe_from_deg <= phi_deg <= r.safe_to_deg:
            return Zone.SAFE
        if r.safe_to_deg < phi_deg <= r.critical_to_deg:
            return Zone.CRITICAL
        if phi_deg > r.critical_to_deg:
            return Zone.FAILURE
        return Zone.OUT_OF_DOMAIN

    def phi_upper_deg(self, beta_deg: float, phi_deg: float) -> float | None:
        if self.zone_of(beta_deg, phi_deg) is not Zone.CRITICAL:
            return None
        return self.row(beta_deg).critical_to_deg

    def safe_upper_deg(self, beta_deg: float, phi_deg: float) -> float | None:
        if self.zone_of(beta_deg, phi_deg) is not Zone.SAFE:
            return None
        return self.row(beta_deg).safe_to_deg

    def note(self, beta_deg: float, phi_deg: float) -> str:
        if phi_deg >= beta_deg:
            return "phi0 >= beta0 is also outside the model's domain"
        return ""


#: Name that selects the paper's Table 1 (shipped with the package) for ``--zones``.
PAPER_TABLE = "paper"


def read_zone_table(path: str | Path) -> TableZones:
    """Read a zone table CSV (``#`` comment lines allowed), columns :data:`TABLE_COLUMNS`.

    ``path == "paper"`` reads the paper's Table 1 shipped with pushsafe.
    """
    if str(path) == PAPER_TABLE:
        from importlib import resources

        text = resources.files("pushsafe.data").joinpath("paper_table1.csv").read_text()
        return _parse_zone_table(text, "paper Table 1")
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")  # a BOM from spreadsheets is fine
    except (OSError, UnicodeDecodeError) as exc:
        raise InputFileError(f"zone table {path}: cannot be read ({exc})") from None
    return _parse_zone_table(text, str(path))


def _parse_zone_table(text: str, source: str) -> TableZones:
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    header, records = csv_records(lines, f"zone table {source}")
    if not header or set(TABLE_COLUMNS) - set(header):
        raise InputFileError(
            f"zone table {source}: needs the columns {','.join(TABLE_COLUMNS)}; "
            f"found {','.join(header or []) or 'none'}"
        )
    rows = []
    for n, rec in enumerate(records, start=1):
        try:
            vals = [float(rec[c]) for c in TABLE_COLUMNS]
        except (TypeError, ValueError):
            raise InputFileError(
                f"zone table {source}: data row {n} has a non-numeric value"
            ) from None
        row = TableRow(*vals)
        if not (
            0 < row.beta_deg <= 90
            and row.safe_from_deg <= row.safe_to_deg < row.critical_from_deg <= row.critical_to_deg
        ):
            raise InputFileError(
                f"zone table {source}: row for beta = {row.beta_deg:g} deg is inconsistent "
                "(need 0 < beta <= 90 and safe_from <= safe_to < critical_from <= critical_to)"
            )
        rows.append(row)
    if not rows:
        raise InputFileError(f"zone table {source}: has no data rows")
    return TableZones(rows=tuple(rows), source=source)
