"""The simulated table run by the exported, compiled controller instead of its own.

`run_plan_exported(plan, precision, folder)` exports the plan's own controller part
(`plan.step.controller`, the Function its trial function calls), writes and compiles the C
(`csource`), loads it (`library`) and runs the plan sample by sample: the C controller gets the
sensors' raw samples and the reference and returns the phase currents; the plan's plant half
(`plan.step.plant`: the mover under those currents and the sensors) advances the table. After
each trial the C library runs the learning law's update itself. The result holds the same series
as `sim.runner.run_plan` (position, measured, u_net, u_applied, limit_factor, the currents), the
raw sensor samples the controller got ("raw": a recording to replay, e.g. through the FMU) and the
indices over the last trial.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mlrt_design import __version__
from mlrt_design._codegen import compiled
from mlrt_design.export.controller import controller_from_step
from mlrt_design.export.csource import build_shared, write_sources
from mlrt_design.export.library import ControllerLibrary
from mlrt_design.sim.metrics import max_abs, rms
from mlrt_design.sim.plan import RunPlan
from mlrt_design.sim.siso import rest_input

__all__ = ["ExportedRun", "plan_library", "run_plan_exported"]


@dataclass(frozen=True)
class ExportedRun:
    """Series (rows per axis, all samples) and the indices e_rms, e_max over the last trial [m, rad]."""

    series: dict[str, np.ndarray]
    e_rms: float
    e_max: float
    library: ControllerLibrary


def plan_library(plan: RunPlan, config, precision: str, folder: Path) -> ControllerLibrary:
    """The plan's controller part exported, written into `folder`, compiled and loaded."""
    ctrl = controller_from_step(config, plan.step.controller, plan.axes, plan.samples_per_trial)
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    meta = {
        "version": __version__,
        "digest": config.digest(),
        "current_limit": config.actuation.current_limit,
    }
    write_sources(ctrl, folder, precision, meta)
    return ControllerLibrary(build_shared(folder), ctrl, precision)


def _raw_for(window: np.ndarray, n_axes: int, n_w: int, n_raw: int, n_new: int) -> np.ndarray:
    """The raw input (n_axes·n_raw) whose push leaves the newest n_new samples of each axis's
    `window` (n_axes·n_w) as the newest of the controller's window; the older raw samples, which
    the window does not keep, are zeros."""
    out = np.zeros((n_axes, n_raw))
    out[:, n_raw - n_new :] = window.reshape(n_axes, n_w)[:, n_w - n_new :]
    return out.reshape(-1)


def run_plan_exported(plan: RunPlan, config, precision: str, folder: Path) -> ExportedRun:
    """Run `plan` with its controller exported to C (module docstring); `folder` receives the build."""
    library = plan_library(plan, config, precision, folder)
    ctrl = library.ctrl
    n_axes, n, trials = len(plan.axes), plan.samples_per_trial, plan.n_trials
    n_w, n_raw = ctrl.n_window, ctrl.n_raw
    n_new = min(n_w, n_raw)
    xs = plan.step.state.slices()
    x = np.array(plan.initial_state, dtype=float)
    inst = library.instance(plan.controller.name, x[xs["plant"]][:n_axes], rest_input(config, plan.axes))
    # the controller's state as the plan's: its window before the first push (older samples only,
    # when the window is longer than a sample's raw samples), PID, observer, delay line
    window0 = x[xs["median"]].reshape(n_axes, n_w)
    before = np.zeros((n_axes, n_w))
    before[:, n_new:] = window0[:, : n_w - n_new]
    inst.set_state(np.concatenate([before.reshape(-1), x[xs["pid"]], x[xs["observer"]], x[xs["delay"]]]))
    raw = _raw_for(x[xs["median"]], n_axes, n_w, n_raw, n_new)
    plant_fn, _ = compiled(plan.step.plant)
    names = ("position", "measured", "u_net", "u_applied", "u_d")
    series = {name: np.zeros((n_axes, n * trials)) for name in names}
    series["limit_factor"] = np.zeros((1, n * trials))
    series["currents"] = np.zeros((ctrl.n_phases, n * trials))
    series["raw"] = np.zeros((n_axes * n_raw, n * trials))
    for trial in range(trials):
        w = plan.step.signals.pack(plan.trial_signals(trial, np.zeros((n_axes, n))), n)
        ref = plan.reference[:, trial * n : (trial + 1) * n]
        for k in range(n):
            i = trial * n + k
            out = inst.step(k, raw, ref[:, k])
            series["raw"][:, i] = raw
            drive = np.array(out.currents[:], dtype=float)
            series["position"][:, i] = x[xs["plant"]][:n_axes]
            series["measured"][:, i] = out.measured[:]
            series["u_net"][:, i] = out.u_net[:]
            series["u_applied"][:, i] = out.wrench[:]
            series["u_d"][:, i] = out.u_d[:]
            series["limit_factor"][0, i] = out.scale
            series["currents"][:, i] = drive
            plant_next, median_next = plant_fn(x, w[:, k], drive)
            x[xs["plant"]] = plant_next.full().ravel()
            x[xs["median"]] = median_next.full().ravel()
            raw = _raw_for(x[xs["median"]], n_axes, n_w, n_raw, n_new)
        inst.trial_boundary()
    error = plan.tracking_error(plan.reference, series["position"])
    last = slice((trials - 1) * n, trials * n)
    return ExportedRun(series, rms(error[last]), max_abs(error[last]), library)
