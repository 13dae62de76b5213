"""Run one controller on one experiment, or the publication's whole suite (32 runs).

A run is a sequence of trials (one reference period each). Each trial is one call of the
closed-loop step function mapped over the trial's samples (`casadi.Function.mapaccum`, the
CasADi virtual machine: no Python in the per-sample path); between trials the ILC update of
Eq. 18 runs on the stored trial (M3, M4) and the divergence bounds are checked.

Random elements (all from config.simulation.seed): the true table's force-map errors (one
draw per configuration), and per experiment the sensor noise and the foam's random force —
the same realisation for M1–M4, so the four controllers are compared on identical data.
"""

from __future__ import annotations

import functools
import math
import time as _time
from collections.abc import Callable

import numpy as np

from mlrt_design._codegen import compiled
from mlrt_design._validate import fail
from mlrt_design.config import Config
from mlrt_design.config.experiments import TRIAL_PERIODS
from mlrt_design.errors import SimulationDiverged
from mlrt_design.sim import metrics
from mlrt_design.sim._kernels import trial_function
from mlrt_design.sim.controllers import (
    CONTROLLER_NAMES,
    ControllerSpec,
    axis_controller,
    get_controller,
    ilc_next,
)
from mlrt_design.sim.plant import axis_force_map, sensor_noise
from mlrt_design.sim.results import PaperResult, SimulationResult
from mlrt_design.sim.scenarios import (
    SCENARIO_NAMES,
    Scenario,
    disturbance_weights,
    foam_random_force,
    get_scenario,
    held_disturbance,
    reference,
    reference_rate,
)
from mlrt_design.sim.siso import siso_initial_state, siso_step_function

__all__ = ["simulate", "run_paper", "run_paper_suite", "scenario_rngs", "samples_per_trial"]

_AXIS_INDEX = {"z": 2, "gamma": 5}


def samples_per_trial(config: Config, scenario: Scenario) -> int:
    """Samples of one trial (one reference period) at config.actuation.sample_rate."""
    return int(round(scenario.period * config.actuation.sample_rate))


def scenario_rngs(config: Config, scenario: Scenario) -> tuple[np.random.Generator, np.random.Generator]:
    """(noise, foam) generators of `scenario`, derived from config.simulation.seed."""
    ss = np.random.SeedSequence([config.simulation.seed, 2, SCENARIO_NAMES.index(scenario.name)])
    noise, foam = ss.spawn(2)
    return np.random.default_rng(noise), np.random.default_rng(foam)


@functools.lru_cache(maxsize=16)
def _siso_trial_function(config: Config, axis: str, n: int, use_force_map: bool):
    """The trial function of `axis` (every controller and scenario of it): step mapped over n samples."""
    ctrl = axis_controller(config, axis)
    fmap = axis_force_map(config, axis) if use_force_map else None
    step, layout = siso_step_function(config, axis, ctrl, fmap)
    trial = trial_function(step, n)
    if config.simulation.codegen:
        trial, backend = compiled(trial)
    else:
        backend = "vm"
    return trial, layout, backend


def trial_config(config: Config, period: float) -> Config:
    """`config` for the ILC of a `period`-s trial: the ILC operator takes N from the stored trial, and
    `period` must be one of config.experiments.TRIAL_PERIODS, the trial lengths the design check covers."""
    if not any(math.isclose(period, p, rel_tol=1e-12) for p in TRIAL_PERIODS.values()):
        fail("scenario.period", "one of config.experiments.TRIAL_PERIODS " + str(TRIAL_PERIODS), period)
    return config


def _bound(config: Config, unit: str) -> float:
    div = config.simulation.divergence
    return div.translation if unit == "m" else div.rotation


def _check_divergence(error: np.ndarray, t: np.ndarray, bound: float) -> float | None:
    """Time of the first sample whose |error| exceeds `bound` or is not finite; None if none."""
    bad = ~np.isfinite(error) | (np.abs(error) > bound)
    if not np.any(bad):
        return None
    return float(t[int(np.argmax(bad))])


