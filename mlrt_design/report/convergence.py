"""Predicted against simulated ILC convergence, per trial (the two halves of the toolkit side by side).

Prediction (design, periodic steady state of the sampled loop, SISO): for Eq. 18 (config.ilc.law
"pd") the error of trial k is e_k = |ρ∞ + λᵏ·(1 − ρ∞)|·e_0 at the trial's fundamental frequency
f_0 = 1/period (`design.ilc_error_ratio`), with e_0 the error without learning: the last trial of
M1 for M3, of M2 for M4 (the same loop without the ILC term). For the lifted laws
("norm-optimal", "constrained", and any registered `design.laws.LiftedLaw`) the lifted model
run over the trials back to back from that trial's error series and the baseline's first trial
(`design.laws.predicted_error_ratio`). Each law gives its own (`design.laws`). Simulation: the e_RMS of every trial of M3
and M4 on the undisturbed tracks, the error of the true position.

What the prediction leaves out (stated next to it, not fitted away): the controller and the
ILC see the median-filtered measurement, which lags the true position by τ = (W − 1)/2 raw
samples (W the median window). Learning drives the measured error down, so the true error
tends to the lag itself, τ·ẋ_d, whose RMS over a trial is `lag_floor` = τ·RMS(ẋ_d): a floor no
learning from the measurement can go below. Sensor noise adds to it.

The clean comparison removes what the prediction leaves out: the same runs in `clean_config`
(no sensor noise, median window 1, no plant mismatch — the replacements of
tests/test_sim_evidence.py) on the design model (`force_map=False`), so the simulated loop is
the analysed linear loop, and the prediction from the same configuration. The two then differ
only by the start of a run (the table starts at rest, not in the periodic steady state; trial
1) and by rounding; `relative_deviation` = simulated/predicted − 1 per trial. Each comparison also
carries the spectral radius of the back-to-back trial map (`design.carried`: the loop's state
carried across the trial boundary), the contraction per trial after the first few.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mlrt_design.config import Config
from mlrt_design.design.sampling import measurement_lag

__all__ = [
    "CLEAN_REPLACEMENTS",
    "CleanComparison",
    "ConvergenceComparison",
    "clean_config",
    "convergence_comparisons",
    "lag_floor",
    "measurement_lag",
    "TRACK_AXES",
    "track_axes",
]


def track_axes() -> tuple[tuple[str, str], ...]:
    """(axis, experiment): the first undisturbed single-axis experiment of each tracked axis in the
    experiment registry (`config.experiments.undisturbed_experiment`): z Track1, γ Track2."""
    from mlrt_design.config.experiments import experiments, undisturbed_experiment

    axes = dict.fromkeys(e.axis for e in experiments() if not e.coupled)
    found = ((a, undisturbed_experiment(axis=a)) for a in axes)
    return tuple((a, e.name) for a, e in found if e is not None)


#: undisturbed experiment of each tracked axis, of the publication's experiments (`track_axes`)
TRACK_AXES: tuple[tuple[str, str], ...] = track_axes()
#: (learning controller, its no-learning counterpart, observer in the loop)
_PAIRS = (("M3", "M1", False), ("M4", "M2", True))
#: the clean configuration's `simulation` replacements (those of tests/test_sim_evidence.py)
CLEAN_REPLACEMENTS = {
    "noise": {"position": 0.0, "angle": 0.0, "median_window": 1},
    "mismatch": {"remanence": 0.0, "polarization_angle": 0.0, "turns": 0.0, "mass": 0.0, "inertia": 0.0},
}


def clean_config(config: Config) -> Config:
    """`config` with `CLEAN_REPLACEMENTS` merged into its simulation section (the rest kept)."""
    sim = config.to_dict()["simulation"]
    return config.replace(simulation={k: {**sim[k], **v} for k, v in CLEAN_REPLACEMENTS.items()})


@dataclass(frozen=True)
class CleanComparison:
    """The same comparison in `clean_config` on the design model (module docstring) [SI]."""

    e0: float
    predicted: tuple[float, ...]
    simulated: tuple[float, ...]

    @property
    def relative_deviation(self) -> tuple[float, ...]:
        """simulated/predicted − 1 per trial [-]."""
        return tuple(s / p - 1.0 for s, p in zip(self.simulated, self.predicted, strict=True))

    @property
    def max_deviation_after_first(self) -> float:
        """max |simulated/predicted − 1| over trials 2… (trial 1 starts at rest) [-]."""
        return max(abs(d) for d in self.relative_deviation[1:])

    def to_dict(self) -> dict:
        return {
            "simulation_replacements": CLEAN_REPLACEMENTS,
            "force_map": False,
            "e0": self.e0,
            "predicted_trial_e_rms": list(self.predicted),
            "simulated_trial_e_rms": list(self.simulated),
            "relative_deviation": list(self.relative_deviation),
            "first_trial_relative_deviation": self.relative_deviation[0],
            "max_relative_deviation_after_first_trial": self.max_deviation_after_first,
        }


@dataclass(frozen=True)
class ConvergenceComparison:
    """Per-trial e_RMS of one learning controller on one track: predicted and simulated [SI]."""

    axis: str
    scenario: str
    controller: str
    baseline: str
    unit: str
    frequency_hz: float
    e0: float
    predicted: tuple[float, ...]
    simulated: tuple[float, ...]
    lag_floor: float
    lag: float = 0.0
    """τ: the median filter's lag of the measurement behind the true position [s]"""
    clean: CleanComparison | None = None
    carried_spectral_radius: float | None = None
    """ρ of the back-to-back trial map of this loop and trial (`design.carried`): the predicted
    per-trial contraction after the first trials [-]"""

    def to_dict(self) -> dict:
        out = {
            "axis": self.axis,
            "scenario": self.scenario,
            "controller": self.controller,
            "baseline": self.baseline,
            "unit": self.unit,
            "frequency_hz": self.frequency_hz,
            "e0": self.e0,
            "predicted_trial_e_rms": list(self.predicted),
            "simulated_trial_e_rms": list(self.simulated),
            "measurement_lag_floor": self.lag_floor,
            "measurement_lag": self.lag,
            "carried_spectral_radius": self.carried_spectral_radius,
        }
        if self.clean is not None:
            out["clean"] = self.clean.to_dict()
            # what the default table adds (noise, median lag, mismatch, force map) at the last trial
            out["last_trial_excess_over_clean"] = self.simulated[-1] - self.clean.simulated[-1]
        return out


