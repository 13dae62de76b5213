"""Scaling of the study engine from 1 to 2 workers: the local pool and a Dask LocalCluster.

The task is numpy work of a realistic cost per sample (about 100 ms single-threaded:
elementwise transcendental functions and a cumulative sum on arrays of 200 000 values, drawn
from the sample's own generator), the cost of one design-only Monte-Carlo sample. Each
configuration runs the same study `--repeats` times; the table gives the medians of

- wall: samples / (time from the call to the last chunk written), pool or client start included;
- steady: samples after the first chunk / (time from the first to the last chunk written), the
  rate once every worker is busy (what a long study sees);

and the ratio of the 2-worker to the 1-worker rate, measured in this one run, and the CPU
seconds the samples got per wall second ("cores got": below the worker count when other
processes share the cores, which then bounds the scaling whatever the engine). The peak resident
memory of a worker process is printed too. BLAS threads are pinned to 1 (as Dask's nanny does
for its workers), so that one worker uses one core.

Run: python benchmarks/bench_study_engine.py [--samples 48] [--cost-ms 100] [--repeats 3]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import resource  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from mlrt_design.study import DaskExecutor, LocalExecutor, Study, loopback_cluster, run_study  # noqa: E402

SIZE = 200_000


def costly_task(plan, sample):
    """About `plan["rounds"]` × 10 ms of single-threaded numpy work; a few statistics back."""
    cpu = time.process_time()
    rng = sample.rng
    x = rng.normal(size=SIZE)
    acc = 0.0
    for _ in range(plan["rounds"]):
        y = np.sin(x) * np.exp(-0.5 * x * x) + np.sqrt(np.abs(x))
        acc += float(np.cumsum(y)[-1])
        x = x + 1e-3 * y
    # the CPU time this sample got (the benchmark's own column: not reproducible, not compared)
    return {"acc": acc, "mean": float(x.mean()), "ok": bool(acc > 0), "cpu_s": time.process_time() - cpu}


def cheap_task(plan, sample):
    """A hundred floats from the sample's generator: rows cost nothing, so memory is the store's."""
    values = sample.rng.normal(size=100)
    return {f"m{i:02d}": float(v) for i, v in enumerate(values)}


def _rss_mib() -> float:
    """Current resident memory of this process [MiB] (Linux /proc)."""
    with open("/proc/self/statm") as handle:
        return int(handle.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def _driver_memory(samples: int, tmp: Path) -> tuple[float, float, float]:
    """Largest RSS growth of this (driver) process during a `samples`-sample study, the time [s],
    and the whole table's size in memory [MiB]."""
    study = Study(cheap_task, {}, n=samples, seed=2)
    before = _rss_mib()
    peak = [before]

    def progress(done, total, label):
        peak[0] = max(peak[0], _rss_mib())

    t = time.perf_counter()
    result = run_study(study, tmp / "memory", executor=LocalExecutor(2), progress=progress)
    elapsed = time.perf_counter() - t
    table_mib = result.table().nbytes / 2**20
    return peak[0] - before, table_mib, elapsed


def _rounds_for(cost_ms: float) -> int:
    from mlrt_design.study import Sample

    plan = {"rounds": 5}
    costly_task(plan, Sample(0, 0))  # warm-up
    per_round = statistics.median(costly_task(plan, Sample(i, 0))["cpu_s"] for i in range(3)) / 5
    return max(1, round(cost_ms / 1e3 / per_round))


def _run(study: Study, executor, tmp: Path, tag: str) -> tuple[float, float]:
    marks: list[tuple[float, int]] = []
    start = time.perf_counter()

    def progress(done, total, label):
        marks.append((time.perf_counter(), done))

    result = run_study(study, tmp / f"{tag}-{time.perf_counter_ns()}", executor=executor, progress=progress)
    end = time.perf_counter()
    wall = study.size / (end - start)
    (t1, d1), (tn, dn) = marks[1], marks[-1]
    steady = (dn - d1) / (tn - t1) if tn > t1 else float("nan")
    # CPU seconds the samples got per wall second: the cores the workers really had
    busy = sum(result.table(["cpu_s"]).column("cpu_s").to_pylist()) / (end - start)
    return wall, steady, busy


def _worker_rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=48)
    parser.add_argument("--chunk", type=int, default=2)
    parser.add_argument("--cost-ms", type=float, default=100.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--no-dask", action="store_true")
    parser.add_argument("--memory-samples", type=int, default=10_000, help="0 skips the memory run")
    args = parser.parse_args(argv)

    rounds = _rounds_for(args.cost_ms)
    study = Study(costly_task, {"rounds": rounds}, n=args.samples, seed=1, chunk_size=args.chunk)
    from mlrt_design.study import Sample

    cost = statistics.median(costly_task(study.plan, Sample(i, 1))["cpu_s"] for i in range(3))
    print(
        f"task: {cost * 1e3:.0f} ms CPU per sample in this process ({rounds} rounds); "
        f"{args.samples} samples, {args.chunk} per chunk, {args.repeats} repeats, {os.cpu_count()} CPUs"
    )
    rows = []
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        for workers in (1, 2):
            runs = [_run(study, LocalExecutor(workers), tmp, f"pool{workers}") for _ in range(args.repeats)]
            rows.append(("local pool", workers, runs))
        pool_rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
        memory = (
            _driver_memory(args.memory_samples, tmp)
            if args.memory_samples and os.path.exists("/proc/self/statm")
            else None
        )
        dask_rss = None
        if not args.no_dask:
            for workers in (1, 2):
                with (
                    loopback_cluster(workers) as cluster,
                    DaskExecutor(cluster.scheduler_address) as executor,
                ):
                    runs = [_run(study, executor, tmp, f"dask{workers}") for _ in range(args.repeats)]
                    rss = executor.client.run(_worker_rss_mib)
                    dask_rss = max(rss.values()) if dask_rss is None else max(dask_rss, *rss.values())
                rows.append(("Dask LocalCluster", workers, runs))

    print(
        f"\n{'executor':<18} {'workers':>7} {'wall [1/s]':>11} {'steady [1/s]':>13} {'× (wall)':>9} {'× (steady)':>11}"
    )
    base: dict[str, tuple[float, float]] = {}
    for name, workers, runs in rows:
        wall = statistics.median(r[0] for r in runs)
        steady = statistics.median(r[1] for r in runs)
        busy = statistics.median(r[2] for r in runs)
        if workers == 1:
            base[name] = (wall, steady)
        bw, bs = base[name]
        print(
            f"{name:<18} {workers:>7} {wall:>11.2f} {steady:>13.2f} {wall / bw:>9.2f} {steady / bs:>11.2f} "
            f"{busy:>10.2f}"
        )
    print(f"\npeak RSS of a local pool worker: {pool_rss:.0f} MiB", end="")
    print(f"; of a Dask worker: {dask_rss:.0f} MiB" if dask_rss is not None else "")
    if memory is not None:
        grown, table_mib, elapsed = memory
        print(
            f"driver of a {args.memory_samples}-sample study (100 floats a row, local pool, {elapsed:.1f} s): "
            f"RSS grew at most {grown:.1f} MiB during the run; the whole table is {table_mib:.1f} MiB "
            f"in memory (read back after the run)"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
