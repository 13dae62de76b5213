"""The SISO reduction of Track1 against the coupled 6-DOF loop.

Runs on the synthetic 14-pole-pair Γ of test_sim_synthetic (model and seeded imperfect truth):
inlining the machine's full quadrature Γ into the coupled step function exhausts memory (the
coupled loop must call it as a compiled Function node; open work, see the issue-4 report).

The SISO run maps the true table's force-map errors onto z along the trajectory with the other
five coordinates at nominal; the coupled run controls all six axes, allocates with Γ_model(p̂)⁺
at the measured pose and drives the exact rigid body with Γ_true(p) at every RK4 stage. Both use
the same seeded imperfections. Noise is off so that the two runs see the same inputs (their
noise realisations are drawn per axis and cannot coincide).
"""

import numpy as np
import pytest
from test_sim_synthetic import clear_caches, use_synthetic_gamma

from mlrt_design.config import Config
from mlrt_design.sim import get_controller, get_scenario, simulate
from mlrt_design.sim.coupled import run_coupled

QUIET = {"noise": {"position": 0.0, "angle": 0.0}, "n_trials": 3}


@pytest.mark.parametrize(("controller", "scenario"), [("M1", "track1-none"), ("M4", "track1-complex")])
def test_coupled_6dof_and_siso_track1_agree(controller, scenario, monkeypatch):
    """Per-trial e_RMS (after the first) and e_M agree within 1 %, the trajectories within 2 % of e_M.

    Why so close: at the nominal x = y = α = β = 0 the ring's symmetry makes F_z stationary in the
    four tilt/planar coordinates, so their regulation errors (sub-µm, sub-µrad: driven only by the
    force-map imperfections) change F_z at second order; γ is regulated at 0 in both models.
    The first trial is left out: the five extra axes start at rest and settle (tens of ms).
    """
    cfg = Config().replace(simulation=QUIET)
    use_synthetic_gamma(monkeypatch, cfg)
    siso = simulate(cfg, controller, scenario)
    coupled = run_coupled(cfg, get_controller(controller), get_scenario(scenario))
    assert siso.model == "siso-force-map" and coupled.model == "coupled-6dof"
    assert np.allclose(coupled.trial_e_rms[1:], siso.trial_e_rms[1:], rtol=0.01, atol=0)
    assert coupled.e_max == pytest.approx(siso.e_max, rel=0.01)
    later = slice(siso.samples_per_trial, None)
    assert np.max(np.abs(coupled.position[later] - siso.position[later])) < 0.02 * siso.e_max
    assert coupled.info["max_current"] <= cfg.actuation.current_limit
    monkeypatch.undo()
    clear_caches()
