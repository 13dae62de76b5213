"""The exported controller: per-sample time in C, the trial-boundary update's time, code and data size.

Exports the six-axis controller (`mlrt-design export`, default configuration or --config) and
times it with `mlrt_design.export.timing.time_export`: --samples samples (default 100 000: 50
trials of 2000) of the nominal pose with seeded sensor noise after --warmup samples (4000: caches,
branch predictors, the trial memory touched), each mlrt_step and mlrt_trial_boundary timed with
clock_gettime(CLOCK_MONOTONIC), the harness pinned to one core (sched_setaffinity), with
--realtime at SCHED_FIFO priority where allowed. Prints median, 99th, 99.9th percentile and worst
per sample (target: 99.9th ≤ 20 µs, 2 % of the 1 ms period) over all samples and over the samples
during which the process was not involuntarily switched out (getrusage's ru_nivcsw): on a shared
machine the worst case is pre-emption by other processes, the code's own worst case is the clean
maximum. Builds: the sources' own flags (-std=c99 -O2 ..., IEEE), and --flags for more
(e.g. "-O3 -march=native"). Then, per learning law (pd with zero-phase and with causal Q,
norm-optimal; the constrained law is not exported, its refusal is printed), the trial-boundary
update's time (median, worst) and whether it fits in one sample beside a step, and the static
library's text/data/bss. For norm-optimal the boundary only stores the trial's data: its update
runs row by row inside the steps (`export.learning`), so the step times of that export are printed
as well (its export writes the 768 MB operator file and takes about a minute).

--compare also runs the simulated table with the exported controller (double) against the
toolkit's own simulation for every controller × experiment (32 runs, --trials trials each) and
prints the largest relative deviation of position, measured, applied command and the indices;
with --single also the single-precision build's largest deviation (currents [A] against the double
build, position [µm, µrad] against the simulation).

Run: python benchmarks/bench_export.py [--samples 100000] [--precision double] [--realtime]
     [--flags "-O3 -march=native"] [--compare --trials 2 --single]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import tempfile
from pathlib import Path


def _line(label: str, t: dict) -> str:
    s, c = t["step_us"], t["step_not_preempted_us"]
    return (
        f"{label}: median {s['median']:.2f} µs, 99th {s['p99']:.2f} µs, 99.9th {s['p99.9']:.2f} µs, worst "
        f"{s['worst']:.1f} µs; not pre-empted ({c['n']} of {s['n']}): 99.9th {c['p99.9']:.2f} µs, worst "
        f"{c['worst']:.1f} µs; target 99.9th <= {t['target_p999_us']:.0f} µs: "
        f"{'met' if t['target_met'] else 'NOT met'}"
    )


def timing(config, precision: str, samples: int, warmup: int, flags: list[str], realtime: bool) -> dict:
    """Per-sample timing of the default law's export with the sources' flags and each of `flags`."""
    from mlrt_design.export import export_controller
    from mlrt_design.export.csource import CFLAGS
    from mlrt_design.export.timing import time_export

    out = {}
    with tempfile.TemporaryDirectory() as folder:
        ctrl = Path(folder) / "ctrl"
        info = export_controller(config, ctrl, precision)
        gap = config.working_range.nominal_gap
        for extra in ["", *flags]:
            cflags = (*CFLAGS, *extra.split()) if extra else CFLAGS
            t = time_export(ctrl, samples, warmup, gap=gap, cflags=cflags, realtime=realtime).summary()
            out[t["cflags"]] = t
            print(_line(f"per sample ({precision}, {t['cflags']}, core {t['pinned_core']})", t), flush=True)
    return {"precision": precision, "state_bytes": info["state_bytes_lp64"], "builds": out}


def laws(config, samples: int, warmup: int) -> dict:
    """Trial-boundary time and library size per learning law (pd zero-phase, pd causal; the others refused)."""
    from mlrt_design.export import ExportUnsupported, export_controller
    from mlrt_design.export.timing import library_size, time_export

    rows = {}
    variants = [
        ("pd, zero-phase Q", dataclasses.replace(config.ilc, law="pd", filtering="zero-phase")),
        ("pd, causal Q", dataclasses.replace(config.ilc, law="pd", filtering="causal")),
        ("norm-optimal", dataclasses.replace(config.ilc, law="norm-optimal")),
        ("constrained", dataclasses.replace(config.ilc, law="constrained")),
    ]
    for label, ilc in variants:
        c = dataclasses.replace(config, ilc=ilc)
        with tempfile.TemporaryDirectory() as folder:
            ctrl = Path(folder) / "ctrl"
            try:
                info = export_controller(c, ctrl)
            except ExportUnsupported as exc:
                rows[label] = {"exported": False, "reason": str(exc)}
                print(f"{label}: not exported: {exc}", flush=True)
                continue
            t = time_export(ctrl, samples, warmup, gap=c.working_range.nominal_gap).summary()
            size = library_size(ctrl)
        # the code's own worst case: the samples and boundaries the scheduler did not interrupt
        b, s = t["boundary_not_preempted_us"], t["step_not_preempted_us"]
        fits = b["worst"] + s["p99.9"] <= 1e6 * c.actuation.sample_time
        rows[label] = {"exported": True, "boundary_us": b, "fits_in_one_sample": fits, "library_bytes": size}
        if info["learning_law"] == "norm-optimal":
            rows[label]["step_us"] = s
            print(_line(f"{label}: step with the update's rows", t), flush=True)
        print(
            f"{label}: trial boundary (6 axes, N = {info['trial_samples']}) median {b['median']:.0f} µs, worst "
            f"{b['worst']:.0f} µs over {b['n']} not pre-empted; with a step's 99.9th: "
            f"{'fits' if fits else 'does NOT fit'} in one {1e3 * c.actuation.sample_time:g} ms sample; library "
            f"text {size['text']} B, data {size['data']} B, bss {size['bss']} B",
            flush=True,
        )
    return rows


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
    parser.add_argument(
        "--flags", action="append", default=[], help='more flags to time, e.g. "-O3 -march=native"'
    )
    parser.add_argument(
        "--realtime", action="store_true", help="SCHED_FIFO priority for the harness if allowed"
    )
    parser.add_argument("--no-laws", action="store_true", help="skip the per-law boundary and size figures")
    parser.add_argument("--json", default=None, help="write the figures to this file")
    parser.add_argument("--compare", action="store_true")
    parser.add_argument("--trials", type=int, default=2)
    parser.add_argument("--single", action="store_true", help="--compare also in single precision")
    args = parser.parse_args()
    config = load_config(args.config)
    result = {"timing": timing(config, args.precision, args.samples, args.warmup, args.flags, args.realtime)}
    if not args.no_laws:
        result["laws"] = laws(config, min(args.samples, 20_000), args.warmup)
    if args.compare:
        rows = compare(config, args.trials, args.single)
        result["compare"] = rows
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
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
