"""ILC convergence (Theorem 1, Eq. 19–25): learning factor, predicted error, lifted trial-to-trial map.

With N_r the closed loop from the PID(DC) loop's reference to the output, the ILC input obeys
Δu_{k+1} = Q(1 − G_ILC·N_r)·Δu_k (Δ: deviation from the converged signal) and, for SISO LTI
blocks, the error differences the same factor (Eq. 25): convergence iff
‖Q(1 − N_r·G_ILC)‖∞ < 1. Q here is the *effective* Q of the configured filtering (|Q|² for
zero-phase) and G_ILC its difference form for the sampled loop (see `ilc`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse.linalg as spla

from mlrt_design import _validate as v
from mlrt_design.config import Config
from mlrt_design.design._freq import markov_parameters as impulse
from mlrt_design.design._freq import ss_response
from mlrt_design.design.ilc import _g_resp, _q_resp, ilc_update, ilc_update_adjoint
from mlrt_design.design.loops import closed_loop, loop_parts
from mlrt_design.dynamics import AXES, axis_inertia

__all__ = [
    "IlcNorm",
    "convergence_norm",
    "eq18_trial_operator",
    "reference_response",
    "learning_factor",
    "learning_factor_parts",
    "ilc_error_ratio",
    "lifted_loop_matrix",
    "lifted_ilc_matrix",
    "lifted_operator",
    "lifted_norm",
]


def reference_response(
    config: Config,
    axis: str,
    frequencies_hz,
    *,
    sampled: bool = True,
    observer: bool = False,
    theta_scale: float = 1.0,
) -> np.ndarray:
    """N_r, the closed loop from the PID(DC) loop's reference to the position.

    Parameters
    ----------
    config : Config
        The configuration (controller settings, θ, sample rate, delay, median filter).
    axis : {"x", "y", "z", "alpha", "beta", "gamma"}
        The axis.
    frequencies_hz : array_like
        Frequencies [Hz].
    sampled : bool, optional
        The sampled loop (plant held by ZOH, discretised PID, computation delay, median lag)
        when true, the continuous loop when false.
    observer : bool, optional
        With the disturbance observer in the loop (M4) when true, the PID loop alone (M3) when
        false.
    theta_scale : float, optional
        Factor on the plant's θ, the controller unchanged (the robustness family) [-].

    Returns
    -------
    n_r : ndarray of complex
        Same shape as `frequencies_hz` [-].

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, "Development of Magnetically Levitated Rotary Table for
       Repetitive Trajectory Tracking", Sensors 22 (2022) 4270, Sect. 3, Theorem 1 (N_r = GC/(1 + GC), Eq. 19–25).
    """
    w = 2.0 * np.pi * np.asarray(frequencies_hz, dtype=float)
    return ss_response(_closed(config, axis, bool(sampled), bool(observer), float(theta_scale)), w)


@functools.lru_cache(maxsize=64)
def _closed(config: Config, axis: str, sampled: bool, observer: bool, theta_scale: float):
    return closed_loop(loop_parts(config, axis, sampled=sampled, observer=observer, theta_scale=theta_scale))


def _factor(config, f, nr, sampled):
    q = _q_resp(config.ilc, config.actuation.sample_time, f, sampled)
    g = _g_resp(config.ilc, config.actuation.sample_time, f, sampled)
    return q, g, q * (1.0 - nr * g)


def learning_factor_parts(
    config: Config, frequencies_hz: np.ndarray, n_r: np.ndarray, *, sampled: bool = True
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Q, G_ILC and the learning factor λ = Q(1 − N_r·G_ILC) of the configured ILC for a given N_r.

    `learning_factor` for a closed loop the caller built (a perturbed table, an extra lag).

    Parameters
    ----------
    config : Config
        The configuration (ILC settings and sample time).
    frequencies_hz : ndarray
        Frequencies [Hz].
    n_r : ndarray of complex
        The closed loop's reference-to-position response at `frequencies_hz` [-].
    sampled : bool, optional
        The sampled ILC filters (difference form, ZOH) when true, the continuous ones when false.

    Returns
    -------
    q, g_ilc, lam : ndarray of complex
        Each the shape of `frequencies_hz` [-].

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, Sensors 22 (2022) 4270, Sect. 3, Theorem 1 (Eq. 19–25).
    """
    return _factor(config, frequencies_hz, n_r, sampled)


