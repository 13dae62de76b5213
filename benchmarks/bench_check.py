"""Wall time of `mlrt-design check` on the default configuration in a fresh process (cold start:
interpreter, imports, design of every axis, wrench-map check). Target: ≤ 3 s (issue 3; a CI step).

Prints the median and range of `--runs` runs (default 5), the split between imports and the
checks themselves, and whether the gate passed.

Run: python benchmarks/bench_check.py [--runs 5]
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import time

TARGET_S = 3.0

_IMPORTS = "import mlrt_design.cli.check_cmd, mlrt_design.config, mlrt_design.design"


def _run(cmd: list[str]) -> tuple[float, float, int]:
    """(wall [s], CPU user + system of the child [s], exit code) of one fresh process."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime), proc.returncode


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    runs = parser.parse_args().runs
    check = [sys.executable, "-m", "mlrt_design.cli", "check"]
    _run(check)  # warm the OS file cache and the on-disk code cache once, not timed
    walls, cpus, codes = zip(*(_run(check) for _ in range(runs)), strict=True)
    imports = [_run([sys.executable, "-c", _IMPORTS])[0] for _ in range(runs)]
    med = statistics.median(walls)
    print(
        f"mlrt-design check, fresh process, {runs} runs: wall median {med:.2f} s (min {min(walls):.2f}, max {max(walls):.2f})"
    )
    print(
        f"  CPU (user + system) median {statistics.median(cpus):.2f} s (≈ the wall time on an idle machine)"
    )
    print(f"  of which interpreter + design imports (wall median): {statistics.median(imports):.2f} s")
    print(f"  exit codes: {sorted(set(codes))} (0: all checks passed)")
    print(f"  load average during the runs: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print(f"  target ≤ {TARGET_S:.1f} s wall: {'met' if med <= TARGET_S else 'MISSED'}")


if __name__ == "__main__":
    main()
