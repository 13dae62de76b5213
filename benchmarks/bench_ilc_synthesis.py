"""The PD / phase-lead learning-law synthesis: its figures against the targets, and its wall time.

Targets: learning factor ≤ 0.2 in the default band (0–5.5 Hz, the experiments' significant
harmonics), the sampled ∞-norm over the plant family below 1 by ilc.synthesis_margin (0.1),
the lifted σ̄ over the family likewise. Prints the before (the publication's law) / after table,
what binds, the time of `synthesize_learning` in this process (median of `--runs`, the first
call, which fills the in-process caches of loops and responses, reported apart), and with
`--simulate` the last-trial e_RMS of M1–M4 on every experiment, M3 and M4 with the
publication's law and with the tuned one (the default simulated table: force map, noise,
median filter, mismatch; the circle on the coupled 6-DOF model).

`--sweep` re-solves for a range of noise-gain bounds: the learning speed it costs.

Run: python benchmarks/bench_ilc_synthesis.py [--runs 3] [--simulate] [--sweep]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

from mlrt_design.config import Config
from mlrt_design.design.ilc_synthesis import METRIC_KEYS, synthesize_learning


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--simulate", action="store_true")
    parser.add_argument("--sweep", action="store_true", help="learning factor against the noise-gain bound")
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
        f"lifted {a.lifted_norm_member}; noise gain {a.noise_gain_member} ({a.noise_gain_peak_hz:.3g} Hz); "
        f"converged error in the band {a.converged_error_band:.4f}"
    )
    margin = cfg.ilc.synthesis_margin
    print(
        "targets: learning factor ≤ 0.2: "
        f"{'met' if a.learning_factor_band_family <= 0.2 else 'MISSED'} ({a.learning_factor_band_family:.4f}, "
        f"worst member); sampled ∞-norm ≤ {1 - margin:g}: "
        f"{'met' if a.sampled_norm_family <= 1 - margin else 'MISSED'}; lifted σ̄ ≤ {1 - margin:g}: "
        f"{'met' if a.lifted_norm_family <= 1 - margin else 'MISSED'}"
    )
    if args.sweep:
        print("noise_gain_max  learning factor (band, family)  noise gain  trials to 10x  feasible")
        for bound in (1.1, 1.25, 1.5, 1.75, 2.0, 2.5, 3.0):
            r = synthesize_learning(cfg.replace(ilc={"noise_gain_max": bound}))
            m = r.after_metrics
            print(
                f"{bound:14.2f}  {m.learning_factor_band_family:30.4f}  {m.noise_gain:10.3f}  "
                f"{m.trials_to_10x:13g}  {r.feasible}"
            )
    if args.simulate:
        from mlrt_design.sim import SCENARIO_NAMES, simulate

        print("last-trial e_RMS [µm or µrad]; publ. = the publication's law, tuned = the synthesis'")
        head = ("M1", "M3 publ.", "M3 tuned", "M3t/M1", "M2", "M4 publ.", "M4 tuned", "M4t/M2")
        print(f"{'scenario':16s}" + "".join(f"{h:>10s}" for h in head))
        for name in SCENARIO_NAMES:
            m1, m2 = simulate(cfg, "M1", name).e_rms, simulate(cfg, "M2", name).e_rms
            m3p, m4p = simulate(cfg, "M3", name).e_rms, simulate(cfg, "M4", name).e_rms
            m3t = simulate(result.config, "M3", name).e_rms
            m4t = simulate(result.config, "M4", name).e_rms
            row = (m1 * 1e6, m3p * 1e6, m3t * 1e6, m3t / m1, m2 * 1e6, m4p * 1e6, m4t * 1e6, m4t / m2)
            print(f"{name:16s}" + "".join(f"{x:10.4g}" for x in row))


if __name__ == "__main__":
    main()
