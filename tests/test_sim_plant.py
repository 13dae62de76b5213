"""The simulated table on the synthetic Γ of `test_sim_synthetic`: integration accuracy, the
allocation's decoupling, force-map ripple that repeats every trial. The synthetic Γ is passed to
the runs as their `SimulatedTable` (nothing is patched).

The synthetic Γ isolates these properties of the simulation from the field model; the agreement
of the coupled 6-DOF loop with the SISO reduction on the machine's own Γ is in
test_sim_coupled.py.
"""

import numpy as np
import pytest
from test_sim_synthetic import synthetic_table

from mlrt_design.config import Config
from mlrt_design.sim import build_plan, run_plan

QUIET = {"noise": {"position": 0.0, "angle": 0.0, "median_window": 1}}
PERFECT = {"remanence": 0.0, "polarization_angle": 0.0, "turns": 0.0, "mass": 0.0, "inertia": 0.0}


def simulate(config, controller, scenario, *, mismatch=True, force_map=True):
    """`sim.simulate` on the synthetic table of `config`."""
    plan = build_plan(
        config, controller, scenario, force_map=force_map, table=synthetic_table(config, mismatch)
    )
    return run_plan(plan)


def test_rk4_between_samples_is_converged():
    """One RK4 step per 1 ms sample against 16: the trajectories agree to 1e-4 of the tracking error.

    The plant's fastest dynamics is the closed loop (≈ 21 Hz crossover, poles below 1 kHz), so
    h·|λ| ≲ 0.5 and the RK4 error (∝ (h|λ|)⁵ per step) is 1e-4 or less of the motion's deviation
    from the reference; the complex disturbance (sin 4πt, z-dependent terms) is smooth too.
    """
    cfg = Config().replace(simulation={**QUIET, "n_trials": 2})
    one = simulate(cfg, "M4", "track1-complex")
    fine = simulate(cfg.replace(simulation={"rk4_substeps": 16}), "M4", "track1-complex")
    assert np.max(np.abs(one.position - fine.position)) < 1e-4 * one.e_max


def test_allocation_decouples_a_perfect_table_up_to_the_in_sample_stiffness():
    """With Γ_true = Γ_model, no noise and no mass error the force-map run is the design-model run
    except for one physical effect the design model leaves out, predicted here in closed form.

    The allocation realises Γ[z,:]·Γ⁺[:,z]·(m·g + u) = m·g + u exactly at the measured gap; inside
    the sample the table moves on by ż·(t − t_k) while the currents are held, and the force of the
    held currents falls as the field, e^(−k·gap) with k = p/r̄ (the stand-in's decay): on average a
    force error k·m·g·ż·h/2, in phase with the velocity (peak ż = 0.5 mm·π). The PID loop (|G·C| ≈
    4e3 at 0.5 Hz) turns a force at 0.5 Hz into an error F/|C(jπ)|. Tolerance 5 %: the terms left out
    are 1/|GC| ≈ 2e-4, the curvature of the decay over 1.6 µm and the higher harmonics of ż².
    """
    from mlrt_design.design import axis_pid, pid_statespace

    cfg = Config().replace(simulation={**QUIET, "n_trials": 2, "mismatch": PERFECT})
    table = simulate(cfg, "M1", "track1-none", mismatch=False)
    design = simulate(cfg, "M1", "track1-none", mismatch=False, force_map=False)
    assert table.model == "siso-force-map" and design.model == "siso-design-model"
    last = slice(-table.samples_per_trial, None)
    diff = np.max(np.abs(table.position[last] - design.position[last]))
    k = cfg.magnets.pole_pairs / (0.5 * (cfg.coils.r_inner + cfg.coils.r_outer))
    force = k * cfg.mass.mass * cfg.mass.gravity * 0.5e-3 * np.pi * cfg.actuation.sample_time / 2
    predicted = force / abs(pid_statespace(axis_pid(cfg, "z"))(1j * np.pi))
    assert diff == pytest.approx(predicted, rel=0.05)


def test_force_map_mismatch_is_a_ripple_that_repeats_every_trial():
    """The true table's force errors depend on position only: M1 tracks the same error every trial
    (after the start), and M3 learns it away — the ILC exists for exactly this."""
    cfg = Config().replace(simulation={**QUIET, "n_trials": 6})
    m1 = simulate(cfg, "M1", "track2-none")
    perfect = cfg.replace(simulation={"mismatch": PERFECT})
    m1_perfect = simulate(perfect, "M1", "track2-none", mismatch=False)
    ripple = m1.error - m1_perfect.error
    n = m1.samples_per_trial
    trials = ripple.reshape(-1, n)[1:]
    assert np.max(np.abs(ripple)) > 0.01 * m1.e_max  # the mismatch is visible
    # periodic to 1 % of its size (only the start transient differs between trials)
    assert np.max(np.abs(trials - trials[-1])) < 0.01 * np.max(np.abs(trials))