def _check_saturation(limit_factor: np.ndarray, t: np.ndarray, history: np.ndarray, window: int):
    """(first time the current limit was active on more than a quarter of the last `window` samples,
    or None; the saturation flags of the last `window` samples, to carry into the next trial).

    An unstable loop on current-limited amplifiers settles into a limit cycle in which the limit
    is active on a large share of the samples (every second one for the Nyquist-frequency
    oscillation of too large an observer gain); a stable loop saturates only in short transients."""
    flags = np.concatenate([history, np.asarray(limit_factor) < 1.0 - 1e-12]).astype(float)
    csum = np.concatenate([[0.0], np.cumsum(flags)])
    end = np.arange(history.size, flags.size) + 1  # windows ending at each new sample
    counts = csum[end] - csum[np.maximum(end - window, 0)]
    mask = counts > 0.25 * window
    if np.any(mask):
        return float(t[int(np.argmax(mask))]), flags[-window:]
    return None, flags[-window:]


def _diverged(spec: ControllerSpec, scenario: Scenario, t_div: float, raise_on_divergence: bool, **kw):
    message = (
        f"{spec.name} {scenario.name}: diverged at t = {t_div:.3f} s "
        f"(tracking error beyond config.simulation.divergence, or the loop held at the current limit)"
    )
    if raise_on_divergence:
        raise SimulationDiverged(message, time=t_div)
    return SimulationResult(
        controller=spec.name,
        scenario=scenario.name,
        unit=scenario.unit,
        e_rms=None,
        e_max=None,
        trial_e_rms=tuple(kw.get("trial_e_rms", ())),
        e_max_all=None,
        sample_time=1.0,
        samples_per_trial=0,
        model=kw.get("model", ""),
        diverged_at=t_div,
    )


def _run_siso(
    config: Config, spec: ControllerSpec, scenario: Scenario, use_force_map: bool, raise_on_divergence: bool
) -> SimulationResult:
    fs = config.actuation.sample_rate
    h = 1.0 / fs
    n = samples_per_trial(config, scenario)
    trials = scenario.n_trials(config)
    total = n * trials
    t = np.arange(total) * h
    axis_row = _AXIS_INDEX[scenario.axis]
    ref = reference(scenario, t, config)[axis_row]
    rng_noise, rng_foam = scenario_rngs(config, scenario)
    noise = sensor_noise(config, total, rng_noise, (scenario.axis,))[0]
    held = held_disturbance(scenario, t, config)
    foam = (
        foam_random_force(total, config, rng_foam)
        if scenario.disturbance == "polyfoam"
        else np.zeros(total + 1)
    )
    trial_fn, _, backend = _siso_trial_function(config, scenario.axis, n, use_force_map)
    ctrl = axis_controller(config, scenario.axis)
    switches = np.array([[float(spec.dc)], *([w] for w in disturbance_weights(scenario))]) * np.ones(n)
    v0 = (
        float(reference_rate(scenario, 0.0, config)[axis_row])
        if config.simulation.start_on_reference
        else 0.0
    )
    x = siso_initial_state(config, scenario.axis, spec, ctrl, float(ref[0]), v0)
    bound = _bound(config, scenario.unit)
    model = "siso-force-map" if use_force_map else "siso-design-model"

    ilc_config = trial_config(config, scenario.period)
    outs = []
    max_sat = int(round(config.simulation.divergence.saturation_time * fs))
    sat_run = np.zeros(0)
    u_ilc = np.zeros(n)
    trial_rms = []
    for k in range(trials):
        sl = slice(k * n, (k + 1) * n)
        w = np.vstack(
            [
                ref[sl],
                u_ilc,
                t[sl],
                held[sl],
                foam[k * n : (k + 1) * n],
                foam[k * n + 1 : (k + 1) * n + 1],
                switches,
                noise[:, sl],
            ]
        )
        x_end, out = trial_fn(x, w)
        out = out.full()
        error = ref[sl] - out[0]
        t_div = _check_divergence(error, t[sl], bound)
        t_sat, sat_run = _check_saturation(out[5], t[sl], sat_run, max_sat)
        if t_div is None or (t_sat is not None and t_sat < t_div):
            t_div = t_sat
        if t_div is not None:
            return _diverged(spec, scenario, t_div, raise_on_divergence, trial_e_rms=trial_rms, model=model)
        trial_rms.append(metrics.rms(error))
        outs.append(out)
        x = x_end.full().ravel()
        if spec.ilc:
            u_ilc = ilc_next(u_ilc, ref[sl] - out[1], ilc_config)
    out = np.hstack(outs)
    error = ref - out[0]
    last = slice((trials - 1) * n, trials * n)
    after = metrics.window(t, 0.5, np.inf, h)
    return SimulationResult(
        controller=spec.name,
        scenario=scenario.name,
        unit=scenario.unit,
        e_rms=metrics.rms(error[last]),
        e_max=metrics.max_abs(error[last]),
        trial_e_rms=tuple(trial_rms),
        e_max_all=metrics.max_abs(error[after]),
        sample_time=h,
        samples_per_trial=n,
        model=model,
        limit_fraction=float(np.mean(out[5] < 1.0 - 1e-12)),
        time=t,
        reference=ref,
        position=out[0],
        measured=out[1],
        u_applied=out[3],
        error=error,
        info={"backend": backend},
    )


