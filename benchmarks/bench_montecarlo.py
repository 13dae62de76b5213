"""Speed of the Monte-Carlo tolerance analysis: design-only samples, samples with experiments,
1 → 2 worker scaling (local pool and a Dask LocalCluster), and the memory of a worker.

- per sample: the median time of one design-only sample in this process, warm (the nominal
  model and its Γ basis built; with and without the lifted ILC norms), and of a sample with
  the 8 experiments of M4 (after one warm-up sample: the configuration's loops compiled),
  wall and CPU time, on the fast path (`MonteCarloPlan.fast_experiments`; `--exact` the
  reference path);
- scaling: a design-only study of `--samples` samples run on 1 and on 2 workers, in this one
  run: wall (call to last chunk, pool or cluster start included) and steady rate (first to
  last chunk written), and the 2-worker / 1-worker ratios;
- memory: peak resident memory of a local pool worker and of a Dask worker (the plan holds the
  Γ basis, ~70 MB).

BLAS threads are pinned to 1 so that a worker uses one core. The machine may be shared: the
"cores got" column (CPU seconds of the workers per wall second, from the OS) says how many
cores the workers really had.

Run: python benchmarks/bench_montecarlo.py [--samples 40] [--chunk 2] [--experiments 3] [--exact]
[--experiments-only] [--no-dask]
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

from mlrt_design.config import Config  # noqa: E402
from mlrt_design.robustness.montecarlo import MonteCarloPlan, montecarlo_study, montecarlo_task  # noqa: E402
from mlrt_design.study import DaskExecutor, LocalExecutor, Sample, loopback_cluster, run_study  # noqa: E402


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _run(study, executor, tmp: Path, tag: str, cpu_of=None) -> tuple[float, float, float]:
    marks: list[tuple[float, int]] = []
    cpu0 = cpu_of() if cpu_of else 0.0
    start = time.perf_counter()

    def progress(done, total, label):
        marks.append((time.perf_counter(), done))

    run_study(study, tmp / f"{tag}-{time.perf_counter_ns()}", executor=executor, progress=progress)
    end = time.perf_counter()
    (t1, d1), (tn, dn) = marks[1], marks[-1]
    steady = (dn - d1) / (tn - t1) if tn > t1 else float("nan")
    busy = (cpu_of() - cpu0) / (end - start) if cpu_of else float("nan")
    return study.size / (end - start), steady, busy


def _worker_stats() -> tuple[float, float]:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_maxrss / 1024, r.ru_utime + r.ru_stime


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=40)
    parser.add_argument("--chunk", type=int, default=2)
    parser.add_argument(
        "--experiments", type=int, default=3, help="samples with the 8 experiments after a warm-up (0 skips)"
    )
    parser.add_argument("--exact", action="store_true", help="the experiments on the reference path")
    parser.add_argument(
        "--experiments-only", action="store_true", help="only the samples with experiments (no scaling)"
    )
    parser.add_argument("--no-dask", action="store_true")
    args = parser.parse_args(argv)

    config = Config()
    t = time.perf_counter()
    study = montecarlo_study(config, args.samples, chunk_size=args.chunk)
    print(f"nominal model and Γ basis: {time.perf_counter() - t:.1f} s (basis from the disk cache when warm)")
    plan = study.plan
    for lifted in (True, False) if not args.experiments_only else ():
        p = MonteCarloPlan(plan.model, lifted=lifted)
        montecarlo_task(p, Sample(0, 1))  # warm-up
        times = []
        for i in range(1, 8):
            t = time.perf_counter()
            montecarlo_task(p, Sample(i, 1))
            times.append(time.perf_counter() - t)
        med = statistics.median(times)
        print(
            f"design-only sample, lifted={lifted}: {med * 1e3:.0f} ms median ({1 / med:.2f} samples/s per core)"
        )
    if args.experiments:
        from mlrt_design.sim import SCENARIO_NAMES

        p = MonteCarloPlan(plan.model, tuple(SCENARIO_NAMES), ("M4",), fast_experiments=not args.exact)
        t = time.perf_counter()
        montecarlo_task(p, Sample(0, 1))  # warm-up: the loops of the configuration
        print(f"warm-up sample with the 8 experiments: {time.perf_counter() - t:.1f} s")
        times, cpu = [], []
        for i in range(1, 1 + args.experiments):
            t, c = time.perf_counter(), time.process_time()
            montecarlo_task(p, Sample(i, 1))
            times.append(time.perf_counter() - t)
            cpu.append(time.process_time() - c)
        med, med_cpu = statistics.median(times), statistics.median(cpu)
        path = "reference" if args.exact else "fast"
        print(
            f"sample with the 8 experiments of M4 ({path} path): {med:.2f} s wall, {med_cpu:.2f} s CPU, "
            f"median of {len(times)} ({1 / med:.2f} samples/s per core; {1 / med_cpu:.2f} by CPU time)"
        )
    if args.experiments_only:
        return 0

    rows = []
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        for workers in (1, 2):
            rows.append(
                (
                    "local pool",
                    workers,
                    _run(study, LocalExecutor(workers), tmp, f"pool{workers}", _children_cpu),
                )
            )
        pool_rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
        dask_rss = None
        if not args.no_dask:
            for workers in (1, 2):
                with (
                    loopback_cluster(workers) as cluster,
                    DaskExecutor(cluster.scheduler_address) as executor,
                ):

                    def cpu_of(executor=executor):
                        return sum(v[1] for v in executor.client.run(_worker_stats).values())

                    rows.append(
                        ("Dask LocalCluster", workers, _run(study, executor, tmp, f"dask{workers}", cpu_of))
                    )
                    rss = max(v[0] for v in executor.client.run(_worker_stats).values())
                    dask_rss = rss if dask_rss is None else max(dask_rss, rss)

    print(f"\n{args.samples} design-only samples, {args.chunk} per chunk, {os.cpu_count()} CPUs")
    print(
        f"{'executor':<18} {'workers':>7} {'wall [1/s]':>11} {'steady [1/s]':>13} {'× wall':>7} {'× steady':>9} {'cores got':>10}"
    )
    base = {}
    for name, workers, (wall, steady, busy) in rows:
        if workers == 1:
            base[name] = (wall, steady)
        bw, bs = base[name]
        print(
            f"{name:<18} {workers:>7} {wall:>11.2f} {steady:>13.2f} {wall / bw:>7.2f} {steady / bs:>9.2f} {busy:>10.2f}"
        )
    print(f"\npeak RSS of a local pool worker: {pool_rss:.0f} MiB", end="")
    print(f"; of a Dask worker: {dask_rss:.0f} MiB" if dask_rss is not None else "")
    return 0


if __name__ == "__main__":
    sys.exit(main())
