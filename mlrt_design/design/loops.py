"""The closed and open loops of one axis, continuous or sampled, with or without the observer.

Structure (publication Sect. 3; signals in SI):

    e_m = r − (y + n)                    r: reference (+ ILC output), n: sensor noise
    u   = C·e_m − u_d                    Eq. 17, u_d = DOB(y + n, u_a) when the DC term is on
    u_a = z^(−n_d)·u                     n_d samples of computation delay (sampled loop only)
    y   = G·(u_a + d)                    d: disturbance force/torque at the plant input

Sampled: G is the plant held by ZOH, C the discretised PID, the DOB the discrete observer.
With a measurement lag τ > 0 (the running median in front of the controller, see
`measurement_lag`) the sampled plant's output is the position τ before the sample,
y[k] = q(t_k − τ): with τ = n·T + f·T (0 ≤ f < 1), q(t_k − f·T) = C·e^(−A·fT)·(x[k] − Γ(fT)·p[k−1])
(exact for the input p = u_a + d held over the sample; one extra state p[k−1]), then n samples
of shift register. Then "y" (output, and what the PID and the observer see) is that
measured position.
The observer receives u_a, the command applied to the plant in the current sample (with a
delay, the one computed n_d samples earlier, which the controller knows). Continuous: C(s),
the continuous observer, no delay. `theta_scale` multiplies the plant's θ only (the controller
is designed for the nominal θ): the plant family of the robustness checks.

These interconnections are assembled here with numpy (they run inside searches); the tests
compare them with `ct.interconnect`.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import control as ct
import numpy as np

from mlrt_design.config import Config
from mlrt_design.design.observer import continuous_observer, discrete_observer
from mlrt_design.design.pid import axis_pid, discrete_pid, pid_statespace
from mlrt_design.design.sampling import lagged_output, measurement_lag
from mlrt_design.dynamics import axis_inertia

__all__ = [
    "LoopParts",
    "loop_parts",
    "closed_loop",
    "loop_gain",
    "measurement_lag",
    "CLOSED_LOOP_INPUTS",
    "CLOSED_LOOP_OUTPUTS",
]

CLOSED_LOOP_INPUTS = ("r", "d", "n")
CLOSED_LOOP_OUTPUTS = ("y", "u", "u_d", "e")


@dataclass(frozen=True)
class LoopParts:
    """The blocks of one loop: plant, PID, optional observer, delay [samples], dt (0 = continuous),
    and the measurement lag [s] already included in the (sampled) plant's output."""

    plant: ct.StateSpace
    """the plant, continuous, or held by ZOH and measured with the lag"""
    controller: ct.StateSpace
    """the PID, continuous or discretised"""
    observer: ct.StateSpace | None
    """the disturbance observer, or None"""
    delay: int
    """computation delay [samples]"""
    dt: float
    """sample time [s]; 0 for a continuous loop"""
    lag: float = 0.0
    """measurement lag included in the sampled plant's output [s]"""


