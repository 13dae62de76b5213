"""Iterative learning control (Eq. 18–25): Q filter, G_ILC, the trial update and its lifted form.

Trial update (Eq. 18): u_k = Q·(u_{k−1} + G_ILC·e_{k−1}) on the N samples of a stored trial,
N = round(period·f_s) for the period of the repeated reference: the trial lengths of the
experiments are `trial_lengths(config)` (2000 for Track1/Track2, 400 for the circle at 1 kHz;
from `mlrt_design.config.experiments`, which the simulation's scenarios use as well).

- Q: the second-order low-pass ω_q²/(s² + 2ζω_q s + ω_q²) (config.ilc.q_cutoff_hz, q_damping),
  discretised by Tustin with prewarping at ω_q (cut-off kept exactly; |Q_d| ≤ 1 for ζ ≥ 1/√2).
- G_ILC = (k_ip + k_id·s)·z^ℓ with s a difference: central (e[n+1] − e[n−1])/(2T) for
  "zero-phase", backward (e[n] − e[n−1])/T for "causal", and ℓ = config.ilc.lead samples of
  lead, (z^ℓ e)[n] = e[n + ℓ] (0 in the publication's Eq. 18; a phase lead ωℓT that offsets the
  loop's lag, possible because the update acts on the stored previous trial).
- filtering "zero-phase": Q applied forward then backward (magnitude |Q_d|², phase 0);
  "causal": Q_d applied once.
- Edge handling (both modes): the stored trial is treated as one period of a periodic signal
  (consecutive trials of a periodic reference), so every filter acts by circular convolution,
  i.e. in its periodic steady state. For "zero-phase" this equals scipy's `filtfilt` on an
  infinite periodic tiling of the trial (tested), for "causal" the samples "before" the trial
  start are those of its end, which in consecutive running are the samples just before it.
  Unlike zero-state or reflected edges, this neither attenuates the learned signal near the
  trial ends nor amplifies it (every bin gain is |Q_d(e^{jωT})|^{1 or 2} ≤ 1).
The operator is computed exactly in the DFT domain. The lifted check uses this same function.
"""

from __future__ import annotations

import functools

import control as ct
import numpy as np

from mlrt_design import _validate as v
from mlrt_design.config import Config, experiments
from mlrt_design.errors import MlrtInputError

__all__ = [
    "trial_samples",
    "trial_lengths",
    "q_filter",
    "q_filter_discrete",
    "q_filter_coefficients",
    "q_response",
    "g_ilc_response",
    "ilc_update",
    "ilc_update_adjoint",
    "eq18_bins",
    "eq18_step",
]


def trial_samples(config: Config, period: float) -> int:
    """Samples of one trial: N = round(period · ``config.actuation.sample_rate``).

    Parameters
    ----------
    config : Config
        The configuration (controller settings, θ, sample rate, delay, median filter).
    period : float
        Trial period [s].

    Returns
    -------
    n : int
        Samples per trial [-].
    """
    v.positive("period", period)
    return experiments.trial_samples(period, config.actuation.sample_rate)


def trial_lengths(config: Config) -> dict[str, int]:
    """N of every repeated trajectory the experiments run, by name: {"track": 2000, "circle": 400}
    at 1 kHz (`mlrt_design.config.experiments.TRIAL_PERIODS`); the design check covers each."""
    return experiments.trial_lengths(config.actuation.sample_rate)


def q_filter(config: Config) -> ct.TransferFunction:
    """Continuous Q(s) = ω_q²/(s² + 2ζ·ω_q·s + ω_q²), ω_q = 2π·``config.ilc.q_cutoff_hz``.

    Parameters
    ----------
    config : Config
        The configuration (controller settings, θ, sample rate, delay, median filter).

    Returns
    -------
    q : control.TransferFunction
        The second-order low-pass (ζ = ``config.ilc.q_damping``).

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, "Development of Magnetically Levitated Rotary Table for
       Repetitive Trajectory Tracking", Sensors 22 (2022) 4270, Sect. 3, Eq. 18.
    """
    wq = 2.0 * np.pi * config.ilc.q_cutoff_hz
    return ct.tf([wq**2], [1.0, 2.0 * config.ilc.q_damping * wq, wq**2], name="Q")


