"""The study engine: index-seeded samples, executors, the chunked store, resume, summaries.

The toy task is pure numpy on the sample's own generator with a moderate, sleep-free cost
(a few ms), so the tests exercise real processes without depending on the physics.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import socket
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from _study_tasks import crash_once_task, failing_task, modules_task, pid_task, toy_task  # noqa: E402  (tests/ is on sys.path)
from scipy import stats

from mlrt_design.errors import MlrtInputError
from mlrt_design.study import (
    DEFAULT_CONNECT_TIMEOUT,
    DaskExecutor,
    LocalExecutor,
    ProgressTracker,
    SerialExecutor,
    Study,
    StudyStore,
    make_executor,
    resume,
    run_study,
    sample_seed_sequence,
    sensitivity,
    summarize,
    write_summary,
    yield_estimate,
)
from mlrt_design.study import store as store_module
from mlrt_design.study._chunk import rows_to_table

PLAN = {"mu": 0.05, "limit": 2.9}
N, CHUNK, SEED = 48, 5, 20260101


def toy_study(**changes) -> Study:
    kwargs = {"task": toy_task, "plan": PLAN, "n": N, "seed": SEED, "chunk_size": CHUNK}
    kwargs.update(changes)
    return Study(**kwargs)


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> pa.Table:
    """The toy study run in this process: the table every executor must reproduce."""
    out = tmp_path_factory.mktemp("reference")
    return run_study(toy_study(), out, executor=SerialExecutor()).table()


# --- seeding -------------------------------------------------------------------------------


def test_sample_stream_is_the_spawned_child():
    # NumPy's SeedSequence.spawn gives child i the spawn key (i,): same state, no n objects
    children = np.random.SeedSequence(SEED).spawn(12)
    for i in (0, 5, 11):
        assert np.array_equal(sample_seed_sequence(SEED, i).generate_state(8), children[i].generate_state(8))
    assert not np.array_equal(
        sample_seed_sequence(SEED, 0).generate_state(8), sample_seed_sequence(SEED, 1).generate_state(8)
    )


# --- identical tables whatever the workers ---------------------------------------------------


def test_local_pool_gives_the_in_process_table(tmp_path, reference):
    assert reference.num_rows == N
    assert reference.column("index").to_pylist() == list(range(N))
    result = run_study(toy_study(), tmp_path / "pool2", executor=LocalExecutor(2))
    assert result.computed == N and result.reused == 0
    assert result.table().equals(reference)
    frame = result.to_pandas()
    assert (
        list(frame.index) == list(range(N)) and frame["mean"].tolist() == reference.column("mean").to_pylist()
    )
    # the types the task returned survive the round trip
    schema = reference.schema
    assert schema.field("ok").type == pa.bool_() and schema.field("count").type == pa.int64()
    assert schema.field("tag").type == pa.string() and schema.field("mean").type == pa.float64()


def test_an_open_local_pool_runs_its_studies_on_the_same_workers(tmp_path):
    def pids(result):
        return set(result.table().column("pid").to_pylist())

    def study(tag):
        return Study(pid_task, {"tag": tag}, n=8, seed=SEED, chunk_size=1)

    executor = LocalExecutor(2)
    with executor:
        first = run_study(study("a"), tmp_path / "a", executor=executor)
        second = run_study(study("b"), tmp_path / "b", executor=executor)
    # each study got its own plan, and the second one the first one's processes
    assert first.table().column("tag").to_pylist() == ["a"] * 8
    assert second.table().column("tag").to_pylist() == ["b"] * 8
    assert pids(second) <= pids(first) and os.getpid() not in pids(first)
    # closed: the workers are gone, and the next study (its own `with`) starts new ones
    third = run_study(study("c"), tmp_path / "c", executor=executor)
    assert not pids(third) & pids(first)


def test_an_open_local_pool_has_started_its_workers_with_the_preloaded_modules(tmp_path):
    # `wave` (the standard library's WAV files): a module nothing else here imports
    study = Study(modules_task, {"module": "wave"}, n=4, seed=SEED, chunk_size=1)
    with LocalExecutor(2, preload=("wave",)) as executor:
        loaded = run_study(study, tmp_path / "preloaded", executor=executor).table().column("loaded")
    assert loaded.to_pylist() == [True] * 4
    plain = run_study(study, tmp_path / "plain", executor=LocalExecutor(2)).table().column("loaded")
    assert plain.to_pylist() == [False] * 4
    with pytest.raises(MlrtInputError, match="`preload` must be a tuple of module names"):
        LocalExecutor(2, preload="wave")


def test_dask_cluster_gives_the_in_process_table(tmp_path, reference, cluster):
    with DaskExecutor(cluster.scheduler_address) as executor:
        assert executor.workers == 2
        result = run_study(toy_study(), tmp_path / "dask", executor=executor)
        client = executor.client
        assert client.status == "running"  # the caller's `with` still holds the connection
    assert client.status == "closed"
    assert result.table().equals(reference)
    assert "Dask" in result.executor


def test_chunking_does_not_change_the_rows(tmp_path, reference):
    # a sample's row depends on its index only, not on the chunk it was computed in
    other = run_study(toy_study(chunk_size=7), tmp_path / "c7").table()
    assert other.equals(reference)


def test_points_study_is_identical_across_executors(tmp_path, cluster):
    points = [{"sigma": s, "k": k} for s in (200.0, 600.0, 2000.0) for k in (0.05, 0.5)]
    study = Study(toy_task, PLAN, points=points, seed=3, chunk_size=2)
    a = run_study(study, tmp_path / "serial").table()
    b = run_study(study, tmp_path / "pool", executor=LocalExecutor(2)).table()
    c = run_study(study, tmp_path / "dask", executor=DaskExecutor(cluster.scheduler_address)).table()
    assert a.equals(b) and a.equals(c)
    assert a.column("point_sigma").to_pylist() == [p["sigma"] for p in points]


@pytest.mark.parametrize("kind", ["pool", "dask"])
def test_only_a_window_of_chunks_is_in_flight(tmp_path, kind, request):
    # the driver holds the rows of at most 2 × workers chunks: until it takes the next finished
    # chunk, no more are submitted, so a 10 000-sample study never piles up in memory
    calls = tmp_path / "calls.txt"
    study = toy_study(n=200, plan={**PLAN, "calls": str(calls)})
    if kind == "pool":
        executor = LocalExecutor(2)
    else:
        executor = DaskExecutor(request.getfixturevalue("cluster").scheduler_address)
    with executor, contextlib.closing(executor.execute(study, range(study.n_chunks))) as finished:
        next(finished)
        time.sleep(1.0)  # time for the workers to run whatever they were given
        started = len(calls.read_text().split())
    assert CHUNK <= started <= 4 * CHUNK


# --- resume ----------------------------------------------------------------------------------


class Stop(Exception):
    pass


def _stop_after(chunks: int):
    def progress(done, total, label):
        if done >= chunks * CHUNK:
            raise Stop

    return progress


def test_resume_after_interruption_recomputes_nothing_written(tmp_path, reference):
    calls = tmp_path / "calls.txt"
    study = toy_study(plan={**PLAN, "calls": str(calls)})
    out = tmp_path / "study"
    with pytest.raises(Stop):
        run_study(study, out, executor=LocalExecutor(2), progress=_stop_after(3))
    store = StudyStore(out)
    written = store.done_chunks()
    assert len(written) == 3  # exactly the chunks finished before the stop
    on_disk = {i for c in written for i in study.chunk_range(c)}
    assert not list(store.rows_dir.glob(".tmp-*"))

    calls.write_text("")
    with pytest.raises(MlrtInputError, match="already holds this study"):
        run_study(study, out)
    result = resume(out, study, executor=LocalExecutor(2))
    recomputed = [int(line) for line in calls.read_text().split()]
    assert sorted(recomputed) == sorted(set(range(N)) - on_disk)  # each missing sample once, nothing else
    assert result.reused == len(on_disk) and result.computed == N - len(on_disk)
    # the rows do not depend on the calls file's path: same table as an uninterrupted run
    assert result.table().equals(reference)

    calls.write_text("")
    again = resume(out, study)  # complete: nothing to run
    assert again.computed == 0 and calls.read_text() == ""


def test_resume_refuses_a_different_study(tmp_path):
    out = tmp_path / "study"
    run_study(toy_study(n=10), out)
    with pytest.raises(MlrtInputError, match=r"different study \(differs in: seed\)"):
        resume(out, toy_study(n=10, seed=SEED + 1))
    with pytest.raises(MlrtInputError, match=r"definition\.tolerance"):
        resume(out, toy_study(n=10, definition={"tolerance": 0.01}))
    with pytest.raises(MlrtInputError, match="plan_digest"):
        resume(out, toy_study(n=10, plan={**PLAN, "mu": 0.0}))
    with pytest.raises(MlrtInputError, match="`--resume` must be a study folder"):
        resume(tmp_path / "nothing", toy_study(n=10))


def test_chunk_files_without_a_manifest_are_refused(tmp_path):
    out = tmp_path / "study"
    run_study(toy_study(n=10), out)
    (out / "study.json").unlink()
    with pytest.raises(MlrtInputError, match="has chunk files but no study.json"):
        run_study(toy_study(n=10), out)


def test_resume_rejects_a_chunk_of_the_wrong_size(tmp_path):
    out = tmp_path / "study"
    with pytest.raises(Stop):
        run_study(toy_study(), out, progress=_stop_after(2))
    store = StudyStore(out)
    pq.write_table(pq.read_table(store.chunk_path(0)).slice(0, 2), store.chunk_path(0))
    with pytest.raises(MlrtInputError, match="must hold 5 rows of chunk 0; got 2"):
        resume(out, toy_study())


# --- fault tolerance -------------------------------------------------------------------------


def test_dask_retries_a_chunk_whose_worker_died(tmp_path, reference, cluster):
    marker = tmp_path / "crashed"
    plan = {**PLAN, "crash_index": 17, "marker": str(marker)}
    study = Study(crash_once_task, plan, n=N, seed=SEED, chunk_size=CHUNK)
    result = run_study(study, tmp_path / "dask", executor=DaskExecutor(cluster.scheduler_address))
    assert marker.exists()  # a worker really died on sample 17
    assert result.computed == N
    assert result.table().equals(reference)


def test_dask_sends_the_plan_again_when_it_died_with_its_only_worker(tmp_path, reference):
    """One worker holds the scattered plan, and it dies on sample 2: the plan is lost with it (as
    when a worker dies before the broadcast reached the others). Its nanny starts a new worker,
    the plan is sent again and the study finishes with the serial table."""
    from mlrt_design.study import loopback_cluster

    marker = tmp_path / "crashed"
    plan = {**PLAN, "crash_index": 2, "marker": str(marker)}
    study = Study(crash_once_task, plan, n=N, seed=SEED, chunk_size=CHUNK)
    with loopback_cluster(1) as single:
        result = run_study(study, tmp_path / "dask", executor=DaskExecutor(single.scheduler_address))
    assert marker.exists()
    assert result.computed == N
    assert result.table().equals(reference)


def test_local_pool_restarts_after_a_worker_died(tmp_path, reference):
    marker = tmp_path / "crashed"
    plan = {**PLAN, "crash_index": 30, "marker": str(marker)}
    study = Study(crash_once_task, plan, n=N, seed=SEED, chunk_size=CHUNK)
    result = run_study(study, tmp_path / "pool", executor=LocalExecutor(2, retries=1))
    assert marker.exists()
    assert result.table().equals(reference)


def test_unreachable_scheduler_is_a_clear_error_within_the_connect_timeout():
    with socket.socket() as sock:  # a loopback port nobody listens on
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    # the command line's default wait is bounded; it is the executor's, unless --connect-timeout
    assert DEFAULT_CONNECT_TIMEOUT < 15
    assert make_executor(scheduler=f"tcp://127.0.0.1:{port}").timeout == DEFAULT_CONNECT_TIMEOUT
    # the wait itself, with a short timeout (the default's 10 s would only be waited out): the
    # error comes after about that long, not after distributed's own retries
    start = time.perf_counter()
    with pytest.raises(
        MlrtInputError, match=r"`--scheduler` must be the address of a running Dask scheduler.*within 1 s"
    ):
        make_executor(scheduler=f"tcp://127.0.0.1:{port}", timeout=1.0).open()
    assert time.perf_counter() - start < 6


def test_executor_choice_and_its_errors(monkeypatch):
    monkeypatch.delenv("DASK_SCHEDULER_ADDRESS", raising=False)
    assert isinstance(make_executor(workers=1), SerialExecutor)
    assert isinstance(make_executor(workers=2), LocalExecutor)
    monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", "tcp://127.0.0.1:1")
    assert isinstance(make_executor(), DaskExecutor)
    with pytest.raises(MlrtInputError, match="`--workers` must be omitted .*DASK_SCHEDULER_ADDRESS"):
        make_executor(workers=2)
    with pytest.raises(MlrtInputError, match="`workers` must be an integer >= 1; got 0"):
        LocalExecutor(0)


@pytest.mark.parametrize("executor", [SerialExecutor, lambda: LocalExecutor(2)], ids=["serial", "pool"])
def test_a_failing_task_stops_the_study_and_names_its_samples(tmp_path, executor):
    study = Study(failing_task, {"bad": 7}, n=12, chunk_size=3)
    with pytest.raises(ZeroDivisionError) as info:
        run_study(study, tmp_path / "s", executor=executor())
    assert "in chunk 2 (samples 6–8) of the study" in info.value.__notes__
    assert 2 not in StudyStore(tmp_path / "s").done_chunks()


def test_a_task_the_workers_cannot_import_is_refused(tmp_path):
    study = Study(lambda plan, sample: {"x": 1.0}, {}, n=2)
    with pytest.raises(TypeError, match="`task` must be a module-level function"):
        run_study(study, tmp_path / "s", executor=LocalExecutor(2))


# --- the store is atomic ---------------------------------------------------------------------


def test_no_partial_chunk_file_is_ever_visible(tmp_path, monkeypatch):
    seen = []
    real_replace = os.replace

    def checking_replace(src, dst):
        # at the rename the temporary is already a complete Parquet file and the target absent
        if str(dst).endswith(".parquet"):
            seen.append((pq.read_table(src).num_rows, Path(dst).exists()))
        real_replace(src, dst)

    monkeypatch.setattr(os, "replace", checking_replace)
    run_study(toy_study(n=12), tmp_path / "ok")
    assert seen == [(5, False), (5, False), (2, False)]

    # a write that fails half-way leaves neither the chunk nor its temporary
    def failing_write(table, where, **kwargs):
        where.write(b"PAR1 half a file")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(store_module.pq, "write_table", failing_write)
    with pytest.raises(OSError, match="No space"):
        run_study(toy_study(n=12, seed=1), tmp_path / "full")
    rows = tmp_path / "full" / "rows"
    assert list(rows.iterdir()) == []


def test_a_stale_temporary_is_never_a_chunk_and_is_removed_on_resume(tmp_path, reference):
    out = tmp_path / "study"
    with pytest.raises(Stop):
        run_study(toy_study(), out, progress=_stop_after(1))
    store = StudyStore(out)
    stale = store.rows_dir / ".tmp-chunk-000001.parquet-killed"
    stale.write_bytes(b"PAR1 partial")
    assert list(store.done_chunks()) == [0]
    assert resume(out, toy_study()).table().equals(reference)
    assert not stale.exists()


def test_summary_json_is_written_whole_or_not_at_all(tmp_path, monkeypatch):
    out = tmp_path / "study"
    run_study(toy_study(n=10), out)
    first = write_summary(out, {"samples": 10})
    assert json.loads(first.read_text()) == {"samples": 10}
    with pytest.raises(ValueError):  # NaN is not JSON: refused before anything is written
        write_summary(out, {"samples": math.nan})

    def failing_fsync(fd):
        raise OSError(5, "Input/output error")

    monkeypatch.setattr(os, "fsync", failing_fsync)
    with pytest.raises(OSError, match="Input/output"):
        write_summary(out, {"samples": 11, "yield": {"fraction": 0.5}})
    assert json.loads(first.read_text()) == {"samples": 10}  # the old file, intact
    assert sorted(p.name for p in out.iterdir()) == ["rows", "study.json", "summary.json"]


# --- rows and definitions --------------------------------------------------------------------


def test_rows_must_be_flat_scalars():
    with pytest.raises(TypeError, match=r"row of sample 3: `x` must be a scalar .*got ndarray"):
        rows_to_table([3], [{"x": np.zeros(2)}])
    with pytest.raises(TypeError, match="the key `index` is the engine's"):
        rows_to_table([0], [{"index": 1}])
    with pytest.raises(TypeError, match="row of sample 1 must have the keys of sample 0"):
        rows_to_table([0, 1], [{"a": 1.0}, {"b": 1.0}])
    table = rows_to_table(
        [0, 1, 2], [{"a": 1, "b": None}, {"a": 2.5, "b": "x"}, {"a": np.float32(3), "b": None}]
    )
    assert table.column("a").to_pylist() == [1.0, 2.5, 3.0]
    assert table.column("b").to_pylist() == [None, "x", None]


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"n": 0}, "`n` must be an integer >= 1; got 0"),
        ({"n": None}, "`n, points` must be exactly one given"),
        ({"seed": -1}, "`seed` must be an integer >= 0; got -1"),
        ({"chunk_size": 0}, "`chunk_size` must be an integer >= 1; got 0"),
        ({"definition": {"x": math.nan}}, "`definition` must be a JSON-serialisable dict"),
        ({"n": None, "points": [{"a": object()}]}, r"`points\[0\]` must be a dict of finite JSON scalars"),
    ],
)
def test_bad_study_definitions_are_clear_errors(changes, message):
    with pytest.raises(MlrtInputError, match=message):
        toy_study(**changes)


def test_the_plan_digest_comes_from_the_plan():
    class Plan:
        def digest(self):
            return "abc123"

    assert toy_study(plan=Plan()).plan_digest == "abc123"
    assert toy_study(plan=Plan(), plan_digest="given").plan_digest == "given"
    assert toy_study().plan_digest != toy_study(plan={**PLAN, "mu": 0.0}).plan_digest
    with pytest.raises(MlrtInputError, match="`plan_digest` must be given when the plan has no digest"):
        toy_study(plan={"f": lambda: 0})


def test_progress_reports_rate_and_time_left():
    now = [100.0]
    seen = []
    tracker = ProgressTracker(100, done=20, callback=lambda *a: seen.append(a), clock=lambda: now[0])
    tracker.report()
    now[0] = 110.0
    info = tracker.advance(40)  # 40 new samples in 10 s: 4 samples/s, 40 left → 10 s
    assert info.rate == pytest.approx(4.0) and info.eta == pytest.approx(10.0)
    assert seen == [(20, 100, "starting"), (60, 100, "4 samples/s, 10 s left")]


def test_the_command_line_progress_bar_takes_the_engine_progress(tmp_path):
    import io

    from mlrt_design.cli._progress import Progress

    stream = io.StringIO()
    run_study(toy_study(n=10), tmp_path / "s", progress=Progress(stream=stream))
    lines = stream.getvalue().splitlines()
    assert len(lines) == 1 + 2  # the start, then each of the 2 chunks
    assert lines[0].endswith("starting") and " 5/10 " in lines[1] and "samples/s" in lines[1]
    assert lines[-1].startswith("[" + "#" * 28 + "]") and lines[-1].endswith("done")


# --- summaries against independent references --------------------------------------------------


def test_yield_interval_against_closed_forms_and_published_values():
    z = stats.norm.ppf(0.975)
    for passed, n in [(81, 263), (15, 148), (0, 20), (20, 20), (997, 1000)]:
        p = passed / n
        # Wilson's score interval in closed form (Wilson 1927)
        centre = (p + z**2 / (2 * n)) / (1 + z**2 / n)
        half = z / (1 + z**2 / n) * math.sqrt(p * (1 - p) / n + z**2 / (4 * n**2))
        w = yield_estimate(passed, n)
        assert w.fraction == p
        assert w.low == pytest.approx(max(centre - half, 0.0), abs=1e-12)
        assert w.high == pytest.approx(min(centre + half, 1.0), abs=1e-12)
        # Clopper–Pearson from the beta quantiles (Clopper & Pearson 1934)
        cp = yield_estimate(passed, n, method="clopper-pearson")
        low = 0.0 if passed == 0 else stats.beta.ppf(0.025, passed, n - passed + 1)
        high = 1.0 if passed == n else stats.beta.ppf(0.975, passed + 1, n - passed)
        assert cp.low == pytest.approx(low, abs=1e-10) and cp.high == pytest.approx(high, abs=1e-10)
    # Newcombe, Stat. Med. 17 (1998) 857, Table I, 81/263, printed to 4 decimals: Wilson
    # 0.2553–0.3662, Clopper–Pearson 0.2527–0.3676
    w, cp = yield_estimate(81, 263), yield_estimate(81, 263, method="clopper-pearson")
    assert (round(w.low, 4), round(w.high, 4)) == (0.2553, 0.3662)
    assert (round(cp.low, 4), round(cp.high, 4)) == (0.2527, 0.3676)
    with pytest.raises(MlrtInputError, match=r"`passed` must be an integer in \[0, 10\]; got 11"):
        yield_estimate(11, 10)


def _written_store(tmp_path, columns: dict[str, np.ndarray]) -> StudyStore:
    store = StudyStore(tmp_path / "s")
    store.create()
    n = len(next(iter(columns.values())))
    for c, start in enumerate(range(0, n, 7)):
        rows = [{k: v[i].item() for k, v in columns.items()} for i in range(start, min(start + 7, n))]
        store.write_chunk(c, rows_to_table(list(range(start, start + len(rows))), rows))
    return store


def test_sensitivity_ranking_against_scipy_and_the_rank_formula(tmp_path):
    rng = np.random.default_rng(7)
    n = 200
    x1, x2, x3 = rng.normal(size=n), rng.normal(size=n), rng.normal(size=n)
    margin = 1.0 - 2.0 * x1 + 0.5 * x2 + 0.1 * rng.normal(size=n)
    store = _written_store(
        tmp_path, {"x1": x1, "x2": x2, "x3": x3, "flat": np.ones(n), "margin": margin, "ok": margin > 0}
    )
    ranking = sensitivity(store, ["x3", "flat", "x2", "x1"], ["margin"])["margin"]
    assert [r["input"] for r in ranking] == ["x1", "x2", "x3", "flat"]
    assert ranking[-1]["rho"] is None  # constant: no correlation, ranked last
    for r in ranking[:3]:
        x = {"x1": x1, "x2": x2, "x3": x3}[r["input"]]
        ref = stats.spearmanr(x, margin)
        assert r["rho"] == pytest.approx(ref.statistic, abs=1e-12)
        assert r["pvalue"] == pytest.approx(ref.pvalue, rel=1e-9)
        # continuous draws have no ties: ρ = 1 − 6 Σ d² / (n (n² − 1)) (Spearman 1904)
        d = stats.rankdata(x) - stats.rankdata(margin)
        assert r["rho"] == pytest.approx(1 - 6 * np.sum(d**2) / (n * (n**2 - 1)), abs=1e-12)

    summary = summarize(
        store, checks=["ok"], metrics=["margin"], inputs=["x1", "x2"], margins={"ok": "margin"}
    )
    assert summary["samples"] == n
    assert summary["yield"]["passed"] == int((margin > 0).sum())
    assert summary["sensitivity"]["ok"]["against"] == "margin"
    assert summary["sensitivity"]["ok"]["ranking"][0]["input"] == "x1"
    q = summary["metrics"]["margin"]["quantiles"]
    assert q["0.5"] == pytest.approx(np.median(margin), abs=1e-12) and q["0"] == margin.min()
    worst = summary["worst"]["margin"]
    assert [w["index"] for w in worst] == list(np.argsort(margin)[:5])
    assert [w["value"] for w in worst] == sorted(margin)[:5]
    json.dumps(summary, allow_nan=False)  # JSON-ready as it is
