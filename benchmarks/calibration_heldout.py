"""The calibration's held-out prediction on a synthetic data set with known truth.

A "true" table (`TRUTH`: the larger family's terms, another `simulation.seed` than the model's, so
another realisation of the noise and the drawn force-map errors) is run M1–M4 on every experiment.
Of its cells, the calibration is given what the shipped data set holds (the M1 row of the
publication's tables and the step peaks of M1–M4) plus a few cells of a learning controller
(`--learning`, default M3 e_RMS on track1-none and track2-none), and fits `TRUTH`'s parameters.
The calibrated table then predicts every remaining M2–M4 cell (e_RMS and e_M of the last trial on
the six experiments of the tables). Printed: the share of those predictions within a factor 2 of
the truth (target ≥ 60 %), the median |ln(predicted/true)|, and the share of controller pairs per
(experiment, index) whose order the prediction gets right among the pairs that differ by more than
5 % in the truth (target ≥ 85 %), with the same figures for the default (uncalibrated) table.

Run: python benchmarks/calibration_heldout.py [--starts 1] [--screen 4] [--trials 12]
"""

from __future__ import annotations

import argparse
import itertools
import math
import time

from mlrt_design.calibration import calibrate
from mlrt_design.calibration.parameters import apply_parameters
from mlrt_design.calibration.problem import cell_value, simulate_cells
from mlrt_design.config import Config
from mlrt_design.measured.indices import MeasuredIndex, MeasuredIndices
from mlrt_design.sim.controllers import CONTROLLER_NAMES
from mlrt_design.sim.scenarios import get_scenario

#: the synthetic truth: of the size the shipped data set asks for (µm of sensor noise, a repeatable
#: force-map error on both axes, a slower γ observer than z's, a faster learning law than stated)
TRUTH = {
    "noise_position": 3e-6,
    "periodic_force_2": 0.3,
    "periodic_torque_1": 0.05,
    "observer_lowpass_z": 40.0,
    "observer_lowpass_gamma": 12.0,
    "learning_gain_scale": 6.0,
}
TABLE_EXPERIMENTS = (
    "track1-none",
    "track2-none",
    "track1-complex",
    "track2-complex",
    "track1-polyfoam",
    "circle",
)
STEPS = ("track1-step", "track2-step")
SEED = 12345


def cells_of(runs, keys) -> list[MeasuredIndex]:
    out = []
    for controller, scenario, index in keys:
        unit = get_scenario(scenario).unit
        value = cell_value(
            runs[(controller, scenario)], MeasuredIndex(controller, scenario, index, 1.0, unit)
        )
        if value is not None and value > 0:
            out.append(MeasuredIndex(controller, scenario, index, value, unit, uncertainty=0.01 * value))
    return out


def scores(predicted: dict, truth: dict) -> tuple[float, float, float]:
    """(share within 2×, median |ln ratio|, share of ordered pairs right) over the keys of truth."""
    logs = [abs(math.log(predicted[k] / v)) if predicted.get(k) else math.inf for k, v in truth.items()]
    within = sum(1 for x in logs if x <= math.log(2.0)) / len(logs)
    median = sorted(logs)[len(logs) // 2]
    agree = total = 0
    groups = {(s, i) for _, s, i in truth}
    for scenario, index in groups:
        for a, b in itertools.combinations(CONTROLLER_NAMES, 2):
            ka, kb = (a, scenario, index), (b, scenario, index)
            if ka not in truth or kb not in truth or not predicted.get(ka) or not predicted.get(kb):
                continue
            ta, tb = truth[ka], truth[kb]
            if abs(math.log(ta / tb)) <= math.log(1.05):
                continue
            total += 1
            agree += (ta > tb) == (predicted[ka] > predicted[kb])
    return within, median, (agree / total if total else math.nan)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--starts", type=int, default=1)
    parser.add_argument("--screen", type=int, default=4)
    parser.add_argument("--trials", type=int, default=12)
    parser.add_argument("--learning", default="M3:track1-none,M3:track2-none")
    args = parser.parse_args()
    base = Config().replace(simulation={"n_trials": args.trials})
    truth_config = apply_parameters(base.replace(simulation={"seed": SEED}), TRUTH)
    runs = tuple((c, s) for c in CONTROLLER_NAMES for s in (*TABLE_EXPERIMENTS, *STEPS))
    start = time.perf_counter()
    true_runs = simulate_cells(truth_config, runs)
    learning = [tuple(x.split(":")) for x in args.learning.split(",") if x]
    given_keys = [("M1", s, i) for s in TABLE_EXPERIMENTS for i in ("e_rms", "e_max")]
    given_keys += [(c, s, "e_max_all") for c in CONTROLLER_NAMES for s in STEPS]
    given_keys += [(c, s, "e_rms") for c, s in learning]
    measured = MeasuredIndices(tuple(cells_of(true_runs, given_keys)), "synthetic truth")
    result = calibrate(base, measured, parameters=tuple(TRUTH), starts=args.starts, screen=args.screen)
    fit_s = time.perf_counter() - start
    held_keys = [
        (c, s, i)
        for c in CONTROLLER_NAMES[1:]
        for s in TABLE_EXPERIMENTS
        for i in ("e_rms", "e_max")
        if (c, s, i) not in given_keys
    ]
    truth = {
        (m.controller, m.scenario, m.index): m.value for m in cells_of(true_runs, held_keys + given_keys)
    }
    held = {k: truth[k] for k in held_keys if k in truth}
    pair_truth = {k: v for k, v in truth.items() if k[1] in TABLE_EXPERIMENTS and k[2] != "e_max_all"}
    out = {}
    for label, config in (("default", base), ("calibrated", result.calibrated_config)):
        sim = simulate_cells(config, tuple((c, s) for c in CONTROLLER_NAMES for s in TABLE_EXPERIMENTS))
        pred = {(m.controller, m.scenario, m.index): m.value for m in cells_of(sim, list(pair_truth))}
        w, med, _ = scores(pred, held)
        _, _, order = scores(pred, pair_truth)
        out[label] = (w, med, order)
    print(f"fit {fit_s:.0f} s, {len(measured)} cells given, {len(held)} M2-M4 cells held out")
    for e in result.estimates:
        print(f"  {e.name}: truth {TRUTH[e.name]:.4g}, fitted {e.value:.4g} [{e.low:.4g}, {e.high:.4g}]")
    print("  " + result.criteria_text())
    for label, (w, med, order) in out.items():
        print(
            f"{label}: {w:.0%} of held-out cells within 2x, median |ln ratio| {med:.2f}, "
            f"order right on {order:.0%} of the pairs that differ by > 5 %"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