def q_filter_coefficients(q_cutoff_hz: float, q_damping: float, sample_time: float):
    """(num, den) of the Tustin-prewarped Q_d(z) of Eq. 18 in powers of z⁻¹: cut-off `q_cutoff_hz` [Hz],
    damping `q_damping` [-], sample time `sample_time` [s]."""
    wq = 2.0 * np.pi * q_cutoff_hz
    k = wq / np.tan(wq * sample_time / 2.0)  # prewarped 2/T
    a0 = k**2 + 2.0 * q_damping * wq * k + wq**2
    num = np.array([wq**2, 2.0 * wq**2, wq**2]) / a0
    den = np.array([a0, 2.0 * (wq**2 - k**2), k**2 - 2.0 * q_damping * wq * k + wq**2]) / a0
    return num, den


def q_filter_discrete(config: Config) -> ct.TransferFunction:
    """Q_d(z): Q(s) by Tustin prewarped at the cut-off (the cut-off kept exactly).

    Parameters
    ----------
    config : Config
        The configuration (controller settings, θ, sample rate, delay, median filter).

    Returns
    -------
    q : control.TransferFunction
        Discrete, dt = T [s].

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, "Development of Magnetically Levitated Rotary Table for
       Repetitive Trajectory Tracking", Sensors 22 (2022) 4270, Sect. 3, Eq. 18.
    """
    ts = config.actuation.sample_time
    num, den = q_filter_coefficients(config.ilc.q_cutoff_hz, config.ilc.q_damping, ts)
    return ct.tf(num, den, ts, name="Q_d")


def _q_resp(ilc, sample_time: float, f: np.ndarray, sampled: bool) -> np.ndarray:
    w = 2.0 * np.pi * f
    if sampled:
        num, den = q_filter_coefficients(ilc.q_cutoff_hz, ilc.q_damping, sample_time)
        zi = np.exp(-1j * w * sample_time)  # z⁻¹
        q = (num[0] + num[1] * zi + num[2] * zi**2) / (den[0] + den[1] * zi + den[2] * zi**2)
    else:
        wq = 2.0 * np.pi * ilc.q_cutoff_hz
        s = 1j * w
        q = wq**2 / (s**2 + 2.0 * ilc.q_damping * wq * s + wq**2)
    return np.abs(q) ** 2 + 0j if ilc.filtering == "zero-phase" else q


def _g_resp(ilc, sample_time: float, f: np.ndarray, sampled: bool) -> np.ndarray:
    w = 2.0 * np.pi * f
    # the lead z^ℓ is e^{jωℓT} in both: ℓ samples of the stored trial, a time advance ℓT
    lead = np.exp(1j * w * ilc.lead * sample_time) if ilc.lead else 1.0
    if not sampled:
        return (ilc.k_p + ilc.k_d * 1j * w) * lead
    if ilc.filtering == "zero-phase":
        deriv = 1j * np.sin(w * sample_time) / sample_time
    else:
        deriv = (1.0 - np.exp(-1j * w * sample_time)) / sample_time
    return (ilc.k_p + ilc.k_d * deriv) * lead + 0j


def q_response(config: Config, frequencies_hz, *, sampled: bool = True) -> np.ndarray:
    """Frequency response of the effective Q of the configured filtering.

    Parameters
    ----------
    config : Config
        The configuration (controller settings, θ, sample rate, delay, median filter).
    frequencies_hz : array_like
        Frequencies [Hz].
    sampled : bool, optional
        Q_d(e^(jωT)) when true, Q(jω) when false.

    Returns
    -------
    q : ndarray of complex
        Same shape as `frequencies_hz`: |Q|² for ``"zero-phase"`` filtering, Q for
        ``"causal"`` [-].

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, "Development of Magnetically Levitated Rotary Table for
       Repetitive Trajectory Tracking", Sensors 22 (2022) 4270, Sect. 3, Eq. 18.
    """
    f = np.asarray(frequencies_hz, dtype=float)
    return _q_resp(config.ilc, config.actuation.sample_time, f, sampled)


def g_ilc_response(config: Config, frequencies_hz, *, sampled: bool = True) -> np.ndarray:
    """Frequency response of the learning operator G_ILC = (k_ip + k_id·s)·e^{sℓT}.

    Parameters
    ----------
    config : Config
        The configuration (controller settings, θ, sample rate, delay, median filter).
    frequencies_hz : array_like
        Frequencies [Hz].
    sampled : bool, optional
        When true, s is the configured difference: central (e[n+1] − e[n−1])/(2T) for
        ``"zero-phase"``, backward (e[n] − e[n−1])/T for ``"causal"``, and the lead e^{sℓT}
        is z^ℓ (ℓ = ``config.ilc.lead`` samples; the same e^{jωℓT} in both).

    Returns
    -------
    g : ndarray of complex
        Same shape as `frequencies_hz` [-].

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, "Development of Magnetically Levitated Rotary Table for
       Repetitive Trajectory Tracking", Sensors 22 (2022) 4270, Sect. 3, Eq. 18 (with lead).
    """
    f = np.asarray(frequencies_hz, dtype=float)
    return _g_resp(config.ilc, config.actuation.sample_time, f, sampled)


