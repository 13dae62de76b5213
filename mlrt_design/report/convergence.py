"""Predicted against simulated ILC convergence, per trial (the two halves of the toolkit side by side).

Prediction (design, periodic steady state of the sampled loop, SISO): the error of trial k is
e_k = |ρ∞ + λᵏ·(1 − ρ∞)|·e_0 at the trial's fundamental frequency f_0 = 1/period
(`design.ilc_error_ratio`), with e_0 the error without learning: the last trial of M1 for M3,
of M2 for M4 (the same loop without the ILC term). Simulation: the e_RMS of every trial of M3
and M4 on the undisturbed tracks, the error of the true position.

What the prediction leaves out (stated next to it, not fitted away): the controller and the
ILC see the median-filtered measurement, which lags the true position by τ = (W − 1)/2 raw
samples (W the median window). Learning drives the measured error down, so the true error
tends to the lag itself, τ·ẋ_d, whose RMS over a trial is `lag_floor` = τ·RMS(ẋ_d): a floor no
learning from the measurement can go below. Sensor noise adds to it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mlrt_design.config import Config

__all__ = ["ConvergenceComparison", "convergence_comparisons", "lag_floor", "measurement_lag", "TRACK_AXES"]

#: undisturbed experiment of each tracked axis
TRACK_AXES: tuple[tuple[str, str], ...] = (("z", "track1-none"), ("gamma", "track2-none"))
#: (learning controller, its no-learning counterpart, observer in the loop)
_PAIRS = (("M3", "M1", False), ("M4", "M2", True))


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

    def to_dict(self) -> dict:
        return {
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
        }


def measurement_lag(config: Config) -> float:
    """τ [s]: the median filter's lag of a smooth signal, (W − 1)/2 raw sensor samples."""
    noise = config.simulation.noise
    return (noise.median_window - 1) / 2 / (noise.oversampling * config.actuation.sample_rate)


def lag_floor(config: Config, scenario) -> float:
    """τ·RMS(ẋ_d) over one trial of `scenario` [m or rad] (module docstring)."""
    from mlrt_design.sim.scenarios import reference_rate

    index = {"z": 2, "gamma": 5}[scenario.axis]
    n = int(round(scenario.period * config.actuation.sample_rate))
    t = np.arange(n) * config.actuation.sample_time
    rate = np.array([reference_rate(scenario, float(tk), config)[index] for tk in t])
    return float(measurement_lag(config) * np.sqrt(np.mean(rate**2)))


def convergence_comparisons(config: Config, paper) -> list[ConvergenceComparison]:
    """Comparisons for M3 and M4 on every undisturbed track present in `paper` (a PaperResult)."""
    from mlrt_design.design import ilc_error_ratio
    from mlrt_design.sim import get_scenario

    out = []
    for axis, scenario in TRACK_AXES:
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
            trials = len(run.trial_e_rms)
            predicted = tuple(
                float(abs(ilc_error_ratio(config, axis, [f0], k, observer=observer)[0]) * e0)
                for k in range(trials)
            )
            out.append(
                ConvergenceComparison(
                    axis=axis,
                    scenario=scenario,
                    controller=learner,
                    baseline=baseline,
                    unit=run.unit,
                    frequency_hz=f0,
                    e0=e0,
                    predicted=predicted,
                    simulated=tuple(float(x) for x in run.trial_e_rms),
                    lag_floor=lag_floor(config, scen),
                )
            )
    return out


def plot_comparisons(comparisons: list[ConvergenceComparison]):
    """One panel per track: predicted (line) and simulated (markers) e_RMS per trial, M3 and M4."""
    from matplotlib.figure import Figure

    from mlrt_design.sim.results import DISPLAY_UNITS

    scenarios = list(dict.fromkeys(c.scenario for c in comparisons))
    fig = Figure(figsize=(4.6 * max(1, len(scenarios)), 3.6), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, max(1, len(scenarios)), squeeze=False)[0])
    colours = {"M3": "tab:green", "M4": "tab:red"}
    for ax, scenario in zip(axes, scenarios, strict=False):
        for c in (c for c in comparisons if c.scenario == scenario):
            name, factor = DISPLAY_UNITS[c.unit]
            k = np.arange(1, len(c.simulated) + 1)
            colour = colours.get(c.controller, "k")
            ax.plot(
                k,
                np.array(c.predicted) * factor,
                "-",
                color=colour,
                lw=1.2,
                label=f"{c.controller} predicted",
            )
            ax.plot(
                k,
                np.array(c.simulated) * factor,
                "o",
                color=colour,
                ms=4,
                mfc="none",
                label=f"{c.controller} simulated",
            )
            ax.set_ylabel(f"e_RMS of the trial [{name}]")
        floor = next(c for c in comparisons if c.scenario == scenario)
        ax.axhline(floor.lag_floor * factor, color="0.4", ls=":", lw=1.0, label="median-filter lag floor")
        ax.set_ylim(bottom=0.0)  # linear from 0: the values span less than a decade
        ax.set_xlabel("trial")
        ax.set_title(f"{scenario} (axis {_axis(scenario)})")
        ax.grid(True, which="both", lw=0.3, alpha=0.5)
        ax.legend(fontsize=7)
    return fig


def _axis(scenario: str) -> str:
    return dict((s, a) for a, s in TRACK_AXES)[scenario].replace("gamma", "γ")
