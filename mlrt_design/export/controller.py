"""The exported controller's CasADi Functions: per sample, initial state, and the trial boundary.

Per sample ("mlrt_ctrl_step") the loop's own controller part (`sim.loop.controller_function`, the
Function the simulated step calls, `StepFunction.controller`) behind the one thing a target adds:
the sensors' raw samples of the sample period are pushed into the median filter's window (the
raw samples at the oversampling rate go in, `oversampling` per axis, oldest first, the newest
taken at t_k; the window keeps the newest `median_window`). Then, as in the simulation:
y = median, e = (r + u_ILC) − y, the discretised PID and the observer (DC switch dc_on: M2, M4),
the computation delay, the allocation at the measured pose with the current limit (scale s), the
observer's update from y and s·u. Outputs: the eight phase currents, the applied wrench s·u, s,
y, the error r − y the learning law stores, u_net, u_d and the next states.

"mlrt_ctrl_rest" gives the state at rest at the measured y0 carrying u_rest (the window full of
y0, the observer's estimate D̂ = 0, the PID's integrator holding u_rest when the observer is
off, the delay line full of u_rest): `sim.loop.initial_state` at zero rate, as a linear map.

The references are inputs (one value per axis and sample), not generated: a target may run any
trajectory; the ILC's trial memory (`N` samples per axis) is indexed by the trial clock.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np

from mlrt_design.config import Config
from mlrt_design.dynamics import AXES
from mlrt_design.export.learning import learning_row_function, learning_update_function, write_learning_data
from mlrt_design.sim.controllers import AxisController, axis_controller
from mlrt_design.sim.loop import LoopSettings, controller_function, state_layout, with_observer_values

__all__ = ["ExportedController", "exported_controller", "controller_from_step", "STEP_OUTPUTS"]

#: outputs of "mlrt_ctrl_step", in order
STEP_OUTPUTS: tuple[str, ...] = (
    "currents",
    "wrench",
    "scale",
    "measured",
    "error",
    "u_net",
    "u_d",
    "window_next",
    "pid_next",
    "observer_next",
    "delay_next",
)


@dataclass(frozen=True, eq=False)
class ExportedController:
    """The Functions to generate and the sizes the glue code is written with.

    Attributes
    ----------
    step : casadi.Function
        "mlrt_ctrl_step", the per-sample controller (module docstring).
    rest : casadi.Function
        "mlrt_ctrl_rest", the state at rest at the measured y0 carrying u_rest.
    learning : casadi.Function
        The learning law's update at the trial boundary (`export.learning`): "mlrt_ilc_update"
        for "pd", the row Function "mlrt_ilc_row" for "norm-optimal".
    axes : tuple[str, ...]
        The controlled axes, in order.
    n_raw : int
        Raw sensor samples per axis and sample period.
    n_window : int
        The median filter's window [samples].
    n_pid, n_observer, n_delay : int
        State sizes of the PIDs, the observers and the delay line, all axes together.
    n_phases : int
        Number of phase currents.
    n_trial : int
        Samples of one ILC trial [samples].
    sample_time : float
        Control sample time [s].
    law : str
        The learning law, config.ilc.law.
    filtering : str
        Its Q filtering, config.ilc.filtering: "zero-phase" or "causal".
    learning_data : callable or None
        For "norm-optimal", ``learning_data(path, precision) -> dict`` writes its operators
        (`learning.write_learning_data`); None for "pd".
    """

    step: ca.Function
    rest: ca.Function
    learning: ca.Function
    axes: tuple[str, ...]
    n_raw: int
    n_window: int
    n_pid: int
    n_observer: int
    n_delay: int
    n_phases: int
    n_trial: int
    sample_time: float
    law: str
    filtering: str = ""
    learning_data: Callable[..., dict] | None = None

    @property
    def n_axes(self) -> int:
        return len(self.axes)

    @property
    def functions(self) -> tuple[ca.Function, ...]:
        return (self.step, self.rest, self.learning)


def _step_function(controller: ca.Function, n: int, n_w: int, n_raw: int) -> ca.Function:
    window, pid, obs, delay = (
        ca.MX.sym(name, controller.size1_in(i))
        for i, name in enumerate(("window", "pid", "observer", "delay"))
    )
    raw = ca.MX.sym("raw", n * n_raw)
    ref, ilc, dc_on = ca.MX.sym("reference", n), ca.MX.sym("ilc", n), ca.MX.sym("dc_on")
    pushed = [
        ca.vertcat(window[i * n_w : (i + 1) * n_w], raw[i * n_raw : (i + 1) * n_raw])[-n_w:] for i in range(n)
    ]
    window_next = ca.vertcat(*pushed)
    y, u_net, u_d, u_app, s, drive, pid_n, obs_n, delay_n = controller(
        window_next, pid, obs, delay, ref, ilc, dc_on
    )
    return ca.Function(
        "mlrt_ctrl_step",
        [window, pid, obs, delay, raw, ref, ilc, dc_on],
        [drive, u_app, s, y, ref - y, u_net, u_d, window_next, pid_n, obs_n, delay_n],
        ["window", "pid", "observer", "delay", "raw", "reference", "ilc", "dc_on"],
        list(STEP_OUTPUTS),
    )


def _rest_function(settings: LoopSettings, controllers: tuple[AxisController, ...]) -> ca.Function:
    n = len(controllers)
    y0, u_rest, dc_on = ca.SX.sym("y0", n), ca.SX.sym("u_rest", n), ca.SX.sym("dc_on")
    window = ca.vertcat(*[ca.repmat(y0[i], settings.median_window, 1) for i in range(n)])
    pid, obs = [], []
    for i, c in enumerate(controllers):
        pid.append(ca.DM(c.pid.rest_state_with_output(1.0)) * u_rest[i] * (1 - dc_on))
        gain = np.linalg.solve(np.eye(c.observer.n_states) - c.observer.a, c.observer.b)  # (I − A)⁻¹B
        obs.append(ca.mtimes(ca.DM(gain), ca.vertcat(y0[i], u_rest[i])))
    delay = ca.repmat(u_rest, settings.delay_samples, 1) if settings.delay_samples else ca.SX(0, 1)
    return ca.Function(
        "mlrt_ctrl_rest",
        [y0, u_rest, dc_on],
        [window, ca.vertcat(*pid), ca.vertcat(*obs), delay],
        ["y0", "u_rest", "dc_on"],
        ["window", "pid", "observer", "delay"],
    )


def controller_from_step(
    config: Config,
    controller: ca.Function,
    axes: tuple[str, ...],
    n_trial: int,
) -> ExportedController:
    """The exported controller around `controller`, a loop's controller part (`StepFunction.controller`
    of a run plan, or `controller_function`): the simulated Function itself, not a copy (a run's
    loop reads its observers' matrices as an input: they are fixed to `config`'s here)."""
    settings = LoopSettings.from_config(config)
    controllers = tuple(axis_controller(config, a) for a in axes)
    controller = with_observer_values(controller, controllers)
    state = state_layout(settings, controllers)
    sizes = dict(state.blocks)
    n_raw = settings.oversampling
    rows = config.ilc.law == "norm-optimal"
    if rows:
        learning_update_function(config, n_trial)  # the law's checks
    return ExportedController(
        step=_step_function(controller, len(axes), settings.median_window, n_raw),
        rest=_rest_function(settings, controllers),
        learning=learning_row_function(n_trial) if rows else learning_update_function(config, n_trial),
        axes=tuple(axes),
        n_raw=n_raw,
        n_window=settings.median_window,
        n_pid=sizes["pid"],
        n_observer=sizes["observer"],
        n_delay=sizes["delay"],
        n_phases=controller.size1_out(5),
        n_trial=int(n_trial),
        sample_time=settings.sample_time,
        law=config.ilc.law,
        filtering=config.ilc.filtering,
        learning_data=functools.partial(write_learning_data, config, tuple(axes), int(n_trial))
        if rows
        else None,
    )


def exported_controller(config: Config, n_trial: int | None = None) -> ExportedController:
    """The six-axis controller of the table, allocating with the Γ surrogate.

    The allocation is the coupled loop's (`sim.coupled.CoupledPlant.allocate`: I = Γ(p̂)⁺·(u + m·g·e_z),
    the hold first, the command scaled by s so every phase stays within ±actuation.current_limit)
    with Γ_model the real-time surrogate of the wrench map (`magnetics.surrogate`, valid over its
    box: the working range widened ×1.5), the form a target evaluates at every sample. n_trial
    defaults to the Track1/Track2 trial (`design.ilc.trial_lengths`).
    """
    from mlrt_design.design.ilc import trial_lengths
    from mlrt_design.magnetics.surrogate import wrench_surrogate_function
    from mlrt_design.sim.coupled import CoupledPlant

    if n_trial is None:
        n_trial = max(trial_lengths(config).values())
    learning_update_function(config, n_trial)  # refuses an unsupported law before the slow part
    hold = config.mass.mass * config.mass.gravity if config.simulation.gravity_feedforward else 0.0
    plant = CoupledPlant(
        wrench_surrogate_function(config),
        None,
        None,
        hold,
        config.actuation.current_limit,
        config.actuation.sample_time,
        config.simulation.polyfoam,
    )
    settings = LoopSettings.from_config(config)
    controller = controller_function(settings, tuple(axis_controller(config, a) for a in AXES), plant)
    return controller_from_step(config, controller, AXES, n_trial)
