"""The one matplotlib setup of pushsafe: the Agg backend, one dpi, one save helper."""

from __future__ import annotations

import contextlib
import math
from collections.abc import Sequence
from pathlib import Path

from .._util import atomic_path

__all__ = ["DPI", "MIN_PRINT_PT", "PRINT_WIDTH_IN", "printed_text_pt", "pyplot", "save"]

#: Resolution of every PNG pushsafe writes, dots per inch.
DPI = 130
#: The widest a figure is printed: A4's 210 mm less the 12 mm margins of ``report.html``'s
#: ``@page`` (US Letter is wider). A wider figure is scaled down to this, its text with it.
PRINT_WIDTH_IN = (210 - 2 * 12) / 25.4
#: The smallest text a printed figure may have, pt (the usual floor for figure labels).
MIN_PRINT_PT = 7.0


def pyplot():
    """``matplotlib.pyplot`` on the non-interactive Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def printed_text_pt(fig) -> float:
    """The smallest visible text of ``fig``, pt, once printed at most :data:`PRINT_WIDTH_IN` wide.

    The figure is measured as :func:`save` writes it (its tight bounding box): a
    figure wider than the page is scaled down, and its text with it.
    """
    import matplotlib
    from matplotlib.text import Text

    renderer = fig.canvas.get_renderer()
    pad = float(matplotlib.rcParams["savefig.pad_inches"])  # bbox_inches="tight" adds it
    width_in = fig.get_tightbbox(renderer).width + 2 * pad  # inches
    scale = min(1.0, PRINT_WIDTH_IN / width_in)
    sizes = [
        t.get_fontsize()
        for t in fig.findobj(Text)
        if t.get_visible() and t.get_text().strip() and t.get_window_extent(renderer).width > 0
    ]
    return min(sizes) * scale if sizes else math.inf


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
