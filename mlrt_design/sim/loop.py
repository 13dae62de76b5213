"""The sampled LPIDDC loop, one controller sample as a CasADi Function, for any plant part.

One call of the step function advances the loop by one sample h (Sect. 3, Eq. 17), on every
controlled axis at once:

1. measure: the sensors sample the true position `oversampling` times per controller sample,
   each raw sample with its own noise; y = median of the last `median_window` raw samples
   (the newest taken at t_k);
2. control: e = (r_k + u_ILC,k) − y, u_PID from the discretised PID, u_d from the discrete
   observer, u_net = u_PID − dc_on·u_d (Eq. 17; the observer always runs, M2 and M4 switch it in);
3. delay u_net by `delay_samples` samples;
4. the plant part (`siso.AxisPlant` for one axis, `coupled.CoupledPlant` for the 6-DOF table):
   allocation with the current limit, giving the scale s ∈ [0, 1], the applied command s·u and
   the right-hand side of the mover with the inputs held over [t_k, t_k + h];
5. `rk4_substeps` RK4 steps of the mover, the observer fed the applied s·u, and the sensors' raw
   samples after the sample (Hermite-interpolated true position plus noise).

Steps 1–4 up to the allocation, and the observer's update, are one named Function of their own,
`StepFunction.controller` ("loop_controller": `CONTROLLER_INPUTS` → `CONTROLLER_OUTPUTS`), which
the step calls: `mlrt_design.export` generates C from that same Function, so the simulated
controller is the exported one. The plant part provides the allocation (`PlantPart.allocate`) and
the mover (`PlantPart.mover`) separately.

Inputs and outputs are named: the per-sample input column is packed from a dict of named signals
by a `Layout` (`signals`), and the outputs are named rows (`outputs`), so the trial runner never
indexes by position. The measurement and controller, observer and sensor pieces are SX Functions;
a plant part that calls other Functions (the coupled table's Γ) is assembled as an MX graph.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol

import casadi as ca
import numpy as np

from mlrt_design.config import Config
from mlrt_design.sim._kernels import median, new_raw_samples, rk4, sensor_buffer_next
from mlrt_design.sim.controllers import AxisController

__all__ = [
    "LoopSettings",
    "Layout",
    "PlantPart",
    "StepFunction",
    "step_function",
    "controller_function",
    "state_layout",
    "initial_state",
    "SCALAR_SIGNALS",
    "CONTROLLER_INPUTS",
    "CONTROLLER_OUTPUTS",
    "OBSERVER_SIGNAL",
    "observer_values",
    "with_observer_values",
]

#: inputs of the controller part (`StepFunction.controller`): the median filter's raw-sample windows
#: (axis after axis, oldest first, the newest taken at t_k) [m, rad], the PID, observer and delay-line
#: states, the reference and the ILC input (one row per axis) [m, rad], the DC switch (0/1)
CONTROLLER_INPUTS: tuple[str, ...] = ("window", "pid", "observer", "delay", "reference", "ilc", "dc_on")
#: outputs of the controller part: the filtered measurement y [m, rad], u_net, u_d and the applied
#: command s·u [N, N·m], the scale s of the current limit, the drive (`PlantPart.drive_size` rows: the
#: phase currents [A]) and the next PID, observer and delay-line states
CONTROLLER_OUTPUTS: tuple[str, ...] = (
    "y",
    "u_net",
    "u_d",
    "u_applied",
    "scale",
    "drive",
    "pid_next",
    "observer_next",
    "delay_next",
)
#: the signal (and the controller part's last input, when the step reads it) that carries every
#: axis's observer matrices A, B, C, D (`observer_values`): the observer's numbers are then a run's
#: input, not compiled in, so a study or a calibration varying σ or the D̂ filter builds no new loop
OBSERVER_SIGNAL = "observer_matrices"
#: the per-sample scalar signals every loop reads (after "reference" and "ilc", one row per axis):
#: time [s], held (step) disturbance [N or N·m], the foam's random force at both sample ends [N],
#: the 0/1 switches of the DC term and of the state-dependent disturbances, and the sensors'
#: latency [s] (config.simulation.measurement.latency)
SCALAR_SIGNALS: tuple[str, ...] = (
    "time",
    "held",
    "foam_start",
    "foam_end",
    "dc_on",
    "complex_on",
    "foam_on",
    "sensor_latency",
)


@dataclass(frozen=True)
class LoopSettings:
    """The sampled-data settings of a loop: sample time h [s], the median filter's window and the
    sensor's raw samples per controller sample, RK4 steps per sample, computation delay [samples]."""

    sample_time: float
    median_window: int
    oversampling: int
    rk4_substeps: int
    delay_samples: int

    @classmethod
    def from_config(cls, config: Config) -> LoopSettings:
        noise = config.simulation.noise
        return cls(
            config.actuation.sample_time,
            noise.median_window,
            noise.oversampling,
            config.simulation.rk4_substeps,
            config.actuation.computation_delay_samples,
        )

    @property
    def n_noise(self) -> int:
        """Raw samples per controller sample that reach the median window (one noise value each)."""
        return new_raw_samples(self.median_window, self.oversampling)


