"""Wall time of `mlrt-design check` (default configuration) in fresh processes: cold, warm, and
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
compiled from source in every process, ~0.3 s, and the bare import is not charged for that). Prints medians of `--runs` runs (default
5) and the ratios of the medians; each round runs the three commands back to back so machine
load affects them alike.

Run: python benchmarks/bench_check.py [--runs 5]
"""

from __future__ import annotations

import argparse
import os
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


def _run(cmd: list[str], env: dict | None = None) -> tuple[float, int]:
    """(wall [s], exit code) of one fresh process."""
    env = _env() if env is None else env
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False, env=env)
    return time.perf_counter() - t0, proc.returncode


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    runs = parser.parse_args().runs
    check = [sys.executable, "-m", "mlrt_design.cli", "check"]
    bare = [sys.executable, "-c", "import control"]
    _run(check)  # fill the user's cache and the OS file cache once, not timed
    cold, warm, computed, floor, codes = [], [], [], [], set()
    for _ in range(runs):
        with tempfile.TemporaryDirectory(prefix="mlrt-cold-") as tmp:
            wall, code = _run(check, _env(MLRT_DESIGN_CACHE=tmp))
            cold.append(wall)
            codes.add(code)
        wall, code = _run(check)
        warm.append(wall)
        codes.add(code)
        wall, code = _run(check, _env(MLRT_DESIGN_RESULT_CACHE="off"))
        computed.append(wall)
        codes.add(code)
        floor.append(_run(bare)[0])
    m_cold, m_warm, m_comp, m_floor = (statistics.median(x) for x in (cold, warm, computed, floor))
    print(f"mlrt-design check, fresh processes, {runs} interleaved rounds (wall medians, min–max):")
    print(f"  cold (empty cache)         {m_cold:6.2f} s  ({min(cold):.2f}–{max(cold):.2f})")
    print(f"  warm                       {m_warm:6.2f} s  ({min(warm):.2f}–{max(warm):.2f})")
    print(f"  computed (no result cache) {m_comp:6.2f} s  ({min(computed):.2f}–{max(computed):.2f})")
    print(f"  import control             {m_floor:6.2f} s  ({min(floor):.2f}–{max(floor):.2f})")
    print(f"  exit codes: {sorted(codes)} (0: all checks passed)")
    print(f"  load average: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    r_cold, r_warm = m_cold / m_warm, m_warm / m_floor
    print(
        f"  cold / warm = {r_cold:.2f} (target ≤ {COLD_RATIO_MAX:g}: {'met' if r_cold <= COLD_RATIO_MAX else 'MISSED'})"
    )
    print(
        f"  warm / import control = {r_warm:.2f} (target ≤ {WARM_RATIO_MAX:g}: "
        f"{'met' if r_warm <= WARM_RATIO_MAX else 'MISSED'}); computed / import control = {m_comp / m_floor:.2f}"
    )


if __name__ == "__main__":
    main()