def simulate(
    config: Config,
    controller: str,
    scenario: str,
    *,
    force_map: bool = True,
    raise_on_divergence: bool = True,
) -> SimulationResult:
    """Run `controller` (M1–M4) on `scenario` (one of `SCENARIO_NAMES`) on the true table.

    force_map: SISO experiments only — True runs the axis with the true table's force map,
    allocation and current limit mapped onto it (`plant.axis_force_map`); False runs the design
    model θ·Ẍ = u + f_d itself (for comparisons with the frequency-domain analysis). The circle
    always runs the coupled 6-DOF model. Raises `SimulationDiverged` (message "diverged at
    t = … s") when the tracking error leaves config.simulation.divergence, unless
    `raise_on_divergence` is False (then the result carries `diverged_at`).
    """
    spec = get_controller(controller)
    scen = get_scenario(scenario)
    if scen.coupled:
        from mlrt_design.sim.coupled import run_coupled

        return run_coupled(config, spec, scen, raise_on_divergence=raise_on_divergence)
    return _run_siso(config, spec, scen, force_map, raise_on_divergence)


def run_paper(
    config: Config,
    *,
    progress: Callable[[int, int, str], None] | None = None,
    controllers: tuple[str, ...] = CONTROLLER_NAMES,
    scenarios: tuple[str, ...] = SCENARIO_NAMES,
) -> PaperResult:
    """All controller × scenario runs (default 4 × 8 = 32); diverged runs are recorded, not raised.

    progress(done, total, label) is called before each run and once at the end.
    """
    for c in controllers:
        get_controller(c)
    for s in scenarios:
        get_scenario(s)
    start = _time.perf_counter()
    jobs = [(c, s) for s in scenarios for c in controllers]
    runs = []
    for i, (c, s) in enumerate(jobs):
        if progress is not None:
            progress(i, len(jobs), f"{c} {s}")
        runs.append(simulate(config, c, s, raise_on_divergence=False))
    if progress is not None:
        progress(len(jobs), len(jobs), "done")
    return PaperResult(
        tuple(runs),
        _time.perf_counter() - start,
        config.digest(),
        step_interval=(config.simulation.step.start, config.simulation.step.end),
    )


#: the name the report and the issue use for `run_paper`
run_paper_suite = run_paper