@functools.lru_cache(maxsize=16)
def _bins(ilc_settings, sample_time: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(Q, G_ILC) responses at the rfft bins of an n-sample trial."""
    f = np.fft.rfftfreq(n, d=sample_time)
    return _q_resp(ilc_settings, sample_time, f, True), _g_resp(ilc_settings, sample_time, f, True)


def eq18_bins(config: Config, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(Q, G_ILC) of config.ilc at the rfft bins of an n-sample trial (read-only, cached): the
    operator of Eq. 18 in the DFT domain, as `eq18_step` applies it."""
    return _bins(config.ilc, config.actuation.sample_time, int(n))


def eq18_step(q: np.ndarray, g: np.ndarray, u: np.ndarray, e: np.ndarray, axis: int) -> np.ndarray:
    """u_k = Q·(u_(k−1) + G_ILC·e_(k−1)) (Eq. 18) along `axis` of `u` and `e` (the trial's samples),
    the bin gains `q`, `g` (`eq18_bins`) broadcast against the spectra: the one implementation of
    the update, which `ilc_update` and the simulation's `design.laws.Eq18Learning` call."""
    n = u.shape[axis]
    spec = q * (np.fft.rfft(u, axis=axis) + g * np.fft.rfft(e, axis=axis))
    return np.fft.irfft(spec, n=n, axis=axis)


def ilc_update(u_prev: np.ndarray, e_prev: np.ndarray, config: Config) -> np.ndarray:
    """One trial update of the learning law, u_k = Q·(u_(k−1) + G_ILC·e_(k−1)), G_ILC with its lead z^ℓ.

    Filtering and edge handling (the stored trial is one period of a periodic signal): module
    docstring.

    Parameters
    ----------
    u_prev : ndarray, shape (N,) or (N, m)
        ILC signal of the previous trial, added to the PID loop's reference [m or rad];
        m trials or signals along axis 1 are updated independently; N ≥ 2 samples at
        ``config.actuation.sample_rate``.
    e_prev : ndarray, same shape as `u_prev`
        Tracking error x_d − x of the previous trial [m or rad].
    config : Config
        The ILC settings (``config.ilc``) and the sample rate.

    Returns
    -------
    u : ndarray, same shape as `u_prev`
        The ILC signal of the next trial [m or rad].

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, "Development of Magnetically Levitated Rotary Table for
       Repetitive Trajectory Tracking", Sensors 22 (2022) 4270, Sect. 3, Eq. 18.
    """
    u = np.asarray(u_prev, dtype=float)
    e = np.asarray(e_prev, dtype=float)
    if u.shape != e.shape or u.ndim not in (1, 2) or u.shape[0] < 2:
        raise MlrtInputError(
            "`u_prev` and `e_prev` must have the same shape (N,) or (N, m), N >= 2 samples of one "
            f"trial at {config.actuation.sample_rate:g} Hz; got {u.shape} and {e.shape}"
        )
    n = u.shape[0]
    if not (np.all(np.isfinite(u)) and np.all(np.isfinite(e))):
        raise MlrtInputError("`u_prev` and `e_prev` must be finite")
    q, g = _bins(config.ilc, config.actuation.sample_time, n)
    if u.ndim == 2:
        q, g = q[:, None], g[:, None]
    return eq18_step(q, g, u, e, 0)


def ilc_update_adjoint(y: np.ndarray, config: Config) -> tuple[np.ndarray, np.ndarray]:
    """Adjoint of the linear map (u, e) ↦ ``ilc_update(u, e, config)``.

    Used by the matrix-free lifted norm; circulant operators have the conjugate bin gains as
    adjoints.

    Parameters
    ----------
    y : ndarray, shape (N,)
        A trial signal [m or rad].
    config : Config
        The ILC settings and the sample rate.

    Returns
    -------
    qt_y : ndarray, shape (N,)
        Qᵀ·y.
    qgt_y : ndarray, shape (N,)
        (Q·G_ILC)ᵀ·y.
    """
    n = np.shape(y)[0]
    q, g = _bins(config.ilc, config.actuation.sample_time, n)
    spec = np.conj(q) * np.fft.rfft(np.asarray(y, dtype=float), axis=0)
    return np.fft.irfft(spec, n=n, axis=0), np.fft.irfft(np.conj(g) * spec, n=n, axis=0)
