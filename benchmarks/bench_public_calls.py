"""Speed of the public numeric calls `magnetics.wrench_matrix` and `magnetics.allocate`: medians.

Target: ≤ 50 µs per call from Python with the default configuration (params None or a Config
equal to the default), with the accuracy the docstrings state. Prints which form answers
(`magnetics.gamma_form`: the surrogate inside its box, the compiled quadrature outside it or
with exact=True), the per-call medians of each, the batched call per pose, and the first call
in this process (loading the shipped surrogate).

Run: python benchmarks/bench_public_calls.py [--repeat 9]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np
from _timing import median_us

TARGET_US = 50.0


def median_cpu_us(fn, repeat: int, number: int) -> float:
    """Median over `repeat` runs of the mean CPU time (this process) of `number` calls [µs]:
    on a loaded machine the wall time also counts the waits for a core."""
    runs = []
    for _ in range(repeat):
        t0 = time.process_time()
        for _ in range(number):
            fn()
        runs.append((time.process_time() - t0) / number * 1e6)
    return statistics.median(runs)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=9, help="runs per median")
    args = parser.parse_args()

    from mlrt_design.config import Config
    from mlrt_design.magnetics import allocate, gamma_form, surrogate_box, wrench_matrix

    cfg = Config()
    lo, hi = surrogate_box(cfg)
    poses = np.random.default_rng(0).uniform(lo, hi, (1000, 6))
    pose = poses[0].copy()
    outside = pose.copy()
    outside[5] = hi[5] + 0.1
    wrench = np.array([0.5, -0.3, cfg.mass.mass * cfg.mass.gravity, 0.01, -0.02, 1.45])

    t0 = time.perf_counter()
    wrench_matrix(pose)
    first = time.perf_counter() - t0
    t0 = time.perf_counter()
    wrench_matrix(pose, exact=True)
    first_exact = time.perf_counter() - t0
    print(
        f"first call in this process: surrogate {first * 1e3:.1f} ms, quadrature {first_exact * 1e3:.1f} ms"
    )

    rows = [
        ("wrench_matrix(pose)", gamma_form(pose), lambda: wrench_matrix(pose), 2000),
        ("wrench_matrix(pose, Config())", gamma_form(pose, cfg), lambda: wrench_matrix(pose, cfg), 2000),
        ("allocate(wrench, pose)", gamma_form(pose), lambda: allocate(wrench, pose), 2000),
        ("wrench_matrix(pose, exact=True)", "quadrature", lambda: wrench_matrix(pose, exact=True), 100),
        ("wrench_matrix(outside pose)", gamma_form(outside), lambda: wrench_matrix(outside), 100),
        ("allocate(..., exact=True)", "quadrature", lambda: allocate(wrench, pose, exact=True), 100),
    ]
    print(f"{'call':34s} {'form':>11s} {'wall median':>14s} {'CPU median':>13s}")
    results = {}
    for label, form, fn, number in rows:
        results[label] = median_us(fn, args.repeat, number)
        cpu = median_cpu_us(fn, args.repeat, number)
        print(f"{label:34s} {form:>11s} {results[label]:11.1f} µs {cpu:10.1f} µs")
    batch = median_us(lambda: wrench_matrix(poses), args.repeat, 5) / len(poses)
    print(f"{'wrench_matrix(poses (1000, 6))':34s} {'surrogate':>11s} {batch:13.1f} µs per pose")
    print(f"load average during the runs: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    worst = max(results["wrench_matrix(pose)"], results["allocate(wrench, pose)"])
    print(
        f"target ≤ {TARGET_US:.0f} µs per default call (Γ and allocation): {worst:.1f} µs, "
        f"{'met' if worst <= TARGET_US else 'MISSED'}"
    )


if __name__ == "__main__":
    main()
