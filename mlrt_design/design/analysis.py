"""Per-axis design results: PID loop margins, ILC convergence, and the axis design that holds them."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mlrt_design._json import json_safe
from mlrt_design.config import Config
from mlrt_design.config.experiments import experiments, trial_periods
from mlrt_design.design import _tables
from mlrt_design.design._freq import ss_response
from mlrt_design.design.convergence import (
    IlcNorm,
    convergence_norm,
    ilc_error_ratio,
    lifted_norm,
)
from mlrt_design.design.dob import DobAnalysis, analyse_dob
from mlrt_design.design.ilc import trial_lengths
from mlrt_design.design.laws import carried_figures, get_law
from mlrt_design.design.loops import closed_loop, loop_gain, loop_parts
from mlrt_design.design.margins import LoopMargins, frequency_grid, loop_margins, step_overshoot
from mlrt_design.design.pid import DISCRETIZATIONS, PidGains, axis_pid, discrete_pid
from mlrt_design.dynamics import axis_inertia

__all__ = [
    "PREDICTED_TRIALS",
    "PidAnalysis",
    "IlcAnalysis",
    "IlcNorm",
    "LiftedNorm",
    "AxisDesign",
    "analyse_pid",
    "analyse_ilc",
    "design_axis",
    "rescaled_design",
]


#: Horizon of the design check's predicted learning curve e_k/e_0, k = 0 … PREDICTED_TRIALS − 1:
#: the default run of the experiments (12 trials of 2 s, 24 s). A fixed horizon of the design's
#: own, so that the design check is the same whatever length of simulation is configured
#: (config.simulation.n_trials sets how long the time-domain runs are; the report compares those
#: runs with the prediction over their own trials, mlrt_design.report.convergence).
PREDICTED_TRIALS = 12


@dataclass(frozen=True)
class PidAnalysis:
    """The PID loop of one axis: gains, continuous and sampled margins, step overshoot."""

    axis: str
    """the axis (x, y, z, alpha, beta, gamma)"""
    gains: PidGains
    """the tuned gains (SI: N/m or N·m/rad and their integral and derivative forms)"""
    tuned_for: str
    """the loop that meets the targets exactly: ``"continuous"`` or ``"sampled"``"""
    discretization: str
    """the controller's discretisation method (config.pid.discretization)"""
    delay_samples: int
    """computation delay of the sampled loop [samples]"""
    continuous: LoopMargins
    """margins of the continuous loop"""
    sampled: LoopMargins
    """margins of the sampled loop, configured delay"""
    sampled_one_delay: LoopMargins
    """margins of the sampled loop with one sample more of delay"""
    overshoot_pct: float
    """unit-step overshoot of the continuous closed loop [%]"""
    sampled_overshoot_pct: float
    """unit-step overshoot of the sampled closed loop [%]"""
    frequencies_hz: np.ndarray
    """frequency grid of the responses [Hz]"""
    loop_continuous: np.ndarray
    """L(jω) on frequencies_hz, complex [-]"""
    loop_sampled: np.ndarray
    """L(e^(jωT)) on frequencies_hz, complex [-] (NaN above the Nyquist frequency)"""
    by_method: dict[str, LoopMargins]
    """sampled margins, the same gains discretised by each method"""
    by_method_overshoot_pct: dict[str, float]
    """sampled step overshoot per method [%]"""
    loop_by_method: dict[str, np.ndarray]
    """L(e^(jωT)) per method on frequencies_hz [-] (NaN above the Nyquist frequency)"""

    @property
    def tuned(self) -> LoopMargins:
        """The loop that was tuned to meet the targets (config.pid.tune_for)."""
        return self.sampled if self.tuned_for == "sampled" else self.continuous

    def method_table(self) -> list[dict]:
        """One row per discretisation method (the same gains, configured delay): sampled crossover
        [Hz], PM [deg], upper/lower GM [dB], Ms, Mt, delay margin [s], step overshoot [%]; the
        continuous loop first for reference."""
        rows = []
        for name, m, os_ in (
            ("continuous", self.continuous, self.overshoot_pct),
            *((k, self.by_method[k], self.by_method_overshoot_pct[k]) for k in self.by_method),
        ):
            rows.append(
                {
                    "method": name,
                    "crossover_hz": m.crossover_hz,
                    "phase_margin_deg": m.phase_margin_deg,
                    "gain_margin_upper_db": m.gain_margin_upper_db,
                    "gain_margin_lower_db": m.gain_margin_lower_db,
                    "sensitivity_peak": m.sensitivity_peak,
                    "complementary_peak": m.complementary_peak,
                    "delay_margin_s": m.delay_margin_s,
                    "overshoot_pct": os_,
                    "stable": m.stable,
                }
            )
        return rows

    def to_dict(self) -> dict:
        c = self.continuous.to_dict()
        return json_safe(
            {
                **{k: c[k] for k in ("crossover_hz", "phase_margin_deg")},
                "gains": self.gains.to_dict(),
                "tuned_for": self.tuned_for,
                "discretization": self.discretization,
                "delay_samples": self.delay_samples,
                "continuous": c,
                "overshoot_pct": self.overshoot_pct,
                "sampled": {**self.sampled.to_dict(), "overshoot_pct": self.sampled_overshoot_pct},
                "sampled_delay_plus_1": self.sampled_one_delay.to_dict(),
                "sampled_by_method": {
                    k: {**m.to_dict(), "overshoot_pct": self.by_method_overshoot_pct[k]}
                    for k, m in self.by_method.items()
                },
            }
        )

    def plot(self, kind: str = "bode", fig=None):
        """A matplotlib Figure; kind "bode", "nyquist" or "sensitivity" (continuous and sampled loops)."""
        from mlrt_design.plotting.design import plot_pid

        return plot_pid(self, kind=kind, fig=fig)

    def _repr_html_(self) -> str:
        return _tables.pid_html(self)

    def to_pandas(self):
        """`method_table` as a pandas DataFrame, one row per discretisation method (needs pandas)."""
        return _tables.pid_frame(self)


