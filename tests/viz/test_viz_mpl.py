"""viz/_mpl.py: every figure is readable printed (text size on an A4 page)."""

from __future__ import annotations

from pathlib import Path

import pytest

from pushsafe.assessment import assess
from pushsafe.platform import load_platform


def test_every_figure_of_the_report_is_readable_printed(tmp_path, monkeypatch):
    """Printed on A4 (the report's @page), no text of any figure is under 7 pt.

    A figure wider than the page is scaled down with its text: the zones figure was 15.7 in wide
    with 8 pt labels, 3.7 pt on paper.
    """
    from matplotlib.figure import Figure

    from pushsafe.viz import _mpl

    sizes = {}
    save = Figure.savefig

    def measured(fig, fname, *args, **kwargs):
        stem = Path(fname).name.lstrip(".").split(".")[0]
        sizes[stem] = _mpl.printed_text_pt(fig)
        return save(fig, fname, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", measured)
    assess(load_platform("x500-paper")).write(tmp_path)
    assert set(sizes) == {"fig_fe", "fig_zones", "fig_evaluation", "fig_envelope", "fig_force"}
    small = {k: round(v, 2) for k, v in sizes.items() if v < _mpl.MIN_PRINT_PT}
    assert not small, f"text under {_mpl.MIN_PRINT_PT} pt when printed: {small}"
    assert "@page { margin: 12mm; }" in (tmp_path / "report.html").read_text()
    assert _mpl.PRINT_WIDTH_IN == pytest.approx((210 - 24) / 25.4)  # A4 less those margins


def test_printed_text_size_scales_with_a_figure_wider_than_the_page():
    """The size on paper is the drawn size times page width over the width of the saved image."""
    import io

    from matplotlib.image import imread

    from pushsafe.viz import _mpl

    plt = _mpl.pyplot()
    fig, ax = plt.subplots(figsize=(2 * _mpl.PRINT_WIDTH_IN, 3))
    ax.set_title("wide", fontsize=10)
    ax.tick_params(labelsize=10)
    wide = _mpl.printed_text_pt(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, bbox_inches="tight")  # as save() writes it
    saved_in = imread(io.BytesIO(buf.getvalue())).shape[1] / 100
    fig.set_size_inches(_mpl.PRINT_WIDTH_IN / 2, 3)
    narrow = _mpl.printed_text_pt(fig)
    plt.close(fig)
    assert saved_in > _mpl.PRINT_WIDTH_IN
    assert wide == pytest.approx(10 * _mpl.PRINT_WIDTH_IN / saved_in, rel=0.02)
    assert narrow == pytest.approx(10)  # fits the page: printed as drawn


def test_evaluation_figure_says_held_back_not_stopped(paper, tmp_path):
    """A case held back by its predicted P(failure) is not drawn as a stopped campaign."""
    from pushsafe.planning import Status, hold_back, make_plan, paper_cases
    from pushsafe.viz.model import STATE_STYLES, case_state, evaluation_figure
    from pushsafe.zones import ModelZones

    plan = make_plan(paper_cases(), ModelZones(paper))
    crit = [pc for pc in plan.cases if pc.risk is not None]
    held = hold_back(plan, {pc.case: 0.5 for pc in crit[:2]}, max_risk=0.05)
    # panel (b) draws the critical cases (risk given); none of them is stopped here
    states = {pc.case: case_state(pc) for pc in held.cases if pc.risk is not None}
    for pc in held.cases:
        assert case_state(pc) in STATE_STYLES
        if pc.status is Status.NOT_RUN_PREDICTED:
            assert case_state(pc) == "held back (predicted P(failure))"
    assert sum(s == "held back (predicted P(failure))" for s in states.values()) == 2
    assert "not run (stopped)" not in states.values()
    assert evaluation_figure(held, tmp_path / "eval", svg=False)[0].stat().st_size > 5_000
