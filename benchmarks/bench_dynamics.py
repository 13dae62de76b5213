"""Speed of the dynamics kernels with the real Γ: prints medians.

Run: python benchmarks/bench_dynamics.py
"""

from __future__ import annotations

import time

import numpy as np
from _timing import median_us

from mlrt_design import _codegen
from mlrt_design import dynamics as dy
from mlrt_design.config import Config


def main() -> None:
    from mlrt_design.magnetics import wrench_matrix_function

    cfg = Config()
    gamma = wrench_matrix_function(cfg)
    eq = dy.equilibrium(cfg, gamma)
    x, i, w = eq.state, eq.currents, np.zeros(6)
    print(f"Γ(pose) alone (casadi VM, from Python):  {median_us(lambda: gamma(eq.pose)):8.1f} µs")
    for expand in (False, True):
        f = dy.rigid_body_function(cfg, gamma, expand=expand)
        print(f"rigid_body (expand={expand!s:5}):             {median_us(lambda f=f: f(x, i, w)):8.1f} µs")
    for substeps in (1, 2):
        for expand in (False, True):
            step = dy.rigid_body_step(cfg, cfg.actuation.sample_time, gamma, substeps=substeps, expand=expand)
            t = median_us(lambda step=step: step(x, i, w))
            print(f"rigid_body_step (substeps={substeps}, expand={expand!s:5}): {t:8.1f} µs")
    # the same step as generated C (what a simulation loop should call; cached on disk)
    step, backend = _codegen.compiled(dy.rigid_body_step(cfg, cfg.actuation.sample_time, gamma))
    t = median_us(lambda: step(x, i, w))
    print(f"rigid_body_step (substeps=1, {backend}):      {t:8.1f} µs")
    t = median_us(lambda: dy.linearize(cfg, gamma, at=eq), repeat=3, number=3)
    print(f"linearize (incl. building the Jacobian):  {t / 1e3:8.1f} ms")
    for grid_points in (2, cfg.working_range.grid_points):
        # the first call also generates and compiles Γ with its Jacobian (cached on disk)
        t0 = time.perf_counter()
        result = dy.coupling_analysis(cfg, gamma, grid_points=grid_points)
        print(f"coupling_analysis ({result.n_poses:4d} poses):   {time.perf_counter() - t0:8.1f} s")


if __name__ == "__main__":
    main()
