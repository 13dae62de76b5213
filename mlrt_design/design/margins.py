"""Stability margins, sensitivity peaks, bandwidth and overshoot of a loop (continuous or sampled).

Margins come from `ct.stability_margins(..., returnall=True)`: for continuous loops on the
state-space model (python-control's polynomial method); for sampled loops on an FRD of the
loop on a dense grid up to the Nyquist frequency, whose spline interpolation is exact to
~1e-6 for these smooth responses (tested against a 400 000-point brute-force sweep).

Why not the polynomial method for sampled loops (python-control 0.10; its GitHub issue #523). It finds
|L| = 1 as the roots of num(z)·num(1/z) − den(z)·den(1/z) and keeps those with
||z| − 1| < ε^(1/n) (ε machine precision, n the polynomial's length): 0.018 for the 4th-order
ZOH loop here. The roots come in reciprocal pairs r, 1/r; this loop has a pair *off* the unit
circle at |z| = 1.0098 and 0.9903, arg z = 21.8 rad/s·T, which that tolerance accepts twice as a
"crossover" at 3.47 Hz, where in fact |L| = 10.1 and the phase is −133°, giving the spurious
PM of 46.8° (the true crossover, 37.5 Hz with 66.9°, is reported too). The minimum over
crossovers is then wrong. Tested: every crossover we report has |L| = 1 to 1e-5.

A note on the gain margins of these loops. The plant 1/(θ s²) contributes −180° at every
frequency and the integral action up to −90° more at low frequency, so below some frequency
the phase of L is beyond −180° while |L| > 1: the loop is *conditionally stable*. Reducing the
loop gain by more than the lower gain margin (a factor < 1) moves the crossover into that region
and destabilises it; increasing it by more than the upper gain margin (∞ for the continuous
PID loop, whose phase tends to −180° from above; finite once sampling delays add lag)
does too.
"""

from __future__ import annotations

from dataclasses import dataclass

import control as ct
import numpy as np
import scipy.optimize as so

from mlrt_design.design._freq import markov_parameters, ss_response
from mlrt_design.design.hinf import Peak, complementary_sensitivity, hinf_norm, peak_gain, sensitivity

__all__ = [
    "LoopMargins",
    "loop_margins",
    "closed_loop_pole_bound",
    "frequency_grid",
    "phase_margin_fast",
    "step_overshoot",
]


def frequency_grid(dt: float, *, low: float = 2 * np.pi * 0.01, n: int = 1000, high: float | None = None):
    """Log-spaced angular frequencies [rad/s] from `low` to Nyquist (sampled) or `high`."""
    if dt:
        top = np.pi / dt * (1.0 - 1e-6)
    else:
        top = high if high is not None else 2 * np.pi * 1e4
    return np.geomspace(low, top, n)


