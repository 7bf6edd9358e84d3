"""Sweeps: determinism across schedulers and workers, resume, bad files, end to end."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("pyarrow")

from pushsafe.cli import main
from pushsafe.sweep.analysis import analyse, wilson
from pushsafe.sweep.backends.static import StaticBackend
from pushsafe.sweep.core import (
    SweepError,
    SweepSpec,
    Task,
    episode_rng,
    parse_range,
    read_episodes,
    run_sweep,
)
from pushsafe.sweep.uncertainty import (
    QUANTITIES,
    UncertaintyError,
    load_uncertainty,
)


def spec_for(paper, unc, betas=(30.0, 60.0, 90.0), phis=(0.0, 5.0, 10.0, 20.0, 30.0), samples=6):
    return SweepSpec(
        betas_deg=tuple(betas),
        phis_deg=tuple(phis),
        samples=samples,
        seed=7,
        backend="static",
        platform=paper.to_dict(),
        uncertainty=unc.to_dict(),
        options={},
    )


def rows(table):
    """Rows with NaN made comparable (NaN != NaN)."""
    return [
        {k: ("nan" if isinstance(v, float) and v != v else v) for k, v in r.items()}
        for r in table.to_pylist()
    ]


@pytest.fixture(scope="module")
def unc():
    return load_uncertainty()


def test_rng_depends_only_on_the_task():
    a = episode_rng(3, Task(60.0, 10.0, 2)).normal(size=4)
    b = episode_rng(3, Task(60.0, 10.0, 2)).normal(size=4)
    c = episode_rng(3, Task(60.0, 10.0, 3)).normal(size=4)
    assert (a == b).all() and not (a == c).all()


def test_same_results_on_every_scheduler_and_worker_count(tmp_path, paper, unc):
    spec = spec_for(paper, unc)
    results = []
    for name, sched, workers, chunk in (
        ("w1", "local", 1, 7),
        ("w2", "local", 2, 5),
        ("dask", "dask-local", 2, 11),
    ):
        run_sweep(
            spec, paper, unc, StaticBackend(), tmp_path / name, sched, workers, chunk_size=chunk
        )
        results.append(rows(read_episodes(tmp_path / name)))
    assert len(results[0]) == len(spec.tasks()) == (4 + 5 + 5) * 6
    assert results[0] == results[1] == results[2]


def test_an_existing_dask_scheduler_gives_the_same_rows(tmp_path, paper, unc):
    """--scheduler tcp://HOST:PORT, against a cluster on loopback started here."""
    distributed = pytest.importorskip("distributed")
    spec = spec_for(paper, unc, samples=3)
    run_sweep(spec, paper, unc, StaticBackend(), tmp_path / "ref", "local", 1)
    with distributed.LocalCluster(
        n_workers=1,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        host="127.0.0.1",
    ) as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tcp://127.0.0.1:")
        run_sweep(spec, paper, unc, StaticBackend(), tmp_path / "tcp", address, chunk_size=9)
    assert rows(read_episodes(tmp_path / "tcp")) == rows(read_episodes(tmp_path / "ref"))


def test_unreachable_scheduler_is_one_line_and_leaves_no_sweep(tmp_path, paper, unc):
    pytest.importorskip("distributed")
    spec = spec_for(paper, unc, samples=1)
    with pytest.raises(SweepError, match="cannot connect"):
        run_sweep(
            spec, paper, unc, StaticBackend(), tmp_path / "x", "tcp://127.0.0.1:9", chunk_size=4
        )
    # the failed start left no episodes, so a plain rerun is not refused as "already there"
    run_sweep(spec, paper, unc, StaticBackend(), tmp_path / "x", "local", 1)
    assert read_episodes(tmp_path / "x").num_rows == len(spec.tasks())


def test_resume_after_interruption_runs_only_what_is_missing(tmp_path, paper, unc):
    spec = spec_for(paper, unc)
    full = tmp_path / "full"
    run_sweep(spec, paper, unc, StaticBackend(), full, "local", 1, chunk_size=8)

    part = tmp_path / "part"
    calls = []

    def stop_after_two_chunks(done, total):
        calls.append(done)
        if len(calls) == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(
            spec,
            paper,
            unc,
            StaticBackend(),
            part,
            "local",
            1,
            chunk_size=8,
            progress=stop_after_two_chunks,
        )
    assert read_episodes(part).num_rows == 16
    with pytest.raises(SweepError, match="already holds a sweep"):
        run_sweep(spec, paper, unc, StaticBackend(), part, "local", 1)
    res = run_sweep(spec, paper, unc, StaticBackend(), part, "local", 2, resume=True, chunk_size=5)
    assert res.skipped == 16 and res.ran == len(spec.tasks()) - 16
    assert rows(read_episodes(part)) == rows(read_episodes(full))
    other = spec_for(paper, unc, samples=3)
    with pytest.raises(SweepError, match="differs in samples"):
        run_sweep(other, paper, unc, StaticBackend(), part, "local", 1, resume=True)


