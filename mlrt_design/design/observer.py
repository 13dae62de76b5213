"""Nonlinear disturbance observer, DC term (Eq. 9–16): continuous model and discrete realisation.

With L = σ and p(x1, x2) = σ·x2 (Eq. 15) the observer

    D̂ = r0 + σ·x̂2,      ṙ0 = −σ·r0 − σ·(σ·x̂2 + u/θ)

gives dD̂/dt = σ·(D − D̂) (for x̂2 = x2): D̂ follows D through a first-order lag of bandwidth σ
[rad/s]. Eliminating r0, D̂ = σ/(s + σ)·(s·x̂2 − u/θ), the classic DOB with a first-order Q.
The compensation is u_d = θ·D̂ (Eq. 16), optionally low-passed, D̂_f = D̂·ω_l/(s + ω_l); the net
input is u = u_PID − u_d (Eq. 17).

Velocity estimate x̂2 (x2 is not measured): a first-order-filtered backward difference of the
(median-filtered) position, bandwidth f_v = config.observer.velocity_filter_hz,

    x̂2[k] = a_v·x̂2[k−1] + (1 − a_v)·(y[k] − y[k−1])/T,     a_v = exp(−2π f_v T),

unit gain for a ramp (its continuous counterpart is s/(s/ω_v + 1)).

Discretisation (exact at the samples). The discrete observer keeps the structure of Eq. 15–16
with the error pole mapped exactly, p_σ = exp(−σT), and the gain of p(x2) = σ_d·x2 chosen as
σ_d = (1 − p_σ)/T:

    D̂[k] = r0[k] + σ_d·x̂2[k],     r0[k+1] = p_σ·r0[k] − (1 − p_σ)·(σ_d·x̂2[k] + u[k]/θ).

Then D̂[k+1] − D̂[k] = (1 − p_σ)·(Δx̂2/T − u[k]/θ − D̂[k]): whenever the velocity increment over
the sample equals the true one (u[k] held by the amplifiers, D constant), the estimate error
obeys e[k+1] = exp(−σT)·e[k], i.e. decays exactly as e^(−σt) at the samples, and a constant
disturbance is estimated without bias. (ZOH-discretising ṙ0 with x̂2 held instead — the
step-invariant transform — samples the sawtooth that the held x̂2 staircase produces at its
peak and overestimates a constant disturbance by σT/(1 − e^(−σT)), 1.58 at σ = 1000 rad/s,
T = 1 ms; tested.) For σT → 0, σ_d → σ: the continuous observer. The optional low-pass on D̂
is ZOH-exact with D̂[k] held: D̂_f[k+1] = p_l·D̂_f[k] + (1 − p_l)·D̂[k], p_l = exp(−ω_l T).
The output u_d[k] has direct feedthrough from y[k] (through x̂2[k]) when the low-pass is off,
and never from u[k] (u enters only the integrated states), so there is no algebraic loop.
"""

from __future__ import annotations

import control as ct
import numpy as np

from mlrt_design.config import Config
from mlrt_design.dynamics import axis_inertia

__all__ = ["continuous_observer", "discrete_observer", "observer_from_parameters", "velocity_estimator"]


def _core_matrices(sigma: float, theta: float, lowpass_hz: float):
    """Continuous (A, B, C, D) of the r0 (+ low-pass) part: inputs [x̂2, u], output u_d [N or N·m]."""
    if lowpass_hz > 0:
        wl = 2.0 * np.pi * lowpass_hz
        # states: r0, D̂_f
        a = np.array([[-sigma, 0.0], [wl, -wl]])
        b = np.array([[-(sigma**2), -sigma / theta], [wl * sigma, 0.0]])
        c = np.array([[0.0, theta]])
        d = np.array([[0.0, 0.0]])
    else:
        a = np.array([[-sigma]])
        b = np.array([[-(sigma**2), -sigma / theta]])
        c = np.array([[theta]])
        d = np.array([[theta * sigma, 0.0]])
    return a, b, c, d


def velocity_estimator(config: Config) -> ct.StateSpace:
    """Velocity estimate x̂2 from the measured position: a filtered backward difference.

    x̂2[k] = a_v·x̂2[k−1] + (1 − a_v)·(y[k] − y[k−1])/T with a_v = exp(−2π·f_v·T),
    f_v = ``config.observer.velocity_filter_hz`` (x2 is not measured; module docstring).

    Parameters
    ----------
    config : Config
        The configuration (controller settings, θ, sample rate, delay, median filter).

    Returns
    -------
    estimator : control.StateSpace
        Discrete, dt = T [s]; input y [m or rad], output x̂2 [m/s or rad/s]; states y[k−1]
        and x̂2[k−1].

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, "Development of Magnetically Levitated Rotary Table for
       Repetitive Trajectory Tracking", Sensors 22 (2022) 4270, Sect. 3, Eq. 15 (the observer needs x2).
    """
    ts = config.actuation.sample_time
    av = float(np.exp(-2.0 * np.pi * config.observer.velocity_filter_hz * ts))
    cv = (1.0 - av) / ts
    a = np.array([[0.0, 0.0], [-cv, av]])
    b = np.array([[1.0], [cv]])
    c = np.array([[-cv, av]])
    d = np.array([[cv]])
    return ct.ss(a, b, c, d, ts, inputs="y", outputs="v", states=["y_prev", "v_prev"], name="velocity")


