"""Time-domain validation: controllers M1–M4 on a simulated table that differs from the design model.

>>> from mlrt_design.sim import simulate, run_paper_suite
>>> result = simulate(config, "M4", "track1-complex")
>>> result.e_rms, result.trial_e_rms
>>> paper = run_paper_suite(config)        # the 32 runs; paper.tables, paper.figures(), paper.to_dict()
"""

from mlrt_design.sim.controllers import CONTROLLER_NAMES, CONTROLLERS, ControllerSpec, get_controller
from mlrt_design.sim.results import PaperResult, SimulationResult
from mlrt_design.sim.runner import run_paper, run_paper_suite, simulate
from mlrt_design.sim.scenarios import SCENARIO_NAMES, SCENARIOS, Scenario, get_scenario

__all__ = [
    "CONTROLLERS",
    "CONTROLLER_NAMES",
    "ControllerSpec",
    "get_controller",
    "SCENARIOS",
    "SCENARIO_NAMES",
    "Scenario",
    "get_scenario",
    "SimulationResult",
    "PaperResult",
    "simulate",
    "run_paper",
    "run_paper_suite",
]
