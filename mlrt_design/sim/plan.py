"""A run resolved once: everything one controller on one experiment needs, built from the configuration.

`build_plan(config, controller, scenario)` reads the configuration in this one place and returns a
`RunPlan`: sample time, trial length and count, the reference per axis, the disturbance signals,
the seeded sensor-noise and foam sequences, the plant part (single axis with its force-map tables,
the design model, or the coupled 6-DOF table with its pose tables) and the controllers compiled
into one trial function, the initial state, the divergence bounds and the learning law.
`runner.run_plan` runs any plan through one trial loop.

Random elements (all from config.simulation.seed): the true table's force-map errors (one draw per
configuration, `truth`), and per experiment the sensor noise and the foam's random force — the
same realisation for M1–M4, so the four controllers are compared on identical data.

A Monte-Carlo sample passes its own `truth.SimulatedTable` (`table=`); a learning law replaces
`plan.learning` (``dataclasses.replace``). The plant is compiled into `trial_function`: change it
through `build_plan`, not by replacing fields.

Before anything is allocated, `build_plan` estimates the run's memory and time (`run_size`) and
refuses, naming `simulation.n_trials` or `simulation.circle_trials`, a run whose arrays would exceed
`MEMORY_FRACTION` of the physical memory or whose estimated time exceeds `TIME_CEILING`.
"""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from mlrt_design._codegen import compiled
from mlrt_design._validate import fail, one_of
from mlrt_design.config import Config
from mlrt_design.config.experiments import experiment_names
from mlrt_design.dynamics import AXES
from mlrt_design.sim._kernels import trial_function
from mlrt_design.sim.controllers import ControllerSpec, axis_controller, get_controller
from mlrt_design.sim.coupled import CoupledPlant, coupled_gamma_functions, coupled_table_info
from mlrt_design.sim.learning import LearningLaw, learning_law
from mlrt_design.sim.loop import (
    OBSERVER_SIGNAL,
    LoopSettings,
    StepFunction,
    initial_state,
    observer_values,
    step_function,
)
from mlrt_design.sim.metrics import contour_error
from mlrt_design.sim.plant import axis_force_map, sensor_noise
from mlrt_design.sim.sampled import (
    TABLE_SIGNAL,
    SampledAxisPlant,
    SampledCoupledPlant,
    axis_values,
    coupled_values,
)
from mlrt_design.sim.scenarios import (
    Scenario,
    disturbance_weights,
    foam_random_force,
    get_scenario,
    held_disturbance,
    periodic_force,
    reference,
    reference_rate,
    vibration_force,
)
from mlrt_design.sim.siso import AxisPlant, rest_input
from mlrt_design.sim.truth import SimulatedTable, default_table

__all__ = [
    "RunPlan",
    "build_plan",
    "run_size",
    "scenario_rngs",
    "samples_per_trial",
    "MEMORY_FRACTION",
    "TIME_CEILING",
]

#: share of the physical memory a run's arrays may take
MEMORY_FRACTION = 0.5
#: longest estimated run time accepted [s] (one day)
TIME_CEILING = 86400.0
#: rough cost per simulated sample [s], about twice the slowest median measured with compiled C on a
#: shared two-core machine (single axis 2.5–4.3 µs, coupled 6-DOF 28–53 µs), so the estimate errs long
SECONDS_PER_SAMPLE = {"siso": 1e-5, "coupled": 1e-4}


def samples_per_trial(config: Config, scenario: Scenario) -> int:
    """Samples of one trial (one reference period) at config.actuation.sample_rate."""
    return scenario.samples(config.actuation.sample_rate)


def scenario_rngs(
    config: Config, scenario: Scenario
) -> tuple[np.random.Generator, np.random.Generator, np.random.Generator]:
    """(noise, foam, vibration) generators of `scenario`, derived from config.simulation.seed
    (children of one SeedSequence by index: adding the third left the first two unchanged); the
    experiment enters by its place in the registry (`config.experiments.experiment_names`)."""
    ss = np.random.SeedSequence([config.simulation.seed, 2, experiment_names().index(scenario.name)])
    noise, foam, vibration = ss.spawn(3)
    return tuple(np.random.default_rng(s) for s in (noise, foam, vibration))