def analyse_pid(config: Config, axis: str) -> PidAnalysis:
    """Margins of one axis's PID loop, continuous and sampled (configured discretisation and delay).

    ``by_method`` holds the sampled loop with the same gains discretised by every method
    offered (zoh, tustin, forward-euler, backward-euler), so the effect of the choice is visible.

    Parameters
    ----------
    config : Config
        The configuration (controller settings, θ, sample rate, delay, median filter).
    axis : {"x", "y", "z", "alpha", "beta", "gamma"}
        The axis.

    Returns
    -------
    analysis : PidAnalysis
        Gains (`axis_pid`), margins (frequencies [Hz], phase [deg], gain ratios and dB),
        step overshoot [%], and the loop's frequency responses.

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, "Development of Magnetically Levitated Rotary Table for
       Repetitive Trajectory Tracking", Sensors 22 (2022) 4270, Sect. 3 (the PID term, 68.5° at 21 Hz, discretised at 1 kHz).
    """
    gains = axis_pid(config, axis)
    cont = loop_parts(config, axis, sampled=False)
    samp = loop_parts(config, axis, sampled=True)
    samp1 = dataclasses.replace(samp, delay=samp.delay + 1)
    lc, ls = loop_gain(cont), loop_gain(samp)
    w = frequency_grid(0.0, low=2 * np.pi * 0.1, high=2 * np.pi * 2e3, n=600)
    below = w < np.pi / samp.dt

    def sampled_response(loop):
        resp = np.full(w.shape, np.nan + 0j)
        resp[below] = ss_response(loop, w[below])
        return resp

    by_method, by_method_os, loop_by_method = {}, {}, {}
    for method in DISCRETIZATIONS:
        if method == config.pid.discretization:
            parts_m, loop_m = samp, ls
        else:
            parts_m = dataclasses.replace(samp, controller=discrete_pid(gains, samp.dt, method))
            loop_m = loop_gain(parts_m)
        by_method[method] = loop_margins(loop_m)
        by_method_os[method] = step_overshoot(closed_loop(parts_m)) if by_method[method].stable else np.nan
        loop_by_method[method] = sampled_response(loop_m)
    return PidAnalysis(
        axis=axis,
        gains=gains,
        tuned_for=config.pid.tune_for,
        discretization=config.pid.discretization,
        delay_samples=samp.delay,
        continuous=loop_margins(lc),
        sampled=by_method[config.pid.discretization],
        sampled_one_delay=loop_margins(loop_gain(samp1)),
        overshoot_pct=step_overshoot(closed_loop(cont)),
        sampled_overshoot_pct=by_method_os[config.pid.discretization],
        frequencies_hz=w / (2 * np.pi),
        loop_continuous=ss_response(lc, w),
        loop_sampled=loop_by_method[config.pid.discretization],
        by_method=by_method,
        by_method_overshoot_pct=by_method_os,
        loop_by_method=loop_by_method,
    )