@dataclass(frozen=True)
class Layout:
    """Named blocks of rows of a column vector, in order: ((name, rows), ...)."""

    blocks: tuple[tuple[str, int], ...]

    # derived once per layout (a trial packs and unpacks through these; the dataclass is frozen,
    # so they cannot go stale)
    @functools.cached_property
    def size(self) -> int:
        return sum(n for _, n in self.blocks)

    @functools.cached_property
    def names(self) -> tuple[str, ...]:
        return tuple(name for name, _ in self.blocks)

    @functools.cached_property
    def _slices(self) -> dict[str, slice]:
        out, start = {}, 0
        for name, n in self.blocks:
            out[name] = slice(start, start + n)
            start += n
        return out

    def slices(self) -> dict[str, slice]:
        return dict(self._slices)

    def __getitem__(self, name: str) -> slice:
        return self._slices[name]

    def pack(self, values: Mapping[str, object], n: int) -> np.ndarray:
        """(size, n) array of the named values: each a scalar, an (n,) row, a (rows, n) block or a
        (rows, 1) column held over the n samples."""
        if len(values) != len(self.blocks) or any(name not in values for name in self.names):
            missing = [name for name in self.names if name not in values]
            extra = [name for name in values if name not in self.names]
            raise KeyError(f"signals missing {missing}, unknown {extra}")
        out = np.empty((self.size, n))
        for (name, rows), sl in zip(self.blocks, self._slices.values(), strict=True):
            value = np.asarray(values[name], dtype=float)
            if value.ndim and value.shape != (rows, 1):
                value = value.reshape(rows, n)
            out[sl] = value  # a scalar or a (rows, 1) column broadcasts over the n samples
        return out

    def unpack(self, array: np.ndarray) -> dict[str, np.ndarray]:
        """The named blocks of a (size, n) array (views)."""
        return {name: array[sl] for name, sl in self._slices.items()}


class PlantPart(Protocol):
    """What `step_function` needs of a plant part (`siso.AxisPlant`, `coupled.CoupledPlant`).

    n_axes: controlled axes; symbol: ca.SX (everything inlined) or ca.MX (the part calls other
    Functions); name: of the step Function; drive_size: rows of what the allocation hands the
    mover (the 8 phase currents [A], or the applied command itself for the design model);
    extra_signals, extra_outputs: the part's own named per-sample inputs and outputs
    ((name, rows), ...).
    """

    n_axes: int
    symbol: type
    name: str
    drive_size: int
    extra_signals: tuple[tuple[str, int], ...]
    extra_outputs: tuple[tuple[str, int], ...]

    def allocate(self, y: Any, u_cmd: Any) -> tuple[Any, Any, Any]:
        """(s, applied command s·u, drive) for the measurement y and the delayed command u_cmd
        (columns of n_axes): the controller's allocation at the measured pose (Eq. 6)."""
        ...

    def mover(self, drive: Any, w: Any, signals: dict[str, slice]) -> tuple[Callable, list]:
        """(rhs(state, t) of the mover's (q, q̇), extra outputs) under `drive` held over the sample
        and the sample's inputs w."""
        ...


