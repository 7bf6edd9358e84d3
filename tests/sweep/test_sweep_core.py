"""The sweep library: determinism across schedulers and workers, resume, checks before work."""

from __future__ import annotations

import pytest

pytest.importorskip("pyarrow")

from sweepdata import rows, spec_for  # noqa: E402

from pushsafe.sampling import QUANTITIES, Task, UncertaintyError, episode_rng, load_uncertainty
from pushsafe.sweep import (
    MAX_EPISODES,
    SweepError,
    SweepInterrupted,
    SweepSpec,
    parse_range,
    read_episodes,
    run_sweep,
)
from pushsafe.sweep.backends.static import StaticBackend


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
            spec,
            paper,
            unc,
            StaticBackend(),
            tmp_path / name,
            scheduler=sched,
            workers=workers,
            chunk_size=chunk,
        )
        results.append(rows(read_episodes(tmp_path / name)))
    assert len(results[0]) == len(spec.tasks()) == (4 + 5 + 5) * 6
    assert results[0] == results[1] == results[2]


def test_an_existing_dask_scheduler_gives_the_same_rows(tmp_path, paper, unc):
    """--scheduler tcp://HOST:PORT, against a cluster on loopback started here."""
    distributed = pytest.importorskip("distributed")
    spec = spec_for(paper, unc, samples=3)
    run_sweep(spec, paper, unc, StaticBackend(), tmp_path / "ref", workers=1)
    with distributed.LocalCluster(
        n_workers=1,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        host="127.0.0.1",
    ) as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tcp://127.0.0.1:")
        run_sweep(
            spec, paper, unc, StaticBackend(), tmp_path / "tcp", scheduler=address, chunk_size=9
        )
    assert rows(read_episodes(tmp_path / "tcp")) == rows(read_episodes(tmp_path / "ref"))


def test_unreachable_scheduler_is_one_line_and_leaves_no_sweep(tmp_path, paper, unc):
    pytest.importorskip("distributed")
    spec = spec_for(paper, unc, samples=1)
    with pytest.raises(SweepError, match="cannot connect"):
        run_sweep(
            spec,
            paper,
            unc,
            StaticBackend(),
            tmp_path / "x",
            scheduler="tcp://127.0.0.1:9",
            chunk_size=4,
        )
    assert not (tmp_path / "x").exists()  # checked before anything was written
    run_sweep(spec, paper, unc, StaticBackend(), tmp_path / "x", workers=1)
    assert read_episodes(tmp_path / "x").num_rows == len(spec.tasks())


def test_resume_after_interruption_runs_only_what_is_missing(tmp_path, paper, unc):
    spec = spec_for(paper, unc)
    full = tmp_path / "full"
    run_sweep(spec, paper, unc, StaticBackend(), full, workers=1, chunk_size=8)

    part = tmp_path / "part"
    calls = []

    def stop_after_two_chunks(done, total):
        calls.append(done)
        if len(calls) == 3:
            raise KeyboardInterrupt

    with pytest.raises(SweepInterrupted) as info:
        run_sweep(
            spec,
            paper,
            unc,
            StaticBackend(),
            part,
            workers=1,
            chunk_size=8,
            progress=stop_after_two_chunks,
        )
    assert read_episodes(part).num_rows == 16 == info.value.stored
    assert info.value.total == len(spec.tasks())
    with pytest.raises(SweepError, match="already holds a sweep"):
        run_sweep(spec, paper, unc, StaticBackend(), part, workers=1)
    res = run_sweep(spec, paper, unc, StaticBackend(), part, workers=2, resume=True, chunk_size=5)
    assert res.skipped == 16 and res.ran == len(spec.tasks()) - 16
    assert rows(read_episodes(part)) == rows(read_episodes(full))
    other = spec_for(paper, unc, samples=3)
    with pytest.raises(SweepError, match="differs in samples"):
        run_sweep(other, paper, unc, StaticBackend(), part, workers=1, resume=True)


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
    assert parse_range("10:30:10", "beta") == [10.0, 20.0, 30.0]
    assert parse_range("0:1:0.25", "phi") == [0, 0.25, 0.5, 0.75, 1.0]
    assert parse_range("60", "beta") == [60.0]
    for bad, words in (
        ("10:5:1", "STOP 5 is below START 10"),
        ("1:2", "expected START:STOP:STEP"),
        ("a:b:c", "expected START:STOP:STEP"),
        ("10:20:0", "STEP 0 must be > 0"),
        ("0:30:0.0000001", f"more than the limit of {MAX_EPISODES}"),
        ("nan", "finite"),
    ):
        with pytest.raises(SweepError, match=words) as info:
            parse_range(bad, "beta")
        assert str(info.value).startswith(f"beta {bad!r}") and info.value.param == "beta"