def loop_parts(
    config: Config,
    axis: str,
    *,
    sampled: bool,
    observer: bool = False,
    delay_samples: int | None = None,
    theta_scale: float = 1.0,
    lag: float | None = None,
) -> LoopParts:
    """The blocks of one axis's loop: plant, PID, observer, delay and measurement lag.

    Parameters
    ----------
    config : Config
        The configuration (controller settings, θ, sample rate, delay, median filter).
    axis : {"x", "y", "z", "alpha", "beta", "gamma"}
        The axis.
    sampled : bool
        Sampled blocks (ZOH plant, discretised PID, discrete observer) or continuous ones.
    observer : bool, optional
        Include the disturbance observer (the DC term).
    delay_samples : int, optional
        Computation delay [samples]; ``config.actuation.computation_delay_samples`` if None.
    theta_scale : float, optional
        Factor on the plant's θ only (the controller keeps the nominal θ) [-].
    lag : float, optional
        Measurement lag τ [s] of the sampled loop; None: `measurement_lag` (the median
        filter's); 0: the position at the sample instant.

    Returns
    -------
    parts : LoopParts
        The blocks, for `closed_loop` and `loop_gain`.

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, "Development of Magnetically Levitated Rotary Table for
       Repetitive Trajectory Tracking", Sensors 22 (2022) 4270, Eq. 7–8 and 17.
    """
    theta = float(axis_inertia(config, axis)) * theta_scale
    gains = axis_pid(config, axis)
    if sampled:
        ts = config.actuation.sample_time
        n = config.actuation.computation_delay_samples if delay_samples is None else int(delay_samples)
        lag = measurement_lag(config) if lag is None else float(lag)
        if not (np.isfinite(lag) and lag >= 0.0):
            from mlrt_design.errors import MlrtInputError

            raise MlrtInputError(f"`lag` must be a finite measurement lag >= 0 s; got {lag}")
        return LoopParts(
            _lagged_sampled_plant(theta, ts, lag),
            discrete_pid(gains, ts, config.pid.discretization),
            discrete_observer(config, axis) if observer else None,
            n,
            ts,
            lag,
        )
    plant_c = ct.ss(ct.tf([1.0], [theta, 0.0, 0.0]))
    return LoopParts(
        plant_c, pid_statespace(gains), continuous_observer(config, axis) if observer else None, 0, 0.0
    )


@functools.lru_cache(maxsize=64)
def _lagged_sampled_plant(theta: float, sample_time: float, lag: float) -> ct.StateSpace:
    """1/(θ s²) held by ZOH, sampled, its output `lag` [s] before the sample (`sampling.lagged_output`;
    cached: python-control's sampling is slow inside searches)."""
    return lagged_output(ct.tf([1.0], [theta, 0.0, 0.0]), sample_time, lag)


def _delay_matrices(n: int):
    """Shift register u_a[k] = u[k−n] (n ≥ 1): A, B, C (no feedthrough)."""
    a = np.eye(n, k=-1)
    b = np.zeros((n, 1))
    b[0, 0] = 1.0
    c = np.zeros((1, n))
    c[0, -1] = 1.0
    return a, b, c


def _observer_blocks(parts: LoopParts):
    if parts.observer is None:
        return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((0, 1)), np.zeros((1, 0)), 0.0
    o = parts.observer
    return o.A, o.B[:, :1], o.B[:, 1:], o.C, float(o.D[0, 0])


def _layout(parts: LoopParts):
    """Blocks of the loop and the state layout [plant, PID, observer, delay] both assemblies share:
    (plant A, B, C), (PID A, B, C, D), observer blocks, (n_states, n_observer, n_delay), slices."""
    p, c = parts.plant, parts.controller
    ap, ac = p.A, c.A
    observer = _observer_blocks(parts)
    n_p, n_c, n_o, n_d = ap.shape[0], ac.shape[0], observer[0].shape[0], parts.delay
    nx = n_p + n_c + n_o + n_d
    slices = (
        slice(0, n_p),
        slice(n_p, n_p + n_c),
        slice(n_p + n_c, n_p + n_c + n_o),
        slice(nx - n_d, nx),
    )
    return (ap, p.B, p.C), (ac, c.B, c.C, float(c.D[0, 0])), observer, (nx, n_o, n_d), slices