def lag_floor(config: Config, scenario) -> float:
    """τ·RMS(ẋ_d) over one trial of `scenario` [m or rad] (module docstring)."""
    from mlrt_design.sim.scenarios import reference_rate

    index = {"z": 2, "gamma": 5}[scenario.axis]
    n = int(round(scenario.period * config.actuation.sample_rate))
    t = np.arange(n) * config.actuation.sample_time
    rate = np.array([reference_rate(scenario, float(tk), config)[index] for tk in t])
    return float(measurement_lag(config) * np.sqrt(np.mean(rate**2)))


def _predicted(config: Config, axis: str, f0: float, observer: bool, base, trials: int):
    """Per-trial e_RMS predicted from the baseline run `base` (the same loop without learning), by
    the configured law (`design.laws`, its `predicted_trial_e_rms`): for Eq. 18 at the
    fundamental f0 in the frequency domain, for the lifted laws the back-to-back lifted model
    from the baseline's periodic error (its last trial) and its first trial (module docstring)."""
    from mlrt_design.design.laws import get_law

    return get_law(config.ilc.law).predicted_trial_e_rms(
        config, axis, trial_frequency_hz=f0, observer=observer, baseline=base, trials=trials
    )


def _carried_radius(config: Config, axis: str, observer: bool, n: int) -> float | None:
    """ρ of the configured law's back-to-back map on the nominal loop (`design.laws.carried_figures`)."""
    from mlrt_design.design.laws import carried_figures

    loop = "PID+DOB" if observer else "PID"
    return next(
        (c.spectral_radius for c in carried_figures(config, axis) if c.loop == loop and c.samples == n), None
    )


def _clean(config: Config, axis: str, scenario: str, f0: float, learner: str, baseline: str, observer: bool):
    """CleanComparison of one pair, or None when a clean run diverges."""
    from mlrt_design.sim import simulate

    run, base = (
        simulate(config, c, scenario, force_map=False, raise_on_divergence=False) for c in (learner, baseline)
    )
    if run.diverged or base.diverged:
        return None
    e0 = float(base.trial_e_rms[-1])
    predicted = _predicted(config, axis, f0, observer, base, len(run.trial_e_rms))
    return CleanComparison(e0, predicted, tuple(float(x) for x in run.trial_e_rms))