def learning_factor(
    config: Config,
    axis: str,
    frequencies_hz,
    *,
    sampled: bool = True,
    observer: bool = False,
    theta_scale: float = 1.0,
) -> np.ndarray:
    """The learning factor |Q(1 − N_r·G_ILC)|: the per-trial contraction at each frequency.

    Parameters
    ----------
    config : Config
        The configuration (controller settings, θ, sample rate, delay, median filter).
    axis : {"x", "y", "z", "alpha", "beta", "gamma"}
        The axis.
    frequencies_hz : array_like
        Frequencies [Hz].
    sampled : bool, optional
        The sampled loop (plant held by ZOH, discretised PID, computation delay, median lag)
        when true, the continuous loop when false.
    observer : bool, optional
        With the disturbance observer in the loop (M4) when true, the PID loop alone (M3) when
        false.
    theta_scale : float, optional
        Factor on the plant's θ, the controller unchanged (the robustness family) [-].

    Returns
    -------
    factor : ndarray
        Same shape as `frequencies_hz` [-]; the ILC converges if its maximum is below 1.

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, "Development of Magnetically Levitated Rotary Table for
       Repetitive Trajectory Tracking", Sensors 22 (2022) 4270, Sect. 3, Theorem 1, Eq. 25.
    """
    f = np.asarray(frequencies_hz, dtype=float)
    nr = reference_response(config, axis, f, sampled=sampled, observer=observer, theta_scale=theta_scale)
    return np.abs(_factor(config, f, nr, sampled)[2])


@dataclass(frozen=True)
class IlcNorm:
    """‖Q(1 − N_r·G_ILC)‖∞ on the grid and where it peaks [Hz]."""

    norm: float
    """‖Q(1 − N_r·G_ILC)‖∞ [-]"""
    peak_hz: float
    """frequency of the peak [Hz]"""

    def to_dict(self) -> dict:
        return {"convergence_norm": self.norm, "peak_hz": self.peak_hz}


def convergence_norm(
    config: Config, axis: str, f, *, sampled: bool, observer: bool = False, theta_scale: float = 1.0
) -> tuple[IlcNorm, np.ndarray]:
    """‖Q(1 − N_r·G_ILC)‖∞ over the band of the grid `f` [Hz] (positive, increasing), every local
    maximum of the grid refined by a bounded scalar search in log f between its neighbours
    (`hinf.peak_gain`: exact to ~1e-9 relative for every peak the grid brackets), and
    |Q(1 − N_r·G_ILC)| on the grid (Eq. 25)."""
    from mlrt_design.design.hinf import peak_gain

    f = np.asarray(f, dtype=float)
    nr = reference_response(config, axis, f, sampled=sampled, observer=observer, theta_scale=theta_scale)
    lam = np.abs(_factor(config, f, nr, sampled)[2])

    def mag(w):
        fi = np.atleast_1d(w) / (2.0 * np.pi)
        n1 = reference_response(config, axis, fi, sampled=sampled, observer=observer, theta_scale=theta_scale)
        return np.abs(_factor(config, fi, n1, sampled)[2])

    p = peak_gain(mag, 2.0 * np.pi * f, values=lam)
    return IlcNorm(p.value, p.hz), lam