@dataclass(frozen=True)
class StepFunction:
    """x[k+1], out[k] = function(x[k], w[k]) and the layouts of x (`state`), w (`signals`), out (`outputs`).

    controller: the controller part of the step as its own Function (`CONTROLLER_INPUTS` →
    `CONTROLLER_OUTPUTS`), the one `function` calls: what `mlrt_design.export` generates C from;
    plant: the rest of the step driven from outside, "loop_plant" (state, w, drive) →
    (plant_next, median_next): the mover and the sensors, the same expressions (to run the loop
    with a controller that runs elsewhere, e.g. the exported C).
    """

    function: ca.Function
    state: Layout
    signals: Layout
    outputs: Layout
    controller: ca.Function
    plant: ca.Function


def state_layout(settings: LoopSettings, controllers: tuple[AxisController, ...]) -> Layout:
    """Plant (q then q̇, 2 per axis), raw-sample windows, PID, observer states (axis after axis), and
    the delay line (oldest command first, one value per axis)."""
    n = len(controllers)
    return Layout(
        (
            ("plant", 2 * n),
            ("median", n * settings.median_window),
            ("pid", sum(c.pid.n_states for c in controllers)),
            ("observer", sum(c.observer.n_states for c in controllers)),
            ("delay", n * settings.delay_samples),
        )
    )


def _blocks(vector, sizes: list[int], start: int) -> list:
    out = []
    for n in sizes:
        out.append(vector[start : start + n])
        start += n
    return out


def observer_values(controllers: tuple[AxisController, ...]) -> np.ndarray:
    """The `OBSERVER_SIGNAL` column of `controllers`: each axis's observer A, B, C, D (inputs
    [y, u]), axis after axis, each matrix column by column."""
    parts = [
        np.asarray(m, dtype=float).reshape(-1, order="F")
        for c in controllers
        for m in (c.observer.a, c.observer.b, c.observer.c, c.observer.d)
    ]
    return np.concatenate(parts) if parts else np.zeros(0)


def _observer_matrices(controllers: tuple[AxisController, ...], values) -> list[tuple]:
    """(A, B, C, D) of each axis: DM constants (`values` None) or blocks of the symbol `values`
    (laid out as `observer_values`)."""
    out, k = [], 0
    for c in controllers:
        mats = []
        for m in (c.observer.a, c.observer.b, c.observer.c, c.observer.d):
            rows, cols = np.shape(m)
            if values is None:
                mats.append(ca.DM(m))
            else:
                mats.append(ca.reshape(values[k : k + rows * cols], rows, cols))
            k += rows * cols
        out.append(tuple(mats))
    return out


def with_observer_values(controller: ca.Function, controllers: tuple[AxisController, ...]) -> ca.Function:
    """A controller part that reads the observers' matrices (`OBSERVER_SIGNAL`) with those of
    `controllers` fixed in: "loop_controller", `CONTROLLER_INPUTS` → `CONTROLLER_OUTPUTS`, what
    `controller_function` gives with the matrices compiled in (the export's form); `controller`
    itself when it has them compiled in already."""
    names = controller.name_in()
    if OBSERVER_SIGNAL not in names:
        return controller
    symbol = ca.SX if controller.is_a("SXFunction") else ca.MX
    args = {n: symbol.sym(n, controller.sparsity_in(i)) for i, n in enumerate(names) if n != OBSERVER_SIGNAL}
    outs = controller.call({**args, OBSERVER_SIGNAL: ca.DM(observer_values(controllers))})
    return ca.Function(
        "loop_controller",
        [args[n] for n in CONTROLLER_INPUTS],
        [outs[n] for n in CONTROLLER_OUTPUTS],
        list(CONTROLLER_INPUTS),
        list(CONTROLLER_OUTPUTS),
    )


