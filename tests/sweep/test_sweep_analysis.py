"""Sweep analysis: counts, intervals, the eta rule, the summary and the report files."""

from __future__ import annotations

import pytest

pytest.importorskip("pyarrow")

from sweepdata import spec_for  # noqa: E402

from pushsafe.errors import PushsafeError
from pushsafe.sweep import SweepSpec, read_episodes, run_sweep
from pushsafe.sweep.analysis import analyse, run_and_report
from pushsafe.sweep.backends.static import StaticBackend
from pushsafe.sweep.estimate import interval95


def test_analysis_counts_and_intervals(tmp_path, paper, unc):
    spec = spec_for(paper, unc, samples=10)
    run_sweep(spec, paper, unc, StaticBackend(), tmp_path / "s", workers=1)
    table = read_episodes(tmp_path / "s")
    an = analyse(table, paper)
    assert sum(p.n for p in an.points) == table.num_rows
    fails = sum(o != "success" for o in table.column("outcome").to_pylist())
    assert sum(p.failures for p in an.points) == fails
    for p in an.points:
        lo, hi = interval95(p.failures, p.n)
        assert lo <= p.p_failure <= hi
    k, n = an.safe_pooled
    assert n == sum(p.n for p in an.points if p.zone.value == "safe" and p.phi_deg > 0)
    k0, n0 = an.no_push_pooled
    assert n0 == sum(p.n for p in an.points if p.phi_deg == 0) > 0
    assert sum(c for *_, c in an.outcomes) == table.num_rows


def test_the_one_interval_is_jeffreys_and_covers():
    from scipy.special import betainc
    from scipy.stats import binom

    lo, hi = interval95(0, 100)
    assert lo == 0 and 0 < hi < 0.05
    lo, hi = interval95(50, 100)
    assert lo < 0.5 < hi and hi - 0.5 == pytest.approx(0.5 - lo)
    assert interval95(7, 7)[1] == 1.0 and interval95(0, 0) == (0.0, 1.0)
    # the ends are the 2.5 and 97.5 % points of Beta(k + 1/2, n - k + 1/2)
    lo, hi = interval95(3, 40)
    assert betainc(3.5, 37.5, lo) == pytest.approx(0.025)
    assert betainc(3.5, 37.5, hi) == pytest.approx(0.975)
    # and it covers: the exact coverage over k ~ Binomial(n, p) is close to 95 %
    for n, p in ((40, 0.1), (100, 0.03), (20, 0.5)):
        cover = sum(
            binom.pmf(k, n, p)
            for k in range(n + 1)
            if interval95(k, n)[0] <= p <= interval95(k, n)[1]
        )
        assert 0.92 <= cover <= 0.99, (n, p, cover)


#: The uncertainty of the newcomer report (the default file before issue 9, as the static
#: backend sees it; its normals as truncnorms at +-6 std, which draw the same numbers).
REPORTED_UNCERTAINTY = {
    "mass_scale": {"dist": "truncnorm", "mean": 1.0, "std": 0.02, "low": 0.88, "high": 1.12},
    "thrust_scale": {"dist": "truncnorm", "mean": 0.97, "std": 0.03, "low": 0.85, "high": 1.02},
    "attitude_bias_deg": {"dist": "truncnorm", "mean": 0.0, "std": 0.5, "low": -3, "high": 3},
    "attitude_noise_deg": {"dist": "fixed", "value": 0.2},
    "surface_angle_error_deg": {"dist": "truncnorm", "mean": 0, "std": 1, "low": -6, "high": 6},
    "com_offset_y": {"dist": "truncnorm", "mean": 0.0, "std": 0.005, "low": -0.03, "high": 0.03},
}


def test_the_two_eta_lines_agree_on_the_reported_case(tmp_path, paper):
    """The newcomer report's case (static, 20 samples, the default grid): the safe zone's
    95 % bound at eta 0.7 is under 1 %, so the confident eta is found, and never above the
    estimate's eta; smaller etas with few episodes (wide bounds) do not veto it."""
    from pushsafe.sampling import uncertainty_from_dict

    unc = uncertainty_from_dict(REPORTED_UNCERTAINTY, "newcomer report")
    spec = SweepSpec(
        betas_deg=tuple(range(10, 91, 5)),
        phis_deg=tuple(range(0, 46)),
        samples=20,
        seed=0,
        backend="static",
        platform=paper.to_dict(),
        uncertainty=unc.to_dict(),
        options={},
    )
    run_sweep(spec, paper, unc, StaticBackend(), tmp_path / "s", workers=2)
    an = analyse(read_episodes(tmp_path / "s"), paper)
    k, n = an.safe_pooled
    assert interval95(k, n)[1] <= an.target  # the case: the bound at eta 0.7 meets the target
    assert an.eta_max is not None and an.eta_max_confident is not None
    assert 0.7 <= an.eta_max_confident <= an.eta_max
    scan = {e: (k, n) for e, k, n in an.eta_scan}
    assert interval95(*scan[an.eta_max_confident])[1] <= an.target
    # every eta up to eta_max meets the estimate; some smaller eta misses the bound
    assert all(k / n <= an.target for e, (k, n) in scan.items() if n and e <= an.eta_max)
    assert any(interval95(k, n)[1] > an.target for e, (k, n) in scan.items() if n)
    lines = an.summary_lines()
    assert not any("none" in line for line in lines if "largest" in line)


def test_eta_rule_on_made_up_counts(paper):
    """A failing small safe zone stops both etas there, whatever the larger zones pool."""
    pa = pytest.importorskip("pyarrow")
    rows = []
    for phi, fails in ((2.0, 5), (10.0, 0), (20.0, 0)):
        rows += [
            {"beta_deg": 60.0, "phi_deg": phi, "outcome": "success" if i >= fails else "x"}
            for i in range(400)
        ]
    an = analyse(pa.Table.from_pylist(rows), paper)
    e_small = min(e for e, _, n in an.eta_scan if n)
    k, n = dict((e, (k, n)) for e, k, n in an.eta_scan)[e_small]
    assert k / n > an.target  # phi0 = 2 deg alone fails more than 1 %
    assert an.eta_max is None and an.eta_max_confident is None


def test_analysis_refuses_a_bad_target(paper):
    with pytest.raises(PushsafeError) as info:
        analyse(None, paper, target=2)
    assert info.value.param == "target" and str(info.value).startswith("target")


def test_report_shares_the_summary_and_a_full_disk_is_one_error(tmp_path, paper, unc, monkeypatch):
    spec = spec_for(paper, unc, samples=4)
    rep = run_and_report(spec, paper, unc, StaticBackend(), tmp_path / "s", workers=1)
    text = (tmp_path / "s" / "report.md").read_text()
    for line in rep.analysis.summary_lines():
        assert f"- {line}\n" in text
    assert {p.name for p in rep.files} >= {"pfailure_map.png", "analysis.json", "report.md"}
    assert rep.summary_lines()[0].startswith(f"sweep: {spec.n_tasks} episodes run")

    import matplotlib.figure

    def full(*a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", full)
    (tmp_path / "s" / "report.md").unlink()
    with pytest.raises(PushsafeError, match="No space left"):
        run_and_report(spec, paper, unc, StaticBackend(), tmp_path / "s", resume=True)
    assert not list((tmp_path / "s").glob(".*tmp")) and not (tmp_path / "s" / "report.md").exists()
    monkeypatch.undo()
    rep = run_and_report(spec, paper, unc, StaticBackend(), tmp_path / "s", resume=True)
    assert rep.run.ran == 0 and (tmp_path / "s" / "report.md").exists()
