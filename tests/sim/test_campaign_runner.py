"""The one campaign runner, ``pushsafe.sim.executor.fly_campaign``: files kept, Ctrl-C counted.

A scripted executor stands in for the simulator (no MuJoCo): it writes each case's
folder as the simulator's does (whole, by a rename) and reports scripted outcomes.
Ctrl-C is planted where a user's lands: while a case flies, between its folder and its
row, and while a later step (the learning of ``--learn``) runs.
"""

from __future__ import annotations

import csv
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from pushsafe.planning import CampaignStep, Case, CaseResult, Outcome, Status, make_plan
from pushsafe.platform import load_platform
from pushsafe.sim.executor import CampaignInterrupted, case_folder_name, fly_campaign
from pushsafe.zones import ModelZones

PAPER = load_platform("x500-paper")
CASES = [Case(90, 5), Case(80, 5), Case(90, 10), Case(60, 5)]


@dataclass
class Scripted:
    """Flies nothing: writes a folder per case and reports success (or Ctrl-C where told)."""

    out: Path
    interrupt_at: int | None = None  # 0-based case index
    after_folder: bool = False  # the Ctrl-C lands once the folder is written
    finished: list = field(default_factory=list)
    flown: int = 0

    def execute(self, pc):
        k, self.flown = self.flown, self.flown + 1
        if k == self.interrupt_at and not self.after_folder:
            raise KeyboardInterrupt
        tmp = Path(tempfile.mkdtemp(dir=self.out, prefix=".staging-"))
        (tmp / "episode.json").write_text("{}")
        os.rename(tmp, self.out / case_folder_name(pc))
        result = CaseResult(Outcome.SUCCESS, reason="success", details={})
        self.finished.append((pc, result))
        if k == self.interrupt_at:
            raise KeyboardInterrupt
        return result


def _plan():
    return make_plan(CASES, ModelZones(PAPER))


def _rows(out):
    return list(csv.DictReader((out / "campaign.csv").read_text().splitlines()))


def _kept(out):
    done = [r for r in _rows(out) if r["status"].startswith("done")]
    folders = sorted(p.name for p in out.iterdir() if p.is_dir() and not p.name.startswith("."))
    return len(done), folders


def test_a_finished_campaign_keeps_every_file(tmp_path):
    out = tmp_path / "camp"
    seen = []
    plan = fly_campaign(_plan(), Scripted(out), on_case=lambda pc, p: seen.append(pc.case))
    assert len(seen) == len(CASES) and plan.to_run() == []
    assert _kept(out)[0] == len(CASES) and (out / "evaluation.png").is_file()


class LearnsSlowly(CampaignStep):
    """A later step (as --learn's): Ctrl-C lands in it after the ``n``-th case."""

    def __init__(self, n, out):
        self.n, self.calls, self.out = n, 0, out

    def after(self, case, result, plan):
        self.calls += 1
        # campaign.csv already holds the case: written before any later step runs
        assert _kept(self.out)[0] == self.calls
        if self.calls == self.n:
            raise KeyboardInterrupt


def test_ctrl_c_while_learning_counts_the_case_just_flown(tmp_path):
    """Issue 24, F13: Ctrl-C during the learning after case 1 said "0 of 11 cases flown",
    with no campaign.csv and the case's folder left uncounted."""
    out = tmp_path / "camp"
    with pytest.raises(CampaignInterrupted) as info:
        fly_campaign(_plan(), Scripted(out), steps=[LearnsSlowly(2, out)])
    stop = info.value
    assert (stop.flown, stop.total) == (2, len(CASES))
    assert _kept(out) == (2, sorted(case_folder_name(pc) for pc in _plan().to_run()[:2]))
    assert str(stop) == (
        f"interrupted: 2 of {len(CASES)} cases flown and kept in {out / 'campaign.csv'} "
        "and their folders"
    )


def test_ctrl_c_between_a_folder_and_its_row_counts_the_folder(tmp_path):
    out = tmp_path / "camp"
    with pytest.raises(CampaignInterrupted) as info:
        fly_campaign(_plan(), Scripted(out, interrupt_at=2, after_folder=True))
    assert info.value.flown == 3
    assert _kept(out) == (3, sorted(case_folder_name(pc) for pc in _plan().to_run()[:3]))


def test_ctrl_c_in_a_case_keeps_the_ones_before_it(tmp_path):
    out = tmp_path / "camp"
    with pytest.raises(CampaignInterrupted) as info:
        fly_campaign(_plan(), Scripted(out, interrupt_at=2))
    assert info.value.flown == 2 and _kept(out)[0] == 2
    assert [r["status"] for r in _rows(out)].count(Status.TO_RUN.value) == len(CASES) - 2


def test_ctrl_c_before_any_case_keeps_nothing_and_says_so(tmp_path):
    out = tmp_path / "camp"
    with pytest.raises(CampaignInterrupted) as info:
        fly_campaign(_plan(), Scripted(out, interrupt_at=0))
    assert info.value.flown == 0 and not out.exists()
    assert str(info.value) == f"interrupted: 0 of {len(CASES)} cases flown; nothing kept in {out}"
    # an earlier campaign in the folder is left as it was
    fly_campaign(_plan(), Scripted(out))
    before = _rows(out)
    with pytest.raises(CampaignInterrupted):
        fly_campaign(_plan(), Scripted(out, interrupt_at=0))
    assert _rows(out) == before and _kept(out)[0] == len(CASES)