@dataclass(frozen=True, eq=False)
class RunPlan:
    """One controller on one experiment, resolved (see the module docstring).

    n_total is n_trials · samples_per_trial.

    Attributes
    ----------
    controller : ControllerSpec
        The controller (M1–M4).
    scenario : Scenario
        The experiment.
    model : str
        The plant part: "siso-force-map", "siso-design-model" or "coupled-6dof".
    axes : tuple[str, ...]
        The loop's axes: ("z",), ("gamma",) or `dynamics.AXES`.
    sample_time : float
        Control sample time [s].
    samples_per_trial : int
        Samples of one trial [samples].
    n_trials : int
        Number of trials.
    time : numpy.ndarray
        Sample times, shape (n_total,) [s].
    reference : numpy.ndarray
        Reference per axis, shape (n_axes, n_total) [m, rad].
    held : numpy.ndarray
        The step, the vibration and the trial-synchronous force on the tracked axis, shape
        (n_total,) [N or N·m].
    foam : numpy.ndarray
        The foam's random force, shape (n_total + 1,) [N].
    noise : numpy.ndarray
        The raw-sample sensor noise, shape (n_axes·n_noise, n_total) [m, rad].
    switches : dict[str, float or numpy.ndarray]
        Per-run parameters of the trial function: the 0/1 switches of the DC term, the
        disturbance kinds and (coupled) the disturbed axis, sensor_latency [s], and the
        observers' matrices (`loop.OBSERVER_SIGNAL`, a column held over the trial).
    step : StepFunction
        The per-sample Function and its named layouts.
    trial_function : casadi.Function
        `step` mapped over one trial.
    backend : str
        How `trial_function` runs: "c" (compiled) or "vm" (CasADi's virtual machine).
    initial_state : numpy.ndarray
        The loop's state at the start of the run.
    bounds : numpy.ndarray
        Divergence bounds per axis, shape (n_axes,) [m, rad].
    saturation_window : int
        Divergence saturation time [samples].
    learning : LearningLaw or None
        The law applied between trials; None: no ILC.
    info : dict[str, Any]
        Facts about the plant for the result.
    """

    controller: ControllerSpec
    scenario: Scenario
    model: str
    axes: tuple[str, ...]
    sample_time: float
    samples_per_trial: int
    n_trials: int
    time: np.ndarray = field(repr=False)
    reference: np.ndarray = field(repr=False)
    held: np.ndarray = field(repr=False)
    foam: np.ndarray = field(repr=False)
    noise: np.ndarray = field(repr=False)
    switches: dict[str, float]
    step: StepFunction = field(repr=False)
    trial_function: ca.Function = field(repr=False)
    backend: str
    initial_state: np.ndarray = field(repr=False)
    bounds: np.ndarray
    saturation_window: int
    learning: LearningLaw | None
    info: dict[str, Any] = field(default_factory=dict, repr=False)

    def trial_signals(self, k: int, u_ilc: np.ndarray) -> dict[str, np.ndarray | float]:
        """The named per-sample signals of trial k (0-based) with ILC input `u_ilc` (n_axes, N)."""
        n = self.samples_per_trial
        sl = slice(k * n, (k + 1) * n)
        return {
            "reference": self.reference[:, sl],
            "ilc": u_ilc,
            "time": self.time[sl],
            "held": self.held[sl],
            "foam_start": self.foam[k * n : (k + 1) * n],
            "foam_end": self.foam[k * n + 1 : (k + 1) * n + 1],
            **self.switches,
            "noise": self.noise[:, sl],
        }

    def tracking_error(self, reference: np.ndarray, position: np.ndarray) -> np.ndarray:
        """The experiment's error [m, rad]: the contour error for the circle, r − x on the tracked axis."""
        if self.scenario.contour:
            return contour_error(position[0], position[1], self.scenario.contour_radius)
        row = self.axes.index(self.scenario.axis)
        return reference[row] - position[row]

    def shown(self, rows: np.ndarray) -> np.ndarray:
        """The rows a result keeps: x and y (2, n) for the circle, the tracked axis (n,) otherwise."""
        if self.scenario.contour:
            return rows[[self.axes.index("x"), self.axes.index("y")]]
        return rows[self.axes.index(self.scenario.axis)]


def _physical_memory() -> float:
    """Bytes of physical memory (8 GiB if the system does not say)."""
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, OSError, ValueError):
        return 8.0 * 2**30