def discrete_observer(config: Config, axis: str) -> ct.StateSpace:
    """The disturbance-compensation (DC) term of one axis as a discrete system.

    Exact at the samples: the error pole exp(−σT), gain σ_d = (1 − exp(−σT))/T, so a constant
    disturbance is estimated without bias (module docstring). No feedthrough from u.

    Parameters
    ----------
    config : Config
        The configuration (controller settings, θ, sample rate, delay, median filter).
    axis : {"x", "y", "z", "alpha", "beta", "gamma"}
        The axis.

    Returns
    -------
    observer : control.StateSpace
        Discrete, dt = T = 1/``config.actuation.sample_rate`` [s]. Inputs y (the median-filtered
        position) [m or rad] and u (the net command applied to the plant in this sample,
        u_PID − u_d before saturation) [N or N·m]; output the compensation u_d = θ·D̂
        [N or N·m].

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, "Development of Magnetically Levitated Rotary Table for
       Repetitive Trajectory Tracking", Sensors 22 (2022) 4270, Sect. 3, Eq. 9–16.
    """
    obs = config.observer
    return observer_from_parameters(
        float(axis_inertia(config, axis)),
        obs.sigma,
        obs.lowpass_hz,
        obs.velocity_filter_hz,
        config.actuation.sample_time,
        name=f"dob_{axis}",
    )


def observer_from_parameters(
    theta: float,
    sigma: float,
    lowpass_hz: float,
    velocity_filter_hz: float,
    sample_time: float,
    *,
    name="dob",
) -> ct.StateSpace:
    """`discrete_observer` from explicit parameters instead of a configuration.

    Parameters
    ----------
    theta : float
        Mass [kg] or moment of inertia [kg·m²] of the axis.
    sigma : float
        Observer gain σ = L [rad/s] (Eq. 15).
    lowpass_hz : float
        Cut-off [Hz] of the optional first-order low-pass on D̂; 0 for none.
    velocity_filter_hz : float
        Bandwidth [Hz] of the velocity estimate.
    sample_time : float
        Sample time T [s].
    name : str, optional
        Name of the returned system.

    Returns
    -------
    observer : control.StateSpace
        States [y[k−1], x̂2[k−1], r0 (, D̂_f)]; inputs [y, u]; output u_d [N or N·m].

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, "Development of Magnetically Levitated Rotary Table for
       Repetitive Trajectory Tracking", Sensors 22 (2022) 4270, Sect. 3, Eq. 9–16.
    """
    ts = sample_time
    av = float(np.exp(-2.0 * np.pi * velocity_filter_hz * ts))
    cv = (1.0 - av) / ts
    ps = float(np.exp(-sigma * ts))
    sd = (1.0 - ps) / ts  # σ_d
    # x̂2[k] = −cv·y[k−1] + av·v[k−1] + cv·y[k]
    v_x, v_y = np.array([-cv, av, 0.0]), cv
    a = np.zeros((3, 3))
    b = np.zeros((3, 2))
    a[0, :], b[0, 0] = 0.0, 1.0  # y_prev ← y
    a[1, :], b[1, 0] = v_x, v_y  # v_prev ← x̂2[k]
    a[2, :] = -(1.0 - ps) * sd * v_x  # r0 update
    a[2, 2] += ps
    b[2, 0] = -(1.0 - ps) * sd * v_y
    b[2, 1] = -(1.0 - ps) / theta
    dhat_x = sd * v_x + np.array([0.0, 0.0, 1.0])  # D̂[k] = r0 + σ_d x̂2
    dhat_y = sd * v_y
    states = ["y_prev", "v_prev", "r0"]
    if lowpass_hz > 0:
        pl = float(np.exp(-2.0 * np.pi * lowpass_hz * ts))
        a = np.block([[a, np.zeros((3, 1))], [(1.0 - pl) * dhat_x[None, :], np.array([[pl]])]])
        b = np.vstack([b, [(1.0 - pl) * dhat_y, 0.0]])
        c = np.array([[0.0, 0.0, 0.0, theta]])
        d = np.zeros((1, 2))
        states.append("D_f")
    else:
        c = theta * dhat_x[None, :]
        d = np.array([[theta * dhat_y, 0.0]])
    return ct.ss(a, b, c, d, ts, inputs=["y", "u"], outputs="u_d", states=states, name=name)


def continuous_observer(config: Config, axis: str) -> ct.StateSpace:
    """The continuous DC term of one axis (the design model of Eq. 9–16).

    Parameters
    ----------
    config : Config
        The configuration (controller settings, θ, sample rate, delay, median filter).
    axis : {"x", "y", "z", "alpha", "beta", "gamma"}
        The axis.

    Returns
    -------
    observer : control.StateSpace
        Inputs y [m or rad] and u [N or N·m], output u_d = θ·D̂ [N or N·m]; the velocity from
        s/(s/ω_v + 1)·y.

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, "Development of Magnetically Levitated Rotary Table for
       Repetitive Trajectory Tracking", Sensors 22 (2022) 4270, Sect. 3, Eq. 9–16.
    """
    theta = float(axis_inertia(config, axis))
    obs = config.observer
    a, b, c, d = _core_matrices(obs.sigma, theta, obs.lowpass_hz)
    wv = 2.0 * np.pi * obs.velocity_filter_hz
    # velocity filter: state q, q' = −ω_v q + ω_v y, x̂2 = ω_v (y − q)
    av, bv, cv, dv = np.array([[-wv]]), np.array([[wv]]), np.array([[-wv]]), np.array([[wv]])
    b_v, b_u = b[:, :1], b[:, 1:]
    d_v, d_u = d[:, :1], d[:, 1:]
    nc = a.shape[0]
    a_full = np.block([[av, np.zeros((1, nc))], [b_v @ cv, a]])
    b_full = np.block([[bv, np.zeros((1, 1))], [b_v @ dv, b_u]])
    c_full = np.hstack([d_v @ cv, c])
    d_full = np.hstack([d_v @ dv, d_u])
    return ct.ss(a_full, b_full, c_full, d_full, inputs=["y", "u"], outputs="u_d", name=f"dob_{axis}_c")