@pytest.mark.parametrize(
    ("change", "param"),
    [
        ({"betas_deg": (0.0, 30.0)}, "beta"),
        ({"betas_deg": ()}, "beta"),
        ({"phis_deg": (90.0,)}, "phi"),
        ({"phis_deg": (45.0,), "betas_deg": (30.0,)}, "phi"),  # no point with phi0 < beta0
        ({"samples": 0}, "samples"),
        ({"samples": 2.5}, "samples"),
        ({"seed": -1}, "seed"),
        ({"samples": MAX_EPISODES}, "samples"),  # 14 points x 10^6 samples: over the limit
    ],
)
def test_spec_checks_its_own_fields(paper, unc, change, param):
    base = spec_for(paper, unc).__dict__ | change
    with pytest.raises(SweepError) as info:
        SweepSpec(**base)
    assert info.value.param == param and str(info.value).startswith(param)


def test_spec_counts_its_episodes_without_listing_them(paper, unc):
    spec = spec_for(paper, unc)
    assert spec.n_tasks == len(spec.tasks()) == (4 + 5 + 5) * 6
    big = SweepSpec(**spec.__dict__ | {"phis_deg": tuple(range(0, 90)), "samples": 700})
    assert big.n_points == 30 + 60 + 90  # phi0 in 0..89 below each beta0
    assert big.n_tasks == big.n_points * 700


@pytest.mark.parametrize(
    ("kwargs", "param"),
    [
        ({"chunk_size": 0}, "chunk_size"),
        ({"chunk_size": -3}, "chunk_size"),
        ({"workers": 0}, "workers"),
        ({"scheduler": "udp://x"}, "scheduler"),
    ],
)
def test_run_settings_are_refused_before_anything_is_written(tmp_path, paper, unc, kwargs, param):
    calls = []
    with pytest.raises(SweepError) as info:
        run_sweep(
            spec_for(paper, unc),
            paper,
            unc,
            StaticBackend(),
            tmp_path / "s",
            progress=lambda *a: calls.append(a),
            **kwargs,
        )
    assert info.value.param == param and str(info.value).startswith(param)
    assert not (tmp_path / "s").exists() and not calls


def test_out_that_is_a_file_or_not_writable_is_refused(tmp_path, paper, unc, monkeypatch):
    spec = spec_for(paper, unc, samples=1)
    (tmp_path / "f").write_text("x")
    for out in (tmp_path / "f", tmp_path / "f" / "sub"):
        with pytest.raises(SweepError, match="not a folder") as info:
            run_sweep(spec, paper, unc, StaticBackend(), out, workers=1)
        assert info.value.param == "out"
    # a read-only folder (root ignores chmod, so the check is made to fail instead)
    monkeypatch.setattr("pushsafe.sweep.store.os.access", lambda *a: False)
    with pytest.raises(SweepError, match="cannot write there"):
        run_sweep(spec, paper, unc, StaticBackend(), tmp_path, workers=1)
    with pytest.raises(SweepError, match="cannot create it in"):
        run_sweep(spec, paper, unc, StaticBackend(), tmp_path / "new", workers=1)
    assert not (tmp_path / "new").exists()


def test_resume_problems_are_found_before_any_progress(tmp_path, paper, unc):
    spec = spec_for(paper, unc, samples=2)
    out = tmp_path / "s"
    run_sweep(spec, paper, unc, StaticBackend(), out, workers=1, chunk_size=4)
    calls = []

    def progress(*a):
        calls.append(a)

    with pytest.raises(SweepError, match="already holds a sweep"):
        run_sweep(spec, paper, unc, StaticBackend(), out, workers=1, progress=progress)
    other = spec_for(paper, unc, samples=3)
    with pytest.raises(SweepError, match="differs in samples") as info:
        run_sweep(other, paper, unc, StaticBackend(), out, resume=True, progress=progress)
    assert info.value.param == "resume"
    (out / "episodes" / "part-000001.parquet").write_bytes(b"not parquet")
    with pytest.raises(SweepError, match="part-000001.parquet is damaged"):
        run_sweep(spec, paper, unc, StaticBackend(), out, resume=True, progress=progress)
    assert not calls


