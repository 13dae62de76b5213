"""Every learning law's simulated per-trial contraction against the lifted prediction (clean table).

Clean configuration (`report.convergence.clean_config`: no sensor noise, median window 1, no
mismatch) on the design model (`force_map=False`), so the simulated loop is the analysed linear
loop. The prediction (`design.laws.predicted_error_ratio`) runs the lifted N_r over the
trials back to back from the periodic error e0 of the loop without learning (the baseline's last
trial) and the run's first trial (its start transient, which the law sees): what remains is
rounding. Tolerance 1e-7 relative per trial: the largest deviation measured is 4e-10 (benchmarks/bench_learning_laws.py), from the CG solves (residual 1e-13) and FFT rounding accumulated over 12 trials.
"""

import dataclasses

import numpy as np
import pytest

from mlrt_design.config import Config
from mlrt_design.design import ilc_update
from mlrt_design.design.laws import predicted_error_ratio
from mlrt_design.report.convergence import clean_config
from mlrt_design.sim import build_plan, run_plan, simulate
from mlrt_design.sim.learning import (
    ConstrainedLearning,
    Eq18Learning,
    NormOptimalLearning,
    command_bounds,
    learning_law,
)

LAWS = ["pd", "norm-optimal", "constrained"]


def _clean(law: str) -> Config:
    return clean_config(Config()).replace(ilc={"law": law})


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize(("learner", "baseline", "observer"), [("M3", "M1", False), ("M4", "M2", True)])
def test_simulated_contraction_is_the_lifted_prediction(law, learner, baseline, observer):
    cfg = _clean(law)
    base = simulate(cfg, baseline, "track1-none", force_map=False)
    run = simulate(cfg, learner, "track1-none", force_map=False)
    n = run.samples_per_trial
    ratio = predicted_error_ratio(
        cfg, "z", base.error[-n:], len(run.trial_e_rms) - 1, observer=observer, first_trial=base.error[:n]
    )
    predicted = ratio * base.trial_e_rms[-1]
    np.testing.assert_allclose(run.trial_e_rms, predicted, rtol=1e-7)
    # the error does fall (a flat curve matched by a flat prediction would not test anything)
    assert run.trial_e_rms[-1] < 0.8 * run.trial_e_rms[0]


@pytest.mark.parametrize("law", ["norm-optimal", "constrained"])
def test_norm_optimal_reaches_one_percent_in_five_trials(law):
    """e_RMS of trial 5 (after 5 updates) ≤ 1 % of trial 0's on track1-none (measured 0.31 %)."""
    run = simulate(_clean(law), "M3", "track1-none", force_map=False)
    assert run.trial_e_rms[5] <= 0.01 * run.trial_e_rms[0]


def test_factory_picks_the_configured_law():
    cfg = Config()
    assert isinstance(learning_law(cfg, ("z",), 400), Eq18Learning)
    axes = ("x", "y", "z", "alpha", "beta", "gamma")
    assert isinstance(learning_law(cfg.replace(ilc={"law": "norm-optimal"}), axes, 400), NormOptimalLearning)
    law = learning_law(cfg.replace(ilc={"law": "constrained"}), ("z",), 400)
    assert isinstance(law, ConstrainedLearning) and law.uses_command


def test_plans_of_every_experiment_use_the_configured_law():
    """M3 and M4, single axis and the coupled circle, through build_plan."""
    cfg = Config().replace(ilc={"law": "norm-optimal"})
    for controller, scenario in (("M3", "track1-none"), ("M4", "track2-complex"), ("M4", "circle")):
        plan = build_plan(cfg, controller, scenario)
        assert isinstance(plan.learning, NormOptimalLearning)
        assert len(plan.learning.laws) == len(plan.axes)
    assert build_plan(cfg, "M2", "circle").learning is None


@pytest.mark.parametrize("cfg", [Config(), Config().replace(ilc={"filtering": "causal", "lead": 2})])
def test_eq18_learning_is_bit_identical_to_ilc_update(cfg):
    """The law resolved once per plan, on (n_axes, N) rows, applies exactly the operator of
    `design.ilc_update` on (N, m) columns (one implementation, `design.ilc.eq18_step`)."""
    rng = np.random.default_rng(7)
    for rows, n in ((1, 2000), (6, 400)):
        u, e = rng.standard_normal((2, rows, n))
        old = ilc_update(u[0], e[0], cfg)[None, :] if rows == 1 else ilc_update(u.T, e.T, cfg).T
        assert np.array_equal(Eq18Learning.from_config(cfg, n).update(u, e), old)


