"""Bandwidth of the disturbance observer's estimate D̂ (Eq. 15–16): nominal σ/2π and effective.

The nominal bandwidth σ/2π holds for an exact velocity; the observer differentiates a filtered
position, so the effective bandwidth, disturbance → estimate with the velocity filter (and the
sampled loop's discretisation and measurement lag), is lower. Both are reported side by side.
"""

from __future__ import annotations

import functools

import control as ct
import numpy as np
import scipy.optimize as so

from mlrt_design.config import Config
from mlrt_design.design._freq import ss_response
from mlrt_design.design.loops import _lagged_sampled_plant, measurement_lag
from mlrt_design.design.observer import observer_from_parameters
from mlrt_design.dynamics import axis_inertia

__all__ = ["effective_bandwidth_hz", "estimate_bandwidth_hz"]


def estimate_bandwidth_hz(sigma: float, lowpass_hz: float) -> float:
    """−3 dB bandwidth of the estimate, D̂/D = σ/(s + σ), times ω_l/(s + ω_l) with the low-pass.

    Parameters
    ----------
    sigma : float
        Observer gain σ [rad/s].
    lowpass_hz : float
        Cut-off of the low-pass on D̂ [Hz]; 0 or less for none.

    Returns
    -------
    bandwidth : float
        [Hz]; σ/(2π) without the low-pass.

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, "Development of Magnetically Levitated Rotary Table for
       Repetitive Trajectory Tracking", Sensors 22 (2022) 4270, Sect. 3, Eq. 15 (D̂ follows D through a first-order lag of bandwidth σ).
    """
    if lowpass_hz <= 0:
        return sigma / (2.0 * np.pi)
    wl = 2.0 * np.pi * lowpass_hz

    def mag(w):
        return sigma / np.hypot(w, sigma) * wl / np.hypot(w, wl) - 1.0 / np.sqrt(2.0)

    return so.brentq(mag, 1e-9, min(sigma, wl)) / (2.0 * np.pi)


def effective_bandwidth_hz(
    config: Config,
    axis: str,
    *,
    sigma: float | None = None,
    velocity_filter_hz: float | None = None,
    lowpass_hz: float | None = None,
    sampled: bool = True,
) -> float:
    """−3 dB bandwidth [Hz] of the estimate, disturbance D → D̂, *with* the velocity filter (Eq. 15–16).

    `estimate_bandwidth_hz` is σ/2π, the bandwidth of D̂/D = σ/(s + σ) for an exact velocity.
    The observer differentiates a filtered velocity x̂2 = s/(s/ω_v + 1)·y instead, so with the
    control input's path cancelled (u = 0) D̂/D = σ/(s + σ) · ω_v/(s + ω_v) (· ω_l/(s + ω_l)
    with the low-pass): two lags, and a lower −3 dB point (113.8 Hz for σ = 1000 rad/s and a
    200 Hz filter, against σ/2π = 159.2 Hz). `sampled` (default): the discrete observer on the
    ZOH-sampled plant seen through the median filter's lag (`loops.measurement_lag`), D held
    over the sample; the exact discretisation's gain σ_d = (1 − e^(−σT))/T < σ lowers it
    further (109 Hz at T = 1 ms). Other parameters: None takes the configured value.

    Parameters
    ----------
    config : Config
        Sample time, θ of `axis` and the observer's configured parameters.
    axis : str
        The axis (the ratio D̂/D does not depend on θ; θ only fixes the units).
    sigma : float, optional
        Observer gain σ [rad/s].
    velocity_filter_hz, lowpass_hz : float, optional
        Velocity filter bandwidth and low-pass on D̂ (0: off) [Hz].
    sampled : bool
        Discrete observer and sampled plant (True) or the continuous transfer function.

    Returns
    -------
    float
        The −3 dB frequency of |D̂/D| [Hz] (its DC gain is 1); inf if it stays above −3 dB
        up to the Nyquist frequency.

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, Sensors 22 (2022) 4270, Sect. 3, Eq. 15–16.
    """
    obs = config.observer
    sig = float(obs.sigma if sigma is None else sigma)
    fv = float(obs.velocity_filter_hz if velocity_filter_hz is None else velocity_filter_hz)
    lp = float(obs.lowpass_hz if lowpass_hz is None else lowpass_hz)
    ts = config.actuation.sample_time
    if sampled:
        resp = _estimate_response(float(axis_inertia(config, axis)), sig, fv, lp, ts, measurement_lag(config))
        w_max = np.pi / ts
    else:
        wv, wl = 2.0 * np.pi * fv, 2.0 * np.pi * lp

        def resp(w):
            s = 1j * np.asarray(w, dtype=float)
            h = sig / (s + sig) * wv / (s + wv)
            return h * wl / (s + wl) if lp > 0 else h

        w_max = 10.0 * max(sig, wv)
    w = np.geomspace(1e-2, w_max, 2000)
    excess = np.abs(resp(w)) - 1.0 / np.sqrt(2.0)
    below = np.nonzero(excess < 0)[0]
    if not below.size:
        return float("inf")
    i = int(below[0])
    root = so.brentq(lambda x: float(np.abs(resp(np.array([x]))[0])) - 1.0 / np.sqrt(2.0), w[i - 1], w[i])
    return float(root / (2.0 * np.pi))


@functools.lru_cache(maxsize=64)
def _estimate_response(theta: float, sigma: float, fv: float, lp: float, ts: float, lag: float):
    """ω ↦ D̂/D of the sampled observer on the sampled plant (u = 0), D as an acceleration."""
    plant = _lagged_sampled_plant(theta, ts, lag)
    o = observer_from_parameters(theta, sigma, lp, fv, ts)
    # y input only (u = 0), output D̂ = u_d/θ; the plant driven by the force θ·D
    o_y = ct.ss(o.A, o.B[:, :1], o.C / theta, o.D[:, :1] / theta, ts)
    chain = ct.series(plant * theta, o_y)
    return lambda w: ss_response(chain, w)