def test_analysis_counts_and_intervals(tmp_path, paper, unc):
    spec = spec_for(paper, unc, samples=10)
    run_sweep(spec, paper, unc, StaticBackend(), tmp_path / "s", "local", 1)
    table = read_episodes(tmp_path / "s")
    an = analyse(table, paper)
    assert sum(p.n for p in an.points) == table.num_rows
    fails = sum(o != "success" for o in table.column("outcome").to_pylist())
    assert sum(p.failures for p in an.points) == fails
    for p in an.points:
        lo, hi = wilson(p.failures, p.n)
        assert lo <= p.p_failure <= hi
    k, n = an.safe_pooled
    assert n == sum(p.n for p in an.points if p.zone.value == "safe" and p.phi_deg > 0)
    k0, n0 = an.no_push_pooled
    assert n0 == sum(p.n for p in an.points if p.phi_deg == 0) > 0
    assert sum(c for *_, c in an.outcomes) == table.num_rows


def test_wilson_interval():
    lo, hi = wilson(0, 100)
    assert lo == 0 and 0 < hi < 0.05
    lo, hi = wilson(50, 100)
    assert lo < 0.5 < hi and hi - 0.5 == pytest.approx(0.5 - lo)
    assert wilson(7, 7)[1] == 1.0


def test_sampled_values_are_in_range_and_seeded(unc):
    rng = episode_rng(1, Task(60.0, 10.0, 0))
    v = unc.sample(rng).as_dict()
    assert list(v) == list(QUANTITIES)  # the typed sample has exactly the declared quantities
    for k, (_, _, (lo, hi), _) in QUANTITIES.items():
        if k in unc.names():
            assert lo <= v[k] <= hi
    assert v == unc.sample(episode_rng(1, Task(60.0, 10.0, 0))).as_dict()


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("[mass]\ndist = 'normal'\nmean = 1\nstd = 0.1\n", "unknown quantity [mass]"),
        ("[mass_scale]\ndist = 'gaussian'\n", "mass_scale.dist"),
        ("[mass_scale]\ndist = 'normal'\nmean = 1\n", "missing key std"),
        ("[mass_scale]\ndist = 'normal'\nmean = 1\nstd = -1\n", "must be >= 0"),
        ("[mass_scale]\ndist = 'uniform'\nlow = 1.1\nhigh = 0.9\n", "must be below"),
        ("[thrust_scale]\ndist = 'fixed'\nvalue = 9\n", "out of range"),
        ("[friction]\ndist = 'fixed'\nvalue = 'x'\n", "not a finite number"),
        ("[friction]\ndist = 'fixed'\nvalue = 1\nstd = 2\n", "unknown key friction.std"),
        ("friction = 3\n", "must be a table"),
        ("[friction\n", "not valid TOML"),
    ],
)
def test_bad_uncertainty_files(tmp_path, text, words):
    path = tmp_path / "u.toml"
    path.write_text(text)
    with pytest.raises(UncertaintyError, match=None) as info:
        load_uncertainty(path)
    msg = str(info.value)
    assert words in msg and str(path) in msg and "\n" not in msg


def test_parse_range():
    assert parse_range("10:30:10", "--beta") == [10.0, 20.0, 30.0]
    assert parse_range("0:1:0.25", "--phi") == [0, 0.25, 0.5, 0.75, 1.0]
    assert parse_range("60", "--beta") == [60.0]
    for bad in ("10:5:1", "1:2", "a:b:c", "10:20:0"):
        with pytest.raises(SweepError):
            parse_range(bad, "--beta")


def test_sweep_cli_end_to_end(tmp_path, capsys):
    out = tmp_path / "sw"
    argv = [
        "sweep",
        "--backend",
        "static",
        "--beta",
        "30:90:30",
        "--phi",
        "0:30:5",
        "--samples",
        "5",
        "--seed",
        "3",
        "--out",
        str(out),
        "--workers",
        "1",
    ]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "P(failure) inside the safe zone" in text
    for name in ("report.md", "analysis.json", "pfailure_map.png", "sweep.json"):
        assert (out / name).exists()
    doc = json.loads((out / "analysis.json").read_text())
    assert {
        "safe_zone",
        "critical_zone",
        "eta_max_for_target",
        "lambda_at_p5",
        "lambda_at_p50",
    } <= set(doc)
    assert main(argv) == 2  # already there: refuses, overwrites nothing
    assert "already holds a sweep" in capsys.readouterr().err
    assert main([*argv, "--resume"]) == 0
    assert "0 episodes run" in capsys.readouterr().out


@pytest.mark.parametrize(
    "extra",
    [
        ["--beta", "0:90:10"],
        ["--phi", "a"],
        ["--samples", "0"],
        ["--scheduler", "udp://x"],
        ["--uncertainty", "missing.toml"],
        ["--target", "2"],
    ],
)
def test_sweep_bad_input(tmp_path, monkeypatch, capsys, extra):
    monkeypatch.chdir(tmp_path)
    code = main(["sweep", "--backend", "static", "--samples", "2", *extra])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and "error" in err
    assert not (tmp_path / "pushsafe-sweep").exists()