def test_command_bounds_are_the_current_limit():
    """At each bound the allocation's currents put one phase exactly at ±current_limit (fraction 1)."""
    from mlrt_design.sim.siso import hold_force
    from mlrt_design.sim.tables import axis_pose, gamma_batch
    from mlrt_design.sim.truth import default_table

    cfg = Config().replace(ilc={"constrained": {"command_fraction": 1.0}})
    bounds = command_bounds(cfg, ("z", "gamma"))
    pose = axis_pose(cfg, "z", cfg.working_range.nominal_gap)
    p = np.linalg.pinv(gamma_batch(default_table(cfg).gamma("model"), pose[None])[0])
    for row, (axis, col) in enumerate((("z", 2), ("gamma", 5))):
        hold = p[:, 2] * hold_force(cfg, axis)
        for u in bounds[row]:
            assert np.max(np.abs(hold + p[:, col] * u)) == pytest.approx(
                cfg.actuation.current_limit, rel=1e-12
            )
    # a smaller amplifier limit gives a smaller range
    half = command_bounds(cfg.replace(actuation={"current_limit": 2.0}), ("z", "gamma"))
    assert np.all(half[:, 1] < bounds[:, 1]) and np.all(half[:, 0] > bounds[:, 0])


def test_replaced_law_runs_through_the_plan():
    cfg = clean_config(Config())
    plan = build_plan(cfg, "M3", "track1-none", force_map=False)
    law = learning_law(cfg.replace(ilc={"law": "norm-optimal"}), plan.axes, plan.samples_per_trial)
    run = run_plan(dataclasses.replace(plan, learning=law))
    assert run.trial_e_rms[5] <= 0.01 * run.trial_e_rms[0]


def test_report_clean_comparison_uses_the_lifted_prediction():
    """The report's clean predicted-against-simulated comparison works for a lifted law."""
    from mlrt_design.report.convergence import _clean as clean_comparison

    comparison = clean_comparison(_clean("norm-optimal"), "z", "track1-none", 0.5, "M4", "M2", True)
    assert max(abs(d) for d in comparison.relative_deviation) < 1e-7
    assert comparison.simulated[5] <= 0.01 * comparison.simulated[0]


def test_constrained_law_keeps_the_amplifiers_off_their_limit_where_the_unconstrained_hits_it():
    """A case where the bound matters: γ, start at rest (start_on_reference false), 1.2 A amplifiers.

    Trial 0's start transient is not repeated; the fast norm-optimal law learns it and commands
    in trial 1 a feed-forward whose torque peak (1.18 N·m) is past what 1.2 A gives along γ
    (−0.68…1.18 N·m at the nominal pose): the current limit is hit, the limited torque leaves
    an error the law learns again. The constrained law's QP keeps the predicted command inside
    0.9 of that range: the limit is never active and trial 2 is within 10 % of the converged
    error, against 1.75× it for the unconstrained law (measured 48.1 against 77.8 µrad).
    """
    cfg = Config().replace(simulation={"start_on_reference": False}, actuation={"current_limit": 1.2})
    free = simulate(cfg.replace(ilc={"law": "norm-optimal"}), "M3", "track2-none")
    bounded = simulate(cfg.replace(ilc={"law": "constrained"}), "M3", "track2-none")
    assert free.limit_fraction > 0.0 and bounded.limit_fraction == 0.0
    assert bounded.trial_e_rms[2] < 1.1 * bounded.trial_e_rms[-1]
    assert free.trial_e_rms[2] > 1.5 * free.trial_e_rms[-1]
    # both converge to the same error once the transient is unlearned (the bound no longer binds)
    assert bounded.trial_e_rms[-1] == pytest.approx(free.trial_e_rms[-1], rel=0.02)


def test_norm_optimal_learns_on_the_coupled_circle():
    """The circle (coupled 6-DOF table, each axis on its own N_r): M4's last-trial contour error
    with the norm-optimal law is below a tenth of M2's (measured 0.035; Eq. 18: 0.71)."""
    cfg = Config().replace(ilc={"law": "norm-optimal"})
    m2, m4 = simulate(cfg, "M2", "circle"), simulate(cfg, "M4", "circle")
    assert m4.e_rms < 0.1 * m2.e_rms


def test_a_law_the_family_check_rejects_diverges_on_that_member():
    """Without its robustness filter the norm-optimal law fails the lifted check on the member
    θ×0.7 with one more sample of delay and the observer (σ̄ 4.9, tests/test_design_lifted_laws.py):
    run on that member (design-model plant, clean), M4's error grows trial by trial (measured
    ×1.7 per trial from trial 3, 21× the first trial's by the last); the filtered law, which
    passes the check (σ̄ ≤ 0.73), converges on the same member (1.3e-4 of the first trial)."""
    nominal = clean_config(Config())
    mismatch = nominal.to_dict()["simulation"]["mismatch"]
    member = nominal.replace(
        actuation={"computation_delay_samples": nominal.actuation.computation_delay_samples + 1},
        simulation={"mismatch": {**mismatch, "inertia": -0.3, "mass": -0.3}},
    )
    plan = build_plan(member, "M4", "track1-none", force_map=False)
    runs = {}
    for q_filter in (False, True):
        law_config = nominal.replace(ilc={"law": "norm-optimal", "norm_optimal": {"q_filter": q_filter}})
        law = learning_law(law_config, plan.axes, plan.samples_per_trial, observer=True)
        runs[q_filter] = np.array(run_plan(dataclasses.replace(plan, learning=law)).trial_e_rms)
    rejected, accepted = runs[False], runs[True]
    assert np.all(np.diff(rejected[-6:]) > 0) and rejected[-1] > 5.0 * rejected[0]
    assert accepted[-1] < 0.01 * accepted[0]
