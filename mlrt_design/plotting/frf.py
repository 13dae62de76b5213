"""Figure of a measured frequency response against the model and the plant family's envelope.

Arrays only (duck type, no domain import): frequencies [Hz], the measured and the model's complex
response, the envelope's magnitude band [unit of the response] and phase band of P/P_model [deg],
optionally the measured points' confidence radius and the frequencies the envelope misses.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from mlrt_design.plotting.simulation import _new

__all__ = ["plot_frf_envelope"]


def plot_frf_envelope(
    frequencies_hz,
    measured,
    model,
    envelope,
    *,
    radius=None,
    outside_hz=(),
    fig: Figure | None = None,
) -> Figure:
    """|P| (top), |P/P_model| (middle) and the phase of P/P_model (bottom) against frequency: the
    model's response, the family's envelope shaded, the measured points with their confidence
    bounds, and the points outside the envelope ringed.

    Parameters
    ----------
    frequencies_hz : array_like
        The measured points [Hz].
    measured, model : array_like of complex
        The measured and the model's (nominal) response on them.
    envelope : mapping
        "mag_low", "mag_high" [unit of the response]; "phase_low_deg", "phase_high_deg" [deg, of
        P/P_model] (`design.frf_checks.family_envelope` gives them).
    radius : array_like, optional
        Confidence radius of each measured point [unit of the response] (error bars).
    outside_hz : array_like, optional
        Frequencies [Hz] where the measurement lies outside the envelope.
    """
    f = np.asarray(frequencies_hz, dtype=float)
    g = np.asarray(measured, dtype=complex)
    m = np.asarray(model, dtype=complex)
    r = None if radius is None else np.nan_to_num(np.asarray(radius, dtype=float), nan=0.0)
    out = np.isin(f, np.asarray(outside_hz, dtype=float))
    fig, axes = _new(fig, 3, 1, (7.0, 7.5))
    top, mid, bottom = axes[0, 0], axes[1, 0], axes[2, 0]
    # |P|: the model and the measurement
    top.fill_between(
        f,
        envelope["mag_low"],
        envelope["mag_high"],
        color="tab:blue",
        alpha=0.2,
        lw=0,
        label="family envelope",
    )
    top.loglog(f, np.abs(m), color="tab:blue", lw=1.2, label="model (nominal)")
    top.loglog(f, np.abs(g), "k.", ms=3, label="measured")
    # |P / P_model| and the phase of P / P_model: the envelope at its own scale
    rel = np.abs(g / m)
    ph = np.degrees(np.angle(g / m))
    mid.fill_between(
        f,
        envelope["mag_low"] / np.abs(m),
        envelope["mag_high"] / np.abs(m),
        color="tab:blue",
        alpha=0.2,
        lw=0,
    )
    mid.axhline(1.0, color="tab:blue", lw=1.2)
    bottom.fill_between(
        f, envelope["phase_low_deg"], envelope["phase_high_deg"], color="tab:blue", alpha=0.2, lw=0
    )
    bottom.axhline(0.0, color="tab:blue", lw=1.2)
    if r is not None and np.any(r > 0):
        lo = np.minimum(r, np.abs(g) * (1 - 1e-3))
        mid.errorbar(
            f, rel, yerr=(lo / np.abs(m), r / np.abs(m)), fmt="none", ecolor="0.5", lw=0.6, label="95 % bound"
        )
        dph = np.degrees(np.arcsin(np.minimum(r / np.abs(g), 1.0)))
        bottom.errorbar(f, ph, yerr=dph, fmt="none", ecolor="0.5", lw=0.6)
    mid.semilogx(f, rel, "k.", ms=3)
    bottom.semilogx(f, ph, "k.", ms=3)
    if np.any(out):
        top.plot(f[out], np.abs(g[out]), "o", mfc="none", mec="tab:red", ms=7, label="outside the envelope")
        mid.plot(f[out], rel[out], "o", mfc="none", mec="tab:red", ms=7)
        bottom.plot(f[out], ph[out], "o", mfc="none", mec="tab:red", ms=7)
    top.set_ylabel("|P|")
    top.legend(fontsize=7, loc="lower left")
    mid.set_xscale("log")
    mid.set_ylabel("|P / P_model|")
    if r is not None and np.any(r > 0):
        mid.legend(fontsize=7, loc="best")
    bottom.set_xscale("log")
    bottom.set_ylabel("phase of P / P_model [°]")
    bottom.set_xlabel("f [Hz]")
    for ax in (top, mid, bottom):
        ax.grid(True, which="both", lw=0.3)
    return fig
