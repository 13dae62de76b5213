"""Compile time and run time of generated C at several optimisation levels (`_codegen` flags).

    python benchmarks/bench_codegen_flags.py [--runs 7]

Three Functions of the default configuration, each generated once and compiled at -O1, -Og,
-O2 and -O3 (and -O2 -march=native, for comparison only: it contracts multiply-adds into FMA
instructions, so its numbers differ):

- a single-axis trial (M4 on track1-none, 2000 samples), called on its first trial's inputs;
- a coupled trial (M4 on the circle, on the force-map tables), likewise;
- the true table's quadrature Γ (`sim.truth.true_wrench_function`, 4 MB of C), mapped over 200
  poses: what a table of another seed or geometry compiles before it builds its force maps.

Prints the compile time, the median call time over `--runs` batches, and whether the outputs
equal the -O1 object's bit for bit. The measurement behind `_codegen` compiling at -Og and
`sim.plan.SISO_TRIAL_FLAGS`.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np

from mlrt_design._codegen import compiler
from mlrt_design.config import Config
from mlrt_design.sim._kernels import NumpyCall, trial_function
from mlrt_design.sim.plan import build_plan
from mlrt_design.sim.truth import true_wrench_function

FLAG_SETS = (("-O1",), ("-Og",), ("-O2",), ("-O3",), ("-O2", "-march=native"))


def _cases(config: Config):
    """(label, Function, inputs, calls per batch)."""
    for scenario in ("track1-none", "circle"):
        plan = build_plan(config, "M4", scenario)
        n = plan.samples_per_trial
        signals = plan.step.signals.pack(plan.trial_signals(0, np.zeros((len(plan.axes), n))), n)
        yield (
            f"{scenario} trial ({plan.model}, {n} samples)",
            trial_function(plan.step.function, n),
            (plan.initial_state, signals),
            10,
        )
    mapped = true_wrench_function(config).map(200)
    pose = ca.MX.sym("pose", 6, 200)
    poses = np.array([[2e-5 * i, -1e-5 * i, 3e-3 + 1e-6 * i, 0.0, 0.0, 5e-4 * i] for i in range(200)]).T
    yield "true quadrature Γ (200 poses)", ca.Function("gamma200", [pose], [mapped(pose)]), (poses,), 1


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=7)
    args = parser.parse_args()
    cc = compiler()
    for label, fn, inputs, calls in _cases(Config()):
        with tempfile.TemporaryDirectory() as tmp:
            gen = ca.CodeGenerator("fn.c", {"with_header": False})
            gen.add(fn)
            gen.generate(tmp + "/")
            size = Path(tmp, "fn.c").stat().st_size
            reference = None
            print(f"{label}: {size / 1e6:.1f} MB of C")
            for flags in FLAG_SETS:
                target = Path(tmp, f"fn{''.join(flags)}.so")
                start = time.perf_counter()
                subprocess.run(
                    [cc, *flags, "-fPIC", "-shared", str(Path(tmp, "fn.c")), "-o", str(target), "-lm"],
                    check=True,
                )
                compile_s = time.perf_counter() - start
                call = NumpyCall(ca.external(fn.name(), str(target)))
                outputs = call(*inputs)
                times = []
                for _ in range(args.runs):
                    start = time.perf_counter()
                    for _ in range(calls):
                        call(*inputs)
                    times.append((time.perf_counter() - start) / calls)
                same = reference is None or all(
                    np.array_equal(a, b) for a, b in zip(outputs, reference, strict=True)
                )
                reference = reference or outputs
                print(
                    f"  {' '.join(flags):<20} compile {compile_s:5.1f} s   call median {1e3 * statistics.median(times):7.2f} ms"
                    f"   bit-identical to -O1: {same}"
                )


if __name__ == "__main__":
    main()
