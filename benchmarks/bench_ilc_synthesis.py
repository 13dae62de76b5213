"""The PD / phase-lead learning-law synthesis: its figures against the targets, and its wall time.

Targets: learning factor ≤ 0.2 in the default band (0–5.5 Hz, the experiments' significant
harmonics), the sampled ∞-norm over the plant family below 1 by ilc.synthesis_margin (0.1),
the lifted σ̄ over the family likewise. Prints the before (the publication's law) / after table,
what binds, the time of `synthesize_learning` in this process (median of `--runs`, the first
call, which fills the in-process caches of loops and responses, reported apart), and with
`--simulate` the last-trial e_RMS of M1 and M3 on every Track1/Track2 experiment with the
publication's law and with the tuned one (the default simulated table's plant: force map,
noise, median filter, mismatch).

Run: python benchmarks/bench_ilc_synthesis.py [--runs 3] [--simulate]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

from mlrt_design.config import Config
from mlrt_design.design.ilc_synthesis import METRIC_KEYS, synthesize_learning

SCENARIOS = ("track1-none", "track1-complex", "track2-none", "track2-complex")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--simulate", action="store_true")
    args = parser.parse_args()
    cfg = Config()
    t0 = time.perf_counter()
    result = synthesize_learning(cfg)
    first = time.perf_counter() - t0
    times = []
    for _ in range(args.runs):
        t0 = time.perf_counter()
        synthesize_learning(cfg)
        times.append(time.perf_counter() - t0)
    print(
        f"synthesize_learning: first call {first:.2f} s; then median {statistics.median(times):.2f} s "
        f"over {args.runs} runs (load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)"
    )
    print(f"feasible: {result.feasible}; parameters: {result.parameters}")
    print(f"binding: {result.binding}")
    print(f"{'':24s} {'before':>10s} {'after':>10s}")
    for k in METRIC_KEYS:
        print(f"{k:24s} {result.before[k]:10.4g} {result.after[k]:10.4g}")
    a = result.after_metrics
    print(
        f"worst family member: sampled {a.sampled_norm_member} ({a.sampled_norm_peak_hz:.3g} Hz); "
        f"lifted {a.lifted_norm_member}; converged error in the band {a.converged_error_band:.4f}"
    )
    margin = cfg.ilc.synthesis_margin
    print(
        "targets: learning factor ≤ 0.2: "
        f"{'met' if a.learning_factor_band_family <= 0.2 else 'MISSED'} ({a.learning_factor_band_family:.4f}, "
        f"worst member); sampled ∞-norm ≤ {1 - margin:g}: "
        f"{'met' if a.sampled_norm_family <= 1 - margin else 'MISSED'}; lifted σ̄ ≤ {1 - margin:g}: "
        f"{'met' if a.lifted_norm_family <= 1 - margin else 'MISSED'}"
    )
    if args.simulate:
        from mlrt_design.sim import simulate

        print(f"{'scenario':16s} {'M1':>10s} {'M3 publ.':>10s} {'M3 tuned':>10s} {'tuned/M1':>9s}")
        for name in SCENARIOS:
            m1 = simulate(cfg, "M1", name).e_rms
            m3p = simulate(cfg, "M3", name).e_rms
            m3t = simulate(result.config, "M3", name).e_rms
            print(f"{name:16s} {m1:10.3e} {m3p:10.3e} {m3t:10.3e} {m3t / m1:9.4f}")


if __name__ == "__main__":
    main()
