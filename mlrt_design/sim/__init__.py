"""Time-domain validation: controllers M1–M4 on a simulated table that differs from the design model.

>>> from mlrt_design.sim import simulate, run_paper_suite
>>> result = simulate(config, "M4", "track1-complex")
>>> result.e_rms, result.trial_e_rms
>>> paper = run_paper_suite(config)        # the 32 runs; paper.tables, paper.figures(), paper.to_dict()
>>> plan = build_plan(config, "M3", "track1-none")   # resolved once: signals, plant, controllers
>>> run_plan(dataclasses.replace(plan, learning=my_law))   # a part of the plan replaced
"""

from mlrt_design.sim.controllers import CONTROLLER_NAMES, CONTROLLERS, ControllerSpec, get_controller
from mlrt_design.sim.plan import RunPlan, build_plan
from mlrt_design.sim.results import PaperResult, SimulationResult
from mlrt_design.sim.runner import run_paper, run_paper_suite, run_plan, simulate
from mlrt_design.sim.scenarios import SCENARIOS, Scenario, get_scenario
from mlrt_design.sim.truth import SimulatedTable, default_table


def __getattr__(name: str):
    # SCENARIO_NAMES: read from the experiment registry when asked for (`sim.scenarios`)
    if name == "SCENARIO_NAMES":
        from mlrt_design.sim import scenarios

        return getattr(scenarios, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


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
    "RunPlan",
    "build_plan",
    "run_plan",
    "SimulatedTable",
    "default_table",
    "run_paper",
    "run_paper_suite",
]