def controller_function(
    settings: LoopSettings,
    controllers: tuple[AxisController, ...],
    plant: PlantPart,
    *,
    observer_input: bool = False,
) -> ca.Function:
    """The controller part of one sample, "loop_controller" (`CONTROLLER_INPUTS` → `CONTROLLER_OUTPUTS`).

    y = median of each axis's raw-sample window; e = (r + u_ILC) − y; u_PID from the discretised
    PID; u_d = dc_on·(C·x_obs + D_y·y); u_net = u_PID − u_d (Eq. 17); u_net delayed by
    `settings.delay_samples`; the plant part's allocation at y (`PlantPart.allocate`: scale s, s·u,
    the phase currents); the observer's next state from y and the applied s·u. Only `allocate`,
    `n_axes` and `symbol` of `plant` are used. The step function calls this Function, and
    `mlrt_design.export` generates C from it. With `observer_input` the observers' matrices are
    the Function's last input, `OBSERVER_SIGNAL` (laid out as `observer_values`), instead of
    constants; `with_observer_values` fixes them again.

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, Sensors 22 (2022) 4270, Sect. 3, Eq. 17.
    """
    n = len(controllers)
    if n != plant.n_axes:
        raise ValueError(f"{plant.n_axes} axes in the plant, {n} controllers")
    n_w = settings.median_window
    state = state_layout(settings, controllers)
    n_pid = [c.pid.n_states for c in controllers]
    n_obs = [c.observer.n_states for c in controllers]

    # --- SX piece: measurement and the axis controllers (Eq. 17), delay line
    rows = dict(state.blocks)
    window_s = ca.SX.sym("window", n * n_w)
    pid_s, obs_s, delay_s = (ca.SX.sym(part, rows[part]) for part in ("pid", "observer", "delay"))
    r, v_ilc, dc_on = ca.SX.sym("reference", n), ca.SX.sym("ilc", n), ca.SX.sym("dc_on")
    n_values = observer_values(controllers).size
    obs_values = ca.SX.sym(OBSERVER_SIGNAL, n_values) if observer_input else None
    matrices = _observer_matrices(controllers, obs_values)
    windows = [[window_s[i * n_w + j] for j in range(n_w)] for i in range(n)]
    y = ca.vertcat(*[median(b) if n_w > 1 else b[0] for b in windows])
    pid_states = _blocks(pid_s, n_pid, 0)
    obs_states = _blocks(obs_s, n_obs, 0)
    u_net, u_d, pid_next = [], [], []
    for i, c in enumerate(controllers):
        e = r[i] + v_ilc[i] - y[i]
        u_pid, xp_next = c.pid.step(pid_states[i], e)
        pid_next.append(xp_next)
        _, _, c_obs, d_obs = matrices[i]
        u_d.append(dc_on * (ca.mtimes(c_obs, obs_states[i]) + d_obs[0, 0] * y[i]))
        u_net.append(u_pid - u_d[i])
    u_net, u_d = ca.vertcat(*u_net), ca.vertcat(*u_d)
    if settings.delay_samples:
        delay = ca.reshape(delay_s, n, settings.delay_samples)
        u_cmd = delay[:, 0]
        delay_next = ca.reshape(ca.horzcat(delay[:, 1:], u_net), n * settings.delay_samples, 1)
    else:
        u_cmd, delay_next = u_net, ca.SX(0, 1)
    extra_in = [obs_values] if observer_input else []
    input_names = [*CONTROLLER_INPUTS, OBSERVER_SIGNAL] if observer_input else list(CONTROLLER_INPUTS)
    control = ca.Function(
        "loop_control",
        [window_s, pid_s, obs_s, delay_s, r, v_ilc, dc_on, *extra_in],
        [y, u_cmd, u_net, u_d, ca.vertcat(*pid_next), delay_next],
        input_names,
        ["y", "u_cmd", "u_net", "u_d", "pid_next", "delay_next"],
    )

    # --- SX piece: the observers, fed the measurement and the applied command
    y_s, u_s = ca.SX.sym("y", n), ca.SX.sym("u_applied", n)
    obs_next = [
        ca.mtimes(a_obs, obs_states[i]) + ca.mtimes(b_obs, ca.vertcat(y_s[i], u_s[i]))
        for i, (a_obs, b_obs, _, _) in enumerate(matrices)
    ]
    observer = ca.Function(
        "loop_observer",
        [obs_s, y_s, u_s, *extra_in],
        [ca.vertcat(*obs_next)],
        ["observer", "y", "u_applied", *([OBSERVER_SIGNAL] if observer_input else [])],
        ["observer_next"],
    )

    # --- the controller part: measurement, control, delay, allocation, observer update
    sizes = (n * n_w, pid_s.numel(), obs_s.numel(), delay_s.numel(), n, n, 1) + (
        (n_values,) if observer_input else ()
    )
    cin = [plant.symbol.sym(name, rows) for name, rows in zip(input_names, sizes, strict=True)]
    y_c, u_cmd_c, u_net_c, u_d_c, pid_c, delay_c = control(*cin)
    s_c, u_app_c, drive_c = plant.allocate(y_c, u_cmd_c)
    obs_c = observer(cin[2], y_c, u_app_c, *cin[len(CONTROLLER_INPUTS) :])
    controller = ca.Function(
        "loop_controller",
        cin,
        [y_c, u_net_c, u_d_c, u_app_c, s_c, drive_c, pid_c, obs_c, delay_c],
        input_names,
        list(CONTROLLER_OUTPUTS),
    )

    return controller


