"""The coupled 6-DOF loop on the machine's real force map, and the SISO reduction against it.

The coupled loop calls Γ_model (allocation at the measured pose) and Γ_true (the table with its
seeded imperfections, at every RK4 stage) as `sim.tables.PoseTable` interpolants; the first tests
check those against the quadrature Γ of `magnetics` itself, pointwise and over a closed-loop run.

The SISO runs map the true table's force-map errors onto the tracked axis along the trajectory
with the other five coordinates at nominal; the coupled run controls all six axes. Both use the
same seeded imperfections. Noise is off so that the two runs see the same inputs (their noise
realisations are drawn per axis and cannot coincide).
"""

import numpy as np
import pytest

from mlrt_design.config import Config
from mlrt_design.sim import build_plan, default_table, run_plan, simulate
from mlrt_design.sim.tables import REGULATED_HALF_WIDTH, gamma_batch, pose_table
from mlrt_design.sim.truth import model_wrench_function

QUIET = {"noise": {"position": 0.0, "angle": 0.0}, "n_trials": 3}
NO_MISMATCH = {"remanence": 0.0, "polarization_angle": 0.0, "turns": 0.0, "inertia": 0.0}


@pytest.mark.parametrize("moving", [("x", "y"), ("gamma",)])
def test_pose_table_is_the_quadrature_gamma(moving):
    """Γ_model table against Γ_model at random poses (an independent draw from the table's own check).

    Over the whole box (regulated coordinates up to ±20 µm, ±0.2 mrad) the neglected products of
    two regulated excursions, (k·20 µm)·(k·r·0.2 mrad) ≈ 1e-5 with k = p/r ≈ 175 /m, bound the
    error: below 1e-4 of each row's largest entry, 100× below the 1 % force-map mismatch the
    simulation is about. At a tenth of the excursions (the µm, µrad the loops actually reach)
    those products shrink 100×: below 1e-6.
    """
    cfg = Config()
    table = pose_table(cfg, "model", moving, default_table(cfg))
    rng = np.random.default_rng(7)
    for scale, tol in ((1.0, 1e-4), (0.1, 1e-6)):
        poses = np.tile(table.nominal, (16, 1))
        for j, i in enumerate(table.moving):
            poses[:, i] = rng.uniform(table.low[j], table.high[j], 16)
        for k in table.regulated:
            poses[:, k] += scale * REGULATED_HALF_WIDTH[k] * rng.uniform(-1, 1, 16)
        exact = gamma_batch(model_wrench_function(cfg), poses)
        approx = np.stack([table(p) for p in poses])
        row_scale = np.max(np.abs(exact), axis=(0, 2))
        assert np.max(np.max(np.abs(approx - exact), axis=(0, 2)) / row_scale) < tol


@pytest.mark.slow  # ~25 s: builds the imperfect Γ_true and evaluates the quadrature Γ 4000 times
def test_circle_on_tables_and_on_the_quadrature_gamma_agree():
    """Two circle trials of M1 with Γ_model, Γ_true as tables and with the quadrature Γ called at every
    evaluation: the trajectories agree within 1e-3 of the contour error (the tables' 1e-6 force
    error, acting on a loop that tracks within ~10 µm, moves the table by far less)."""
    cfg = Config().replace(simulation={"circle_trials": 2})
    table = run_plan(build_plan(cfg, "M1", "circle", force_map="table"))
    exact = run_plan(build_plan(cfg, "M1", "circle", force_map="exact"))
    assert table.e_max > 1e-6  # a real tracking error, not a trivially zero one
    assert np.max(np.abs(table.position - exact.position)) < 1e-3 * table.e_max
    assert table.e_rms == pytest.approx(exact.e_rms, rel=1e-3)


@pytest.mark.parametrize(("controller", "scenario"), [("M1", "track1-none"), ("M4", "track1-complex")])
def test_coupled_6dof_and_siso_track1_agree(controller, scenario):
    """Per-trial e_RMS (after the first) and e_M agree within 1 %, the trajectories within 2 % of e_M.

    Why so close: at the nominal x = y = α = β = 0 the ring's symmetry makes F_z stationary in the
    four tilt/planar coordinates, so their regulation errors (sub-µm, sub-µrad: driven only by the
    force-map imperfections) change F_z at second order; γ is regulated at 0 in both models.
    The first trial is left out: the five extra axes start at rest and settle (tens of ms).
    """
    cfg = Config().replace(simulation=QUIET)
    siso = simulate(cfg, controller, scenario)
    coupled = run_plan(build_plan(cfg, controller, scenario, coupled=True))
    assert siso.model == "siso-force-map" and coupled.model == "coupled-6dof"
    assert np.allclose(coupled.trial_e_rms[1:], siso.trial_e_rms[1:], rtol=0.01, atol=0)
    assert coupled.e_max == pytest.approx(siso.e_max, rel=0.01)
    later = slice(siso.samples_per_trial, None)
    assert np.max(np.abs(coupled.position[later] - siso.position[later])) < 0.02 * siso.e_max
    assert coupled.info["max_current"] <= cfg.actuation.current_limit


@pytest.mark.parametrize(("mismatch", "rtol"), [(NO_MISMATCH, 1e-4), ({}, 0.01)])
def test_coupled_6dof_and_siso_track2_agree(mismatch, rtol):
    """Track2 (γ turns ±0.1 rad), M1: per-trial e_RMS agree within `rtol`.

    The SISO γ loop carries the holding currents P_z·m·g as the coupled allocation does: with the
    measured γ̂ lagging γ (median filter, currents held over the sample) they produce a torque about
    z of the order of the tracking error's (without them the two models differed by 2–9 %). Without
    imperfections the two models are then the same loop (x, y, α, β stay at 0 by symmetry; the
    z error, ~20 nm, does not enter T_z because the allocation uses the measured z): agreement to
    the tables' ~1e-6, 1e-4 allowed. With the imperfections the five regulated axes move (sub-µm)
    and the SISO model leaves that out: 0.2 % observed, 1 % allowed.
    """
    cfg = Config().replace(simulation={**QUIET, "mismatch": mismatch})
    siso = simulate(cfg, "M1", "track2-none")
    coupled = run_plan(build_plan(cfg, "M1", "track2-none", coupled=True))
    assert np.allclose(coupled.trial_e_rms[1:], siso.trial_e_rms[1:], rtol=rtol, atol=0)
    assert coupled.e_max == pytest.approx(siso.e_max, rel=10 * rtol)
