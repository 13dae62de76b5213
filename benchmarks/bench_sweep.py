"""Points per second of a design-only sweep (σ × k_p) with 1 and 2 local workers, in one run.

Each point designs every axis afresh and evaluates the whole design gate (`design.run_checks`),
so a point costs what ``mlrt-design check`` costs warm, less the process start. Both runs use
the local process pool (1 and 2 processes, BLAS threads pinned to 1), so the ratio measures the
scaling, not the difference between a pool and this process. The wall rate includes the pool's
start and the workers' first (cold) point; the steady rate counts the points after the first
chunk over the time from the first to the last chunk (what a long sweep sees). "cores got" is the
workers' CPU seconds per wall second: below the worker count when other processes share the
machine, which then bounds the scaling. The summary and figures are not timed.

Run: python benchmarks/bench_sweep.py [--sigmas 8] [--kps 4] [--repeats 1]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import statistics  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from mlrt_design.config import Config  # noqa: E402
from mlrt_design.robustness.axes import validate_grid  # noqa: E402
from mlrt_design.robustness.sweep import SweepPlan, sweep_point  # noqa: E402
from mlrt_design.study import LocalExecutor, Study, run_study  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sigmas", type=int, default=8)
    parser.add_argument("--kps", type=int, default=4)
    parser.add_argument("--repeats", type=int, default=1)
    args = parser.parse_args()
    config = Config()
    axes = {
        "observer.sigma": np.linspace(200.0, 3000.0, args.sigmas).tolist(),
        "ilc.k_p": np.geomspace(0.02, 1.5, args.kps).tolist(),
    }
    points = validate_grid(config, axes)
    study = Study(sweep_point, SweepPlan(config), points=points, chunk_size=1)
    rates: dict[int, list[tuple[float, float, float]]] = {1: [], 2: []}
    with tempfile.TemporaryDirectory() as tmp:
        for repeat in range(args.repeats):
            for workers in (1, 2):
                stamps: list[tuple[float, int]] = []
                cpu0, start = os.times(), time.perf_counter()
                run_study(
                    study,
                    Path(tmp) / f"w{workers}-{repeat}",
                    executor=LocalExecutor(workers),
                    progress=lambda done, _total, _label, stamps=stamps: stamps.append(
                        (time.perf_counter(), done)
                    ),
                )
                wall = time.perf_counter() - start
                cpu1 = os.times()
                cpu = (cpu1.children_user - cpu0.children_user) + (
                    cpu1.children_system - cpu0.children_system
                )
                (t1, d1), (t2, d2) = stamps[1], stamps[-1]
                rates[workers].append((len(points) / wall, (d2 - d1) / (t2 - t1), cpu / wall))
    print(f"{len(points)} points, design gate only, median of {args.repeats} run(s)")
    print(f"{'workers':>7} {'wall [points/s]':>16} {'steady [points/s]':>18} {'cores got':>10}")
    med = {w: [statistics.median(r[i] for r in rates[w]) for i in range(3)] for w in rates}
    for w, (wall, steady, cores) in med.items():
        print(f"{w:>7} {wall:16.2f} {steady:18.2f} {cores:10.2f}")
    print(f"scaling 1 → 2 workers: wall ×{med[2][0] / med[1][0]:.2f}, steady ×{med[2][1] / med[1][1]:.2f}")


if __name__ == "__main__":
    main()