def _finite(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


@dataclass(frozen=True)
class LoopMargins:
    """Margins of one loop L (broken at the plant input); frequencies [Hz], delay margin [s]."""

    sampled: bool
    """a sampled (discrete-time) loop"""
    stable: bool
    """closed loop (unity negative feedback of L) stable"""
    pole_bound: float
    """closed loop's largest |z| (sampled) or largest Re(s) [1/s] (continuous)"""
    crossover_hz: float
    """the gain crossover of the smallest phase margin [Hz]"""
    crossovers_hz: tuple[float, ...]
    """every gain crossover |L| = 1 [Hz]"""
    phase_margin_deg: float
    """smallest phase margin over the gain crossovers [deg]"""
    gain_margin_upper: float
    """factor by which the loop gain may grow before instability [-] (inf: none)"""
    gain_margin_lower: float
    """factor below 1 to which the loop gain may shrink (a conditionally stable loop) [-]; 0: none"""
    phase_crossovers_hz: tuple[float, ...]
    """frequencies where the phase of L crosses −180° [Hz]"""
    delay_margin_s: float
    """extra delay the loop tolerates [s]"""
    sensitivity_peak: float
    """Ms = max |1/(1 + L)| [-]"""
    sensitivity_peak_hz: float
    """frequency of Ms [Hz]"""
    complementary_peak: float
    """Mt = max |L/(1 + L)| [-]"""
    complementary_peak_hz: float
    """frequency of Mt [Hz]"""
    bandwidth_hz: float
    """first frequency where |L/(1 + L)| falls below 1/√2 [Hz]; NaN if it never does"""

    @property
    def gain_margin_upper_db(self) -> float:
        return float(20 * np.log10(self.gain_margin_upper)) if np.isfinite(self.gain_margin_upper) else np.inf

    @property
    def gain_margin_lower_db(self) -> float:
        return float(20 * np.log10(self.gain_margin_lower)) if self.gain_margin_lower > 0 else -np.inf

    def to_dict(self) -> dict:
        """JSON-safe dict (None for an infinite margin)."""
        return {
            "sampled": self.sampled,
            "stable": self.stable,
            "pole_bound": self.pole_bound,
            "crossover_hz": self.crossover_hz,
            "crossovers_hz": list(self.crossovers_hz),
            "phase_margin_deg": self.phase_margin_deg,
            "gain_margin_upper": _finite(self.gain_margin_upper),
            "gain_margin_upper_db": _finite(self.gain_margin_upper_db),
            "gain_margin_lower": self.gain_margin_lower,
            "gain_margin_lower_db": _finite(self.gain_margin_lower_db),
            "phase_crossovers_hz": list(self.phase_crossovers_hz),
            "delay_margin_s": _finite(self.delay_margin_s),
            "sensitivity_peak": self.sensitivity_peak,
            "sensitivity_peak_hz": self.sensitivity_peak_hz,
            "complementary_peak": self.complementary_peak,
            "complementary_peak_hz": self.complementary_peak_hz,
            "bandwidth_hz": self.bandwidth_hz,
        }


def _pair(p: Peak) -> tuple[float, float]:
    return p.value, p.w


def loop_margins(loop: ct.StateSpace, *, n_grid: int = 400) -> LoopMargins:
    """Margins of a SISO loop gain L, continuous or sampled.

    Closed-loop stability from the poles of the unity negative feedback of L. The phase margin
    is the smallest over all gain crossovers, and `crossover_hz` is that crossover's. Sampled
    loops: a frequency response on `n_grid` log-spaced points from 0.01 Hz to the Nyquist
    frequency, which python-control interpolates with splines (400 points: margins within
    1e-6 relative of a 10⁴-point grid for these loops; tested).

    Parameters
    ----------
    loop : control.StateSpace
        Strictly proper loop gain, continuous or discrete.
    n_grid : int, optional
        Grid points of a sampled loop's frequency response.

    Returns
    -------
    margins : LoopMargins
        Frequencies [Hz], phase margin [deg], gain margins (ratios; ``*_db`` in dB), delay
        margin [s], sensitivity peaks [-].
    """
    dt = float(loop.dt or 0.0)
    w = frequency_grid(dt, n=n_grid)
    resp = ss_response(loop, w)
    if dt:
        gm, pm, _, wg, wp, _ = ct.stability_margins(ct.frd(resp, w, dt=dt), returnall=True)
    else:
        gm, pm, _, wg, wp, _ = ct.stability_margins(loop, returnall=True)
    gm, pm, wg, wp = (np.atleast_1d(np.asarray(x, dtype=float)) for x in (gm, pm, wg, wp))
    keep = np.isfinite(wp) & (wp > 0)
    pm, wp = pm[keep], wp[keep]
    if pm.size:
        # python-control reports phase margins in (−180, 180]; the margin of a crossover is its
        # distance from −180° either way, |pm| (a crossover whose phase has passed −180° going
        # round, e.g. +156° near the Nyquist frequency, is 24° from it, not −204°; the loop's
        # stability is judged from its poles, `stable`)
        i = int(np.argmin(np.abs(pm)))
        phase_margin, crossover = float(abs(pm[i])), float(wp[i])
        delay = np.where(pm > 0, np.deg2rad(pm) / wp, 0.0)
        delay_margin = float(np.min(delay))
    else:
        phase_margin, crossover, delay_margin = np.inf, np.nan, np.inf
    keep = np.isfinite(gm) & np.isfinite(wg) & (wg > 0)
    gm, wg = gm[keep], wg[keep]
    upper = float(np.min(gm[gm > 1])) if np.any(gm > 1) else np.inf
    lower = float(np.max(gm[gm < 1])) if np.any(gm < 1) else 0.0
    stable, pole_bound = closed_loop_pole_bound(loop)

    def t_mag_v(x):
        lx = ss_response(loop, np.atleast_1d(x))
        return np.abs(lx / (1.0 + lx))

    def t_mag(x):
        return float(t_mag_v(x)[0])

    tmag = np.abs(resp / (1.0 + resp))
    if stable:
        # the ∞-norms of S and T, certified to hinf.RTOL (a sharp peak between grid points included)
        ms, ms_w = _pair(hinf_norm(sensitivity(loop), w=w, values=1.0 / np.abs(1.0 + resp)))
        mt, mt_w = _pair(hinf_norm(complementary_sensitivity(loop), w=w, values=tmag))
    else:
        ms, ms_w = _pair(peak_gain(lambda x: 1.0 / np.abs(1.0 + ss_response(loop, x)), w))
        mt, mt_w = _pair(peak_gain(lambda x: t_mag_v(x), w, values=tmag))
    below = np.nonzero(tmag < 1.0 / np.sqrt(2.0))[0]
    if below.size and below[0] > 0:
        j = below[0]
        bw = so.brentq(lambda x: t_mag(x) - 1.0 / np.sqrt(2.0), w[j - 1], w[j], xtol=1e-10)
    else:
        bw = np.nan
    hz = 1.0 / (2.0 * np.pi)
    return LoopMargins(
        sampled=bool(dt),
        stable=stable,
        pole_bound=pole_bound,
        crossover_hz=crossover * hz,
        crossovers_hz=tuple(float(x) * hz for x in np.sort(wp)),
        phase_margin_deg=phase_margin,
        gain_margin_upper=upper,
        gain_margin_lower=lower,
        phase_crossovers_hz=tuple(float(x) * hz for x in np.sort(wg)),
        delay_margin_s=delay_margin,
        sensitivity_peak=ms,
        sensitivity_peak_hz=ms_w * hz,
        complementary_peak=mt,
        complementary_peak_hz=mt_w * hz,
        bandwidth_hz=float(bw) * hz,
    )


def closed_loop_pole_bound(loop: ct.StateSpace) -> tuple[bool, float]:
    """(stable, bound) of the unity negative feedback of the strictly proper loop gain `loop`.

    bound: spectral radius max |z| (sampled) or spectral abscissa max Re(s) (continuous).
    """
    poles = ct.feedback(loop, 1).poles()
    if loop.dt:
        bound = float(np.max(np.abs(poles)))
        return bound < 1.0, bound
    bound = float(np.max(poles.real))
    return bound < 0.0, bound


def step_overshoot(closed: ct.StateSpace, output: int = 0, input: int = 0) -> float:
    """Overshoot of the unit step response of one channel, 100·(max y − y∞)/y∞.

    Continuous: python-control's ``step_info``. Sampled: the running sum of the Markov
    parameters over as many samples as the slowest closed-loop pole needs to decay to 1e-9,
    y∞ the DC gain, the definition ``step_info`` uses, without its simulation (tested against
    it).

    Parameters
    ----------
    closed : control.StateSpace
        A stable closed loop.
    output, input : int, optional
        The channel.

    Returns
    -------
    overshoot : float
        [%].
    """
    if not closed.dt:
        return float(ct.step_info(closed[output, input])["Overshoot"])
    rho = float(np.max(np.abs(np.linalg.eigvals(closed.A))))
    if rho >= 1.0:
        return float("nan")
    n = int(min(max(np.ceil(np.log(1e-9) / np.log(rho)), 10), 200_000))
    y = np.cumsum(markov_parameters(closed, n, output=output, input=input))
    final = float(np.real(ss_response(closed, np.array([0.0]), output=output, input=input)[0]))
    return float(max(0.0, 100.0 * (np.max(y) - final) / final))


def phase_margin_fast(
    loop: ct.StateSpace, w: np.ndarray, *, response: np.ndarray | None = None
) -> tuple[float, bool]:
    """(smallest phase margin [deg] over the gain crossovers on grid w, closed-loop stable) — for searches.

    Crossovers located by log-linear interpolation of |L| between grid points; the margin of
    each is the distance of its phase from −180° either way, in [0°, 180°], as in `loop_margins`,
    with which it agrees to the grid resolution (tested).
    """
    a = loop.A - loop.B @ loop.C  # unity negative feedback of a strictly proper L
    poles = np.linalg.eigvals(a)
    stable = bool(np.all(np.abs(poles) < 1.0)) if loop.dt else bool(np.all(poles.real < 0.0))
    resp = ss_response(loop, w) if response is None else response
    lm = np.log(np.abs(resp))
    idx = np.nonzero(np.sign(lm[:-1]) != np.sign(lm[1:]))[0]
    if idx.size == 0:
        return np.inf, stable
    lw = np.log(w)
    wc = np.exp(lw[idx] - lm[idx] * (lw[idx + 1] - lw[idx]) / (lm[idx + 1] - lm[idx]))
    phase = np.angle(ss_response(loop, wc), deg=True)
    return float(np.min(np.abs(np.mod(phase, 360.0) - 180.0))), stable