@dataclass(frozen=True)
class LiftedNorm:
    """σ̄ of the lifted trial-to-trial map over one trial of an experiment's repeated reference."""

    trial: str
    """the trial's name: "track" (Track1/Track2) or "circle" (`config.experiments.trial_periods`)"""
    period_s: float
    """trial period [s]"""
    samples: int
    """samples per trial N [-]"""
    norm: float
    """largest singular value of the lifted trial-to-trial map [-]"""

    def to_dict(self) -> dict:
        return {"period_s": self.period_s, "samples": self.samples, "norm": self.norm}


@dataclass(frozen=True)
class IlcAnalysis:
    """ILC convergence of one axis (Theorem 1): learning factor, norms, lifted norm, plant family."""

    axis: str
    filtering: str
    continuous: IlcNorm
    sampled: IlcNorm
    sampled_with_dob: IlcNorm
    lifted_norm: float  # the worst of `lifted`
    lifted: tuple[LiftedNorm, ...]  # one per trial length the experiments use
    family_scales: tuple[float, ...]
    family_continuous: tuple[float, ...]
    family_sampled: tuple[float, ...]
    trials: int  # PREDICTED_TRIALS, the horizon of predicted_ratio
    trial_frequency_hz: float
    predicted_ratio: tuple[float, ...]  # |e_k/e_0| at the trial frequency, k = 0..trials−1
    frequencies_hz: np.ndarray
    factor_continuous: np.ndarray
    factor_sampled: np.ndarray
    factor_sampled_dob: np.ndarray
    law: str = "pd"  # config.ilc.law: the law M3/M4 run and `check` gates
    lead: int = 0  # config.ilc.lead [samples]
    family_members: dict[str, float] = field(default_factory=dict)
    """PD law: sampled ∞-norm of Q(1 − N_r·G_ILC) of every `design.family.plant_family` member"""
    lifted_law: Any = None
    """lifted laws: `design.lifted_laws.LiftedLawNorms` over the family (None for the PD law)"""
    extra: dict = field(default_factory=dict)
    """what else a registered law's `analyse` gives (a law's own gate figures, by name)"""
    carried: tuple = ()
    """`design.laws.CarriedFigures` of the back-to-back map (the loop's state carried across the
    trial boundary) on the nominal loops with and without the observer, every trial length"""

    @property
    def carried_worst(self):
        """The `CarriedFigures` of the largest spectral radius (None if not computed)."""
        return max(self.carried, key=lambda c: c.spectral_radius) if self.carried else None

    @property
    def family_norm(self) -> float:
        """The worst sampled ∞-norm over the plant family (PD law; NaN if not computed) [-]."""
        return max(self.family_members.values()) if self.family_members else float("nan")

    def _repr_html_(self) -> str:
        return _tables.ilc_html(self)

    def to_pandas(self):
        """The learning factor |Q(1 − N_r·G_ILC)| [-] on `frequencies_hz` [Hz] (index), continuous,
        sampled and sampled with the observer, as a pandas DataFrame (needs pandas)."""
        return _tables.ilc_frame(self)

    def to_dict(self) -> dict:
        return json_safe(
            {
                "law": self.law,
                "lead": self.lead,
                "family": {
                    "sampled_convergence_norm": dict(self.family_members),
                    "worst": self.family_norm,
                },
                "lifted_law": None if self.lifted_law is None else self.lifted_law.to_dict(),
                "carried": {
                    "maps": [c.to_dict() for c in self.carried],
                    "spectral_radius": None if not self.carried else self.carried_worst.spectral_radius,
                    "transient_growth": max((c.transient_growth for c in self.carried), default=None),
                },
                "filtering": self.filtering,
                **self.continuous.to_dict(),
                "sampled": self.sampled.to_dict(),
                "sampled_with_dob": self.sampled_with_dob.to_dict(),
                "lifted_norm": self.lifted_norm,
                "lifted": {x.trial: x.to_dict() for x in self.lifted},
                "plant_family": {
                    "theta_scale": list(self.family_scales),
                    "convergence_norm": list(self.family_continuous),
                    "sampled_convergence_norm": list(self.family_sampled),
                },
                "predicted": {
                    "frequency_hz": self.trial_frequency_hz,
                    "error_ratio_per_trial": list(self.predicted_ratio),
                    "error_ratio_last_trial": self.predicted_ratio[-1],
                },
            }
        )

    def plot(self, fig=None):
        """Learning factor |Q(1 − N_r G_ILC)| against frequency, with the line at 1 (a Figure)."""
        from mlrt_design.plotting.design import plot_learning_factor

        return plot_learning_factor(self, fig=fig)