def step_function(
    settings: LoopSettings,
    controllers: tuple[AxisController, ...],
    plant: PlantPart,
    *,
    observer_input: bool = False,
) -> StepFunction:
    """The closed-loop step x[k+1], out[k] = F(x[k], w[k]) of `plant` under `controllers` (Eq. 17).

    Parameters
    ----------
    settings : LoopSettings
        Sample time, median filter, sensor oversampling, RK4 steps, computation delay.
    controllers : tuple of AxisController
        One per axis of the plant, in the plant's order.
    plant : PlantPart
        The allocation and the mover (see the module docstring).

    Returns
    -------
    StepFunction
        The Function and its layouts. Signals (per sample): "reference", "ilc" (one row per axis)
        [m, rad], `SCALAR_SIGNALS`, the plant part's `extra_signals`, "noise" (axis after axis,
        `settings.n_noise` values each) [m, rad]. Outputs (values at t_k, before the step):
        "position", "measured", "u_net", "u_applied", "u_d" (one row per axis) [m, rad, N, N·m],
        "limit_factor" (the s of the current limit), then the plant part's `extra_outputs`.
        With `observer_input`, the signal `OBSERVER_SIGNAL` (before "noise") carries the
        observers' matrices (`observer_values`, the same column at every sample): `controllers`
        then give only the observers' sizes.

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, Sensors 22 (2022) 4270, Sect. 3, Eq. 17.
    """
    n = len(controllers)
    if n != plant.n_axes:
        raise ValueError(f"{plant.n_axes} axes in the plant, {n} controllers")
    h, n_w, n_noise = settings.sample_time, settings.median_window, settings.n_noise
    state = state_layout(settings, controllers)
    observer_rows = ((OBSERVER_SIGNAL, observer_values(controllers).size),) if observer_input else ()
    signals = Layout(
        (("reference", n), ("ilc", n), *((s, 1) for s in SCALAR_SIGNALS), *plant.extra_signals)
        + observer_rows
        + (("noise", n * n_noise),)
    )
    outputs = Layout(
        tuple((name, n) for name in ("position", "measured", "u_net", "u_applied", "u_d"))
        + (("limit_factor", 1), *plant.extra_outputs)
    )
    xs, ws = state.slices(), signals.slices()

    controller = controller_function(settings, controllers, plant, observer_input=observer_input)

    # --- SX piece: the sensors' raw-sample windows after the sample
    x = ca.SX.sym("state", state.size)
    w = ca.SX.sym("w", signals.size)
    p_next = ca.SX.sym("plant_next", 2 * n)
    noise, latency = w[ws["noise"]], w[ws["sensor_latency"]]
    x_windows = [[x[xs["median"].start + i * n_w + j] for j in range(n_w)] for i in range(n)]
    median_next = []
    for i in range(n):
        fresh = [noise[i * n_noise + j] for j in range(n_noise)]
        median_next += sensor_buffer_next(
            x_windows[i], x[i], x[n + i], p_next[i], p_next[n + i], h, settings.oversampling, fresh, latency
        )
    sensors = ca.Function(
        "loop_sensors",
        [x, p_next, w],
        [ca.vertcat(*median_next)],
        ["state", "plant_next", "w"],
        ["median_next"],
    )

    def plant_half(xm, wm, drive):
        rhs, extra = plant.mover(drive, wm, ws)
        plant_next = rk4(rhs, xm[xs["plant"]], wm[ws["time"]], h, settings.rk4_substeps)
        return plant_next, sensors(xm, plant_next, wm), extra

    # --- one sample in the plant part's symbol type (SX: all inlined; MX: calls of the pieces)
    xm = plant.symbol.sym("state", state.size)
    wm = plant.symbol.sym("w", signals.size)
    y_m, u_net_m, u_d_m, u_app_m, s_m, drive_m, pid_m, obs_m, delay_m = controller(
        *(xm[xs[part]] for part in ("median", "pid", "observer", "delay")),
        *(wm[ws[name]] for name in ("reference", "ilc", "dc_on")),
        *([wm[ws[OBSERVER_SIGNAL]]] if observer_input else []),
    )
    plant_next, median_next, extra = plant_half(xm, wm, drive_m)
    x_next = ca.vertcat(plant_next, median_next, pid_m, obs_m, delay_m)
    out = ca.vertcat(xm[xs["plant"]][0:n], y_m, u_net_m, u_app_m, u_d_m, s_m, *extra)
    fn = ca.Function(plant.name, [xm, wm], [x_next, out], ["state", "w"], ["state_next", "out"])

    # --- the same plant half alone, driven from outside (a controller run elsewhere: the export)
    drive_in = plant.symbol.sym("drive", plant.drive_size)
    plant_alone = ca.Function(
        "loop_plant",
        [xm, wm, drive_in],
        list(plant_half(xm, wm, drive_in)[:2]),
        ["state", "w", "drive"],
        ["plant_next", "median_next"],
    )
    return StepFunction(fn, state, signals, outputs, controller, plant_alone)


