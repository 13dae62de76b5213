"""Figure of the exported controller's timing: the per-sample execution time's histogram."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

__all__ = ["plot_step_times"]


def plot_step_times(timing, fig: Figure | None = None) -> Figure:
    """Histogram of the per-sample times of an `export.timing.Timing` (by duck type: ``step`` [s],
    ``step_preempted``, ``cflags``), log counts, with the median, the 99.9th percentile and the
    20 µs target drawn; pre-empted samples (the process switched out) drawn apart. The axis ends at
    1.5× the 99.9th percentile of the samples not pre-empted; longer ones are in the last bin.

    Parameters
    ----------
    timing : Timing
        The measured samples.
    fig : Figure, optional
        Drawn into; a new one otherwise.
    """
    fig = fig if fig is not None else Figure(figsize=(7.0, 3.2))
    ax = fig.subplots()
    fig.subplots_adjust(left=0.09, right=0.98, bottom=0.16, top=0.9)
    us = 1e6 * np.asarray(timing.step, dtype=float)
    pre = np.asarray(timing.step_preempted, dtype=bool)
    clean = us[~pre]
    # the axis spans the samples not pre-empted up to 1.5× their 99.9th percentile; the rest
    # (pre-emption's milliseconds included) is counted in the last bin
    top = float(np.quantile(clean, 0.999)) if clean.size else float(np.max(us, initial=1.0))
    hi = max(25.0, 1.5 * top)
    bins = np.linspace(0.0, hi, 120)
    clipped = np.minimum(us, hi)
    ax.hist(clipped[~pre], bins=bins, color="tab:blue", label="samples")
    if pre.any():
        ax.hist(clipped[pre], bins=bins, color="tab:orange", label="pre-empted (switched out)")
    ax.set_yscale("log")
    ax.set_xlim(0.0, hi)
    med, p999 = float(np.median(us)), float(np.quantile(us, 0.999))
    ax.axvline(med, color="k", lw=1.0, label=f"median {med:.1f} µs")
    if p999 < hi:
        ax.axvline(p999, color="k", lw=1.0, ls=":", label=f"99.9th {p999:.1f} µs")
    else:  # pre-emption sets it: off the axis
        ax.plot([], [], " ", label=f"99.9th {p999:.0f} µs (off the axis)")
    ax.axvline(20.0, color="tab:red", lw=1.2, ls="--", label="target 20 µs (2 % of 1 ms)")
    ax.set_xlabel(f"time per sample [µs] ({int(np.sum(us >= hi))} samples ≥ {hi:.0f} µs in the last bin)")
    ax.set_ylabel("samples")
    ax.set_title(f"{us.size} samples, {' '.join(timing.cflags)}", fontsize=9)
    ax.legend(fontsize=8, loc="upper right")
    return fig