def analyse_ilc(config: Config, axis: str) -> IlcAnalysis:
    """ILC convergence of `axis`: ‖·‖∞ continuous, sampled (PID and PID + DOB loops), lifted, family.

    The configured law (config.ilc.law) gives the gate's figures (`design.laws`, its `analyse`):
    for "pd" the sampled ∞-norm of every member of `design.family.plant_family`
    (`family_members`); for the lifted laws their lifted σ̄ over the family (`lifted_law`,
    `design.lifted_laws.LiftedLawNorms`). The Eq. 18 figures are computed for
    every law (the publication's law is the reference the report compares against).

    Dense grid: 3000 log-spaced points from 1 mHz to 10 kHz (continuous) or to Nyquist
    (sampled), the maximum refined by a bounded scalar search. The lifted norm for every trial
    length the experiments use (`ilc.trial_lengths`: 2000 and 400 samples at 1 kHz; `lifted_norm`
    is the worst). The predicted error is at the Track1/Track2 trial (fundamental) frequency
    1/2 s after k = 0 … PREDICTED_TRIALS − 1 updates (Eq. 25), independent of
    config.simulation, which only sets the length of the time-domain runs.
    """
    ts = config.actuation.sample_time
    f_c = np.geomspace(1e-3, 1e4, 3000)
    f_s = np.geomspace(1e-3, 0.5 / ts * (1 - 1e-9), 3000)
    cont, lam_c = convergence_norm(config, axis, f_c, sampled=False)
    samp, lam_s = convergence_norm(config, axis, f_s, sampled=True)
    samp_dob, lam_sd = convergence_norm(config, axis, f_s, sampled=True, observer=True)
    r = config.ilc.plant_range
    scales = (1.0 - r, 1.0 + r)
    fam_c = tuple(convergence_norm(config, axis, f_c, sampled=False, theta_scale=s)[0].norm for s in scales)
    fam_s = tuple(convergence_norm(config, axis, f_s, sampled=True, theta_scale=s)[0].norm for s in scales)
    trials = PREDICTED_TRIALS
    periods = trial_periods()
    f0 = 1.0 / experiments()[0].period  # the first experiment's trial: Track1's
    lifted = tuple(
        LiftedNorm(name, periods[name], n, lifted_norm(config, axis, n))
        for name, n in trial_lengths(config).items()
    )
    ratio = tuple(float(abs(ilc_error_ratio(config, axis, [f0], k)[0])) for k in range(trials))
    gate = get_law(config.ilc.law).analyse(config, axis)  # the configured law's gate figures
    f_plot = np.geomspace(1e-2, 0.5 / ts * (1 - 1e-9), 800)
    return IlcAnalysis(
        axis=axis,
        filtering=config.ilc.filtering,
        continuous=cont,
        sampled=samp,
        sampled_with_dob=samp_dob,
        lifted_norm=max(x.norm for x in lifted),
        lifted=lifted,
        family_scales=scales,
        family_continuous=fam_c,
        family_sampled=fam_s,
        trials=trials,
        trial_frequency_hz=f0,
        predicted_ratio=ratio,
        frequencies_hz=f_plot,
        factor_continuous=np.interp(np.log(f_plot), np.log(f_c), lam_c),
        factor_sampled=np.interp(np.log(f_plot), np.log(f_s), lam_s),
        factor_sampled_dob=np.interp(np.log(f_plot), np.log(f_s), lam_sd),
        law=config.ilc.law,
        lead=config.ilc.lead,
        carried=carried_figures(config, axis),
        **gate,
    )