def ilc_error_ratio(
    config: Config,
    axis: str,
    frequencies_hz,
    trials: int,
    *,
    sampled: bool = True,
    observer: bool = False,
) -> np.ndarray:
    """Predicted e_K/e_0 after K ILC updates, per frequency (SISO, periodic steady state).

    e_0 is the error of the trial without ILC (u = 0). With λ = Q(1 − G_ILC·N_r) and the
    converged ratio ρ∞ = (1 − Q)/(1 − Q + Q·G_ILC·N_r): e_K/e_0 = ρ∞ + λ^K·(1 − ρ∞).

    Parameters
    ----------
    config : Config
        The configuration (controller settings, θ, sample rate, delay, median filter).
    axis : {"x", "y", "z", "alpha", "beta", "gamma"}
        The axis.
    frequencies_hz : array_like
        Frequencies [Hz].
    trials : int
        K, the number of updates.
    sampled, observer : bool, optional
        As in `learning_factor`.

    Returns
    -------
    ratio : ndarray of complex
        Same shape as `frequencies_hz` [-].

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, "Development of Magnetically Levitated Rotary Table for
       Repetitive Trajectory Tracking", Sensors 22 (2022) 4270, Sect. 3, Eq. 18–25.
    """
    v.positive_int("trials", trials, minimum=0)
    f = np.asarray(frequencies_hz, dtype=float)
    nr = reference_response(config, axis, f, sampled=sampled, observer=observer)
    q, g, lam = _factor(config, f, nr, sampled)
    rho = (1.0 - q) / (1.0 - q + q * g * nr)
    return rho + lam**trials * (1.0 - rho)


def _lifted_impulse(config: Config, axis: str, n: int, observer: bool, theta_scale: float) -> np.ndarray:
    v.positive_int("n", n, minimum=2)
    closed = _closed(config, axis, True, bool(observer), float(theta_scale))
    return impulse(closed, n, output=0, input=0)


def lifted_loop_matrix(
    config: Config, axis: str, n: int, *, observer: bool = False, theta_scale: float = 1.0
) -> np.ndarray:
    """Lifted N_r of one trial: the n×n lower-triangular Toeplitz matrix of its Markov parameters.

    Each trial starts from rest (the standard lifted ILC model).

    Parameters
    ----------
    config : Config
        The configuration (controller settings, θ, sample rate, delay, median filter).
    axis : {"x", "y", "z", "alpha", "beta", "gamma"}
        The axis.
    n : int
        Samples of one trial (the experiments' are ``ilc.trial_lengths(config)``).
    observer : bool, optional
        With the disturbance observer in the loop when true.
    theta_scale : float, optional
        Factor on the plant's θ, the controller unchanged [-].

    Returns
    -------
    n_r : ndarray, shape (n, n)
        Reference [m or rad] to position [m or rad], sampled.
    """
    h = _lifted_impulse(config, axis, n, observer, theta_scale)
    return sla.toeplitz(h, np.zeros_like(h))


def lifted_ilc_matrix(
    config: Config, axis: str, n: int, *, observer: bool = False, theta_scale: float = 1.0
) -> np.ndarray:
    """The lifted trial-to-trial map M = Q(I − G_ILC·N_r) of the ILC input, built with `ilc_update`.

    Column j is ``ilc_update(δ_j, −N_r·δ_j)``, so Δu_(k+1) = M·Δu_k exactly for the operator the
    simulation applies on an n-sample trial. Dense; `lifted_norm` works matrix-free.

    Parameters
    ----------
    config : Config
        The configuration (controller settings, θ, sample rate, delay, median filter).
    axis : {"x", "y", "z", "alpha", "beta", "gamma"}
        The axis.
    n : int
        Samples of one trial (the experiments' are ``ilc.trial_lengths(config)``).
    observer : bool, optional
        With the disturbance observer in the loop when true.
    theta_scale : float, optional
        Factor on the plant's θ, the controller unchanged [-].

    Returns
    -------
    m : ndarray, shape (n, n)
        [-].

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, "Development of Magnetically Levitated Rotary Table for
       Repetitive Trajectory Tracking", Sensors 22 (2022) 4270, Sect. 3, Eq. 18–25.
    """
    n_r = lifted_loop_matrix(config, axis, n, observer=observer, theta_scale=theta_scale)
    return ilc_update(np.eye(n_r.shape[0]), -n_r, config)


