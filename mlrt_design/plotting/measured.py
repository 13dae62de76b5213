"""Figures of measured data: measured against simulated error traces and per-trial e_RMS.

The runs are taken by duck type: anything with ``scenario``, ``controller``, ``unit`` ("m" or
"rad"), ``time`` [s], ``error`` [m or rad] and ``trial_e_rms`` [m or rad] (a `measured.TrialLog`, a
`sim.SimulationResult`). A comparison is anything with ``residuals`` (a `measured.Comparison`).
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from mlrt_design._display import DISPLAY_UNITS
from mlrt_design.plotting.simulation import _envelope, _new

__all__ = ["plot_overlay", "plot_traces", "plot_trial_rms", "plot_comparison", "AGREEMENT_FACTOR"]

_MEASURED, _SIMULATED = "black", "tab:red"
#: the band drawn around simulated = measured: the calibration's target of agreement
AGREEMENT_FACTOR = 1.5


def _label(log, kind: str) -> str:
    return f"{kind} {log.controller}" if log.controller else kind


def plot_traces(measured, simulated=None, *, ax=None, fig: Figure | None = None):
    """The error of `measured` and of `simulated` (optional) against time [s], in µm or mrad
    (contour error for the circle); each a run as the module docstring says."""
    if ax is None:
        fig, axes = _new(fig, 1, 1, (7.0, 3.5))
        ax = axes[0, 0]
    logs = [(measured, "measured", _MEASURED)]
    if simulated is not None:
        logs.append((simulated, "simulated", _SIMULATED))
    name, factor = DISPLAY_UNITS[logs[0][0].unit]
    for log, kind, colour in logs:
        ax.plot(*_envelope(log.time, log.error * factor), lw=0.6, color=colour, label=_label(log, kind))
    kind = "contour error" if logs[0][0].contour else "tracking error x_d − x"
    ax.set_xlabel("t [s]")
    ax.set_ylabel(f"{kind} [{name}]")
    ax.set_title(logs[0][0].scenario, fontsize=9)
    ax.legend(fontsize=7)
    return ax.figure


def plot_trial_rms(measured, simulated=None, *, ax=None, fig: Figure | None = None):
    """e_RMS of every trial of `measured` and `simulated` (log scale, µm or mrad)."""
    if ax is None:
        fig, axes = _new(fig, 1, 1, (5.0, 3.5))
        ax = axes[0, 0]
    logs = [(measured, "measured", _MEASURED, "o")]
    if simulated is not None:
        logs.append((simulated, "simulated", _SIMULATED, "s"))
    name, factor = DISPLAY_UNITS[logs[0][0].unit]
    for log, kind, colour, marker in logs:
        values = np.asarray(log.trial_e_rms) * factor
        ax.plot(
            np.arange(1, values.size + 1), values, marker=marker, ms=3, color=colour, label=_label(log, kind)
        )
    ax.set_yscale("log")
    ax.set_xlabel("trial")
    ax.set_ylabel(f"e_RMS [{name}]")
    ax.legend(fontsize=7)
    return ax.figure


def plot_overlay(measured, simulated=None, fig: Figure | None = None) -> Figure:
    """Measured against simulated: error traces (left) and per-trial e_RMS (right)."""
    fig, axes = _new(fig, 1, 2, (10.0, 3.5))
    plot_traces(measured, simulated, ax=axes[0, 0])
    plot_trial_rms(measured, simulated, ax=axes[0, 1])
    return fig


def plot_comparison(comparison, fig: Figure | None = None) -> Figure:
    """simulated / measured of every comparable cell (log axis), the band 1/1.5 … 1.5 shaded."""
    cells = [r for r in comparison.residuals if r.ratio is not None and r.ratio > 0]
    fig = fig if fig is not None else Figure(figsize=(7.0, 0.25 * max(len(cells), 4) + 1.2))
    ax = fig.subplots()
    fig.subplots_adjust(left=0.38, right=0.97, bottom=0.12, top=0.88)
    labels = [
        f"{r.controller} {r.scenario} {r.index}" + ("" if r.trial is None else f" trial {r.trial}")
        for r in cells
    ]
    y = np.arange(len(cells))
    ax.axvspan(
        1 / AGREEMENT_FACTOR, AGREEMENT_FACTOR, color="0.9", label=f"within a factor {AGREEMENT_FACTOR:g}"
    )
    ax.axvline(1.0, color="0.5", lw=0.8)
    ax.plot([r.ratio for r in cells], y, "o", color=_SIMULATED, ms=4, label="simulated / measured")
    ax.set_xscale("log")
    ax.set_yticks(y, labels, fontsize=7)
    ax.invert_yaxis()
    ax.set_xlabel("simulated / measured")
    # above the axes: inside, it could hide the last rows' markers
    ax.legend(fontsize=7, loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=2, frameon=False)
    return fig
