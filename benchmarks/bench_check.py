"""Wall and CPU time of `mlrt-design check` (default configuration) in fresh processes: cold, warm, and
against a bare `python -c "import control"`, all measured in one run, interleaved.

- cold: `$MLRT_DESIGN_CACHE` a new empty folder for every run (a fresh machine: nothing fitted
  or compiled; the package data of `mlrt_design/data` is what a fresh install carries);
- warm: the same command again with the user's cache (the first, untimed run fills it; the gate's
  report itself is then in the content-addressed result cache, `_resultcache`);
- computed: warm, but with the result cache off (``MLRT_DESIGN_RESULT_CACHE=off``): the gate's
  design work (margins, refined ∞-norms, lifted and back-to-back maps) done in the process;
- import control: the floor — python-control and scipy.signal are most of a warm check.

Targets: cold ≤ 3× warm; warm ≤ 1.25× the bare import.

Every command runs with bytecode caching on (``PYTHONDONTWRITEBYTECODE`` removed from the
environment), as an installed package runs: python-control's modules are read from their .pyc
files, so are this package's after the first run (with it set, this package's ~50 modules are
compiled from source in every process, ~0.3 s, and the bare import is not charged for that).

Prints medians of `--runs` runs (default 5) and the ratios of the medians, of wall time and of
CPU time (user + system: what the process itself spent, less sensitive to other load on a shared
machine); each round runs the commands back to back, warm and the bare import adjacent, so
machine load affects them alike.

Run: python benchmarks/bench_check.py [--runs 5]
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

COLD_RATIO_MAX = 3.0
WARM_RATIO_MAX = 1.25


def _env(**extra: str) -> dict:
    """The environment of every timed command: this one with bytecode caching on, plus `extra`."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    return {**env, **extra}


def _run(cmd: list[str], env: dict | None = None) -> tuple[float, float, int]:
    """(wall [s], CPU time user + system [s], exit code) of one fresh process."""
    env = _env() if env is None else env
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False, env=env)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, proc.returncode


def _line(label: str, x: list[float]) -> str:
    return f"  {label:<27}{statistics.median(x):6.2f} s  ({min(x):.2f}–{max(x):.2f})"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    runs = parser.parse_args().runs
    check = [sys.executable, "-m", "mlrt_design.cli", "check"]
    bare = [sys.executable, "-c", "import control"]
    _run(check)  # fill the user's cache and the OS file cache once, not timed
    kinds = ("cold", "computed", "warm", "floor")
    wall: dict[str, list[float]] = {k: [] for k in kinds}
    cpu: dict[str, list[float]] = {k: [] for k in kinds}
    codes = set()
    for _ in range(runs):
        # warm and the bare import back to back: load changes affect them alike
        with tempfile.TemporaryDirectory(prefix="mlrt-cold-") as tmp:
            runs_of = (
                ("cold", check, _env(MLRT_DESIGN_CACHE=tmp)),
                ("computed", check, _env(MLRT_DESIGN_RESULT_CACHE="off")),
                ("warm", check, None),
                ("floor", bare, None),
            )
            for kind, cmd, env in runs_of:
                w, c, code = _run(cmd, env)
                wall[kind].append(w)
                cpu[kind].append(c)
                if kind != "floor":
                    codes.add(code)
    med = {k: (statistics.median(wall[k]), statistics.median(cpu[k])) for k in kinds}
    labels = {
        "cold": "cold (empty cache)",
        "warm": "warm",
        "computed": "computed (no result cache)",
        "floor": "import control",
    }
    print(f"mlrt-design check, fresh processes, {runs} interleaved rounds (medians, min–max):")
    print(" wall time")
    for k in ("cold", "warm", "computed", "floor"):
        print(_line(labels[k], wall[k]))
    print(" CPU time (user + system)")
    for k in ("cold", "warm", "computed", "floor"):
        print(_line(labels[k], cpu[k]))
    print(f"  exit codes: {sorted(codes)} (0: all checks passed)")
    print(f"  load average: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    r_cold = med["cold"][0] / med["warm"][0]
    print(
        f"  cold / warm = {r_cold:.2f} (target ≤ {COLD_RATIO_MAX:g}: {'met' if r_cold <= COLD_RATIO_MAX else 'MISSED'})"
    )
    for i, what in ((0, "wall"), (1, "CPU")):
        r = med["warm"][i] / med["floor"][i]
        print(
            f"  warm / import control ({what}) = {r:.2f} (target ≤ {WARM_RATIO_MAX:g}: "
            f"{'met' if r <= WARM_RATIO_MAX else 'MISSED'}); computed / import control = "
            f"{med['computed'][i] / med['floor'][i]:.2f}"
        )


if __name__ == "__main__":
    main()