def lifted_operator(config: Config, axis: str, n: int, *, observer: bool = False, theta_scale: float = 1.0):
    """M = Q(I − G_ILC·N_r) of an n-sample trial as a matrix-free operator.

    matvec x ↦ ``ilc_update(x, −N_r·x)`` (N_r·x by FFT convolution with the Markov
    parameters); rmatvec from `ilc_update_adjoint`. Agrees with `lifted_ilc_matrix` (tested).

    Parameters
    ----------
    config : Config
        The configuration (controller settings, θ, sample rate, delay, median filter).
    axis : {"x", "y", "z", "alpha", "beta", "gamma"}
        The axis.
    n : int
        Samples of one trial (the experiments' are ``ilc.trial_lengths(config)``).
    observer : bool, optional
        With the disturbance observer in the loop when true.
    theta_scale : float, optional
        Factor on the plant's θ, the controller unchanged [-].

    Returns
    -------
    m : scipy.sparse.linalg.LinearOperator
        Shape (n, n) [-].
    """
    return eq18_trial_operator(config, _lifted_impulse(config, axis, n, observer, theta_scale))


def eq18_trial_operator(config: Config, h: np.ndarray) -> spla.LinearOperator:
    """M = Q(I − G_ILC·N_r) of an n-sample trial (n = len(h)), matrix-free, N_r the lifted loop of
    Markov parameters `h` (each trial from rest): the one lifted Eq. 18 operator, which
    `lifted_operator` (a configured loop) and the robustness study (a sampled table's loop) use.

    matvec x ↦ ``ilc_update(x, −N_r·x)`` (N_r·x by FFT convolution); rmatvec from
    `ilc_update_adjoint` and N_rᵀ = J·N_r·J (J the reversal).
    """
    n = h.size
    h_spec = np.fft.rfft(h, 2 * n)

    def nr(x):
        return np.fft.irfft(h_spec * np.fft.rfft(x, 2 * n), 2 * n)[:n]

    def matvec(x):
        x = np.ravel(x)
        return ilc_update(x, -nr(x), config)

    def rmatvec(y):
        qy, gqy = ilc_update_adjoint(np.ravel(y), config)
        return qy - nr(gqy[::-1])[::-1]  # N_rᵀ = J N_r J (J: reversal)

    return spla.LinearOperator((n, n), matvec=matvec, rmatvec=rmatvec, dtype=float)


@functools.lru_cache(maxsize=32)
def _lifted_norm_cached(
    config: Config, theta: float, axis: str, n: int, observer: bool, theta_scale: float
) -> float:
    if not np.isfinite(_lifted_impulse(config, axis, n, observer, theta_scale)).all():
        # an unstable sampled loop: its Markov parameters leave float range within the trial, the
        # lifted map has no finite norm (and the design check fails, not the computation)
        return float("inf")
    op = lifted_operator(config, axis, n, observer=observer, theta_scale=theta_scale)
    v0 = np.ones(op.shape[0]) / np.sqrt(op.shape[0])
    # σ̄ by Lanczos bidiagonalisation (ARPACK) on the matrix-free operator; a full SVD of the dense
    # 2000×2000 map gives the same value (tested) at ~100× the cost.
    s = spla.svds(op, k=1, which="LM", return_singular_vectors=False, v0=v0, tol=1e-8)
    return float(s[0])


def lifted_norm(
    config: Config, axis: str, n: int, *, observer: bool = False, theta_scale: float = 1.0
) -> float:
    """Largest singular value of the lifted trial-to-trial map M of an n-sample trial.

    Below 1 the ILC input converges monotonically in the 2-norm. Cached per (config, θ of the
    axis, n): axes of equal θ share one computation.

    Parameters
    ----------
    config : Config
        The configuration (controller settings, θ, sample rate, delay, median filter).
    axis : {"x", "y", "z", "alpha", "beta", "gamma"}
        The axis.
    n : int
        Samples of one trial (the experiments' are ``ilc.trial_lengths(config)``).
    observer : bool, optional
        With the disturbance observer in the loop when true.
    theta_scale : float, optional
        Factor on the plant's θ, the controller unchanged [-].

    Returns
    -------
    norm : float
        σ̄(M) [-].

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, "Development of Magnetically Levitated Rotary Table for
       Repetitive Trajectory Tracking", Sensors 22 (2022) 4270, Sect. 3, Theorem 1 (its lifted, finite-trial counterpart).
    """
    v.positive_int("n", n, minimum=2)
    theta = float(axis_inertia(config, axis))
    first = next(a for a in AXES if float(axis_inertia(config, a)) == theta)
    return _lifted_norm_cached(config, theta, first, int(n), bool(observer), float(theta_scale))