def closed_loop(parts: LoopParts) -> ct.StateSpace:
    """The closed loop of `parts` (module docstring for the structure).

    Parameters
    ----------
    parts : LoopParts
        From `loop_parts`.

    Returns
    -------
    closed : control.StateSpace
        Inputs r (reference) [m or rad], d (disturbance at the plant input) [N or N·m], n
        (sensor noise) [m or rad]; outputs y [m or rad], u and u_d [N or N·m], e = r − y
        [m or rad]. States: plant, PID, observer, delay.

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, "Development of Magnetically Levitated Rotary Table for
       Repetitive Trajectory Tracking", Sensors 22 (2022) 4270, Sect. 3, Eq. 17.
    """
    (ap, bp, cp), (ac, bc, cc, dc), (ao, boy, bou, co, doy), (nx, n_o, n_d), (ip, ic, io, idl) = _layout(
        parts
    )
    # y = cp xp;  u = cc xc + dc (r − y − n) − co xo − doy (y + n)
    u_x = np.zeros((1, nx))
    u_x[:, ip] = -(dc + doy) * cp
    u_x[:, ic] = cc
    u_x[:, io] = -co
    u_w = np.array([[dc, 0.0, -(dc + doy)]])  # w = (r, d, n)
    if n_d:
        ad, bd, cd = _delay_matrices(n_d)
        ua_x = np.zeros((1, nx))
        ua_x[:, idl] = cd
        ua_w = np.zeros((1, 3))
    else:
        ua_x, ua_w = u_x, u_w
    y_x = np.zeros((1, nx))
    y_x[:, ip] = cp
    a = np.zeros((nx, nx))
    b = np.zeros((nx, 3))
    a[ip] += bp @ ua_x
    a[ip, ip] += ap
    b[ip] += bp @ ua_w + bp @ np.array([[0.0, 1.0, 0.0]])
    em_x, em_w = -y_x, np.array([[1.0, 0.0, -1.0]])
    a[ic] += bc @ em_x
    a[ic, ic] += ac
    b[ic] += bc @ em_w
    if n_o:
        a[io] += boy @ y_x + bou @ ua_x
        a[io, io] += ao
        b[io] += boy @ np.array([[0.0, 0.0, 1.0]]) + bou @ ua_w
    if n_d:
        a[idl] += bd @ u_x
        a[idl, idl] += ad
        b[idl] += bd @ u_w
    ud_x = np.zeros((1, nx))
    ud_x[:, io] = co
    ud_x[:, ip] += doy * cp
    ud_w = np.array([[0.0, 0.0, doy]])
    c_out = np.vstack([y_x, u_x, ud_x, -y_x])
    d_out = np.vstack([np.zeros((1, 3)), u_w, ud_w, np.array([[1.0, 0.0, 0.0]])])
    return ct.ss(
        a, b, c_out, d_out, parts.dt, inputs=list(CLOSED_LOOP_INPUTS), outputs=list(CLOSED_LOOP_OUTPUTS)
    )


def loop_gain(parts: LoopParts) -> ct.StateSpace:
    """The loop broken at the command u: L, with u_returned = −L·w for an injected command w.

    L = z^(−n_d)·[(C + O_y)·G + O_u] with the observer, z^(−n_d)·C·G without; 1 + L = 0 gives
    the closed-loop poles, and the margins of L are those of the loop at the plant input.

    Parameters
    ----------
    parts : LoopParts
        From `loop_parts`.

    Returns
    -------
    loop : control.StateSpace
        SISO, strictly proper [-].
    """
    (ap, bp, cp), (ac, bc, cc, dc), (ao, boy, bou, co, doy), (nx, n_o, n_d), (ip, ic, io, idl) = _layout(
        parts
    )
    if n_d:
        ad, bd, cd = _delay_matrices(n_d)
        ua_x = np.zeros((1, nx))
        ua_x[:, idl] = cd
        ua_w = np.zeros((1, 1))
    else:
        ua_x, ua_w = np.zeros((1, nx)), np.ones((1, 1))
    y_x = np.zeros((1, nx))
    y_x[:, ip] = cp
    a = np.zeros((nx, nx))
    b = np.zeros((nx, 1))
    a[ip] += bp @ ua_x
    a[ip, ip] += ap
    b[ip] += bp @ ua_w
    a[ic] += -bc @ y_x
    a[ic, ic] += ac
    if n_o:
        a[io] += boy @ y_x + bou @ ua_x
        a[io, io] += ao
        b[io] += bou @ ua_w
    if n_d:
        a[idl, idl] += ad
        b[idl] += bd
    # returned command u = −dc y + cc xc − (co xo + doy y);  L = −u
    l_x = np.zeros((1, nx))
    l_x[:, ip] = (dc + doy) * cp
    l_x[:, ic] = -cc
    l_x[:, io] = co
    return ct.ss(a, b, l_x, np.zeros((1, 1)), parts.dt, inputs="w", outputs="L")
