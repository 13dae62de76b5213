"""`mlrt-design tune`: its wall time, and the tracking the tuned design gives in simulation.

Timing (default): `mlrt-design tune` on the default configuration in fresh processes with the
on-disk cache warm (field model, compiled C); target ≤ 30 s wall on 2 cores. Prints the median
and range of `--runs` runs and the child's CPU time (≈ the wall time on an idle machine).

Evidence (`--evidence`): tunes the default configuration in-process, then simulates on the
simulated table (noise, median filter, mismatch, current limits; the default experiments):

- M3's last-trial e_RMS on track1-complex against M1's (target ≤ 0.05 × M1);
- M4 against M2 on track1-complex, track2-complex and the circle (target M4 < M2);
- each learning law's amplification of non-repetitive noise in the `none` rows: the RMS of the
  difference of the last two trials' errors over √2 (the part of the error that changes from
  trial to trial), M3 over M1 and M4 over M2 (1: the law passes noise through unchanged).

The publication's design is run beside it. The lifted laws (norm-optimal, constrained) are
included when the simulation's law factory (`sim.learning.learning_law`) is present.

Run: python benchmarks/bench_tune.py [--runs 3]
     python benchmarks/bench_tune.py --evidence [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

TARGET_S = 30.0
M3_OVER_M1_MAX = 0.05
COMPARE = ("track1-complex", "track2-complex", "circle")
NONE_ROWS = ("track1-none", "track2-none")


def _run(cmd: list[str]) -> tuple[float, float, int]:
    """(wall [s], CPU user + system of the child [s], exit code) of one fresh process."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime), proc.returncode


def timing(runs: int) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "mlrt_design.cli", "tune", "--out", str(Path(tmp) / "tuned.toml")]
        walls, cpus, codes = zip(*(_run(cmd) for _ in range(runs)), strict=True)
        imports = [_run([sys.executable, "-c", "import mlrt_design.design.tuning"])[0] for _ in range(runs)]
    med = statistics.median(walls)
    print(
        f"mlrt-design tune, fresh process, {runs} runs: wall median {med:.1f} s "
        f"(min {min(walls):.1f}, max {max(walls):.1f}); CPU median {statistics.median(cpus):.1f} s"
    )
    print(f"  of which interpreter + imports (wall median): {statistics.median(imports):.1f} s")
    print(f"  exit codes: {sorted(set(codes))} (0: tuned)")
    print(f"  load average: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print(f"  target ≤ {TARGET_S:.0f} s wall: {'met' if med <= TARGET_S else 'MISSED'}")


def non_repetitive_rms(result) -> float:
    """RMS of (e_K − e_{K−1})/√2 over the last two trials [m or rad] (both axes for the circle)."""
    e = np.atleast_2d(np.asarray(result.error, dtype=float))
    n = result.samples_per_trial
    k = e.shape[1] // n
    d = e[:, (k - 1) * n : k * n] - e[:, (k - 2) * n : (k - 1) * n]
    return float(np.sqrt(np.mean(np.sum(d**2, axis=0)) / 2.0))


def _laws() -> tuple[str, ...]:
    import mlrt_design.sim.learning as learning

    return ("pd", "norm-optimal", "constrained") if hasattr(learning, "learning_law") else ("pd",)


def evidence(path: str | None) -> int:
    from mlrt_design.config import Config
    from mlrt_design.design.tuning import tune
    from mlrt_design.sim import simulate

    t0 = time.perf_counter()
    result = tune(Config())
    print(f"tune: {time.perf_counter() - t0:.1f} s in-process, feasible {result.feasible}")
    for key, a, b in result.changed():
        print(f"  {key}: {a!r} -> {b!r}")
    designs = {"publication": Config(), "tuned": result.config}
    out: dict = {"changed": [[k, a, b] for k, a, b in result.changed()], "designs": {}}
    ok = True

    def run(cfg, c, s):
        r = simulate(cfg, c, s, raise_on_divergence=False)
        return r

    for name, cfg in designs.items():
        rows: dict = {}
        t = time.perf_counter()
        m1 = run(cfg, "M1", "track1-complex")
        m3 = run(cfg, "M3", "track1-complex")
        ratio = m3.e_rms / m1.e_rms if not (m1.diverged or m3.diverged) else float("nan")
        rows["m3_over_m1_track1_complex"] = ratio
        rows["m3_trials_track1_complex"] = list(m3.trial_e_rms)
        print(
            f"\n[{name}] track1-complex: M1 {m1.e_rms * 1e6:.3f} µm, M3 {m3.e_rms * 1e6:.3f} µm, M3/M1 {ratio:.4f}"
        )
        if name == "tuned":
            met = ratio <= M3_OVER_M1_MAX
            ok &= met
            print(f"  target M3 ≤ {M3_OVER_M1_MAX} × M1: {'met' if met else 'MISSED'}")
        for s in COMPARE:
            m2, m4 = run(cfg, "M2", s), run(cfg, "M4", s)
            less = (not m4.diverged) and (m2.diverged or m4.e_rms < m2.e_rms)
            rows[f"m4_vs_m2_{s}"] = [m2.e_rms, m4.e_rms]
            print(f"  {m2.summary()}\n  {m4.summary()}  -> M4 < M2: {less}")
            if name == "tuned":
                ok &= less
        for law in _laws() if name == "tuned" else ("pd",):
            lcfg = cfg if law == "pd" else cfg.replace(ilc={"law": law})
            for s in NONE_ROWS:
                base = {c: run(cfg, c, s) for c in ("M1", "M2")}
                learnt = {c: run(lcfg, c, s) for c in ("M3", "M4")}
                a3 = non_repetitive_rms(learnt["M3"]) / non_repetitive_rms(base["M1"])
                a4 = non_repetitive_rms(learnt["M4"]) / non_repetitive_rms(base["M2"])
                rows[f"noise_amplification_{law}_{s}"] = {"M3/M1": a3, "M4/M2": a4}
                print(f"  law {law}, {s}: non-repetitive error amplification M3/M1 {a3:.3f}, M4/M2 {a4:.3f}")
        rows["seconds"] = time.perf_counter() - t
        out["designs"][name] = rows
    print(f"\nall targets met: {ok}")
    if path:
        Path(path).write_text(json.dumps(out, indent=2, default=float), encoding="utf-8")
    return 0 if ok else 1


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--evidence", action="store_true", help="simulate the tuned design (about 2 min)")
    parser.add_argument("--json", default=None, help="with --evidence: write the figures to this file")
    args = parser.parse_args()
    if args.evidence:
        return evidence(args.json)
    timing(args.runs)
    return 0


if __name__ == "__main__":
    sys.exit(main())
