"""Figures of the frequency-domain design: Bode, Nyquist, sensitivity, DOB, ILC learning factor."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import FormatStrFormatter, LogLocator, ScalarFormatter

__all__ = [
    "plot_pid",
    "plot_dob",
    "plot_sigma_sweep",
    "plot_learning_factor",
    "plot_observer_tradeoff",
    "plot_learning_comparison",
]

_CONT, _SAMP, _DOB = "tab:blue", "tab:orange", "tab:red"
_METHOD_COLOURS = {
    "zoh": "tab:green",
    "tustin": "tab:orange",
    "forward-euler": "tab:purple",
    "backward-euler": "tab:brown",
}


#: margins of a new figure [inch]: left of the axes (tick labels and the y label), right, below
#: (tick labels and the x label), above (a title; `_SUPTITLE` more for a figure title), between
#: axes side by side (the right one's tick labels and y label) and one above the other (tick
#: labels and an x label, or only a little when the x axis is shared)
_MARGINS = {"left": 0.9, "right": 0.2, "bottom": 0.55, "top": 0.35, "beside": 0.95, "below": 0.6}
_SHARED_BELOW, _SUPTITLE = 0.12, 0.1


def _new(fig: Figure | None, rows: int, cols: int, size: tuple[float, float], *, suptitle=False, **kw):
    """`fig` (or a new Figure of `size` [inch]) with rows × cols axes (`kw` to `Figure.subplots`).

    A new figure gets fixed margins (`_MARGINS`) instead of a layout engine: constrained layout
    measures every tick label of the log axes before drawing, which took about 45 % of the design
    figures' time (0.69 → 0.38 s for the observer figure, 2.5 → 1.4 s for one axis's six).
    """
    if fig is not None:
        return fig, fig.subplots(rows, cols, squeeze=False, **kw)
    fig = Figure(figsize=size)
    axes = fig.subplots(rows, cols, squeeze=False, **kw)
    m, (width, height) = _MARGINS, size
    top = m["top"] + (_SUPTITLE if suptitle else 0.0)
    below = _SHARED_BELOW if kw.get("sharex") else m["below"]
    axis_width = (width - m["left"] - m["right"] - (cols - 1) * m["beside"]) / cols
    axis_height = (height - m["bottom"] - top - (rows - 1) * below) / rows
    fig.subplots_adjust(
        left=m["left"] / width,
        right=1.0 - m["right"] / width,
        bottom=m["bottom"] / height,
        top=1.0 - top / height,
        wspace=m["beside"] / axis_width,
        hspace=below / axis_height,
    )
    return fig, axes


def _phase_deg(resp):
    ok = np.isfinite(resp)
    phase = np.rad2deg(np.unwrap(np.angle(resp[ok])))
    phase -= 360.0 * np.round((phase[0] + 180.0) / 360.0)  # start near −180 ± 90°
    return ok, phase


def _bode(pid, fig):
    """Continuous loop and the sampled loop of every discretisation method (the configured one bold)."""
    fig, axes = _new(fig, 2, 1, (7.5, 6.5), sharex=True)
    f = pid.frequencies_hz
    curves = [(pid.loop_continuous, "continuous", _CONT, pid.continuous, 2.0)]
    for method, resp in pid.loop_by_method.items():
        bold = method == pid.discretization
        label = f"sampled, {method}" + (" (configured)" if bold else "")
        curves.append(
            (resp, label, _METHOD_COLOURS.get(method, _SAMP), pid.by_method[method], 2.0 if bold else 0.9)
        )
    for resp, label, colour, m, lw in curves:
        ok, phase = _phase_deg(resp)
        axes[0, 0].loglog(
            f[ok],
            np.abs(resp[ok]),
            color=colour,
            lw=lw,
            label=f"{label}: {m.phase_margin_deg:.1f}° at {m.crossover_hz:.1f} Hz",
        )
        axes[1, 0].semilogx(f[ok], phase, color=colour, lw=lw)
        axes[1, 0].plot([m.crossover_hz], [m.phase_margin_deg - 180.0], "o", color=colour, ms=4)
    axes[0, 0].axhline(1.0, color="k", lw=0.6)
    axes[1, 0].axhline(-180.0, color="k", lw=0.6)
    for ax in axes[:, 0]:  # the sampled responses end at the Nyquist frequency
        ax.axvline(f[np.isfinite(pid.loop_sampled)].max(), color="grey", ls=":", lw=0.8)
    axes[0, 0].set_ylabel("|L| [-]")
    axes[1, 0].set_ylabel("∠L [deg]")
    axes[1, 0].set_xlabel("f [Hz] (dotted: Nyquist frequency)")
    axes[1, 0].set_ylim(-300, -90)
    axes[0, 0].legend(fontsize=7, title="PM at crossover", title_fontsize=7)
    axes[0, 0].set_title(
        f"loop gain of axis {pid.axis} (broken at the plant input, delay {pid.delay_samples})"
    )
    return fig


def _nyquist(pid, fig):
    fig, axes = _new(fig, 1, 1, (5.5, 5.5))
    ax = axes[0, 0]
    for resp, label, colour in (
        (pid.loop_continuous, "continuous", _CONT),
        (pid.loop_sampled, f"sampled ({pid.discretization})", _SAMP),
    ):
        r = resp[np.isfinite(resp)]
        ax.plot(r.real, r.imag, color=colour, label=label + " (dashed: ω < 0)")
        ax.plot(r.real, -r.imag, color=colour, ls="--", lw=0.6)
    t = np.linspace(0, 2 * np.pi, 200)
    ms = pid.continuous.sensitivity_peak
    ax.plot(np.cos(t), np.sin(t), color="k", lw=0.5)
    ax.plot(
        -1 + np.cos(t) / ms, np.sin(t) / ms, color=_CONT, lw=0.5, ls=":", label=f"1/Ms circle (Ms {ms:.2f})"
    )
    ax.plot([-1], [0], "k+", ms=10)
    ax.set_xlim(-3, 1)
    ax.set_ylim(-2, 2)
    ax.set_aspect("equal")
    ax.set_xlabel("Re L")
    ax.set_ylabel("Im L")
    ax.legend(fontsize=8)
    ax.set_title(f"Nyquist, axis {pid.axis}")
    return fig


def _sensitivity(pid, fig):
    fig, axes = _new(fig, 1, 1, (7.0, 4.0))
    ax = axes[0, 0]
    f = pid.frequencies_hz
    for resp, label, colour, m in (
        (pid.loop_continuous, "continuous", _CONT, pid.continuous),
        (pid.loop_sampled, "sampled", _SAMP, pid.sampled),
    ):
        ok = np.isfinite(resp)
        ax.loglog(
            f[ok], 1 / np.abs(1 + resp[ok]), color=colour, label=f"|S| {label} (Ms {m.sensitivity_peak:.2f})"
        )
        ax.loglog(
            f[ok],
            np.abs(resp[ok] / (1 + resp[ok])),
            color=colour,
            ls="--",
            label=f"|T| {label} (Mt {m.complementary_peak:.2f})",
        )
    ax.axhline(1.0, color="k", lw=0.6)
    ax.set_xlabel("f [Hz]")
    ax.set_ylabel("gain [-]")
    ax.legend(fontsize=8)
    ax.set_title(f"sensitivity and complementary sensitivity, axis {pid.axis}")
    return fig


def plot_pid(pid, kind: str = "bode", fig: Figure | None = None) -> Figure:
    """A `PidAnalysis` as a Bode ("bode"), Nyquist ("nyquist") or sensitivity ("sensitivity") plot."""
    kinds = {"bode": _bode, "nyquist": _nyquist, "sensitivity": _sensitivity}
    if kind not in kinds:
        from mlrt_design.errors import MlrtInputError

        raise MlrtInputError(f"`kind` must be one of {', '.join(kinds)}; got {kind!r}")
    return kinds[kind](pid, fig)


def plot_dob(dob, fig: Figure | None = None) -> Figure:
    """A `DobAnalysis`: disturbance→position and noise→input gains, PID alone and with the DOB (sampled)."""
    fig, axes = _new(fig, 1, 2, (11.0, 4.0))
    f = dob.frequencies_hz
    ax = axes[0, 0]
    ax.loglog(f, dob.rejection_pid, color=_CONT, label="PID alone")
    ax.loglog(f, dob.rejection_dob, color=_DOB, label=f"PID + DOB (σ = {dob.sigma:g} rad/s)")
    ax.axvline(
        dob.bandwidth_hz, color="k", ls=":", lw=0.8, label=f"estimate bandwidth {dob.bandwidth_hz:.0f} Hz"
    )
    ax.set_xlabel("f [Hz]")
    ax.set_ylabel("|y/d| [m/N or rad/(N·m)]")
    ax.set_title(f"disturbance rejection, axis {dob.axis}")
    ax.legend(fontsize=8)
    ax = axes[0, 1]
    ax.loglog(f, dob.noise_pid, color=_CONT, label="PID alone")
    ax.loglog(f, dob.noise_dob, color=_DOB, label="PID + DOB")
    ax.set_xlabel("f [Hz]")
    ax.set_ylabel("|u/n| [N/m or N·m/rad]")
    ax.set_title("sensor noise → input")
    ax.legend(fontsize=8)
    return fig


def plot_sigma_sweep(dob, fig: Figure | None = None) -> Figure:
    """A `DobAnalysis`: sampled-loop PM and Ms against the observer gain σ, with the bounds and limits."""
    fig, axes = _new(fig, 2, 1, (7.0, 6.0), sharex=True)
    sw, c = dob.sweep, dob.configured
    sigma = np.asarray(sw.sigma, dtype=float)
    for pm, ms, stable, ls, label in (
        (sw.phase_margin_deg, sw.sensitivity_peak, sw.stable, "-", "configured delay"),
        (
            sw.phase_margin_deg_delay_1,
            sw.sensitivity_peak_delay_1,
            sw.stable_delay_1,
            "--",
            "one more sample of delay",
        ),
    ):
        # margins of an unstable closed loop mean nothing: drawn only where it is stable, the
        # unstable σ marked on the axis
        unstable = ~np.asarray(stable, dtype=bool)
        pm_s = np.where(unstable, np.nan, np.asarray(pm, dtype=float))
        ms_s = np.where(unstable, np.nan, np.asarray(ms, dtype=float))
        axes[0, 0].semilogx(sigma, pm_s, color=_DOB, ls=ls, label=label)
        axes[1, 0].loglog(sigma, ms_s, color=_DOB, ls=ls, label=label)
        if unstable.any():
            for ax in axes[:, 0]:
                ax.plot(
                    sigma[unstable],
                    np.full(int(unstable.sum()), 0.02),
                    "x",
                    color=_DOB,
                    ms=6,
                    transform=ax.get_xaxis_transform(),
                    label=f"unstable ({label})" if ax is axes[0, 0] else None,
                )
    axes[0, 0].axhline(
        dob.min_phase_margin_deg, color="k", lw=0.8, label=f"PM bound {dob.min_phase_margin_deg:g}°"
    )
    axes[1, 0].axhline(dob.max_sensitivity, color="k", lw=0.8, label=f"Ms bound {dob.max_sensitivity:g}")
    for ax in axes[:, 0]:
        ax.axvline(dob.sigma, color="grey", ls=":", lw=1.0)
    for limit in (c.max_sigma_ms, c.max_sigma_ms_one_delay):
        if np.isfinite(limit) and limit > 0:
            axes[1, 0].plot([limit], [dob.max_sensitivity], "o", color="k", ms=5)
    axes[0, 0].set_ylabel("phase margin [deg]")
    axes[1, 0].set_ylabel("Ms [-]")
    axes[1, 0].yaxis.set_major_formatter(ScalarFormatter())
    axes[1, 0].yaxis.set_minor_formatter(ScalarFormatter())
    axes[1, 0].set_xlabel(
        f"observer gain σ [rad/s] (dotted: configured σ = {dob.sigma:g}; dots: largest σ with Ms ≤ bound)"
    )
    axes[0, 0].legend(fontsize=8)
    axes[1, 0].legend(fontsize=8)
    axes[0, 0].set_title(f"sampled loop with the observer against σ, axis {dob.axis}")
    return fig


def plot_learning_factor(ilc, fig: Figure | None = None) -> Figure:
    """An `IlcAnalysis`: |Q(1 − N_r G_ILC)| against frequency, with the convergence line at 1."""
    fig, axes = _new(fig, 1, 1, (7.0, 4.0))
    ax = axes[0, 0]
    f = ilc.frequencies_hz
    ax.semilogx(f, ilc.factor_continuous, color=_CONT, label=f"continuous (max {ilc.continuous.norm:.4f})")
    ax.semilogx(f, ilc.factor_sampled, color=_SAMP, label=f"sampled (max {ilc.sampled.norm:.4f})")
    ax.semilogx(
        f,
        ilc.factor_sampled_dob,
        color=_DOB,
        ls="--",
        label=f"sampled, with DOB (max {ilc.sampled_with_dob.norm:.4f})",
    )
    ax.axhline(1.0, color="k", lw=1.0, label="convergence limit")
    ax.set_xlabel("f [Hz]")
    ax.set_ylabel("|Q(1 − N_r·G_ILC)|")
    ax.set_title(f"ILC learning factor, axis {ilc.axis} ({ilc.filtering}; lifted σ̄ = {ilc.lifted_norm:.4f})")
    ax.legend(fontsize=8)
    return fig


def plot_observer_tradeoff(tradeoff, fig: Figure | None = None, *, marks=()) -> Figure:
    """Rejection at 2 Hz against the worst Ms over the family and against the noise gain, σ along
    the curve (`design.observer_synthesis.ObserverTradeoff`); `marks`: (label, metrics dict) points
    (keys rejection_2hz, ms_family, noise_gain), e.g. the publication's and the tuned design."""
    fig, axes = _new(fig, 1, 2, (10.0, 4.2), suptitle=True)
    ok = np.isfinite(tradeoff.ms_family)
    for ax, key, bound, name in (
        (axes[0, 0], "ms_family", tradeoff.max_sensitivity, "Ms, worst over the family"),
        (
            axes[0, 1],
            "noise_gain",
            tradeoff.max_noise_gain_ratio,
            "noise gain (noise → input peak, DOB / PID)",
        ),
    ):
        x, y = getattr(tradeoff, key)[ok], tradeoff.rejection_2hz[ok]
        feas = tradeoff.feasible[ok]
        ax.loglog(x, y, "-", color="0.6", lw=1.0)
        ax.loglog(x[feas], y[feas], "o", color=_CONT, ms=4, label="feasible σ")
        ax.loglog(x[~feas], y[~feas], "x", color="0.4", ms=4, label="infeasible σ")
        for i in (0, int(np.argmin(np.abs(np.log(tradeoff.sigma[ok]) - np.log(1000.0))))):
            ax.annotate(
                f"σ = {tradeoff.sigma[ok][i]:.3g}",
                (x[i], y[i]),
                fontsize=7,
                xytext=(4, 4),
                textcoords="offset points",
            )
        ax.axvline(bound, color="k", ls=":", lw=0.8, label=f"bound {bound:g}")
        for (label, m), colour in zip(marks, ("tab:red", "tab:green", "tab:purple"), strict=False):
            if m.get(key) is not None and np.isfinite(m[key]):
                ax.loglog([m[key]], [m["rejection_2hz"]], "*", color=colour, ms=11, label=label)
        for axis in (ax.xaxis, ax.yaxis):  # plain numbers at 1, 2, 5 per decade
            axis.set_minor_locator(LogLocator(subs=(2.0, 5.0)))
            axis.set_major_formatter(FormatStrFormatter("%g"))
            axis.set_minor_formatter(FormatStrFormatter("%g"))
        ax.set_xlabel(name)
        ax.set_ylabel("rejection at 2 Hz, |T_dy| DOB / PID alone")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(
        f"Observer trade-off against σ (velocity filter {tradeoff.velocity_filter_hz:.0f} Hz)", fontsize=10
    )
    return fig


def plot_learning_comparison(frequencies_hz, curves, fig: Figure | None = None, *, band_hz=None) -> Figure:
    """Learning factor |λ(f)| of several designs: `curves` maps a label to (nominal, worst over the
    family) arrays on `frequencies_hz` [Hz]; the learning band's edge `band_hz` [Hz] dotted."""
    fig, axes = _new(fig, 1, 1, (7.5, 4.2))
    ax = axes[0, 0]
    for (label, (nominal, worst)), colour in zip(
        curves.items(), ("tab:red", "tab:green", "tab:blue"), strict=False
    ):
        ax.semilogx(frequencies_hz, nominal, color=colour, lw=1.6, label=f"{label}, nominal loop")
        ax.semilogx(
            frequencies_hz, worst, color=colour, lw=0.9, ls="--", label=f"{label}, worst family member"
        )
    ax.axhline(1.0, color="k", lw=0.8)
    if band_hz:
        ax.axvline(band_hz, color="k", ls=":", lw=0.8, label=f"learning band edge {band_hz:g} Hz")
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("learning factor |Q(1 − L·N_r)|")
    ax.set_ylim(0.0, 1.2)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    return fig