@dataclass(frozen=True)
class AxisDesign:
    """The complete design analysis of one axis."""

    axis: str
    """the axis (x, y, z, alpha, beta, gamma)"""
    theta: float
    """θ: mass [kg] or moment of inertia [kg·m²]"""
    pid: PidAnalysis
    """the PID loop"""
    dob: DobAnalysis
    """the disturbance observer"""
    ilc: IlcAnalysis
    """the ILC convergence"""

    def to_dict(self) -> dict:
        return json_safe(
            {
                "theta": self.theta,
                "pid": self.pid.to_dict(),
                "dob": self.dob.to_dict(),
                "ilc": self.ilc.to_dict(),
            }
        )

    def plot(self, kind: str = "bode", fig=None):
        """A Figure; kind "bode", "nyquist", "sensitivity" (PID loop), "dob", "sigma" (observer)
        or "learning" (ILC)."""
        if kind == "dob":
            return self.dob.plot(fig=fig)
        if kind == "sigma":
            return self.dob.plot(kind="sigma", fig=fig)
        if kind == "learning":
            return self.ilc.plot(fig=fig)
        return self.pid.plot(kind=kind, fig=fig)

    def _repr_html_(self) -> str:
        return _tables.axis_design_html(self)


def design_axis(config: Config, axis: str) -> AxisDesign:
    """Tune and analyse one axis: PID margins, observer, ILC convergence.

    Parameters
    ----------
    config : Config
        The configuration (controller settings, θ, sample rate, delay, median filter).
    axis : {"x", "y", "z", "alpha", "beta", "gamma"}
        The axis.

    Returns
    -------
    design : AxisDesign
        θ [kg or kg·m²] and the `PidAnalysis`, `DobAnalysis` and `IlcAnalysis` of the axis.

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, "Development of Magnetically Levitated Rotary Table for
       Repetitive Trajectory Tracking", Sensors 22 (2022) 4270, Eq. 7–25.
    """
    return AxisDesign(
        axis=axis,
        theta=float(axis_inertia(config, axis)),
        pid=analyse_pid(config, axis),
        dob=analyse_dob(config, axis),
        ilc=analyse_ilc(config, axis),
    )


def rescaled_design(design: AxisDesign, axis: str, theta: float, gains: PidGains) -> AxisDesign:
    """A design carried over to an axis of another θ whose tuned gains are the θ-scaled ones.

    Exact when gains/θ are equal: the loop L = C·G, the observer's loop and every
    dimensionless result are then identical, and only the dimensional ones scale (the gains
    and the noise-to-input gains with θ, the disturbance-to-position gains with 1/θ; tested
    against a direct `design_axis`).

    Parameters
    ----------
    design : AxisDesign
        The analysed axis.
    axis : str
        The axis it is carried over to.
    theta : float
        Its mass [kg] or moment of inertia [kg·m²].
    gains : PidGains
        Its tuned gains.

    Returns
    -------
    design : AxisDesign
        The design of `axis`.

    Raises
    ------
    ValueError
        If `gains` are not `design`'s gains times theta/design.theta (relative 1e-9), or the
        derivative filters differ.
    """
    k = theta / design.theta
    ref = design.pid.gains
    for name in ("kp", "ki", "kd"):
        a, b = getattr(gains, name), getattr(ref, name) * k
        if abs(a - b) > 1e-9 * max(abs(a), abs(b), 1e-300):
            raise ValueError(f"axis {axis}: tuned gains are not the θ-scaled gains of axis {design.axis}")
    if abs(gains.tf - ref.tf) > 1e-12 * ref.tf:
        raise ValueError(f"axis {axis}: derivative filter differs from axis {design.axis}")

    def variant(vv):
        return dataclasses.replace(vv, noise_to_input_peak=vv.noise_to_input_peak * k)

    dob = design.dob
    return AxisDesign(
        axis=axis,
        theta=float(theta),
        pid=dataclasses.replace(design.pid, axis=axis, gains=gains),
        dob=dataclasses.replace(
            dob,
            axis=axis,
            configured=variant(dob.configured),
            lowpass_study=variant(dob.lowpass_study),
            rejection_pid=dob.rejection_pid / k,
            rejection_dob=dob.rejection_dob / k,
            noise_pid=dob.noise_pid * k,
            noise_to_input_pid_peak=dob.noise_to_input_pid_peak * k,
            noise_dob=dob.noise_dob * k,
        ),
        ilc=dataclasses.replace(design.ilc, axis=axis),
    )
