"""Timing helper shared by the benchmark scripts (run them as `python benchmarks/bench_*.py`)."""

from __future__ import annotations

import statistics
import time


def median_us(fn, repeat: int = 7, number: int = 200) -> float:
    """Median over `repeat` runs of the mean time of `number` calls of `fn()` [µs]."""
    runs = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        runs.append((time.perf_counter() - t0) / number * 1e6)
    return statistics.median(runs)
