"""The exported controller: per-sample time in C, the trial-boundary update's time, code and data size.

Exports the six-axis controller (`mlrt-design export`, default configuration or --config), builds
a timing harness against its static library (the sources' own flags, -std=c99 -O2 ...), and runs
--samples samples (default 100 000: 50 trials of 2000) of the nominal pose with seeded sensor noise,
after --warmup samples; each mlrt_step and each mlrt_trial_boundary is timed with
clock_gettime(CLOCK_MONOTONIC). The harness runs pinned to one core (sched_setaffinity, when
allowed). Prints median, 99.9th percentile and worst per sample (target: 99.9th ≤ 20 µs, 2 % of
the 1 ms period), the update's median and worst, and the library's text/data/bss sizes.
On a shared virtual machine the worst case includes pre-emption by other processes: it says
nothing about the code, only the percentiles do.

--compare also runs the simulated table with the exported controller (double) against the
toolkit's own simulation for every controller × experiment (32 runs, --trials trials each) and
prints the largest relative deviation of position, measured, applied command and the indices;
with --single also the single-precision build's largest deviation (currents [A] against the double
build, position [µm, µrad] against the simulation).

Run: python benchmarks/bench_export.py [--samples 100000] [--precision double] [--compare --trials 2 --single]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "mlrt_controller.h"

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* xorshift noise in [-0.5, 0.5) (the timing does not depend on its distribution) */
static unsigned long long seed = 88172645463325252ULL;
static double noise(void) {
    seed ^= seed << 13; seed ^= seed >> 7; seed ^= seed << 17;
    return (double)(seed >> 11) / 9007199254740992.0 - 0.5;
}

int main(int argc, char **argv) {
    static mlrt_state s;
    mlrt_output out;
    casadi_real raw[MLRT_N_AXES * MLRT_N_RAW], ref[MLRT_N_AXES], y0[MLRT_N_AXES], u0[MLRT_N_AXES];
    long n = atol(argv[1]), warm = atol(argv[2]), i, k = 0, nb = 0;
    double gap = atof(argv[3]), t0, *dt = malloc(sizeof(double) * (size_t)n);
    double *db = malloc(sizeof(double) * (size_t)(n / MLRT_N_TRIAL + 2));
    int a, j;
    FILE *f;
    if (argc != 5) return 2;
    f = fopen(argv[4], "w");
    for (a = 0; a < MLRT_N_AXES; ++a) { ref[a] = (a == 2) ? gap : 0; y0[a] = ref[a]; u0[a] = 0; }
    if (mlrt_init(&s, 4, y0, u0)) return 1;
    for (i = -warm; i < n; ++i) {
        for (a = 0; a < MLRT_N_AXES; ++a)
            for (j = 0; j < MLRT_N_RAW; ++j) raw[a * MLRT_N_RAW + j] = ref[a] + 1e-6 * noise();
        t0 = now();
        if (mlrt_step(&s, k, raw, ref, &out)) return 1;
        if (i >= 0) dt[i] = now() - t0;
        if (++k == MLRT_N_TRIAL) {
            k = 0;
            t0 = now();
            if (mlrt_trial_boundary(&s)) return 1;
            if (i >= 0) db[nb++] = now() - t0;
        }
    }
    for (i = 0; i < n; ++i) fprintf(f, "%.9e\n", dt[i]);
    fprintf(f, "boundary\n");
    for (i = 0; i < nb; ++i) fprintf(f, "%.9e\n", db[i]);
    fclose(f);
    printf("%.17g\n", (double)out.currents[0]);
    return 0;
}
"""


def _percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(round(q * (len(ordered) - 1))))]


