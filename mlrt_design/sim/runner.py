"""Run a plan, one controller on one experiment, or the publication's whole suite (32 runs).

A run is a sequence of trials (one reference period each). Each trial is one call of the plan's
trial function (the closed-loop step mapped over the trial's samples with
`casadi.Function.mapaccum`: no Python in the per-sample path); between trials the divergence
bounds are checked and the plan's learning law (Eq. 18 for M3, M4) computes the next ILC input
from the stored trial. `run_plan` is the one trial loop for every plan (single axis, design model,
coupled 6-DOF); `simulate` is `run_plan(build_plan(...))`.
"""

from __future__ import annotations

import dataclasses
import time as _time
from collections.abc import Callable

import numpy as np

from mlrt_design._validate import one_of
from mlrt_design.config import Config
from mlrt_design.config.dataset import dataset_assumptions_text, dataset_config
from mlrt_design.config.experiments import experiment_names, window_groups
from mlrt_design.errors import MlrtInputError, SimulationDiverged
from mlrt_design.sim._kernels import NumpyCall
from mlrt_design.sim.controllers import CONTROLLER_NAMES, get_controller
from mlrt_design.sim.metrics import max_abs, rms, window
from mlrt_design.sim.plan import RunPlan, build_plan
from mlrt_design.sim.results import INDEX_SIGNALS, PaperResult, SimulationResult
from mlrt_design.sim.scenarios import get_scenario

__all__ = ["simulate", "run_plan", "run_paper", "run_paper_suite", "divergence_message"]

#: a sample counts as at the current limit when the scale s of the limit is below 1 by more than this
_LIMIT_TOL = 1e-12


def divergence_message(controller: str, scenario: str, time: float, reason: str) -> str:
    """The one message of a diverged run (raised or returned): "… diverged at t = … s (reason)"."""
    return f"{controller} {scenario}: diverged at t = {time:.3f} s ({reason})"


def _first_divergence(scaled_error: np.ndarray, t: np.ndarray) -> float | None:
    """Time of the first sample whose error, in units of its bound, exceeds 1 or is not finite."""
    bad = ~np.isfinite(scaled_error) | (scaled_error > 1.0)
    if not np.any(bad):
        return None
    return float(t[int(np.argmax(bad))])


def _check_saturation(limit_factor: np.ndarray, t: np.ndarray, history: np.ndarray, window: int):
    """(first time the current limit was active on more than a quarter of the last `window` samples,
    or None; the saturation flags of the last `window` samples, to carry into the next trial).

    An unstable loop on current-limited amplifiers settles into a limit cycle in which the limit
    is active on a large share of the samples (every second one for the Nyquist-frequency
    oscillation of too large an observer gain); a stable loop saturates only in short transients."""
    flags = np.concatenate([history, np.asarray(limit_factor) < 1.0 - _LIMIT_TOL]).astype(float)
    csum = np.concatenate([[0.0], np.cumsum(flags)])
    end = np.arange(history.size, flags.size) + 1  # windows ending at each new sample
    counts = csum[end] - csum[np.maximum(end - window, 0)]
    mask = counts > 0.25 * window
    if np.any(mask):
        return float(t[int(np.argmax(mask))]), flags[-window:]
    return None, flags[-window:]


