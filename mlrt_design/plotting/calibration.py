"""Figures of a calibration: simulated / measured per cell before and after, and the Jacobian's singular values.

The result is taken by duck type (a `calibration.CalibrationResult`: ``cells()``,
``singular_values`` and ``weak_direction``, the identifiability threshold).
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from mlrt_design.plotting.measured import AGREEMENT_FACTOR

__all__ = ["plot_calibration"]


def plot_calibration(result, fig: Figure | None = None) -> Figure:
    """Left: simulated / measured of every cell (log axis) for the default model (open grey) and
    the calibrated one (filled red: fitted, blue: held out), the band 1/1.5 … 1.5 shaded. Right:
    singular values of the range-scaled whitened Jacobian (below `result.weak_direction`, dashed: a
    direction the data cannot see)."""
    cells = result.cells()
    fig = fig if fig is not None else Figure(figsize=(9.0, 0.25 * max(len(cells), 6) + 1.4))
    ax, ax_sv = fig.subplots(1, 2, gridspec_kw={"width_ratios": [3, 1]})
    fig.subplots_adjust(left=0.27, right=0.98, bottom=0.1, top=0.88, wspace=0.35)
    y = np.arange(len(cells))
    ax.axvspan(
        1 / AGREEMENT_FACTOR, AGREEMENT_FACTOR, color="0.9", label=f"within a factor {AGREEMENT_FACTOR:g}"
    )
    ax.axvline(1.0, color="0.5", lw=0.8)
    default = [c["ratio_default"] or np.nan for c in cells]
    ax.plot(default, y, "o", mfc="none", color="0.45", ms=5, label="default model")
    for used, colour in (("fitted", "tab:red"), ("held out", "tab:blue")):
        rows = [i for i, c in enumerate(cells) if c["used"] == used]
        if rows:
            ax.plot(
                [cells[i]["ratio_calibrated"] or np.nan for i in rows],
                rows,
                "o",
                color=colour,
                ms=4,
                label=f"calibrated ({used})",
            )
    ax.set_xscale("log")
    ax.set_yticks(y, [f"{c['controller']} {c['scenario']} {c['index']}" for c in cells], fontsize=7)
    ax.invert_yaxis()
    ax.set_xlabel("simulated / measured")
    ax.set_title("Measured against simulated", fontsize=9, pad=20)
    # above the axes: inside, it hid the last rows' markers
    ax.legend(fontsize=7, loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=3, frameon=False)
    sv = np.asarray(result.singular_values)
    ax_sv.bar(np.arange(1, sv.size + 1), np.maximum(sv, 1e-6), color="tab:gray")
    ax_sv.axhline(result.weak_direction, color="tab:red", lw=0.8, ls="--")
    ax_sv.set_xticks(np.arange(1, sv.size + 1))
    ax_sv.set_yscale("log")
    ax_sv.set_xlabel("direction")
    ax_sv.set_ylabel("singular value")
    ax_sv.set_title("Identifiability", fontsize=9)
    return fig
