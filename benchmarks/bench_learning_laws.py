"""Evidence for the lifted learning laws (norm-optimal, constrained) beside Eq. 18 ("pd").

Per law, printed as JSON:
- clean configuration (`report.convergence.clean_config`, design model): M3 on track1-none, the
  e_RMS of trial 5 over trial 0 (target for norm-optimal: ≤ 1 %) and the largest relative
  deviation of the simulated per-trial e_RMS from the lifted prediction
  (`design.laws.predicted_error_ratio`);
- non-repetitive noise amplification, measured in the `none` rows of the default (noisy) table:
  the RMS of the difference of the last two trials' errors of M3 (learning) over that of M1
  (no learning, so its trial-to-trial difference is the non-repetitive part alone), track1-none
  (z) and track2-none (γ); 1 = no amplification;
- the lifted family check of the lifted laws (`lifted_law_norms`, worst σ̄ and member) and its time;
- the law's time per update (median) on a 2000-sample trial;
- the default table: last-trial e_RMS of M3 over M1 on track1-complex, of M4 over M2 on
  track1-complex, track2-complex and the circle (coupled 6-DOF table);
- a case where the constrained law's bound matters (γ started at rest, 1.2 A amplifiers): the
  share of samples at the current limit and the per-trial e_RMS of the norm-optimal and the
  constrained law (`constrained_case`).

Run: python benchmarks/bench_learning_laws.py [--laws pd norm-optimal constrained]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from mlrt_design.config import Config
from mlrt_design.design.laws import LiftedLaw, get_law, predicted_error_ratio
from mlrt_design.design.lifted_laws import lifted_law_norms
from mlrt_design.report.convergence import clean_config
from mlrt_design.sim import simulate
from mlrt_design.sim.learning import learning_law


def _nonrepetitive(run) -> float:
    n = run.samples_per_trial
    return float(np.sqrt(np.mean((run.error[-n:] - run.error[-2 * n : -n]) ** 2)))


def evidence(law: str) -> dict:
    out: dict = {"law": law}
    clean = clean_config(Config()).replace(ilc={"law": law})
    base = simulate(clean, "M1", "track1-none", force_map=False)
    run = simulate(clean, "M3", "track1-none", force_map=False)
    n = run.samples_per_trial
    ratio = predicted_error_ratio(
        clean, "z", base.error[-n:], len(run.trial_e_rms) - 1, first_trial=base.error[:n]
    )
    predicted = ratio * base.trial_e_rms[-1]
    out["clean_e5_over_e0"] = run.trial_e_rms[5] / run.trial_e_rms[0]
    out["clean_max_relative_deviation_from_prediction"] = float(
        np.max(np.abs(np.array(run.trial_e_rms) / predicted - 1.0))
    )
    cfg = Config().replace(ilc={"law": law})
    for scenario in ("track1-none", "track2-none"):
        m1, m3 = simulate(cfg, "M1", scenario), simulate(cfg, "M3", scenario)
        out[f"noise_amplification_{scenario}"] = _nonrepetitive(m3) / _nonrepetitive(m1)
        out[f"e_rms_last_M3_{scenario}"] = m3.e_rms
    if isinstance(get_law(law), LiftedLaw):
        t = time.perf_counter()
        norms = lifted_law_norms(cfg, "z")
        out["family_check_s"] = time.perf_counter() - t
        out["family_worst_sigma_z"] = norms.worst
        out["family_worst_member_z"] = list(norms.worst_case)
    learner = learning_law(cfg, ("z",), 2000)
    rng = np.random.default_rng(0)
    u, e = rng.standard_normal((2, 1, 2000)) * 1e-6
    kwargs = {"command": np.zeros((1, 2000))} if getattr(learner, "uses_command", False) else {}
    times = []
    for _ in range(7):
        t = time.perf_counter()
        learner.update(u, e, **kwargs)
        times.append(time.perf_counter() - t)
    out["update_median_ms"] = 1e3 * float(np.median(times))
    ratio = {}
    for learner, baseline, scenario in (
        ("M3", "M1", "track1-complex"),
        ("M4", "M2", "track1-complex"),
        ("M4", "M2", "track2-complex"),
        ("M4", "M2", "circle"),
    ):
        ratio[f"{learner}/{baseline} {scenario}"] = (
            simulate(cfg, learner, scenario).e_rms / simulate(cfg, baseline, scenario).e_rms
        )
    out["default_table_last_trial_ratio"] = ratio
    return out


def constrained_case() -> dict:
    """γ from rest with 1.2 A amplifiers: the bound binds in trial 1 (tests/test_sim_learning_laws.py)."""
    cfg = Config().replace(simulation={"start_on_reference": False}, actuation={"current_limit": 1.2})
    out = {}
    for law in ("norm-optimal", "constrained"):
        t = time.perf_counter()
        run = simulate(cfg.replace(ilc={"law": law}), "M3", "track2-none")
        out[law] = {
            "run_s": time.perf_counter() - t,
            "limit_fraction": run.limit_fraction,
            "trial_e_rms_urad": [1e6 * x for x in run.trial_e_rms],
        }
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--laws", nargs="+", default=["pd", "norm-optimal", "constrained"])
    args = parser.parse_args()
    print(
        json.dumps(
            {"laws": [evidence(law) for law in args.laws], "constrained_case": constrained_case()}, indent=2
        )
    )


if __name__ == "__main__":
    main()