def run_plan(
    plan: RunPlan, *, raise_on_divergence: bool = True, index_signal: str = "position"
) -> SimulationResult:
    """Run `plan` trial by trial (see the module docstring).

    Parameters
    ----------
    plan : RunPlan
        From `build_plan`.
    raise_on_divergence : bool, default True
        Raise `SimulationDiverged` when the tracking error leaves the plan's bounds
        (config.simulation.divergence) or the loop is held at the current limit; False returns a
        result with `diverged_at` [s] and the same message in ``info["divergence"]``.
    index_signal : {"position", "sensor"}, default "position"
        The signal the indices (e_rms, e_max, trial_e_rms, e_max_all, error) are taken from: the
        true position, or the median-filtered sensor measurement the controller saw, which is what
        a real table's logger records (config.dataset.index_signal). Divergence is always judged
        on the true position.

    Returns
    -------
    SimulationResult
        Indices over the last trial, the per-trial e_RMS and the time series.
    """
    one_of("index_signal", index_signal, INDEX_SIGNALS)
    indexed = "position" if index_signal == "position" else "measured"
    n, trials = plan.samples_per_trial, plan.n_trials
    t, ref = plan.time, plan.reference
    signals, outputs = plan.step.signals, plan.step.outputs
    x = plan.initial_state
    u_ilc = np.zeros((len(plan.axes), n))
    sat_run = np.zeros(0)
    outs, trial_rms = [], []
    trial = NumpyCall(plan.trial_function)
    for k in range(trials):
        sl = slice(k * n, (k + 1) * n)
        x_end, out = trial(x, signals.pack(plan.trial_signals(k, u_ilc), n))
        out = outputs.unpack(out)
        t_div = _first_divergence(
            np.max(np.abs(ref[:, sl] - out["position"]) / plan.bounds[:, None], axis=0), t[sl]
        )
        reason = "tracking error beyond config.simulation.divergence"
        t_sat, sat_run = _check_saturation(out["limit_factor"][0], t[sl], sat_run, plan.saturation_window)
        if t_sat is not None and (t_div is None or t_sat < t_div):
            t_div = t_sat
            reason = "current limit active on over a quarter of config.simulation.divergence.saturation_time"
        if t_div is not None:
            return _diverged(plan, t_div, reason, trial_rms, raise_on_divergence, index_signal)
        trial_rms.append(rms(plan.tracking_error(ref[:, sl], out[indexed])))
        outs.append(out)
        x = x_end.ravel()
        if plan.learning is not None:
            e = ref[:, sl] - out["measured"]
            if getattr(plan.learning, "uses_command", False):
                u_ilc = plan.learning.update(u_ilc, e, command=out["u_net"])
            else:
                u_ilc = plan.learning.update(u_ilc, e)
            u_ilc = np.asarray(u_ilc, dtype=float)
            if u_ilc.shape != (len(plan.axes), n):
                raise MlrtInputError(
                    f"`learning.update` must return the next ILC input of shape {(len(plan.axes), n)}; "
                    f"got shape {u_ilc.shape}"
                )
    series = {name: np.hstack([o[name] for o in outs]) for name in outputs.names}
    error = plan.tracking_error(ref, series[indexed])
    h = plan.sample_time
    last = slice((trials - 1) * n, trials * n)
    after = window(t, plan.scenario.settle, np.inf, h)  # empty for a run of one 0.4 s circle trial
    info = {}
    if "currents" in series:
        info["max_current"] = float(np.max(np.abs(series["currents"])))
    info["backend"] = plan.backend
    info.update(plan.info)
    return SimulationResult(
        controller=plan.controller.name,
        scenario=plan.scenario.name,
        unit=plan.scenario.unit,
        e_rms=rms(error[last]),
        e_max=max_abs(error[last]),
        trial_e_rms=tuple(trial_rms),
        e_max_all=max_abs(error[after]) if np.any(after) else None,
        sample_time=h,
        samples_per_trial=n,
        model=plan.model,
        limit_fraction=float(np.mean(series["limit_factor"][0] < 1.0 - _LIMIT_TOL)),
        time=t,
        reference=plan.shown(ref),
        position=plan.shown(series["position"]),
        measured=plan.shown(series["measured"]),
        u_applied=plan.shown(series["u_applied"]),
        error=error,
        info=info,
        index_signal=index_signal,
    )


def _diverged(
    plan: RunPlan, t_div: float, reason: str, trial_rms: list, raise_on_divergence: bool, index_signal: str
):
    message = divergence_message(plan.controller.name, plan.scenario.name, t_div, f"{plan.model}: {reason}")
    if raise_on_divergence:
        raise SimulationDiverged(message, time=t_div)
    return SimulationResult(
        controller=plan.controller.name,
        scenario=plan.scenario.name,
        unit=plan.scenario.unit,
        e_rms=None,
        e_max=None,
        trial_e_rms=tuple(trial_rms),
        e_max_all=None,
        sample_time=plan.sample_time,
        samples_per_trial=plan.samples_per_trial,
        model=plan.model,
        diverged_at=t_div,
        info={"divergence": message},
        index_signal=index_signal,
    )