def initial_state(
    settings: LoopSettings,
    controllers: tuple[AxisController, ...],
    position: np.ndarray,
    rate: np.ndarray,
    u_rest: np.ndarray,
    dc: bool,
) -> np.ndarray:
    """The state (layout `state_layout`) of the loop at `position` moving at `rate`.

    Sensor windows on the ramp, PID at rest (e = 0), each observer as after a long ramp at `rate`
    (its estimate D̂ = 0), the delay line full of `u_rest`.

    Parameters
    ----------
    settings : LoopSettings
    controllers : tuple of AxisController
    position, rate : array_like, shape (n_axes,)
        [m, rad] and [m/s, rad/s].
    u_rest : array_like, shape (n_axes,)
        Net controller input at rest [N, N·m]: nonzero only where the loop itself carries a load
        (the weight on z without gravity feed-forward), held by the observer's estimate when `dc`,
        by the PID's integrator otherwise.
    dc : bool
        Whether the observer's u_d enters the command (M2, M4).

    Returns
    -------
    ndarray, shape (state size,)
    """
    position, rate, u_rest = (np.atleast_1d(np.asarray(a, dtype=float)) for a in (position, rate, u_rest))
    state = state_layout(settings, controllers)
    sl = state.slices()
    x = np.zeros(state.size)
    x[sl["plant"]] = np.concatenate([position, rate])
    dt_raw = settings.sample_time / settings.oversampling
    offsets = dt_raw * np.arange(1 - settings.median_window, 1)  # raw samples up to t = 0, oldest first
    x[sl["median"]] = (position[:, None] + rate[:, None] * offsets[None, :]).reshape(-1)
    pid_start, obs_start = sl["pid"].start, sl["observer"].start
    for i, c in enumerate(controllers):
        if u_rest[i] and not dc:
            x[pid_start : pid_start + c.pid.n_states] = c.pid.rest_state_with_output(u_rest[i])
        x[obs_start : obs_start + c.observer.n_states] = c.observer.ramp_state(
            position[i], rate[i], settings.sample_time, u_rest[i]
        )
        pid_start += c.pid.n_states
        obs_start += c.observer.n_states
    x[sl["delay"]] = np.tile(u_rest, settings.delay_samples)  # oldest first, axis after axis
    return x
