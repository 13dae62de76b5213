"""A Monte-Carlo sample's experiments on the fast path against the reference path.

The fast path (`montecarlo._sample_table`, `MonteCarloPlan.fast_experiments`) changes two things
against the reference (`montecarlo._exact_table`):

1. Γ_true: `magnetics.parametric` (the reference's field model by linearity, all terms on a fixed
   structure) instead of `wrench_matrix_function(config, imperfections)`;
2. the force-map tables: the configuration's table structure (`sim.sample_tables`) instead of
   adaptive degrees, read by loops built once per configuration (`sim.sampled`).

Each is compared with the reference on one sample; the whole chain (both together, the 8
experiments of M4 on three samples) agreed with the reference to 8e-10 relative in e_RMS and e_M
when this was written (benchmarks/bench_montecarlo.py prints the speed).
"""

from __future__ import annotations

import numpy as np
import pytest

from mlrt_design.config import Config
from mlrt_design.magnetics import field, wrench, wrench_matrix_function
from mlrt_design.magnetics.conditioning import evaluate_gamma
from mlrt_design.magnetics.parametric import gamma_at_poses, imperfect_field_model, table_parameters
from mlrt_design.robustness.montecarlo import MonteCarloPlan, _sample_table, nominal_model
from mlrt_design.robustness.table import draw_table
from mlrt_design.sim import build_plan, run_plan
from mlrt_design.sim.plant import axis_force_map
from mlrt_design.sim.tables import pose_table
from mlrt_design.sim.truth import SimulatedTable
from mlrt_design.study import Sample


@pytest.fixture(scope="module")
def sample(default_config):
    return draw_table(default_config, Sample(0, 7).rng)


def test_parametric_gamma_is_the_reference_gamma(default_config, sample):
    """Γ_true of `magnetics.parametric` against `wrench_matrix_function(config, imperfections)`
    at poses across the working range (x, y, tilt, turn; the air gap's offset added).

    Both fit the same field model (the same data, the same normal equations, the same pruning);
    the fast one by linearity of the least squares, so they differ by rounding amplified by the
    fit's conditioning. Tolerance: 1e-6 of max|Γ|, 200× below the field model's own fit
    tolerance (`field.TOLERANCE` = 2e-4 of max|B|): a difference that cannot show next to the
    model's error (measured: 3e-10)."""
    config = default_config
    imp = sample.imperfections
    reference = wrench.wrench_matrix_function.__wrapped__(config, imp)
    # the same term set as the reference's fit (that fit is cached by the call above)
    assert set(imperfect_field_model(config, imp).terms) == set(field.field_model(config, imp).terms)
    gap = config.working_range.nominal_gap + sample.gap_offset
    poses = np.array(
        [
            [0.0, 0.0, gap, 0.0, 0.0, 0.0],
            [8e-4, -5e-4, gap, 0.0, 0.0, 0.0],
            [0.0, 0.0, gap + 3e-4, 2e-3, -1e-3, 0.0],
            [0.0, 3e-4, gap, 0.0, 0.0, 0.1],
        ]
    )
    exact = evaluate_gamma(reference, poses)
    fast = gamma_at_poses(config, table_parameters(config, imp), poses)
    field.field_model.cache_clear()
    assert np.max(np.abs(fast - exact)) <= 1e-6 * np.max(np.abs(exact))


def test_sample_tables_and_loops_match_adaptive_tables(default_config, sample):
    """The experiments on the sample's fixed-structure tables and the configuration's loops
    (numbers as inputs) against adaptive tables of the same Γ_true compiled into their own loops
    (the reference's tables and loops), for M4 on Track1 (z), Track2 (γ) and the circle.

    Tolerance, first order: the runs differ only in their force maps, by at most δ of Γ, the
    largest a-posteriori error estimate of the tables involved (both paths). The error an
    experiment sees from the table is driven by the mismatch Γ_true − Γ_model, of relative size
    μ (measured here at the nominal pose), so a table error δ moves e_RMS and e_M by at most
    ~δ/μ of themselves: rtol = δ/μ."""
    config = default_config
    fast = _sample_table(config, sample)
    reference = SimulatedTable(fast.mass, fast.inertia, wrench_matrix_function(config), fast.true_gamma, None)
    estimates = [pose_table(config, "true", ("x", "y"), t).error_estimate for t in (fast, reference)] + [
        axis_force_map(config, a, t).realised.error_estimate
        for a in ("z", "gamma")
        for t in (fast, reference)
    ]
    delta = max(estimates)
    nominal = np.array([[0.0, 0.0, config.working_range.nominal_gap, 0.0, 0.0, 0.0]])
    g_model = evaluate_gamma(wrench_matrix_function(config), nominal)
    g_true = fast.force_maps.gamma_at(nominal)
    mu = np.max(np.abs(g_true - g_model)) / np.max(np.abs(g_model))
    rtol = delta / mu
    assert 0.0 < rtol < 0.01  # tables converged, a mismatch of the tolerances' size
    for scenario in ("track1-none", "track2-none", "circle"):
        plans = [build_plan(config, "M4", scenario, table=t) for t in (fast, reference)]
        assert plans[0].trial_function is not plans[1].trial_function
        a, b = (run_plan(p) for p in plans)
        assert a.e_rms == pytest.approx(b.e_rms, rel=rtol), scenario
        assert a.e_max == pytest.approx(b.e_max, rel=rtol), scenario


def test_the_sampled_loops_are_built_once_per_configuration(default_config, sample):
    """Two samples share the trial Function (only their numbers differ): no compile per sample."""
    other = draw_table(default_config, Sample(1, 7).rng)
    tables = [_sample_table(default_config, s) for s in (sample, other)]
    plans = [build_plan(default_config, "M4", "track1-none", table=t) for t in tables]
    assert plans[0].trial_function is plans[1].trial_function
    assert not np.array_equal(plans[0].switches["table_values"], plans[1].switches["table_values"])


def test_the_exact_path_stays_selectable():
    """`fast_experiments=False` selects the reference tables; the two paths are different studies."""
    model = nominal_model(Config(), fast=False)  # the digest's inputs; no Γ basis needed
    fast = MonteCarloPlan(model, ("track1-none",), ("M4",))
    exact = MonteCarloPlan(model, ("track1-none",), ("M4",), fast_experiments=False)
    assert fast.fast_experiments and not exact.fast_experiments
    assert fast.digest() != exact.digest()
    # without experiments the flag changes nothing
    assert MonteCarloPlan(model).digest() == MonteCarloPlan(model, fast_experiments=False).digest()