def simulate(
    config: Config,
    controller: str,
    scenario: str,
    *,
    force_map: bool = True,
    raise_on_divergence: bool = True,
    as_measured: bool = False,
) -> SimulationResult:
    """Run `controller` (M1–M4) on `scenario` (a registered experiment, `config.experiments`) on the simulated table.

    Parameters
    ----------
    config : Config
        The configuration.
    controller, scenario : str
        Names as in `CONTROLLER_NAMES`, `SCENARIO_NAMES`.
    force_map : bool, default True
        Single-axis experiments: True runs the axis with the true table's force map, allocation and
        current limit mapped onto it (`plant.axis_force_map`); False runs the design model
        θ·Ẍ = u + f_d itself (for comparisons with the frequency-domain analysis). The circle always
        runs the coupled 6-DOF model.
    raise_on_divergence : bool, default True
        Raise `SimulationDiverged` (message "… diverged at t = … s (…)") when the tracking error
        leaves config.simulation.divergence; False returns the result with `diverged_at`.
    as_measured : bool, default False
        Run as the data set of `config.dataset` was taken, so that the indices are comparable with
        measured ones and with `mlrt-design calibrate`'s: the data set's controller assumptions in
        place (`config.dataset`: the D̂ filter of the experiment's axis, the learning-gain scale) and the indices taken from
        `config.dataset.index_signal` (the sensor signal by default). False: the configured
        controller, indices of the true position (`SimulationResult.basis` says which).

    Returns
    -------
    SimulationResult

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, Sensors 22 (2022) 4270, Sect. 3 (Eq. 17–18) and Sect. 4.
    """
    coupled = get_scenario(scenario).coupled
    signal = "position"
    run_config = config
    if as_measured:
        run_config, signal = dataset_config(config, get_scenario(scenario).axis), config.dataset.index_signal
    plan = build_plan(run_config, controller, scenario, force_map="table" if coupled else force_map)
    result = run_plan(plan, raise_on_divergence=raise_on_divergence, index_signal=signal)
    if as_measured:
        result = dataclasses.replace(result, dataset=dataset_assumptions_text(config))
    return result


def run_paper(
    config: Config,
    *,
    progress: Callable[[int, int, str], None] | None = None,
    controllers: tuple[str, ...] = CONTROLLER_NAMES,
    scenarios: tuple[str, ...] | None = None,
    as_measured: bool = False,
) -> PaperResult:
    """All controller × scenario runs (default 4 × 8 = 32); diverged runs are recorded, not raised.

    scenarios: default every registered experiment (`config.experiments.experiment_names`).

    progress(done, total, label) is called before each run and once at the end. `as_measured`:
    every run as `simulate(..., as_measured=True)` (the [dataset] assumptions applied, indices of
    config.dataset.index_signal).
    """
    for c in controllers:
        get_controller(c)
    scenarios = experiment_names() if scenarios is None else tuple(scenarios)
    for s in scenarios:
        get_scenario(s)
    start = _time.perf_counter()
    jobs = [(c, s) for s in scenarios for c in controllers]
    runs = []
    for i, (c, s) in enumerate(jobs):
        if progress is not None:
            progress(i, len(jobs), f"{c} {s}")
        runs.append(simulate(config, c, s, raise_on_divergence=False, as_measured=as_measured))
    if progress is not None:
        progress(len(jobs), len(jobs), "done")
    return PaperResult(
        tuple(runs),
        _time.perf_counter() - start,
        config.digest(),
        step_interval=(config.simulation.step.start, config.simulation.step.end),
        index_signal=config.dataset.index_signal if as_measured else "position",
        dataset=dataset_assumptions_text(config) if as_measured else "",
        windows=window_groups(config, scenarios),
    )


#: the name the report uses for `run_paper`
run_paper_suite = run_paper