def run_size(config: Config, scenario: Scenario, coupled: bool) -> tuple[float, float]:
    """(bytes, seconds): estimated peak memory of a run's arrays and its run time.

    Per sample: the full reference pose (6 rows), time, step and foam rows, the raw-sample noise
    (drawn, then scaled: twice), the trial outputs stored and joined (twice), the error series.
    """
    n_axes = 6 if coupled else 1
    noise = config.simulation.noise
    n_noise = min(noise.median_window, noise.oversampling)
    out_rows = 5 * n_axes + 1 + (8 if coupled else 0)
    rows = 6 + 3 + 2 * n_axes * n_noise + 2 * out_rows + 2
    total = samples_per_trial(config, scenario) * scenario.n_trials(config)
    return 8.0 * rows * total, SECONDS_PER_SAMPLE["coupled" if coupled else "siso"] * total


def _check_run_size(config: Config, scenario: Scenario, coupled: bool) -> None:
    size, seconds = run_size(config, scenario, coupled)
    budget = MEMORY_FRACTION * _physical_memory()
    if size <= budget and seconds <= TIME_CEILING:
        return
    name = f"simulation.{scenario.trials_key}"
    trials = scenario.n_trials(config)
    fit = int(trials * min(budget / size, TIME_CEILING / seconds))
    fail(
        name,
        f"at most {max(fit, 1)} for {scenario.name} (a run's arrays may take {MEMORY_FRACTION:.0%} of the "
        f"physical memory, {budget / 2**30:.1f} GiB, and its estimated time at most {TIME_CEILING / 3600:g} h; "
        f"{trials} trials need {size / 2**30:.3g} GiB and about {seconds / 3600:.3g} h)",
        trials,
    )


#: configuration keys a loop does not compile in: the per-sample signals' sizes (noise σ, the
#: vibration, the trial-synchronous force, the foam's random force, the sensors' latency: all
#: inputs of the step function, `trial_signals`), the run's length (n is passed apart) and the
#: data set's assumptions (applied before `build_plan`). Set to their defaults in the key of the
#: loops' caches, so that a calibration or a study varying only these rebuilds no loop.
_RUNTIME_ONLY = {
    "noise": ("position", "angle"),
    "vibration": ("force", "torque", "bandwidth_hz"),
    "periodic": ("force_1", "force_2", "torque_1", "torque_2"),
    "lateral": ("radial", "anisotropic", "shear", "rotational"),
    "polyfoam": ("random_rms", "random_bandwidth_hz"),
    "measurement": ("latency",),
}


#: a D̂ low-pass cut-off [Hz] that stands for every one in the key of the loops' caches: the
#: filter's numbers are a run's input (`loop.OBSERVER_SIGNAL`); only whether there is one (an
#: observer state more) shapes the loop
_ANY_LOWPASS_HZ = 100.0


@functools.lru_cache(maxsize=64)
def _loop_config(config: Config) -> Config:
    """`config` with the `_RUNTIME_ONLY` keys, the trial counts, [dataset] and the observer's numbers
    at their defaults (the observer's structure kept: with or without the D̂ filter)."""
    data, default = config.to_dict(), Config().to_dict()
    sim, dsim = data["simulation"], default["simulation"]
    for section, keys in _RUNTIME_ONLY.items():
        for key in keys:
            sim[section][key] = dsim[section][key]
    filtered = data["observer"]["lowpass_hz"] > 0.0
    data["observer"] = {**default["observer"], "lowpass_hz": _ANY_LOWPASS_HZ if filtered else 0.0}
    sim["n_trials"], sim["circle_trials"] = dsim["n_trials"], dsim["circle_trials"]
    data["dataset"] = default["dataset"]
    out = Config.from_dict(data)
    return config if out == config else out


#: compiler flags of a single-axis trial, after the default -Og: its C is a short step in a loop,
#: which -O3 runs in 0.85× the time (1.07 vs 1.27 ms per 2000-sample trial,
#: benchmarks/bench_codegen_flags.py) for the same 0.3 s of compiling, with bit-identical results
#: (no -ffast-math, no -march: the same IEEE operations in the same order). The coupled trial
#: gains 4 % for 2.7× the compile time, and keeps -Og.
SISO_TRIAL_FLAGS = ("-O3",)