def convergence_comparisons(config: Config, paper, *, clean: bool = True) -> list[ConvergenceComparison]:
    """Comparisons for M3 and M4 on every undisturbed track present in `paper` (a PaperResult).

    clean: also run each pair in `clean_config(config)` on the design model (8 short runs,
    about 0.1 s each) and attach the clean comparison.
    """
    from mlrt_design.sim import get_scenario

    ideal = clean_config(config) if clean else None
    out = []
    for axis, scenario in track_axes():
        scen = get_scenario(scenario)
        f0 = 1.0 / scen.period
        for learner, baseline, observer in _PAIRS:
            try:
                run, base = paper.get(learner, scenario), paper.get(baseline, scenario)
            except KeyError:
                continue
            if run.diverged or base.diverged:
                continue
            e0 = float(base.trial_e_rms[-1])
            out.append(
                ConvergenceComparison(
                    axis=axis,
                    scenario=scenario,
                    controller=learner,
                    baseline=baseline,
                    unit=run.unit,
                    frequency_hz=f0,
                    e0=e0,
                    predicted=_predicted(config, axis, f0, observer, base, len(run.trial_e_rms)),
                    simulated=tuple(float(x) for x in run.trial_e_rms),
                    lag_floor=lag_floor(config, scen),
                    lag=measurement_lag(config),
                    clean=None
                    if ideal is None
                    else _clean(ideal, axis, scenario, f0, learner, baseline, observer),
                    carried_spectral_radius=_carried_radius(config, axis, observer, base.samples_per_trial),
                )
            )
    return out


def plot_comparisons(comparisons: list[ConvergenceComparison]):
    """Predicted (lines) and simulated (markers) e_RMS per trial, M3 and M4: one row per track.

    Left column the clean configuration (when the comparisons carry it), right column the
    default one with the median-filter lag floor and, for scale, the clean simulation of M3
    (what the default table adds to the analysed loop is the gap to it).
    """
    from matplotlib.figure import Figure

    from mlrt_design._display import DISPLAY_UNITS

    scenarios = list(dict.fromkeys(c.scenario for c in comparisons))
    with_clean = any(c.clean is not None for c in comparisons)
    columns = ("clean", "default") if with_clean else ("default",)
    rows = max(1, len(scenarios))
    fig = Figure(figsize=(4.8 * len(columns), 3.3 * rows), layout="constrained")
    grid = fig.subplots(rows, len(columns), squeeze=False)
    # M3 and M4 nearly coincide in the clean loop: different line and marker styles keep both visible
    styles = {"M3": ("tab:green", "-", "o", 5), "M4": ("tab:red", "--", "s", 3)}
    titles = {"clean": "clean: no noise, no lag, no mismatch", "default": "the report's configuration"}
    for r, scenario in enumerate(scenarios):
        cs = [c for c in comparisons if c.scenario == scenario]
        name, factor = DISPLAY_UNITS[cs[0].unit]
        for ax, column in zip(grid[r], columns, strict=True):
            for c in cs:
                if column == "clean" and c.clean is None:
                    continue
                predicted, simulated = (
                    (c.clean.predicted, c.clean.simulated)
                    if column == "clean"
                    else (c.predicted, c.simulated)
                )
                k = np.arange(1, len(simulated) + 1)
                colour, line, marker, size = styles.get(c.controller, ("k", "-", "o", 4))
                ax.plot(
                    k,
                    np.array(predicted) * factor,
                    line,
                    color=colour,
                    lw=1.2,
                    label=f"{c.controller} predicted",
                )
                ax.plot(
                    k,
                    np.array(simulated) * factor,
                    marker,
                    color=colour,
                    ms=size,
                    mfc="none",
                    ls="none",
                    label=f"{c.controller} simulated",
                )
            if column == "default":
                ax.axhline(
                    cs[0].lag_floor * factor, color="0.4", ls=":", lw=1.0, label="median-filter lag floor"
                )
                ref = next((c for c in cs if c.clean is not None), None)
                if ref is not None:
                    ax.plot(
                        np.arange(1, len(ref.clean.simulated) + 1),
                        np.array(ref.clean.simulated) * factor,
                        "-",
                        color="0.6",
                        lw=2.5,
                        alpha=0.5,
                        label=f"{ref.controller} simulated, clean (left column)",
                    )
            ax.set_ylim(bottom=0.0)  # linear from 0: the values span about a decade at most
            ax.set_xlabel("trial")
            ax.set_ylabel(f"e_RMS of the trial [{name}]")
            ax.set_title(f"{scenario} (axis {_axis(scenario)}), {titles[column]}", fontsize=9)
            ax.grid(True, which="both", lw=0.3, alpha=0.5)
    # one legend under the panels (the default panel has every entry): none covers a curve
    handles, labels = grid[0][-1].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=min(6, len(labels)), fontsize=8)
    return fig


def _axis(scenario: str) -> str:
    return dict((s, a) for a, s in track_axes())[scenario].replace("gamma", "γ")
