"""Figures of the time-domain validation: error against time, per-trial convergence curves.

A run is taken by duck type (a `sim.SimulationResult`: ``controller``, ``scenario``, ``unit``,
``time``, ``error``, ``trial_e_rms``, ``diverged``, ``diverged_at``), a suite likewise (a
`sim.PaperResult`: ``runs`` and ``table_scenarios(key)``).
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, LogLocator, MaxNLocator, NullFormatter

from mlrt_design._display import DISPLAY_UNITS

__all__ = ["plot_run", "plot_convergence", "plot_errors"]

_COLOURS = {"M1": "tab:blue", "M2": "tab:orange", "M3": "tab:green", "M4": "tab:red"}


def _envelope(t: np.ndarray, y: np.ndarray, bins: int = 1500) -> tuple[np.ndarray, np.ndarray]:
    """(t, y) reduced to the min and max of each of `bins` time bins: the drawn envelope is the
    same as the full trace's at screen resolution, with a fraction of the points."""
    if y.size <= 2 * bins:
        return t, y
    starts = np.linspace(0, y.size, bins + 1).astype(int)  # every sample in one bin, none dropped
    lo, hi = np.minimum.reduceat(y, starts[:-1]), np.maximum.reduceat(y, starts[:-1])
    tb = np.column_stack([t[starts[:-1]], t[starts[1:] - 1]])
    return tb.reshape(-1), np.column_stack([lo, hi]).reshape(-1)


def _new(fig: Figure | None, rows: int, cols: int, size: tuple[float, float]):
    # fixed margins instead of a layout engine: the suite draws 11 figures, and constrained
    # layout doubles the drawing time
    fig = fig if fig is not None else Figure(figsize=size)
    axes = fig.subplots(rows, cols, squeeze=False)
    fig.subplots_adjust(
        left=0.09, right=0.98, bottom=0.12 if rows == 1 else 0.07, top=0.9, wspace=0.35, hspace=0.35
    )
    return fig, axes


def _error_label(result) -> str:
    name, _ = DISPLAY_UNITS[result.unit]
    kind = "contour error" if result.contour else "tracking error x_d − x"
    return f"{kind} [{name}]"


def plot_run(result, fig: Figure | None = None) -> Figure:
    """One run: its error against time and the e_RMS of every trial."""
    fig, axes = _new(fig, 1, 2, (10.0, 3.5))
    name, factor = DISPLAY_UNITS[result.unit]
    ax = axes[0, 0]
    if result.diverged:
        ax.text(
            0.5,
            0.5,
            f"diverged at t = {result.diverged_at:.3f} s",
            ha="center",
            va="center",
            transform=ax.transAxes,
        )
    else:
        ax.plot(*_envelope(result.time, result.error * factor), lw=0.6, color=_COLOURS.get(result.controller))
        ax.set_xlabel("t [s]")
        ax.set_ylabel(_error_label(result))
    ax.set_title(f"{result.controller} on {result.scenario}")
    ax = axes[0, 1]
    trials = np.arange(1, len(result.trial_e_rms) + 1)
    ax.plot(trials, np.array(result.trial_e_rms) * factor, "o-", color=_COLOURS.get(result.controller))
    ax.set_xlabel("trial")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_ylabel(f"e_RMS [{name}]")
    ax.set_yscale("log")
    ax.set_title("per-trial e_RMS")
    return fig


def plot_convergence(paper, key: str, fig: Figure | None = None) -> Figure:
    """Per-trial e_RMS of M1–M4 for every experiment of table `key` that ran (one panel each)."""
    scenarios = paper.table_scenarios(key)
    n = max(1, len(scenarios))
    fig, axes = _new(fig, 1, n, (3.6 * n + 0.6, 3.4))
    # room for the y label of the first panel (the default margin is a fraction of the width)
    fig.subplots_adjust(left=0.75 / (3.6 * n + 0.6), wspace=0.45)
    plain = FuncFormatter(lambda value, _: f"{value:g}")
    for ax, scenario in zip(axes[0], scenarios, strict=False):
        for r in (r for r in paper.runs if r.scenario == scenario):
            name, factor = DISPLAY_UNITS[r.unit]
            if r.trial_e_rms:
                trials = np.arange(1, len(r.trial_e_rms) + 1)
                ax.plot(
                    trials,
                    np.array(r.trial_e_rms) * factor,
                    "o-",
                    ms=3,
                    label=r.controller,
                    color=_COLOURS.get(r.controller),
                )
            ax.set_ylabel(f"e_RMS per trial [{name}]")
        ax.set_yscale("log")
        # plain numbers at 1, 2, 3, 5, 7 × 10ⁿ: a curve spanning less than a decade still gets labels
        ax.yaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 3.0, 5.0, 7.0)))
        ax.yaxis.set_major_formatter(plain)
        ax.yaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel("trial")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.set_title(scenario)
        ax.legend(fontsize=7)
    return fig


def plot_errors(paper, scenario: str, fig: Figure | None = None) -> Figure:
    """Error against time of M1–M4 on one experiment (one panel per controller, shared axes)."""
    runs = [r for r in paper.runs if r.scenario == scenario]
    fig, axes = _new(fig, len(runs), 1, (9.0, 1.6 * max(1, len(runs)) + 0.6))
    for ax, r in zip(axes[:, 0], runs, strict=True):
        name, factor = DISPLAY_UNITS[r.unit]
        if r.diverged:
            ax.text(
                0.5,
                0.5,
                f"{r.controller}: diverged at t = {r.diverged_at:.3f} s",
                ha="center",
                va="center",
                transform=ax.transAxes,
            )
            continue
        ax.plot(*_envelope(r.time, r.error * factor), lw=0.5, color=_COLOURS.get(r.controller))
        ax.set_ylabel(f"{r.controller} [{name}]")
    axes[0, 0].set_title(f"{scenario}: {_error_label(runs[0]) if runs else ''}")
    axes[-1, 0].set_xlabel("t [s]")
    return fig
