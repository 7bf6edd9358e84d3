"""The one matplotlib setup of pushsafe: the Agg backend, one dpi, one save helper."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from .._util import atomic_path

__all__ = ["DPI", "pyplot", "save"]

#: Resolution of every PNG pushsafe writes, dots per inch.
DPI = 130


def pyplot():
    """``matplotlib.pyplot`` on the non-interactive Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig, path: str | Path, *, formats: Sequence[str] = ("png",)) -> list[Path]:
    """Write ``fig`` once per format beside ``path`` (its suffix replaced), then close it.

    Each file is written atomically: a failure (full disk, read-only folder)
    leaves no partial image and raises :class:`~pushsafe.errors.OutputError`.

    Returns
    -------
    list of Path
        The files written, in the order of ``formats``.
    """
    path = Path(path)
    out = []
    try:
        for fmt in formats:
            target = path.with_suffix(f".{fmt}")
            with atomic_path(target) as tmp:
                fig.savefig(tmp, format=fmt, dpi=DPI, bbox_inches="tight")
            out.append(target)
    finally:
        pyplot().close(fig)
    return out
