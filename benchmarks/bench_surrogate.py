"""Speed of the surrogate Γ (and Γ + allocation) against the quadrature model: prints medians.

Targets: Γ + allocation ≤ 20 µs per evaluation in C, ≤ 50 µs per call from Python (the public
numpy calls are timed by bench_public_calls.py).
"Per evaluation in C": the Function mapped over a batch and compiled as one C loop; "per call":
one call with numpy arguments, plain (CasADi converts arguments) and through `BufferedFunction`.
Also: the fit time (cold: the quadrature model's samples and the least squares; warm: the disk
cache, or the shipped package data for the default geometry) and the size of the generated C source.

Run: python benchmarks/bench_surrogate.py [--batch 2000] [--repeat 7]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np
from _timing import median_us

from mlrt_design.config import Config


def source_size(fn: ca.Function) -> int:
    """Bytes of the C source CasADi generates for `fn`."""
    with tempfile.TemporaryDirectory() as tmp:
        gen = ca.CodeGenerator(f"{fn.name()}.c", {"with_header": False})
        gen.add(fn)
        gen.generate(tmp + os.sep)
        return Path(tmp, f"{fn.name()}.c").stat().st_size


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=2000, help="poses per mapped call")
    parser.add_argument("--repeat", type=int, default=7, help="runs per median")
    args = parser.parse_args()

    from mlrt_design.magnetics import surrogate as sm
    from mlrt_design.magnetics import wrench_matrix_function
    from mlrt_design.magnetics.allocation import allocation_function, fast_allocation_function
    from mlrt_design.magnetics.compiled import BufferedFunction, compile_function

    cfg = Config()
    settings = sm.SurrogateSettings()
    lo, hi = sm.surrogate_box(cfg, settings)
    compile_function(wrench_matrix_function(cfg))  # the quadrature model's C, so the fit times only sampling
    t0 = time.perf_counter()
    sm._fit(cfg, None, settings, lo, hi)
    cold = time.perf_counter() - t0
    sm.wrench_surrogate.cache_clear()
    t0 = time.perf_counter()
    model = sm.wrench_surrogate(cfg)
    warm = time.perf_counter() - t0
    print(
        f"surrogate: {settings.n_basis} basis functions, {settings.samples} samples, box γ ±{settings.gamma_max} rad"
    )
    print(
        f"fit (cold, quadrature C already compiled): {cold:6.2f} s; load (shipped or disk): {warm * 1e3:6.1f} ms"
    )
    print(f"(loaded without fitting: {model.from_cache})")

    sur = sm.wrench_surrogate_function(cfg)
    sur_alloc = fast_allocation_function(cfg)
    quad = wrench_matrix_function(cfg)
    quad_alloc = allocation_function(cfg)
    for label, fn in (("surrogate Γ", sur), ("surrogate Γ + allocation", sur_alloc), ("quadrature Γ", quad)):
        print(f"generated C source, {label}: {source_size(fn) / 1e3:8.1f} kB")

    rng = np.random.default_rng(0)
    n = args.batch
    poses = rng.uniform(lo, hi, (n, 6)).T
    wrenches = np.tile(np.array([0.0, 0.0, cfg.mass.mass * cfg.mass.gravity, 0.0, 0.0, 1.45]), (n, 1)).T
    pose, wrench = poses[:, 0].copy(), wrenches[:, 0].copy()
    rows = []
    for label, fn, inputs, nq in (
        ("surrogate Γ", sur, (pose,), n),
        ("surrogate Γ + allocation", sur_alloc, (pose, wrench), n),
        ("quadrature Γ", quad, (pose,), 100),
        ("quadrature Γ + allocation", quad_alloc, (pose, wrench), 100),
    ):
        flags = sm.SURROGATE_C_FLAGS if label.startswith("surrogate") else ()
        single, backend = compile_function(fn, flags)
        batch, _ = compile_function(fn.map(nq), flags)
        batch_in = (poses[:, :nq],) if len(inputs) == 1 else (poses[:, :nq], wrenches[:, :nq])
        probe = median_us(lambda s=single, a=inputs: s(*a), 3, 5)
        number = max(5, int(100_000 / max(probe, 1.0)))
        plain = median_us(lambda s=single, a=inputs: s(*a), args.repeat, number)
        kernel = BufferedFunction(single, backend)
        buffered = median_us(lambda k=kernel, a=inputs: k(*a), args.repeat, number)
        per_eval = median_us(lambda b=batch, a=batch_in: b(*a), args.repeat, max(1, number // nq)) / nq
        rows.append((label, backend, per_eval, plain, buffered))
    print(
        f"{'':28s} {'backend':>7s} {'per eval (mapped C)':>20s} {'per call (plain)':>17s} {'(buffered)':>12s}"
    )
    for label, backend, per_eval, plain, buffered in rows:
        print(f"{label:28s} {backend:>7s} {per_eval:17.2f} µs {plain:14.1f} µs {buffered:9.1f} µs")
    _, _, per_eval, plain, buffered = rows[1]
    speedup = rows[3][2] / per_eval
    print(
        f"targets (surrogate Γ + allocation): ≤ 20 µs per evaluation in C -> {per_eval:.2f} µs "
        f"({'met' if per_eval <= 20 else 'NOT met'}); ≤ 50 µs per call from Python -> plain {plain:.1f} µs, "
        f"buffered {buffered:.1f} µs ({'met' if min(plain, buffered) <= 50 else 'NOT met'}); "
        f"{speedup:.0f}× faster than the quadrature model in C"
    )


if __name__ == "__main__":
    main()
