"""The CasADi loop against an independent implementation of the same loop in python-control.

`sim._reference.m1_reference_system` writes the M1 loop on z the obvious way, one sample of
numpy per `update` call of a discrete `ct.NonlinearIOSystem` (np.median of the raw-sample window,
the design's discrete PID, the allocation with the current limit, RK4 of the plant, the Hermite
sensor samples), and `ct.input_output_response` runs it. The two share only the inputs (reference,
step disturbance, the same seeded noise), the PID matrices and the force-map tables.
"""

import control as ct
import numpy as np
import pytest

from mlrt_design.config import Config
from mlrt_design.sim import build_plan, default_table, run_plan
from mlrt_design.sim._reference import m1_reference_system
from mlrt_design.sim.plant import axis_force_map


@pytest.mark.parametrize("force_map", [True, False])
def test_m1_loop_agrees_with_python_control(force_map):
    """Three trials of M1 on track1-step (the step acts from 5 s to 6 s), with noise and the median.

    Tolerance 1e-10 of e_M (about 3e-16 m, 600 units in the last place of the 3 mm position):
    both evaluate the same arithmetic in double precision in a different order (the Chebyshev sum
    with the currents folded in first or last), and the loop is stable, so rounding does not grow
    (measured: 2 units in the last place). A modelling difference — one sample of delay, a
    different median, a missed current limit — moves the trajectory by a fraction of e_M.
    """
    cfg = Config().replace(simulation={"n_trials": 3})
    plan = build_plan(cfg, "M1", "track1-step", force_map=force_map)
    run = run_plan(plan)
    system = m1_reference_system(
        cfg, "z", axis_force_map(cfg, "z", default_table(cfg)) if force_map else None
    )
    inputs = np.vstack([plan.reference[0], plan.held, plan.noise])
    assert np.ptp(plan.held) > 0  # the step is inside the compared run
    response = ct.input_output_response(system, plan.time, inputs, plan.initial_state[: system.nstates])
    tol = 1e-10 * run.e_max
    assert np.max(np.abs(run.position - response.outputs[0])) < tol
    assert np.max(np.abs(run.measured - response.outputs[1])) < tol