def test_a_plain_keyboard_interrupt_in_a_chunk_keeps_the_finished_ones(tmp_path, paper, unc):
    """Ctrl-C inside a backend (in-process) stops at once and says what is stored."""

    class Cut(StaticBackend):
        def run(self, platform, uncertainty, tasks, seed):
            if any(t.beta_deg == 90.0 for t in tasks):
                raise KeyboardInterrupt
            return super().run(platform, uncertainty, tasks, seed)

    spec = spec_for(paper, unc, samples=1)
    with pytest.raises(SweepInterrupted) as info:
        run_sweep(spec, paper, unc, Cut(), tmp_path / "s", workers=1, chunk_size=3)
    stored = read_episodes(tmp_path / "s").num_rows
    assert info.value.stored == stored == 9  # the 30 and 60 deg points, three chunks
    assert isinstance(info.value, KeyboardInterrupt)


def test_spec_build_from_text_equals_the_spec_from_values(paper, unc):
    backend = StaticBackend()
    a = SweepSpec.build(
        betas="30:90:30",
        phis="0,5,10,20,30",
        samples=6,
        seed=7,
        platform=paper,
        uncertainty=unc,
        backend=backend,
    )
    assert a.tasks() == spec_for(paper, unc).tasks()
    assert a.backend == "static" and a.options == {"model": "consistent"} | backend.options()
    with pytest.raises(SweepError) as info:
        SweepSpec.build(
            betas="90:30:10",
            phis="0",
            samples=1,
            seed=0,
            platform=paper,
            uncertainty=unc,
            backend=backend,
        )
    assert info.value.param == "beta"


def test_two_seeds_give_other_rows_and_one_seed_the_same(tmp_path, paper, unc):
    """The seed is part of every episode's stream: dropping it from episode_rng fails here."""
    spec = spec_for(paper, unc, samples=3)
    other = SweepSpec(**spec.__dict__ | {"seed": spec.seed + 1})
    for name, sp in (("a", spec), ("b", spec), ("c", other)):
        run_sweep(sp, paper, unc, StaticBackend(), tmp_path / name, workers=1)
    a, b, c = (rows(read_episodes(tmp_path / n)) for n in "abc")
    assert a == b
    drawn = [k for k in unc.names()]  # the sampled columns (the seed column differs anyway)
    assert drawn
    for ra, rc in zip(a, c, strict=True):
        assert (ra["beta_deg"], ra["phi_deg"], ra["sample"]) == (
            rc["beta_deg"],
            rc["phi_deg"],
            rc["sample"],
        )
        assert all(ra[k] != rc[k] for k in drawn if unc.get(k).dist != "fixed"), (ra, rc)
    t = Task(60.0, 10.0, 2)
    assert episode_rng(3, t).random() != episode_rng(4, t).random()
    assert episode_rng(3, t).random() == episode_rng(3, Task(60.0, 10.0, 2)).random()


def test_workers_are_bounded_by_the_chunks_to_run(tmp_path, paper, unc, monkeypatch):
    from pushsafe.sweep import schedulers

    started = []
    real = schedulers._LocalPool.__init__

    def spy(self, n_workers):
        started.append(n_workers)
        real(self, n_workers)

    monkeypatch.setattr(schedulers._LocalPool, "__init__", spy)
    spec = spec_for(paper, unc, samples=1)  # 14 episodes
    run_sweep(spec, paper, unc, StaticBackend(), tmp_path / "a", workers=8, chunk_size=5)
    assert started == [3]  # three chunks: three workers, not eight
    run_sweep(spec, paper, unc, StaticBackend(), tmp_path / "b", workers=8)
    assert started == [3]  # one chunk: run here, no pool at all
    with pytest.raises(SweepError, match="per core") as info:
        run_sweep(spec, paper, unc, StaticBackend(), tmp_path / "c", workers=10_000)
    assert info.value.param == "workers" and not (tmp_path / "c").exists()


def test_a_run_stopped_before_any_episode_leaves_no_new_folder(tmp_path, paper, unc):
    spec = spec_for(paper, unc, samples=1)
    out = tmp_path / "new" / "sweep"

    def stop(done, total):
        raise KeyboardInterrupt

    with pytest.raises(SweepInterrupted) as info:
        run_sweep(spec, paper, unc, StaticBackend(), out, workers=1, progress=stop)
    assert info.value.stored == 0 and not (tmp_path / "new").exists()
    (tmp_path / "old").mkdir()
    (tmp_path / "old" / "mine.txt").write_text("keep")
    with pytest.raises(SweepInterrupted):
        run_sweep(spec, paper, unc, StaticBackend(), tmp_path / "old", workers=1, progress=stop)
    assert [p.name for p in (tmp_path / "old").iterdir()] == ["mine.txt"]  # only ours removed
