"""`mlrt-design calibrate` on the shipped data set: wall time and what the fit reaches.

Runs `mlrt-design calibrate --measured publication` in fresh processes with the on-disk cache warm
(compiled C), `--workers` local processes for the starts (default 2, the CI machine's cores);
target ≤ 300 s wall on 2 cores. Prints the median and range of `--runs` runs, then, from the last
run's JSON, the simulations run, the cost of each start, and how many fitted M1 cells are within a
factor 1.5 (target: all).

`--parameters all` fits the whole family (`calibration.PARAMETER_NAMES`) instead of the default one.

Run: python benchmarks/bench_calibrate.py [--runs 3] [--workers 2] [--parameters all|NAME,NAME,...]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TARGET_S = 300.0
FACTOR = 1.5


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument(
        "--parameters", default=None, help="'all' or comma-separated names (default: the default family)"
    )
    args = parser.parse_args()
    if args.parameters == "all":
        from mlrt_design.calibration import PARAMETER_NAMES

        args.parameters = ",".join(PARAMETER_NAMES)
    walls, doc = [], None
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder) / "calibrated.toml"
        cmd = [
            sys.executable,
            "-m",
            "mlrt_design.cli",
            "calibrate",
            "--measured",
            "publication",
            "--json",
            "--quiet",
            "--workers",
            str(args.workers),
            "--out",
            str(out),
        ] + (["--parameters", args.parameters] if args.parameters else [])
        for _ in range(args.runs):
            t0 = time.perf_counter()
            proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
            walls.append(time.perf_counter() - t0)
            if proc.returncode != 0:
                print(proc.stderr, file=sys.stderr)
                return proc.returncode
            doc = json.loads(proc.stdout)
    median = statistics.median(walls)
    print(
        f"calibrate --measured publication ({len(doc['parameters'])} parameters), {args.workers} workers, "
        f"{args.runs} runs: median {median:.1f} s "
        f"(range {min(walls):.1f}-{max(walls):.1f} s); target <= {TARGET_S:.0f} s: "
        f"{'met' if median <= TARGET_S else 'NOT met'}"
    )
    print(
        f"simulations in the last run: {doc['simulations']}; starts' costs: "
        + ", ".join(f"{s['cost']:.4g}" for s in doc["starts"])
    )
    m1 = [c for c in doc["cells"] if c["controller"] == "M1" and c["used"] == "fitted"]
    within = [c for c in m1 if c["reconciled"]]
    print(
        f"fitted M1 cells (the tables and the step peaks) within a factor {FACTOR}: {len(within)} of {len(m1)}"
    )
    for c in m1:
        if not c["reconciled"]:
            print(f"  not: {c['scenario']} {c['index']} at {c['ratio_calibrated']:.3g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