@functools.lru_cache(maxsize=16)
def _siso_loop(
    config: Config, settings: LoopSettings, axis: str, use_force_map: bool, table: SimulatedTable, n: int
):
    """(step, trial function, backend, info) of `axis` (shared by every controller and experiment)."""
    ctrl = axis_controller(config, axis)
    fmap = axis_force_map(config, axis, table) if use_force_map else None
    step = step_function(settings, (ctrl,), AxisPlant.build(config, axis, fmap, table), observer_input=True)
    return (step, *_trial(config, step, n, SISO_TRIAL_FLAGS), {})


@functools.lru_cache(maxsize=8)
def _coupled_loop(
    config: Config,
    settings: LoopSettings,
    moving: tuple[str, ...],
    force_map: str,
    table: SimulatedTable,
    n: int,
):
    model_gamma, true_gamma = coupled_gamma_functions(config, moving, force_map, table)
    ctrls = tuple(axis_controller(config, a) for a in AXES)
    plant = CoupledPlant.build(config, model_gamma, true_gamma, table)
    step = step_function(settings, ctrls, plant, observer_input=True)
    info = {
        "force_map": coupled_table_info(config, moving, table)
        if force_map == "table"
        else "exact quadrature Γ"
    }
    return (step, *_trial(config, step, n), info)


@functools.lru_cache(maxsize=8)
def _siso_sampled_loop(config: Config, settings: LoopSettings, axis: str, n: int):
    """`_siso_loop` of a sampled table (`truth.SimulatedTable.force_maps`): the configuration's
    allocation and structure, the table's numbers the run's `sampled.TABLE_SIGNAL` (built once
    per configuration, not per sample)."""
    ctrl = axis_controller(config, axis)
    plant = SampledAxisPlant.build(config, axis, axis_force_map(config, axis, default_table(config)))
    step = step_function(settings, (ctrl,), plant, observer_input=True)
    return (step, *_trial(config, step, n, SISO_TRIAL_FLAGS), {})


@functools.lru_cache(maxsize=4)
def _coupled_sampled_loop(config: Config, settings: LoopSettings, moving: tuple[str, ...], n: int):
    """`_coupled_loop` of a sampled table with Γ as pose tables: the configuration's Γ_model table
    and structure, Γ_true's numbers and the mass properties the run's `sampled.TABLE_SIGNAL`."""
    ctrls = tuple(axis_controller(config, a) for a in AXES)
    plant = SampledCoupledPlant.build_sampled(config, moving)
    step = step_function(settings, ctrls, plant, observer_input=True)
    return (step, *_trial(config, step, n))


def _trial(
    config: Config, step: StepFunction, n: int, extra_flags: tuple[str, ...] = ()
) -> tuple[ca.Function, str]:
    trial = trial_function(step.function, n)
    if config.simulation.codegen:
        return compiled(trial, extra_flags)
    return trial, "vm"


