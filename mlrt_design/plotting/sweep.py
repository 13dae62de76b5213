"""Figures of a parameter sweep: each design condition over the grid, and contour maps over two keys.

A check evaluated on every axis (``x.ilc.lifted_norm`` … ``gamma.ilc.lifted_norm``) is drawn
once, as its worst axis at each point (the axis with the smallest relative margin), against
its limit. Failing points are marked; the contour map shades the feasible region (every check
passes) and draws its boundary.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from mlrt_design._atomic import write_bytes_atomically
from mlrt_design._display import DISPLAY_UNITS
from mlrt_design._validate import fail

__all__ = ["family_values", "plot_sweep_contour", "plot_sweep_metrics", "write_sweep_figures"]

_AXES = ("x", "y", "z", "alpha", "beta", "gamma")
_DPI = 110


def _family(name: str) -> str:
    """``m.z.ilc.lifted_norm`` → ``ilc.lifted_norm``; a name without an axis is its own family."""
    body = name.removeprefix("m.")
    head, _, rest = body.partition(".")
    return rest if head in _AXES and rest else body


def family_values(frame, limits) -> dict[str, dict]:
    """Per check family: the worst axis's value at each point, its limit and sense.

    Returns ``{family: {"value": array, "passed": array, "limit": …, "sense": …, "unit": …}}``
    in the order of the checks; the experiments' metrics and ``min_margin`` follow as their own
    families (no limit).
    """
    out: dict[str, dict] = {}
    groups: dict[str, list[str]] = {}
    for col in frame.columns:
        if col.startswith("m."):
            groups.setdefault(_family(col), []).append(col)
    for fam, cols in groups.items():
        values = frame[cols].to_numpy(dtype=float)
        margins = [f"margin.{c[2:]}" for c in cols]
        meta = limits.get(cols[0], {})
        if all(m in frame.columns for m in margins):
            rel = frame[margins].to_numpy(dtype=float)
            # the worst axis: the smallest margin (a missing one counts as the worst)
            pick = np.argmin(np.where(np.isnan(rel), -np.inf, rel), axis=1)
            value = values[np.arange(len(frame)), pick]
            passed = frame[[f"pass.{c[2:]}" for c in cols]].to_numpy(dtype=bool).all(axis=1)
        else:
            value = values[:, 0]
            check = f"pass.{cols[0][2:].removesuffix('.e_rms').removesuffix('.e_max')}.converged"
            # an experiment's metric fails with its run; the smallest margin with the point
            passed = frame[check if check in frame.columns else "passed"].to_numpy(dtype=bool)
        out[fam] = {"value": value, "passed": passed, "limit": meta.get("limit"), "sense": meta.get("sense")}
    return out


def _experiment_unit(result, family: str) -> tuple[str, float]:
    """Display unit and factor of an experiment's error (µm or mrad, as the publication's tables)."""
    if not family.endswith((".e_rms", ".e_max")):
        return "", 1.0
    return DISPLAY_UNITS[result.experiment_unit(family.split(".")[-2])]


def _numeric_keys(result) -> list[str]:
    return [
        k
        for k, v in result.axes.items()
        if all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)
    ]


def _new(fig: Figure | None, rows: int, cols: int, size: tuple[float, float]):
    fig = fig if fig is not None else Figure(figsize=size)
    axes = fig.subplots(rows, cols, squeeze=False)
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.08, top=0.92, wspace=0.35, hspace=0.55)
    return fig, axes


def _draw_limit(ax, limit, sense) -> None:
    if limit is None:
        return
    for bound in limit if isinstance(limit, (list, tuple)) else [limit]:
        ax.axhline(float(bound), color="k", lw=0.9, ls="--", label=f"limit ({sense})")


def plot_sweep_metrics(result, metrics: Sequence[str] | None = None, fig: Figure | None = None) -> Figure:
    """Each check family's worst-axis value over the first numeric key, one line per other-key combination.

    Parameters
    ----------
    result : SweepResult
        A finished sweep, by duck type: ``to_pandas()``, ``axes``, ``limits`` and
        ``experiment_unit(name)``.
    metrics : sequence of str, optional
        Families to draw (``"ilc.lifted_norm"``, ``"min_margin"``, ``"M4.track1-complex.e_rms"``);
        default every family whose value changes over the grid, and ``min_margin``.
    fig : Figure, optional
        Drawn into; a new one by default.

    Returns
    -------
    Figure
    """
    frame = result.to_pandas()
    keys = list(result.axes)
    numeric = _numeric_keys(result)
    x_key = numeric[0] if numeric else keys[0]
    fams = family_values(frame, result.limits)
    if metrics is None:
        names = [
            f for f, d in fams.items() if f == "min_margin" or np.nanmax(d["value"]) > np.nanmin(d["value"])
        ]
        names = names or list(fams)
    else:
        names = list(metrics)
        for name in names:
            if name not in fams:
                fail("metrics", "families of the sweep's metrics (" + ", ".join(fams) + ")", name)
    others = [k for k in keys if k != x_key]
    combos = frame[[f"set.{k}" for k in others]].drop_duplicates().to_numpy().tolist() if others else [[]]
    cols = min(3, len(names))
    rows = math.ceil(len(names) / cols)
    fig, axes = _new(fig, rows, cols, (4.2 * cols, 2.9 * rows + 0.6))
    x_all = frame[f"set.{x_key}"].to_numpy()
    for ax, name in zip(axes.flat, names, strict=False):
        d = fams[name]
        unit, factor = _experiment_unit(result, name)
        for combo in combos[:8]:
            sel = np.ones(len(frame), bool)
            for k, v in zip(others, combo, strict=True):
                sel &= (frame[f"set.{k}"] == v).to_numpy()
            label = ", ".join(
                f"{k.split('.')[-1]}={v:g}" if isinstance(v, float) else f"{k}={v}"
                for k, v in zip(others, combo, strict=True)
            )
            order = np.argsort(x_all[sel], kind="stable") if numeric else slice(None)
            x, y, ok = x_all[sel][order], factor * d["value"][sel][order], d["passed"][sel][order]
            (line,) = ax.plot(x, y, marker="o", ms=3, lw=1.2, label=label or None)
            ax.plot(x[~ok], y[~ok], "x", color="tab:red", ms=7, mew=1.5)
        _draw_limit(ax, d["limit"], d["sense"])
        ax.set_title(f"{name} [{unit}]" if unit else name, fontsize=9)
        ax.set_xlabel(x_key, fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[len(names) :]:
        ax.set_visible(False)
    handles, labels = axes.flat[0].get_legend_handles_labels()
    if others and len(combos) > 1:
        axes.flat[0].legend(handles, labels, fontsize=6, loc="best")
    extra = "" if len(combos) <= 8 else f" (first 8 of {len(combos)} combinations of {', '.join(others)})"
    fig.suptitle(f"design conditions over {x_key}: worst axis, × fails{extra}", fontsize=10)
    return fig


def plot_sweep_contour(
    result, metric: str = "m.min_margin", *, keys: Sequence[str] | None = None, fig: Figure | None = None
) -> Figure:
    """A filled contour map of `metric` over two keys, the feasible region hatched and outlined.

    Parameters
    ----------
    result : SweepResult
        A finished sweep with at least two numeric keys of two or more values (``to_pandas()``,
        ``axes``, ``limits``).
    metric : str
        A column (``"m.min_margin"``, ``"m.z.ilc.lifted_norm"``) or a family (``"ilc.lifted_norm"``,
        its worst axis).
    keys : (str, str), optional
        The keys of the x and y axes; default the first two numeric keys. Further keys are held at
        their first value (named in the title).
    fig : Figure, optional

    Returns
    -------
    Figure
    """
    frame = result.to_pandas()
    numeric = [k for k in _numeric_keys(result) if len(result.axes[k]) >= 2]
    keys = list(keys) if keys is not None else numeric[:2]
    if len(keys) != 2 or any(k not in numeric for k in keys):
        fail("keys", "two swept numeric keys with two or more values each (" + ", ".join(numeric) + ")", keys)
    held = {k: v[0] for k, v in result.axes.items() if k not in keys}
    sel = np.ones(len(frame), bool)
    for k, v in held.items():
        sel &= (frame[f"set.{k}"] == v).to_numpy()
    if metric in frame.columns:
        values = frame[metric].to_numpy(dtype=float)
    else:
        fams = family_values(frame, result.limits)
        if metric not in fams:
            fail("metric", "a metric column or family of the sweep", metric)
        values = fams[metric]["value"]
    xs, ys = (np.array(sorted(set(result.axes[k])), dtype=float) for k in keys)
    z = np.full((ys.size, xs.size), np.nan)
    ok = np.zeros((ys.size, xs.size))
    fx = frame[f"set.{keys[0]}"].to_numpy(dtype=float)[sel]
    fy = frame[f"set.{keys[1]}"].to_numpy(dtype=float)[sel]
    for xv, yv, v, p in zip(fx, fy, values[sel], frame["passed"].to_numpy(dtype=bool)[sel], strict=True):
        i, j = np.searchsorted(ys, yv), np.searchsorted(xs, xv)
        z[i, j], ok[i, j] = v, float(p)
    fig = fig if fig is not None else Figure(figsize=(6.4, 4.8))
    ax = fig.subplots()
    fig.subplots_adjust(left=0.13, right=0.95, bottom=0.12, top=0.82)
    filled = ax.contourf(xs, ys, np.ma.masked_invalid(z), levels=12, cmap="viridis")
    fig.colorbar(filled, ax=ax, label=metric)
    if ok.any() and not ok.all():
        ax.contourf(xs, ys, ok, levels=[0.5, 1.5], colors="none", hatches=["//"])
        ax.contour(xs, ys, ok, levels=[0.5], colors="white", linewidths=2.0)
    gx, gy = np.meshgrid(xs, ys)
    ax.plot(
        gx[ok > 0.5],
        gy[ok > 0.5],
        "o",
        color="white",
        ms=4,
        mec="k",
        mew=0.5,
        clip_on=False,
        label="feasible",
    )
    ax.plot(
        gx[ok < 0.5], gy[ok < 0.5], "x", color="tab:red", ms=6, mew=1.5, clip_on=False, label="a check fails"
    )
    ax.set_xlabel(keys[0])
    ax.set_ylabel(keys[1])
    ax.legend(fontsize=7, loc="lower left", bbox_to_anchor=(0.0, 1.02), ncol=2, frameon=False)
    where = "" if not held else " at " + ", ".join(f"{k}={v}" for k, v in held.items())
    ax.set_title(
        f"{metric} over {keys[0]} × {keys[1]}{where}\nhatched: feasible (every check passes)", fontsize=9
    )
    return fig


def _png(fig: Figure) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=_DPI, metadata={"Software": None})
    return buf.getvalue()


def write_sweep_figures(result, folder: str | Path) -> list[Path]:
    """metrics.png, and contour.png when two numeric keys have two or more values; each written atomically."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = [write_bytes_atomically(folder / "metrics.png", _png(plot_sweep_metrics(result)))]
    if len([k for k in _numeric_keys(result) if len(result.axes[k]) >= 2]) >= 2:
        written.append(write_bytes_atomically(folder / "contour.png", _png(plot_sweep_contour(result))))
    return written
