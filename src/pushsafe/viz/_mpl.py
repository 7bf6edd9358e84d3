"""The one matplotlib setup of pushsafe: the Agg backend, one dpi, one save helper."""

from __future__ import annotations

import contextlib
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

    All or nothing: every format is written to a temporary file first and the
    files are renamed into place only when all were written, so a failure (full
    disk, read-only folder) leaves no partial image and raises
    :class:`~pushsafe.errors.OutputError`.

    Returns
    -------
    list of Path
        The files written, in the order of ``formats``.
    """
    path = Path(path)
    targets = [path.with_suffix(f".{fmt}") for fmt in formats]
    try:
        with contextlib.ExitStack() as stack:  # every format written, then all renamed
            temps = [stack.enter_context(atomic_path(t)) for t in targets]
            for tmp, fmt in zip(temps, formats, strict=True):
                fig.savefig(tmp, format=fmt, dpi=DPI, bbox_inches="tight")
    finally:
        pyplot().close(fig)
    return targets
