"""The data of the report's "Deployment" section (`collect(..., deployment=True)`).

What the exported C controller (`export.export_controller`) holds and how it behaves:

- the export itself (`export.json`: law, sizes, signals, flags) of the configuration;
- equivalence: M4 (the whole LPIDDC: PID, observer, ILC) on the coupled circle, `TRIALS` trials,
  run by the compiled C in the simulated loop (`export.inloop.run_plan_exported`) against the
  toolkit's own simulation of the same plan: the largest relative deviation of position,
  measured position and applied command in double, and the single-precision build's largest
  deviation (currents [A] against double, position [m] against the simulation, with the sensor
  noise 1σ it must stay below);
- timing: `TIMING_SAMPLES` samples of the per-sample step after a warm-up, pinned
  (`export.timing.time_export`, the sources' own -O2 flags), the trial boundaries among them;
- the static library's text/data/bss and the state's bytes.
"""

from __future__ import annotations

import dataclasses
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["DeploymentData", "collect_deployment", "TRIALS", "TIMING_SAMPLES"]

#: trials of the equivalence run (the learning law updates between them)
TRIALS = 2
#: timed samples of the report's timing (the benchmark's default is 100 000)
TIMING_SAMPLES = 20_000
#: warm-up samples before the timed ones
WARMUP = 2000


@dataclass(frozen=True)
class DeploymentData:
    """The Deployment section's data (module docstring).

    Attributes
    ----------
    export : dict
        The export's description (`export.api.describe`).
    equivalence : dict
        The deviations of the exported controller from the simulation (module docstring):
        relative ones [-] of position, measured position and applied command in double,
        e_rms and e_max of both runs [m], the single-precision build's currents [A] and
        position [m], the sensor noise 1σ [m] and the relative tolerance [-].
    timing : export.timing.Timing
        The per-sample and trial-boundary times.
    library_bytes : dict
        text, data and bss of the static library's objects [bytes] (`export.timing.library_size`).
    run : str
        The equivalence run's name, controller and experiment (``"M4 circle"``).
    wall_time : float
        Wall time of the whole collection [s].
    """

    export: dict
    equivalence: dict
    timing: Any
    library_bytes: dict
    run: str
    wall_time: float

    def to_dict(self) -> dict:
        return {
            "export": self.export,
            "equivalence": {"run": self.run, "trials": TRIALS, **self.equivalence},
            "timing": self.timing.summary(),
            "library_bytes": self.library_bytes,
            "wall_time_s": self.wall_time,
        }


def _rel(got, ref) -> float:
    got, ref = np.asarray(got, dtype=float), np.asarray(ref, dtype=float)
    return float(np.max(np.abs(got - ref)) / max(float(np.max(np.abs(ref))), 1e-300))


def collect_deployment(config, *, samples: int = TIMING_SAMPLES, warmup: int = WARMUP) -> DeploymentData:
    """Export `config`'s controller, compare it in the loop and time it (module docstring).

    Raises `export.ExportUnsupported` (naming the law) for a learning law the exporter refuses."""
    from mlrt_design.export import export_controller
    from mlrt_design.export.inloop import run_plan_exported
    from mlrt_design.export.timing import library_size, time_export
    from mlrt_design.sim.plan import build_plan
    from mlrt_design.sim.runner import run_plan

    start = time.perf_counter()
    short = dataclasses.replace(
        config, simulation=dataclasses.replace(config.simulation, n_trials=TRIALS, circle_trials=TRIALS)
    )
    controller, scenario = "M4", "circle"
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder) / "ctrl"
        info = export_controller(config, out)
        timing = time_export(out, samples, warmup, gap=config.working_range.nominal_gap)
        size = library_size(out)
        plan = build_plan(short, controller, scenario)
        ref = run_plan(plan)
        double = run_plan_exported(plan, short, "double", Path(folder) / "double")
        single = run_plan_exported(plan, short, "single", Path(folder) / "single")
    s = double.series
    noise = config.simulation.noise
    equivalence = {
        "position_rel": _rel(plan.shown(s["position"]), ref.position),
        "measured_rel": _rel(plan.shown(s["measured"]), ref.measured),
        "u_applied_rel": _rel(plan.shown(s["u_applied"]), ref.u_applied),
        "e_rms": {"exported": double.e_rms, "simulated": ref.e_rms},
        "e_max": {"exported": double.e_max, "simulated": ref.e_max},
        "single_currents_A": float(np.max(np.abs(single.series["currents"] - s["currents"]))),
        "single_position_m": float(np.max(np.abs(plan.shown(single.series["position"]) - ref.position))),
        "sensor_noise_m": noise.position,
        "tolerance_rel": 1e-9,
    }
    return DeploymentData(
        info, equivalence, timing, size, f"{controller} {scenario}", time.perf_counter() - start
    )
