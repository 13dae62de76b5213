"""Speed of Γ(pose) + allocation (Eq. 6) in generated C and in CasADi's VM: prints medians.

Targets: ≤ 20 µs per evaluation in C, ≤ 50 µs per call from Python, at the default
quadrature (the public numpy calls, which answer from the surrogate inside its box, are timed
by bench_public_calls.py). "Per evaluation in C" is measured on the Function mapped over a batch of poses and
code-generated as one C loop (`compile_function(fn.map(N))`: one call from Python, so the
Python/CasADi call overhead is shared by the batch);
"per call from Python" is one call with numpy arguments, either the plain `f(pose, wrench)`
(CasADi converts arguments and results: tens of µs) or through `BufferedFunction`
(`magnetics.allocation.allocation_kernel`: CasADi's zero-copy buffers).

Run: python benchmarks/bench_wrench.py [--batch 2000] [--repeat 7]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _timing import median_us

from mlrt_design.config import Config


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=2000, help="poses per mapped call")
    parser.add_argument("--repeat", type=int, default=7, help="runs per median")
    args = parser.parse_args()

    from mlrt_design.magnetics import wrench_matrix_function
    from mlrt_design.magnetics.allocation import _pinv_function, allocate, allocation_function
    from mlrt_design.magnetics.compiled import BufferedFunction, compile_function

    cfg = Config()
    t0 = time.perf_counter()
    gamma_vm = wrench_matrix_function(cfg)
    alloc_vm = allocation_function(cfg)
    t1 = time.perf_counter()
    gamma_c, backend_g = compile_function(gamma_vm)
    alloc_c, backend_a = compile_function(alloc_vm)
    t2 = time.perf_counter()
    print(f"quadrature: {cfg.quadrature.nodes} Gauss nodes per axis (default); batch {args.batch} poses")
    print(
        f"build Γ + allocation Functions: {t1 - t0:6.2f} s; C code generation + compile/load: {t2 - t1:6.2f} s"
    )
    print(f"backends: Γ {backend_g}, allocation {backend_a}")

    rng = np.random.default_rng(0)
    wr = cfg.working_range
    n = args.batch
    poses = np.column_stack(
        [
            rng.uniform(-wr.xy_max, wr.xy_max, n),
            rng.uniform(-wr.xy_max, wr.xy_max, n),
            rng.uniform(wr.gap_min, wr.gap_max, n),
            rng.uniform(-wr.tilt_max, wr.tilt_max, n),
            rng.uniform(-wr.tilt_max, wr.tilt_max, n),
            rng.uniform(-np.pi, np.pi, n),
        ]
    ).T  # 6×n
    wrenches = np.tile(np.array([0.0, 0.0, cfg.mass.mass * cfg.mass.gravity, 0.0, 0.0, 1.45]), (n, 1)).T
    pose, wrench = poses[:, 0].copy(), wrenches[:, 0].copy()

    rows = []
    t3 = time.perf_counter()
    gamma_batch, _ = compile_function(gamma_vm.map(n))
    alloc_batch, _ = compile_function(alloc_vm.map(n))
    print(
        f"C code generation + compile/load of the mapped (batch) Functions: {time.perf_counter() - t3:6.2f} s"
    )
    for label, fn, batch_fn, args_one, args_batch, number in (
        ("Γ only, C", gamma_c, gamma_batch, (pose,), (poses,), 200),
        ("Γ + allocation, C", alloc_c, alloc_batch, (pose, wrench), (poses, wrenches), 200),
        (
            "Γ + allocation, VM",
            alloc_vm,
            alloc_vm.map(min(n, 100)),
            (pose, wrench),
            (poses[:, :100], wrenches[:, :100]),
            5,
        ),
    ):
        per_call = median_us(lambda fn=fn, a=args_one: fn(*a), args.repeat, number)
        size = args_batch[0].shape[1]
        batch_number = max(1, int(200_000 / max(per_call * size, 1.0)))
        per_eval = median_us(lambda f=batch_fn, a=args_batch: f(*a), args.repeat, batch_number) / size
        rows.append((label, per_eval, per_call))
    kernel = BufferedFunction(alloc_c, backend_a)
    kernel_vm = BufferedFunction(alloc_vm, "vm")
    kernel_gamma = BufferedFunction(gamma_c, backend_g)
    buffered = {
        "Γ only, C": median_us(lambda: kernel_gamma(pose), args.repeat, 200),
        "Γ + allocation, C": median_us(lambda: kernel(pose, wrench), args.repeat, 200),
        "Γ + allocation, VM": median_us(lambda: kernel_vm(pose, wrench), args.repeat, 5),
    }
    print(f"{'':22s} {'per evaluation (mapped)':>24s} {'per call (plain)':>18s} {'per call (buffered)':>21s}")
    for label, per_eval, per_call in rows:
        print(f"{label:22s} {per_eval:21.1f} µs {per_call:15.1f} µs {buffered[label]:18.1f} µs")
    pinv = BufferedFunction(*compile_function(_pinv_function()))
    gamma0 = np.array(gamma_c(pose))
    t_pinv = median_us(lambda: pinv(gamma0, wrench), args.repeat, 2000)
    print(f"allocation part alone (Γᵀ(ΓΓᵀ)⁻¹W, C, buffered call): {t_pinv:8.2f} µs")

    t_alloc = median_us(lambda: allocate(wrench, pose, cfg, exact=True), args.repeat, 50)
    big = np.array([15.0, -10.0, 60.0, 1.0, -0.5, 6.0])  # beyond ±4 A: the QP path
    t_qp = median_us(lambda: allocate(big, pose, cfg, exact=True), args.repeat, 5)
    print(
        f"allocate(exact=True) end to end: pseudoinverse path {t_alloc:8.1f} µs, bounded-QP path {t_qp / 1e3:6.2f} ms"
    )
    print(
        "Γ + allocation in C per evaluation (mapped) against the quadrature (nodes per axis; 4·N³ per coil):"
    )
    for nodes in sorted({1, 2, cfg.quadrature.nodes}):
        if nodes == cfg.quadrature.nodes:
            t_nodes = rows[1][1]
        else:
            fn_n, _ = compile_function(allocation_function(cfg.replace(quadrature={"nodes": nodes})).map(n))
            t_nodes = median_us(lambda f=fn_n: f(poses, wrenches), args.repeat, 3) / n
        print(f"  N = {nodes}{' (default)' if nodes == cfg.quadrature.nodes else '':10s} {t_nodes:10.1f} µs")
    per_eval, per_call = rows[1][1], buffered["Γ + allocation, C"]
    print(
        f"targets: ≤ 20 µs per evaluation in C -> {per_eval:.1f} µs ({'met' if per_eval <= 20 else 'NOT met'}); "
        f"≤ 50 µs per call from Python (buffered) -> {per_call:.1f} µs ({'met' if per_call <= 50 else 'NOT met'})"
    )


if __name__ == "__main__":
    main()
