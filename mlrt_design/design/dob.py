"""Disturbance-observer analysis (Eq. 9–17): bandwidth, equivalent loop, rejection, noise, sampled stability.

The equivalent linear loop with the observer in place, broken at the plant input, is
L_eq = z^(−n)·[(C + O_y)·G + O_u] (see `loops.loop_gain`), with O_y, O_u the observer's
transfer functions from the measured position and from the applied input to u_d.

Every sampled loop here includes the measurement lag of the median filter in front of the
controller (`loops.measurement_lag`, 0.2 ms by default: G's output is q(t_k − τ)), as the
simulation and the hardware have it. It matters: the observer with a large σ leaves the loop a
pole near z = −1 (a 500 Hz mode) that a fifth of a sample of extra lag pushes outside the unit
circle; without it the PM-based σ limit looked unbounded while the simulation diverged.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass

import numpy as np

from mlrt_design._json import json_safe
from mlrt_design.config import Config
from mlrt_design.design import _tables
from mlrt_design.design._freq import ss_response
from mlrt_design.design.estimate_bandwidth import effective_bandwidth_hz, estimate_bandwidth_hz
from mlrt_design.design.hinf import hinf_norm, magnitude, peak_gain, sensitivity, sensitivity_norm
from mlrt_design.design.loops import (
    closed_loop,
    loop_gain,
    loop_parts,
    measurement_lag,
)
from mlrt_design.design.margins import LoopMargins, frequency_grid, loop_margins, phase_margin_fast
from mlrt_design.design.observer import observer_from_parameters
from mlrt_design.dynamics import axis_inertia

__all__ = [
    "DobAnalysis",
    "DobVariant",
    "SigmaSweep",
    "analyse_dob",
    "max_sigma",
    "sigma_sweep",
]

#: frequencies [Hz] at which the rejection is tabulated: the trajectories' 0.5 Hz, the complex
#: disturbance's 2 Hz, and 10 Hz
REJECTION_FREQUENCIES_HZ = (0.5, 2.0, 10.0)
#: upper end of the largest-σ search [rad/s]
SIGMA_SEARCH_MAX = 1e6


def _sigma_loop_factory(
    config: Config, axis: str, delay_samples: int, lowpass_hz: float | None, lag: float | None = None
):
    """σ ↦ (PM [deg], Ms, stable) of the sampled loop with the observer of gain σ (everything
    else as configured; lag None: the configured median's); memoised per σ, so searches and the
    sweep share their evaluations."""
    lag = measurement_lag(config) if lag is None else float(lag)
    base = loop_parts(config, axis, sampled=True, observer=True, delay_samples=delay_samples, lag=lag)
    lp = config.observer.lowpass_hz if lowpass_hz is None else lowpass_hz
    theta = float(axis_inertia(config, axis))
    vf = config.observer.velocity_filter_hz
    w = frequency_grid(base.dt, n=600)
    memo: dict[float, tuple[float, float, bool]] = {}

    def margins(sigma: float) -> tuple[float, float, bool]:
        key = float(sigma)
        if key not in memo:
            o = observer_from_parameters(theta, key, lp, vf, base.dt)
            memo[key] = _pm_ms(loop_gain(dataclasses.replace(base, observer=o)), w)
        return memo[key]

    return margins


@functools.lru_cache(maxsize=32)
def _sigma_margins(config: Config, axis: str, delay_samples: int, lowpass_hz: float, lag: float):
    return _sigma_loop_factory(config, axis, delay_samples, lowpass_hz, lag)


def _pm_ms(loop, w: np.ndarray) -> tuple[float, float, bool]:
    """(phase margin [deg], Ms, closed-loop stable) of a sampled loop gain; Ms the ∞-norm of S,
    certified to `hinf.RTOL` when the loop is stable, else the grid's peaks refined (`hinf`)."""
    resp = ss_response(loop, w)
    pm, stable = phase_margin_fast(loop, w, response=resp)
    s_mag = 1.0 / np.abs(1.0 + resp)
    if stable:
        return pm, sensitivity_norm(loop, w, s_mag).value, stable
    return pm, peak_gain(magnitude(sensitivity(loop)), w, values=s_mag).value, stable


def _stable(sys) -> bool:
    """Every pole of the sampled `sys` inside the unit circle."""
    return bool(np.all(np.abs(np.linalg.eigvals(sys.A)) < 1.0))


def _peak(sys, w: np.ndarray, values: np.ndarray, stable: bool, output: int = 0, input: int = 0) -> float:
    """Peak gain of one channel on the band `w` [rad/s]: `hinf.hinf_norm` (certified) when `sys`
    is stable, `hinf.peak_gain` (every grid maximum refined) when not."""
    if stable:
        return hinf_norm(sys, output, input, w=w, values=values).value
    return peak_gain(magnitude(sys, output, input), w, values=values).value


#: σ values [rad/s] of the largest-σ scan: 10^(k/2), 1 to 10⁶
SIGMA_GRID = 10.0 ** (np.arange(0, 13) / 2.0)
#: σ values [rad/s] of the sweep: 10^(k/4), 10 to 10⁵ (every other one shared with the scan)
SWEEP_GRID = 10.0 ** (np.arange(4, 21) / 4.0)


def max_sigma(
    config: Config,
    axis: str,
    *,
    delay_samples: int,
    min_phase_margin_deg: float | None = None,
    max_sensitivity: float | None = None,
    lowpass_hz: float | None = None,
    lag: float | None = None,
) -> float:
    """Largest σ for which the sampled loop with the observer is stable and keeps its margins.

    A scan of [1, 10⁶] rad/s in half-decade steps (``SIGMA_GRID``) finds the first failing σ;
    bisection in log σ between it and the previous, passing, step refines it to 0.5 %. The
    limit can be infinite: with the exact discretisation the observer gain
    σ_d = (1 − exp(−σT))/T saturates at 1/T (the deadbeat observer), so the loop tends to a
    limit as σ → ∞. Whether a closed-loop pole near z = −1 then leaves the unit circle depends
    on the delay and the lag: with the default 0.2 ms median lag and one sample of delay it
    does, near σ = 2400 rad/s.

    Parameters
    ----------
    config : Config
        The configuration (controller settings, θ, sample rate, delay, median filter).
    axis : {"x", "y", "z", "alpha", "beta", "gamma"}
        The axis.
    delay_samples : int
        Computation delay [samples].
    min_phase_margin_deg : float, optional
        Keep PM ≥ this [deg]; not checked if None.
    max_sensitivity : float, optional
        Keep Ms ≤ this [-]; not checked if None.
    lowpass_hz : float, optional
        Low-pass on D̂ [Hz]; ``config.observer.lowpass_hz`` if None.
    lag : float, optional
        Measurement lag [s]; None: the configured median filter's (`measurement_lag`); 0: the
        position at the sample instant.

    Returns
    -------
    sigma : float
        [rad/s]; 0 if σ = 1 rad/s already fails, inf if no σ up to 10⁶ rad/s does.
    """
    lp = config.observer.lowpass_hz if lowpass_hz is None else float(lowpass_hz)
    lag = measurement_lag(config) if lag is None else float(lag)
    margins = _sigma_margins(config, axis, int(delay_samples), lp, lag)

    def ok(log_sigma: float) -> bool:
        pm, ms, stable = margins(float(np.exp(log_sigma)))
        if not stable:
            return False
        if min_phase_margin_deg is not None and pm < min_phase_margin_deg:
            return False
        return max_sensitivity is None or ms <= max_sensitivity

    # scan upwards (the margins need not vary monotonically with σ), then bisect the first failure
    grid = np.log(SIGMA_GRID)
    if not ok(grid[0]):
        return 0.0
    fails = [g for g in grid[1:] if not ok(g)]
    if not fails:
        return float("inf")
    hi = fails[0]
    lo = hi - (grid[1] - grid[0])
    while hi - lo > 0.005:
        mid = 0.5 * (lo + hi)
        if ok(mid):
            lo = mid
        else:
            hi = mid
    return float(np.exp(lo))


@dataclass(frozen=True)
class SigmaSweep:
    """Sampled-loop margins with the observer against σ (configured low-pass), at the configured
    delay and one sample more: σ [rad/s], PM [deg], Ms [-], closed-loop stable."""

    sigma: np.ndarray
    """observer gains σ [rad/s]"""
    phase_margin_deg: np.ndarray
    """phase margin per σ, configured delay [deg]"""
    sensitivity_peak: np.ndarray
    """Ms per σ, configured delay [-]"""
    stable: np.ndarray
    """closed loop stable per σ, configured delay"""
    phase_margin_deg_delay_1: np.ndarray
    """phase margin per σ, one sample more of delay [deg]"""
    sensitivity_peak_delay_1: np.ndarray
    """Ms per σ, one sample more of delay [-]"""
    stable_delay_1: np.ndarray
    """closed loop stable per σ, one sample more of delay"""

    def to_dict(self) -> dict:
        return json_safe({k: getattr(self, k).tolist() for k in self.__dataclass_fields__})

    def _repr_html_(self) -> str:
        return _tables.sweep_html(self)

    def to_pandas(self):
        """One row per σ [rad/s] (index): PM [deg], Ms [-] and stability at the configured delay
        and with one sample more (columns ``*_delay_1``), as a pandas DataFrame (needs pandas)."""
        return _tables.records_frame(_tables.sweep_records(self), index="sigma")


def sigma_sweep(config: Config, axis: str, sigmas=None) -> SigmaSweep:
    """Sampled-loop margins with the observer against σ, at the configured delay and one more.

    Parameters
    ----------
    config : Config
        The configuration (controller settings, θ, sample rate, delay, median filter).
    axis : {"x", "y", "z", "alpha", "beta", "gamma"}
        The axis.
    sigmas : array_like, optional
        Observer gains [rad/s]; default 17 values 10^(k/4), 10 to 10⁵ rad/s.

    Returns
    -------
    sweep : SigmaSweep
        Phase margin [deg], sensitivity peak Ms [-] and closed-loop stability per σ.

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, "Development of Magnetically Levitated Rotary Table for
       Repetitive Trajectory Tracking", Sensors 22 (2022) 4270, Sect. 3, Eq. 9–17.
    """
    sig = SWEEP_GRID if sigmas is None else np.asarray(sigmas, dtype=float)
    delay = config.actuation.computation_delay_samples
    out = []
    for d in (delay, delay + 1):
        margins = _sigma_margins(config, axis, d, float(config.observer.lowpass_hz), measurement_lag(config))
        out.append(np.array([margins(x) for x in sig]))
    (a, b) = out
    return SigmaSweep(sig, a[:, 0], a[:, 1], a[:, 2].astype(bool), b[:, 0], b[:, 1], b[:, 2].astype(bool))


@dataclass(frozen=True)
class DobVariant:
    """The observer analysed with one low-pass setting (lowpass_hz = 0: none)."""

    lowpass_hz: float
    """cut-off of the low-pass on D̂ [Hz]; 0: none"""
    bandwidth_hz: float
    """−3 dB bandwidth of the estimate for an exact velocity: σ/2π (with the low-pass, of
    σ/(s + σ)·ω_l/(s + ω_l)) [Hz]"""
    effective_bandwidth_hz: float
    """−3 dB bandwidth D → D̂ with the velocity filter, sampled (`effective_bandwidth_hz`) [Hz]"""
    effective_bandwidth_continuous_hz: float
    """the same for the continuous transfer function [Hz]"""
    sampled: LoopMargins
    """margins of the sampled loop with the observer, configured delay"""
    sampled_one_delay: LoopMargins
    """the same with one sample more of delay"""
    rejection_ratio: tuple[float, ...]
    """|T_dy| with the observer / PID alone at REJECTION_FREQUENCIES_HZ (0.5, 2, 10 Hz), sampled [-]"""
    noise_to_input_peak: float
    """max |T_nu| (sensor noise → command) with the observer, sampled [N/m or N·m/rad]"""
    noise_to_input_peak_hz: float
    """frequency of that peak [Hz]"""
    max_sigma: float
    """largest σ keeping the observer's phase-margin limit at the configured delay [rad/s]; inf: any"""
    max_sigma_one_delay: float
    """the same with one sample more of delay [rad/s]"""
    max_sigma_ms: float
    """largest σ keeping Ms ≤ observer.max_sensitivity at the configured delay [rad/s]"""
    max_sigma_ms_one_delay: float
    """the same with one sample more of delay [rad/s]"""

    def to_dict(self) -> dict:
        return json_safe(
            {
                "lowpass_hz": self.lowpass_hz,
                "bandwidth_hz": self.bandwidth_hz,
                "effective_bandwidth_hz": self.effective_bandwidth_hz,
                "effective_bandwidth_continuous_hz": self.effective_bandwidth_continuous_hz,
                "sampled": self.sampled.to_dict(),
                "sampled_delay_1": self.sampled_one_delay.to_dict(),
                "rejection_ratio": dict(
                    zip([f"{f:g}_hz" for f in REJECTION_FREQUENCIES_HZ], self.rejection_ratio, strict=True)
                ),
                "noise_to_input_peak": self.noise_to_input_peak,
                "noise_to_input_peak_hz": self.noise_to_input_peak_hz,
                "max_sigma": self.max_sigma,
                "max_sigma_delay_1": self.max_sigma_one_delay,
                "max_sigma_ms": self.max_sigma_ms,
                "max_sigma_ms_delay_1": self.max_sigma_ms_one_delay,
                "max_sigma_searched_up_to": SIGMA_SEARCH_MAX,
            }
        )


@dataclass(frozen=True)
class DobAnalysis:
    """Observer analysis of one axis (frequencies [Hz], gains in SI)."""

    axis: str
    """the axis (x, y, z, alpha, beta, gamma)"""
    sigma: float
    """observer gain σ [rad/s]"""
    velocity_filter_hz: float
    """bandwidth of the velocity estimate x̂2 [Hz]"""
    min_phase_margin_deg: float
    """phase margin the sampled loop with the observer must keep [deg]"""
    max_sensitivity: float
    """sensitivity peak it must keep [-]"""
    continuous: LoopMargins
    """margins of the continuous loop with the observer"""
    configured: DobVariant
    """the observer as configured (its low-pass setting)"""
    lowpass_study: DobVariant
    """the observer with the study low-pass (observer.lowpass_study_hz) when none is configured"""
    frequencies_hz: np.ndarray
    """frequency grid of the responses [Hz]"""
    rejection_pid: np.ndarray
    """|T_dy| (disturbance → position), PID alone, sampled [m/N or rad/(N·m)]"""
    rejection_dob: np.ndarray
    """|T_dy| with the observer, sampled [m/N or rad/(N·m)]"""
    noise_pid: np.ndarray
    """|T_nu| (sensor noise → command), PID alone, sampled [N/m or N·m/rad]"""
    noise_dob: np.ndarray
    """|T_nu| with the observer, sampled [N/m or N·m/rad]"""
    improvement_below_hz: float
    """the observer rejects disturbances better than the PID alone below this [Hz]"""
    sweep: SigmaSweep
    """the sampled margins against σ"""
    noise_to_input_pid_peak: float = float("nan")
    """max |T_nu| with the PID alone, sampled, the ∞-norm (`hinf.hinf_norm`) [N/m or N·m/rad]"""

    @property
    def bandwidth_hz(self) -> float:
        """−3 dB bandwidth of the configured observer's estimate [Hz]."""
        return self.configured.bandwidth_hz

    @property
    def effective_bandwidth_hz(self) -> float:
        """−3 dB bandwidth D → D̂ of the configured observer with its velocity filter, sampled [Hz]."""
        return self.configured.effective_bandwidth_hz

    @property
    def sampled_stable(self) -> bool:
        """The sampled loop with the configured observer is stable."""
        return self.configured.sampled.stable

    def to_dict(self) -> dict:
        return json_safe(
            {
                "sigma": self.sigma,
                "velocity_filter_hz": self.velocity_filter_hz,
                "bandwidth_hz": self.bandwidth_hz,
                "effective_bandwidth_hz": self.configured.effective_bandwidth_hz,
                "effective_bandwidth_continuous_hz": self.configured.effective_bandwidth_continuous_hz,
                "continuous": self.continuous.to_dict(),
                "sampled": {**self.configured.sampled.to_dict()},
                "sampled_delay_1": self.configured.sampled_one_delay.to_dict(),
                "rejection_ratio": self.configured.to_dict()["rejection_ratio"],
                "improvement_below_hz": self.improvement_below_hz,
                "noise_to_input_peak": self.configured.noise_to_input_peak,
                "noise_to_input_peak_hz": self.configured.noise_to_input_peak_hz,
                "noise_to_input_pid_peak": self.noise_to_input_pid_peak,
                "min_phase_margin_deg": self.min_phase_margin_deg,
                "max_sigma": self.configured.max_sigma,
                "max_sigma_delay_1": self.configured.max_sigma_one_delay,
                "max_sensitivity": self.max_sensitivity,
                "max_sigma_ms": self.configured.max_sigma_ms,
                "max_sigma_ms_delay_1": self.configured.max_sigma_ms_one_delay,
                "sigma_sweep": self.sweep.to_dict(),
                "lowpass": self.configured.to_dict() if self.configured.lowpass_hz > 0 else None,
                "lowpass_study": self.lowpass_study.to_dict(),
            }
        )

    def plot(self, kind: str = "rejection", fig=None):
        """A Figure: kind "rejection" (disturbance→position and noise→input gains, PID alone and
        with the DOB) or "sigma" (sampled PM and Ms against σ)."""
        from mlrt_design.plotting.design import plot_dob, plot_sigma_sweep

        if kind == "sigma":
            return plot_sigma_sweep(self, fig=fig)
        if kind != "rejection":
            from mlrt_design.errors import MlrtInputError

            raise MlrtInputError(f"`kind` must be rejection or sigma; got {kind!r}")
        return plot_dob(self, fig=fig)

    def _repr_html_(self) -> str:
        return _tables.dob_html(self, REJECTION_FREQUENCIES_HZ)

    def to_pandas(self):
        """The sampled responses on `frequencies_hz` [Hz] (index): disturbance → position |T_dy|
        and noise → input |T_nu|, PID alone and with the observer, as a pandas DataFrame (needs
        pandas); the σ sweep is `sweep.to_pandas()`."""
        return _tables.dob_frame(self)


def _variant(config: Config, axis: str, lowpass_hz: float, w_table: np.ndarray) -> DobVariant:
    obs = config.observer
    delay = config.actuation.computation_delay_samples
    pm_min, ms_max = obs.min_phase_margin_deg, obs.max_sensitivity
    pid_only = loop_parts(config, axis, sampled=True, observer=False, lag=measurement_lag(config))
    o = observer_from_parameters(
        float(axis_inertia(config, axis)), obs.sigma, lowpass_hz, obs.velocity_filter_hz, pid_only.dt
    )
    parts = dataclasses.replace(pid_only, observer=o)
    parts_1 = dataclasses.replace(parts, delay=delay + 1)
    cl, cl_pid = closed_loop(parts), closed_loop(pid_only)
    t_dy = np.abs(ss_response(cl, w_table, output=0, input=1))
    t_dy_pid = np.abs(ss_response(cl_pid, w_table, output=0, input=1))
    w = frequency_grid(parts.dt)
    t_nu = np.abs(ss_response(cl, w, output=1, input=2))
    nu = (
        hinf_norm(cl, 1, 2, w=w, values=t_nu)
        if _stable(cl)
        else peak_gain(magnitude(cl, 1, 2), w, values=t_nu)
    )
    return DobVariant(
        lowpass_hz=float(lowpass_hz),
        bandwidth_hz=float(estimate_bandwidth_hz(obs.sigma, lowpass_hz)),
        effective_bandwidth_hz=effective_bandwidth_hz(config, axis, lowpass_hz=lowpass_hz),
        effective_bandwidth_continuous_hz=effective_bandwidth_hz(
            config, axis, lowpass_hz=lowpass_hz, sampled=False
        ),
        sampled=loop_margins(loop_gain(parts)),
        sampled_one_delay=loop_margins(loop_gain(parts_1)),
        rejection_ratio=tuple(float(x) for x in t_dy / t_dy_pid),
        noise_to_input_peak=nu.value,
        noise_to_input_peak_hz=nu.hz,
        max_sigma=max_sigma(
            config, axis, delay_samples=delay, min_phase_margin_deg=pm_min, lowpass_hz=lowpass_hz
        ),
        max_sigma_one_delay=max_sigma(
            config, axis, delay_samples=delay + 1, min_phase_margin_deg=pm_min, lowpass_hz=lowpass_hz
        ),
        max_sigma_ms=max_sigma(
            config, axis, delay_samples=delay, max_sensitivity=ms_max, lowpass_hz=lowpass_hz
        ),
        max_sigma_ms_one_delay=max_sigma(
            config, axis, delay_samples=delay + 1, max_sensitivity=ms_max, lowpass_hz=lowpass_hz
        ),
    )


def analyse_dob(config: Config, axis: str) -> DobAnalysis:
    """The observer analysis of one axis: bandwidth, margins, σ limits, rejection and noise.

    Sampled at ``config.actuation.sample_rate``; every sampled loop includes the median
    filter's lag (`measurement_lag`). The ``sampled_one_delay`` results add one sample to the
    configured computation delay (with the default 0 it is the one-sample-delay case).

    Parameters
    ----------
    config : Config
        The configuration (controller settings, θ, sample rate, delay, median filter).
    axis : {"x", "y", "z", "alpha", "beta", "gamma"}
        The axis.

    Returns
    -------
    analysis : DobAnalysis
        Frequencies [Hz], σ [rad/s], disturbance → position gains [m/N or rad/(N·m)],
        noise → input gains [N/m or N·m/rad].

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, "Development of Magnetically Levitated Rotary Table for
       Repetitive Trajectory Tracking", Sensors 22 (2022) 4270, Sect. 3, Eq. 9–17.
    """
    obs = config.observer
    w_table = 2 * np.pi * np.asarray(REJECTION_FREQUENCIES_HZ)
    configured = _variant(config, axis, obs.lowpass_hz, w_table)
    study_hz = obs.lowpass_hz if obs.lowpass_hz > 0 else obs.lowpass_study_hz
    study = configured if study_hz == obs.lowpass_hz else _variant(config, axis, study_hz, w_table)
    lag = measurement_lag(config)
    parts = loop_parts(config, axis, sampled=True, observer=True, lag=lag)
    pid_only = loop_parts(config, axis, sampled=True, observer=False, lag=lag)
    w = frequency_grid(parts.dt, n=400)
    cl, cl_pid = closed_loop(parts), closed_loop(pid_only)
    rej = np.abs(ss_response(cl, w, output=0, input=1))
    rej_pid = np.abs(ss_response(cl_pid, w, output=0, input=1))
    worse = np.nonzero(rej >= rej_pid)[0]
    improvement = float(w[worse[0]] / (2 * np.pi)) if worse.size else float(w[-1] / (2 * np.pi))
    return DobAnalysis(
        axis=axis,
        sigma=float(obs.sigma),
        velocity_filter_hz=float(obs.velocity_filter_hz),
        min_phase_margin_deg=float(obs.min_phase_margin_deg),
        max_sensitivity=float(obs.max_sensitivity),
        continuous=loop_margins(loop_gain(loop_parts(config, axis, sampled=False, observer=True))),
        configured=configured,
        lowpass_study=study,
        frequencies_hz=w / (2 * np.pi),
        rejection_pid=rej_pid,
        rejection_dob=rej,
        noise_pid=np.abs(ss_response(cl_pid, w, output=1, input=2)),
        noise_dob=np.abs(ss_response(cl, w, output=1, input=2)),
        improvement_below_hz=improvement,
        sweep=sigma_sweep(config, axis),
        noise_to_input_pid_peak=_peak(cl_pid, w, np.abs(ss_response(cl_pid, w, 1, 2)), _stable(cl_pid), 1, 2),
    )
