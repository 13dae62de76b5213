"""Wall time of `mlrt-design report` on the default configuration (target ≤ 90 s).

    python benchmarks/bench_report.py            # 3 runs with the on-disk caches as they are
    python benchmarks/bench_report.py --cold     # 1 run with an empty cache (fresh machine)

Each run is the console command in a fresh process (imports included) writing into a
temporary folder; prints every wall time, the median and the target ratio.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

TARGET_S = 90.0


def one_run(env: dict[str, str]) -> float:
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        proc = subprocess.run(
            [sys.executable, "-m", "mlrt_design.cli", "report", "--out", out],
            env=env,
            capture_output=True,
            text=True,
        )
        wall = time.perf_counter() - start
    if proc.returncode not in (0, 1):
        sys.exit(f"mlrt-design report failed ({proc.returncode}): {proc.stderr.strip().splitlines()[-1:]}")
    return wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cold", action="store_true", help="one run with an empty MLRT_DESIGN_CACHE")
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()
    env = dict(os.environ, MPLBACKEND="Agg")
    if args.cold:
        with tempfile.TemporaryDirectory() as cache:
            env["MLRT_DESIGN_CACHE"] = cache
            times = [one_run(env)]
        label = "cold cache"
    else:
        times = [one_run(env) for _ in range(args.runs)]
        label = "warm cache"
    median = statistics.median(times)
    print(f"mlrt-design report, default configuration, {label}, {os.cpu_count()} CPUs")
    print("runs [s]: " + ", ".join(f"{t:.1f}" for t in times))
    print(f"median {median:.1f} s; target {TARGET_S:.0f} s; median/target = {median / TARGET_S:.2f}")


if __name__ == "__main__":
    main()