def timing(config, precision: str, samples: int, warmup: int) -> dict:
    from mlrt_design.export import export_controller
    from mlrt_design.export.csource import CFLAGS

    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder) / "ctrl"
        export_controller(config, out, precision)
        subprocess.run(
            ["make", "-C", str(out), "libmlrt_controller.a", "libmlrt_controller.so"],
            check=True,
            capture_output=True,
        )
        (out / "bench.c").write_text(HARNESS)
        exe = out / "bench"
        subprocess.run(["cc", *CFLAGS, str(out / "bench.c"), str(out / "libmlrt_controller.a"), "-o", str(exe),
                        "-lm"], check=True, capture_output=True, cwd=out)  # fmt: skip
        size = subprocess.run(["size", str(out / "libmlrt_controller.so")], capture_output=True, text=True)
        pin = None
        try:
            cores = sorted(os.sched_getaffinity(0))
            pin = cores[-1]
        except (AttributeError, OSError):
            pass

        def pinned():
            if pin is not None:
                os.sched_setaffinity(0, {pin})

        log = out / "times.txt"
        subprocess.run([str(exe), str(samples), str(warmup), repr(config.working_range.nominal_gap), str(log)],
                       check=True, capture_output=True, preexec_fn=pinned)  # fmt: skip
        text = log.read_text().split("boundary\n")
        steps = [float(x) for x in text[0].split()]
        bounds = [float(x) for x in text[1].split()]
        sizes = size.stdout.split("\n")[1].split()[:3] if size.returncode == 0 else ["?", "?", "?"]
        info = json.loads((out / "export.json").read_text())
    return {
        "precision": precision,
        "samples": len(steps),
        "pinned_core": pin,
        "step_us": {
            "median": 1e6 * statistics.median(steps),
            "p99.9": 1e6 * _percentile(steps, 0.999),
            "worst": 1e6 * max(steps),
        },
        "boundary_us": {
            "n": len(bounds),
            "median": 1e6 * statistics.median(bounds),
            "worst": 1e6 * max(bounds),
        },
        "library_bytes": {"text": sizes[0], "data": sizes[1], "bss": sizes[2]},
        "state_bytes": info["state_bytes_lp64"],
        "norm_optimal_if_exported": info["norm_optimal_if_exported"],
    }


def compare(config, trials: int, single: bool) -> list[dict]:
    import numpy as np

    from mlrt_design.export.inloop import run_plan_exported
    from mlrt_design.sim import CONTROLLER_NAMES, SCENARIO_NAMES
    from mlrt_design.sim.plan import build_plan
    from mlrt_design.sim.runner import run_plan

    config = dataclasses.replace(
        config, simulation=dataclasses.replace(config.simulation, n_trials=trials, circle_trials=trials)
    )
    rows = []
    for scenario in SCENARIO_NAMES:
        for controller in CONTROLLER_NAMES:
            plan = build_plan(config, controller, scenario)
            ref = run_plan(plan)
            with tempfile.TemporaryDirectory() as folder:
                got = run_plan_exported(plan, config, "double", Path(folder))
            row = {"run": f"{controller} {scenario}"}
            for name in ("position", "measured", "u_applied"):
                want = np.asarray(getattr(ref, name))
                row[name] = float(np.max(np.abs(plan.shown(got.series[name]) - want)) / np.max(np.abs(want)))
            row["e_rms_6"] = f"{got.e_rms:.6g}" == f"{ref.e_rms:.6g}"
            row["e_max_6"] = f"{got.e_max:.6g}" == f"{ref.e_max:.6g}"
            if single:
                with tempfile.TemporaryDirectory() as folder:
                    f32 = run_plan_exported(plan, config, "single", Path(folder))
                row["single_position_um_or_urad"] = 1e6 * float(
                    np.max(np.abs(plan.shown(f32.series["position"]) - ref.position))
                )
                row["single_currents_A"] = float(
                    np.max(np.abs(f32.series["currents"] - got.series["currents"]))
                )
            rows.append(row)
            print(rows[-1], flush=True)
    return rows


def main() -> int:
    from mlrt_design.config import load_config

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=None)
    parser.add_argument("--samples", type=int, default=100_000)
    parser.add_argument("--warmup", type=int, default=4000)
    parser.add_argument("--precision", default="double", choices=("double", "single"))
    parser.add_argument("--compare", action="store_true")
    parser.add_argument("--trials", type=int, default=2)
    parser.add_argument("--single", action="store_true", help="--compare also in single precision")
    args = parser.parse_args()
    config = load_config(args.config)
    result = timing(config, args.precision, args.samples, args.warmup)
    print(json.dumps(result, indent=2))
    s = result["step_us"]
    print(
        f"per sample ({result['samples']} samples, {args.precision}, core {result['pinned_core']}): median "
        f"{s['median']:.2f} µs, 99.9th {s['p99.9']:.2f} µs, worst {s['worst']:.1f} µs; target 99.9th <= 20 µs: "
        f"{'met' if s['p99.9'] <= 20 else 'NOT met'}; trial boundary median {result['boundary_us']['median']:.1f} µs"
    )
    if args.compare:
        rows = compare(config, args.trials, args.single)
        worst = max(max(r["position"], r["measured"], r["u_applied"]) for r in rows)
        ok = all(r["e_rms_6"] and r["e_max_6"] for r in rows)
        print(f"{len(rows)} runs: largest relative deviation {worst:.3g}; indices to 6 digits: {ok}")
        if args.single:
            print(
                "single precision: largest current deviation from double "
                f"{max(r['single_currents_A'] for r in rows):.3g} A; position "
                f"{max(r['single_position_um_or_urad'] for r in rows if 'track2' not in r['run']):.3g} µm (z, x/y), "
                f"{max(r['single_position_um_or_urad'] for r in rows if 'track2' in r['run']):.3g} µrad (γ)"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
