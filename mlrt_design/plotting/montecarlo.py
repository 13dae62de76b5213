"""Figures of a Monte-Carlo study: metric distributions against their limits, sensitivity ranking."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

__all__ = ["plot_distributions", "plot_sensitivity", "DEFAULT_METRICS"]

#: metric suffix → axis label; per-axis metrics draw one histogram per axis
DEFAULT_METRICS = {
    "pid_pm": "sampled PID phase margin [deg]",
    "dob_pole": "largest closed-loop |z| with the observer [-]",
    "ilc_norm_dob": "ILC ‖Q(1 − N_r·G_ILC)‖∞ with the observer [-]",
    "ilc_lifted": "lifted ILC map σ̄ [-]",
    "theta_scale": "effective plant gain error θ_true/(θ·g) [-]",
    "wrench_map.condition_number": "largest condition number of Γ_true [-]",
    "levitation_current": "largest levitation phase current [A]",
}
_AXES = ("x", "y", "z", "alpha", "beta", "gamma")


def _limit_lines(ax, limit) -> None:
    values = limit if isinstance(limit, (list, tuple)) else [limit]
    for v in values:
        ax.axvline(float(v), color="tab:red", lw=1.2, ls="--")


def plot_distributions(result, metrics=None, fig: Figure | None = None) -> Figure:
    """Histograms of the study's metrics, one panel per metric (every axis overlaid), with the
    check's limit drawn as a dashed red line.

    Parameters
    ----------
    result : MonteCarloResult
        The study, by duck type: ``column_names()``, ``table(columns)`` (a pyarrow Table) and
        ``limits`` (by metric suffix).
    metrics : sequence of str, optional
        Metric suffixes (keys of `DEFAULT_METRICS`); default all that the study has.
    fig : Figure, optional
        Drawn into; a new one otherwise.
    """
    names = result.column_names()
    metrics = list(metrics) if metrics is not None else list(DEFAULT_METRICS)
    panels = []
    for suffix in metrics:
        per_axis = [f"m.{a}.{suffix}" for a in _AXES if f"m.{a}.{suffix}" in names]
        cols = per_axis or ([f"m.{suffix}"] if f"m.{suffix}" in names else [])
        if cols:
            panels.append((suffix, cols))
    n = max(len(panels), 1)
    ncols = min(3, n)
    nrows = int(np.ceil(n / ncols))
    fig = fig if fig is not None else Figure(figsize=(4.2 * ncols, 3.0 * nrows))
    axes = np.atleast_1d(fig.subplots(nrows, ncols, squeeze=False)).ravel()
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.1, top=0.9, wspace=0.3, hspace=0.55)
    table = result.table([c for _, cols in panels for c in cols]) if panels else None
    for ax, (suffix, cols) in zip(axes, panels, strict=False):
        data = [np.asarray(table.column(c).to_numpy(zero_copy_only=False), dtype=float) for c in cols]
        finite = np.concatenate([d[np.isfinite(d)] for d in data])
        if finite.size == 0:
            ax.text(0.5, 0.5, "no finite values", ha="center", va="center", transform=ax.transAxes)
            continue
        lo, hi = float(finite.min()), float(finite.max())
        key = suffix.split(".")[-1]
        limit = result.limits.get(key, {}).get("limit")
        if limit is not None:
            vals = limit if isinstance(limit, (list, tuple)) else [limit]
            # show the limit when it is near the data (within the data's span again)
            span = max(hi - lo, 1e-12 * max(abs(hi), 1.0))
            near = [float(v) for v in vals if lo - span <= float(v) <= hi + span]
            far = [float(v) for v in vals if float(v) not in near]
            lo, hi = min([lo, *near]), max([hi, *near])
            _limit_lines(ax, near)
            if far:
                # a limit far from every sample would squeeze the histogram into one bin: say it
                text = ", ".join(f"{v:g}" for v in far)
                ax.text(
                    0.02,
                    0.95,
                    f"limit {text} (off scale)",
                    transform=ax.transAxes,
                    fontsize=7,
                    va="top",
                    color="tab:red",
                )
        bins = np.linspace(lo, hi if hi > lo else lo + 1e-12, 31)
        for c, d in zip(cols, data, strict=True):
            label = c.split(".")[1] if len(cols) > 1 else None
            ax.hist(d[np.isfinite(d)], bins=bins, histtype="step", lw=1.1, label=label)
        ax.ticklabel_format(axis="x", useOffset=False)
        ax.xaxis.set_major_locator(MaxNLocator(4))
        ax.set_xlabel(DEFAULT_METRICS.get(suffix, suffix), fontsize=8)
        ax.set_ylabel("tables")
        if len(cols) > 1:
            ax.legend(fontsize=6, ncol=2)
    for ax in axes[len(panels) :]:
        ax.set_visible(False)
    y = result.summary["yield"]
    fig.suptitle(
        f"{result.summary['samples']} built tables: yield {y['fraction']:.3f} "
        f"({y['confidence']:.0%} CI {y['low']:.3f}–{y['high']:.3f}); dashed: the checks' limits",
        fontsize=9,
    )
    return fig


def plot_sensitivity(result, fig: Figure | None = None, top: int = 6) -> Figure:
    """Spearman's ρ of the sampled tolerances with each failing check's margin (or, when no
    check fails, with the metrics of `summary["sensitivity_metrics"]`), strongest first."""
    summary = result.summary
    rankings = {k: v["ranking"] for k, v in summary.get("sensitivity", {}).items()}
    title = "failing check"
    if not rankings:
        rankings = dict(summary.get("sensitivity_metrics", {}))
        title = "metric (no check failed)"
    n = max(len(rankings), 1)
    ncols = min(2, n)
    nrows = int(np.ceil(n / ncols))
    height = 2.6 * nrows + 0.8
    fig = fig if fig is not None else Figure(figsize=(5.5 * ncols, height))
    axes = np.atleast_1d(fig.subplots(nrows, ncols, squeeze=False)).ravel()
    # margins in inches, so one row of panels keeps room for its labels
    fig.subplots_adjust(
        left=0.2, right=0.97, bottom=0.55 / height, top=1 - 0.45 / height, wspace=0.7, hspace=0.8
    )
    if not rankings:
        axes[0].text(0.5, 0.5, "nothing to rank", ha="center", va="center", transform=axes[0].transAxes)
    for ax, (name, rows) in zip(axes, rankings.items(), strict=False):
        rows = [r for r in rows if r["rho"] is not None][:top][::-1]
        ax.barh(
            [r["input"].removeprefix("tol.") for r in rows],
            [r["rho"] for r in rows],
            color=["tab:red" if r["rho"] < 0 else "tab:blue" for r in rows],
        )
        ax.axvline(0.0, color="k", lw=0.6)
        ax.set_xlim(-1, 1)
        ax.set_title(name.removeprefix("pass.").removeprefix("m."), fontsize=8)
        ax.set_xlabel("Spearman ρ", fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in axes[len(rankings) :]:
        ax.set_visible(False)
    fig.suptitle(f"which tolerance drives each {title}", fontsize=9)
    return fig
