"""Speed of the time-domain validation.

1. The whole `paper` suite on the real force map (32 runs: 28 SISO runs of 24 s at 1 kHz, 4 coupled
   6-DOF circle runs with Γ_true in the plant and Γ_model in the allocation):
   `run_paper` in this process (median of repeats, after one warm-up that compiles and fills
   the caches), and the `mlrt-design paper` command in a fresh process (cold start: imports,
   design, force-map tables, figures; compiled loops and force-map tables from the disk cache
   when present: run once with MLRT_DESIGN_CACHE pointing at an empty folder for the cold time,
   which is dominated by the field-model fits of `magnetics`).
2. Per simulated step: the M1 Track1 loop as a straightforward python-control
   `input_output_response` of a discrete `NonlinearIOSystem` (`mlrt_design.sim._reference`,
   the same loop in numpy) against `simulate` (CasADi step function, `mapaccum`, compiled C
   or the VM). The two trajectories are compared too (they are the same loop).

Run: python benchmarks/bench_sim.py [--repeats N]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

import control as ct
import numpy as np

from mlrt_design.config import Config
from mlrt_design.sim import build_plan, default_table, run_paper, simulate
from mlrt_design.sim._reference import m1_reference_system
from mlrt_design.sim.plant import axis_force_map


def _median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def bench_suite(config: Config, repeats: int) -> None:
    start = time.perf_counter()
    run_paper(config)
    first = time.perf_counter() - start
    warm = _median_time(lambda: run_paper(config), repeats)
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        subprocess.run(["mlrt-design", "paper", "--out", out], check=True, capture_output=True)
        command = time.perf_counter() - start
    print(f"paper suite, run_paper (32 runs) first call in process : {first:6.2f} s")
    print(f"paper suite, run_paper (32 runs) median of {repeats}          : {warm:6.2f} s")
    print(f"`mlrt-design paper` fresh process, tables + 11 figures  : {command:6.2f} s")


def _reference_inputs(config: Config):
    """Time, inputs and start state of the python-control loop: the run plan's own signals."""
    plan = build_plan(config, "M1", "track1-none")
    u = np.vstack([plan.reference[0], plan.held, plan.noise])
    return plan.time, u, plan.initial_state


def bench_step(config: Config, repeats: int, trials: int) -> None:
    cfg = config.replace(simulation={"n_trials": trials})
    system = m1_reference_system(cfg, "z", axis_force_map(cfg, "z", default_table(cfg)))
    t, u, x0 = _reference_inputs(cfg)
    x0 = x0[: system.nstates]
    n = t.size
    t_ref = _median_time(lambda: ct.input_output_response(system, t, u, x0), max(1, repeats // 2))
    response = ct.input_output_response(system, t, u, x0)
    rows = []
    for codegen in (True, False):
        c = cfg.replace(simulation={"codegen": codegen})
        run = simulate(c, "M1", "track1-none")  # warm-up: builds (and compiles) the loop
        t_sim = _median_time(lambda c=c: simulate(c, "M1", "track1-none"), repeats)
        rows.append((run.info.get("backend", "?"), t_sim, run))
    print(f"\nM1 Track1, {n} steps ({trials} trials of 2 s)")
    print(f"  python-control input_output_response : {1e6 * t_ref / n:8.2f} µs/step")
    for backend, t_sim, run in rows:
        diff = float(np.max(np.abs(run.position - response.outputs[0])))
        print(
            f"  simulate(), backend {backend:2s}             : {1e6 * t_sim / n:8.2f} µs/step  "
            f"ratio {t_ref / t_sim:6.1f}×  (max |Δz| vs python-control {diff:.1e} m)"
        )


def bench_coupled(config: Config, repeats: int) -> None:
    """Per-step time of the coupled 6-DOF circle loop (Γ_model and Γ_true as pose tables)."""
    run = simulate(config, "M1", "circle")  # warm-up
    t_sim = _median_time(lambda: simulate(config, "M1", "circle"), repeats)
    n = run.time.size
    print(f"\nM1 circle, coupled 6-DOF, {n} steps: {1e6 * t_sim / n:8.2f} µs/step ({run.info['backend']})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument(
        "--trials", type=int, default=12, help="trials of the per-step comparison (12: a paper run)"
    )
    args = parser.parse_args()
    config = Config()
    print(f"python {sys.version.split()[0]}, {os.cpu_count()} CPUs; one process, one core used")
    bench_suite(config, args.repeats)
    bench_step(config, args.repeats, args.trials)
    bench_coupled(config, args.repeats)


if __name__ == "__main__":
    main()