def build_plan(
    config: Config,
    controller: str,
    scenario: str,
    *,
    force_map: bool | str = True,
    coupled: bool | None = None,
    table: SimulatedTable | None = None,
) -> RunPlan:
    """Resolve `controller` (M1–M4) on `scenario` (one of `SCENARIO_NAMES`) into a `RunPlan`.

    Parameters
    ----------
    config : Config
        The configuration (read here, and only here, for the run).
    controller, scenario : str
        Names as in `CONTROLLER_NAMES`, `SCENARIO_NAMES`.
    force_map : bool or str, default True
        Single-axis runs: True, the true table's force map along the axis (allocation and current
        limit mapped onto it, `plant.axis_force_map`); False, the design model θ·q̈ = u + f_d.
        Coupled runs: True or "table", Γ as pose tables (`tables.PoseTable`); "exact", the
        quadrature Γ itself at every evaluation (a check, ~10× slower).
    coupled : bool, optional
        Run on the coupled 6-DOF table; default: when the experiment needs it (the circle).
    table : SimulatedTable, optional
        The simulated table (Γ_model, Γ_true, mass properties); default `truth.default_table(config)`.

    Returns
    -------
    RunPlan
        Run it with `run_plan`.

    Raises
    ------
    MlrtInputError
        Unknown names, a `force_map` the plant does not take, or a run too large to hold in
        memory or to finish within `TIME_CEILING` (naming simulation.n_trials or circle_trials).

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, Sensors 22 (2022) 4270, Sect. 3 (Eq. 17–18) and Sect. 4.
    """
    spec = get_controller(controller)
    scen = get_scenario(scenario)
    coupled = scen.coupled if coupled is None else bool(coupled)
    if coupled:
        force_map = {True: "table"}.get(force_map, force_map)
        one_of("force_map", force_map, ("table", "exact"))
    elif not isinstance(force_map, bool):
        fail("force_map", "True or False for a single-axis run", force_map)
    if scen.coupled and not coupled:
        fail("coupled", f"True for {scen.name} (it moves x and y)", coupled)
    _check_run_size(config, scen, coupled)
    loop_config = _loop_config(config)
    table = default_table(loop_config) if table is None else table

    settings = LoopSettings.from_config(config)
    h = settings.sample_time
    n = samples_per_trial(config, scen)
    trials = scen.n_trials(config)
    total = n * trials
    t = np.arange(total) * h
    pose = reference(scen, t, config)
    rate = reference_rate(scen, 0.0, config) if config.simulation.start_on_reference else np.zeros(6)
    axes = AXES if coupled else (scen.axis,)
    rows = [AXES.index(a) for a in axes]
    rng_noise, rng_foam, rng_vibration = scenario_rngs(config, scen)
    noise = sensor_noise(config, total, rng_noise, axes).reshape(-1, total)
    held = held_disturbance(scen, t, config) + vibration_force(scen, total, config, rng_vibration)
    if config.simulation.periodic.active:
        # the trial-synchronous force (force-map error along the stroke) joins the held input
        held = held + periodic_force(scen, t, config)
    foam = (
        foam_random_force(total, config, rng_foam) if scen.disturbed_by("polyfoam") else np.zeros(total + 1)
    )
    complex_on, foam_on = disturbance_weights(scen)
    # the run's own controllers: their observers' numbers are the loop's input (the loop itself
    # is built from `loop_config`, with the same PID and the same observer structure)
    controllers = tuple(axis_controller(config, a) for a in axes)
    switches = {
        "dc_on": float(spec.dc),
        "complex_on": complex_on,
        "foam_on": foam_on,
        "sensor_latency": config.simulation.measurement.latency,
        OBSERVER_SIGNAL: observer_values(controllers)[:, None],
    }
    # a sampled table (a Monte-Carlo sample's) runs on the configuration's loops, its numbers an input
    sampled = table.force_maps is not None and force_map in (True, "table")
    if coupled:
        moving = scen.tracked_axes
        if sampled:
            step, trial_fn, backend = _coupled_sampled_loop(loop_config, settings, moving, n)
            info = {"force_map": coupled_table_info(loop_config, moving, table)}
            switches[TABLE_SIGNAL] = coupled_values(loop_config, moving, table)[:, None]
        else:
            step, trial_fn, backend, info = _coupled_loop(loop_config, settings, moving, force_map, table, n)
        switches.update(
            on_z=float(scen.axis == "z"),
            on_gamma=float(scen.axis == "gamma"),
            lateral_stiffness=np.array(config.simulation.lateral.matrix)[:, None],
        )
        model = "coupled-6dof"
    elif sampled:
        step, trial_fn, backend, info = _siso_sampled_loop(loop_config, settings, scen.axis, n)
        switches[TABLE_SIGNAL] = axis_values(loop_config, scen.axis, table)[:, None]
        model = "siso-force-map"
    else:
        step, trial_fn, backend, info = _siso_loop(loop_config, settings, scen.axis, force_map, table, n)
        model = "siso-force-map" if force_map else "siso-design-model"
    div = config.simulation.divergence
    return RunPlan(
        controller=spec,
        scenario=scen,
        model=model,
        axes=axes,
        sample_time=h,
        samples_per_trial=n,
        n_trials=trials,
        time=t,
        reference=pose[rows],
        held=held,
        foam=foam,
        noise=noise,
        switches=switches,
        step=step,
        trial_function=trial_fn,
        backend=backend,
        initial_state=initial_state(
            settings,
            controllers,
            pose[rows, 0],
            rate[rows],
            rest_input(config, axes),
            spec.dc,
        ),
        bounds=np.array([div.translation if a in ("x", "y", "z") else div.rotation for a in axes]),
        saturation_window=int(round(div.saturation_time * config.actuation.sample_rate)),
        learning=learning_law(config, axes, n, observer=spec.dc, table=table) if spec.ilc else None,
        info=info,
    )
