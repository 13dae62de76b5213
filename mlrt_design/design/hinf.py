"""Peak gains over frequency: the ∞-norm of a channel, exact to a stated tolerance.

Every peak over frequency the design takes (Ms, Mt, the observer's noise gain, …) goes through
this module. Two primitives:

`peak_gain(fun, w)` — the peak of any |response| ω ↦ fun(ω) over a band. The response is
evaluated on the grid `w` and every local maximum of the grid (the ends included) that could be
the band's peak (within 0.85 of the grid's largest value: a bracketed peak's grid value is
within 0.894 of it) is refined by a bounded Brent search in log ω between its neighbours (scipy `minimize_scalar`, ``xatol`` 1e-10
in ln ω). Exact, to 1e-9 relative, for every peak the grid brackets, i.e. whose half-power width
exceeds two grid steps; a peak narrower than that can be missed (a grid of 2000 log-spaced
points per 5 decades, 0.6 % steps, brackets every resonance with damping above ~0.6 %).

`hinf_norm(sys)` — the ∞-norm of one channel of a stable state-space system, continuous or
discrete, *certified*: the grid peak (with one parabolic step in ln|G| against ln ω through it
and its neighbours) is a lower bound γ_lb, and γ = (1 + 2·rtol)·γ_lb is an upper
bound iff no singular value of G equals γ on the imaginary axis (continuous) or the unit circle
(discrete). The frequencies where |G| = γ are the generalised eigenvalues of a pencil built from
(A, B, C, D) (Boyd, Balakrishnan & Kabamba 1989; Bruinsma & Steinbuch 1990, whose two-step
iteration this is): while there are any, the peak is at least the largest |G| at the midpoints
between them, which raises γ_lb (quadratically); when none are left, the norm is in
[γ_lb, (1 + 2·rtol)·γ_lb]: the returned value is low by at most 2·rtol relative. The pencil (v = (x, p, u), p the adjoint state):

    continuous  [A 0 B; −CᵀC −Aᵀ −CᵀD; DᵀC Bᵀ DᵀD − γ²] v = s·diag(I, I, 0) v
    discrete    [A 0 B; 0 I 0; DᵀC Bᵀ DᵀD − γ²] v = z·[I 0 0; CᵀC Aᵀ CᵀD; 0 0 0] v

(from x' = A x + B u, the adjoint of G at −s or 1/z, and γ²·u = Gᵀ(·)·G·u); the discrete form
needs no inverse of A (delays make A singular). Default rtol 1e-6.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import control as ct
import numpy as np
import scipy.linalg as sl
import scipy.optimize as so

__all__ = [
    "Peak",
    "peak_gain",
    "hinf_norm",
    "magnitude",
    "sensitivity",
    "sensitivity_norm",
    "complementary_sensitivity",
    "RTOL",
    "REFINE_XATOL",
]

#: relative tolerance of `hinf_norm` (the norm is within [value, value·(1 + 2·RTOL)])
RTOL = 1e-6
#: Brent's tolerance on ln ω when refining a grid maximum (peak value exact to ~1e-9 relative)
REFINE_XATOL = 1e-10
#: local maxima of the grid below this fraction of its largest value are not refined (`peak_gain`)
_BRACKETED = 0.85
#: a pencil eigenvalue is on the unit circle / imaginary axis within this (relative) distance
_ON_BOUNDARY = 1e-7


@dataclass(frozen=True)
class Peak:
    """A peak gain: value (the maximum of |G|) [unit of G] and the angular frequency w [rad/s]
    where it is attained."""

    value: float
    w: float

    @property
    def hz(self) -> float:
        """Frequency of the peak [Hz]."""
        return self.w / (2.0 * np.pi)


def _refine(fun: Callable[[float], float], lo: float, hi: float, start: float, start_w: float) -> Peak:
    res = so.minimize_scalar(
        lambda lw: -fun(float(np.exp(lw))),
        bounds=(np.log(lo), np.log(hi)),
        method="bounded",
        options={"xatol": REFINE_XATOL},
    )
    if -res.fun > start:
        return Peak(float(-res.fun), float(np.exp(res.x)))
    return Peak(float(start), float(start_w))


def _channel(sys: ct.StateSpace, output: int, input: int):
    a = np.asarray(sys.A, dtype=float)
    b = np.asarray(sys.B, dtype=float)[:, input : input + 1]
    c = np.asarray(sys.C, dtype=float)[output : output + 1]
    d = np.asarray(sys.D, dtype=float)[output : output + 1, input : input + 1]
    return a, b, c, d, float(sys.dt or 0.0)


def _response(a, b, c, d, dt: float, w: np.ndarray) -> np.ndarray:
    """Complex response c (sI − a)⁻¹ b + d of a SISO (a, b, c, d) at w [rad/s], s = jω or e^{jωT}."""
    w = np.asarray(w, dtype=float).ravel()
    n = a.shape[0]
    s = np.exp(1j * w * dt) if dt else 1j * w
    if n == 0:
        return np.full(w.shape, complex(d[0, 0]))
    if w.size == 1:
        return (c @ np.linalg.solve(s[0] * np.eye(n) - a, b)).ravel() + d[0, 0]
    x = np.linalg.solve(s[:, None, None] * np.eye(n) - a, np.broadcast_to(b, (w.size, n, 1)))
    return (c @ x)[:, 0, 0] + d[0, 0]


def magnitude(sys: ct.StateSpace, output: int = 0, input: int = 0) -> Callable[[np.ndarray], np.ndarray]:
    """ω [rad/s] (1-D array) ↦ |G| of one channel of `sys` (s = jω, or z = e^{jωT} when sampled)."""
    a, b, c, d, dt = _channel(sys, output, input)

    def mag(x) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        return np.abs(_response(a, b, c, d, dt, x)).reshape(x.shape)

    return mag


def _s_parts(loop: ct.StateSpace):
    a, b, c, d = (np.asarray(x, dtype=float) for x in (loop.A, loop.B, loop.C, loop.D))
    k = 1.0 / (1.0 + float(d[0, 0]))
    return a - k * (b @ c), k * b, k * c, k, loop.dt


def _ss(a, b, c, d, dt) -> ct.StateSpace:
    return ct.ss(a, b, c, np.atleast_2d(d), dt) if dt else ct.ss(a, b, c, np.atleast_2d(d))


def sensitivity_norm(loop: ct.StateSpace, w: np.ndarray, values: np.ndarray | None = None) -> Peak:
    """Ms = ‖1/(1 + L)‖∞ of a stable closed loop (`hinf_norm` of `sensitivity(loop)`, without
    building the python-control object: used inside searches)."""
    a, b, c, k, dt = _s_parts(loop)
    return _hinf(a, b, -c, np.array([[k]]), float(dt or 0.0), w=w, values=values)


def sensitivity(loop: ct.StateSpace) -> ct.StateSpace:
    """S = 1/(1 + L) of a SISO loop gain L = (A, B, C, D): with k = 1/(1 + D),
    (A − k·BC, k·B, −k·C, k) (strictly proper L: (A − BC, B, −C, 1))."""
    a, b, c, k, dt = _s_parts(loop)
    return _ss(a, b, -c, k, dt)


def complementary_sensitivity(loop: ct.StateSpace) -> ct.StateSpace:
    """T = L/(1 + L) = 1 − S of a SISO loop gain L: (A − k·BC, k·B, k·C, 1 − k), k = 1/(1 + D)."""
    a, b, c, k, dt = _s_parts(loop)
    return _ss(a, b, c, 1.0 - k, dt)


def peak_gain(
    fun: Callable[[np.ndarray], np.ndarray], w: np.ndarray, *, values: np.ndarray | None = None
) -> Peak:
    """Largest |response| over the band `w`, every local maximum of the grid refined.

    Parameters
    ----------
    fun : callable
        ω [rad/s] (1-D array) ↦ |G(jω)| or |G(e^{jωT})| (array of the same shape), ≥ 0.
    w : ndarray
        Increasing, positive angular frequencies [rad/s] spanning the band (log-spaced is best).
    values : ndarray, optional
        fun(w), when the caller already has it.

    Returns
    -------
    Peak
        The maximum and where it is attained; exact to ~1e-9 relative for every peak the grid
        brackets (module docstring). NaN or infinite values are returned as they are.
    """
    w = np.asarray(w, dtype=float)
    y = np.abs(np.asarray(fun(w) if values is None else values, dtype=float))
    if not np.all(np.isfinite(y)):
        i = int(np.nanargmax(np.where(np.isnan(y), -np.inf, y))) if np.any(~np.isnan(y)) else 0
        return Peak(float(y[i]) if not np.isnan(y).all() else float("nan"), float(w[i]))
    if w.size < 3:
        i = int(np.argmax(y))
        return Peak(float(y[i]), float(w[i]))
    inner = np.nonzero((y[1:-1] >= y[:-2]) & (y[1:-1] >= y[2:]))[0] + 1
    cand = list(inner)
    if y[0] >= y[1]:
        cand.append(0)
    if y[-1] >= y[-2]:
        cand.append(w.size - 1)
    # a bracketed peak's nearest grid point is within a quarter of its half-power half-width:
    # its grid value is ≥ 1/√1.25 ≈ 0.894 of the peak, so a local maximum below _BRACKETED of the
    # grid's largest value cannot be the band's peak (skipping it saves the search, e.g. over
    # the rounding-level ripple of a flat response)
    top = float(np.max(y))
    cand = [i for i in cand if y[i] >= _BRACKETED * top]

    def scalar(x: float) -> float:
        return float(np.abs(fun(np.array([x])))[0])

    best = Peak(float(y[int(np.argmax(y))]), float(w[int(np.argmax(y))]))
    for i in cand:
        lo, hi = w[max(i - 1, 0)], w[min(i + 1, w.size - 1)]
        p = _refine(scalar, lo, hi, float(y[i]), float(w[i]))
        if p.value > best.value:
            best = p
    return best


def _pencil(a, b, c, d, gamma: float, discrete: bool):
    n, m = a.shape[0], b.shape[1]
    k = 2 * n + m
    top, bot = np.zeros((k, k)), np.zeros((k, k))
    x, p, u = slice(0, n), slice(n, 2 * n), slice(2 * n, k)
    top[x, x], top[x, u] = a, b
    top[u, x], top[u, p], top[u, u] = d.T @ c, b.T, d.T @ d - gamma**2 * np.eye(m)
    bot[x, x] = np.eye(n)
    if discrete:
        top[p, p] = np.eye(n)
        bot[p, x], bot[p, p], bot[p, u] = c.T @ c, a.T, c.T @ d
    else:
        top[p, x], top[p, p], top[p, u] = -c.T @ c, -a.T, -c.T @ d
        bot[p, p] = np.eye(n)
    return top, bot


def _balanced(a, b, c, d):
    """(A, B, C, D) after the diagonal similarity that balances [[A, B], [C, D]] (scipy
    `matrix_balance`, powers of 2, so exact): G unchanged, the pencil's eigenvalues accurate
    (the loops' states span ~12 orders of magnitude)."""
    n = a.shape[0]
    _, (scale, _) = sl.matrix_balance(np.block([[a, b], [c, d]]), permute=False, separate=True)
    tx, t = scale[:n], scale[n]
    return a * (tx[None, :] / tx[:, None]), b * (t / tx[:, None]), c * (tx[None, :] / t), d


def _crossings(a, b, c, d, gamma: float, dt: float, w_top: float) -> np.ndarray:
    """Angular frequencies [rad/s] in (0, w_top] where a singular value of G equals γ."""
    top, bot = _pencil(a, b, c / gamma, d / gamma, 1.0, bool(dt))  # G/γ against 1: scaled
    ev = sl.eigvals(top, bot)
    ev = ev[np.isfinite(ev)]
    if dt:
        ev = ev[np.abs(np.abs(ev) - 1.0) < _ON_BOUNDARY]
        w = np.angle(ev) / dt
    else:
        ev = ev[np.abs(ev.real) < _ON_BOUNDARY * np.maximum(1.0, np.abs(ev))]
        w = ev.imag
    w = np.sort(w[(w > 0.0) & (w <= w_top)])
    return w


def hinf_norm(
    sys: ct.StateSpace,
    output: int = 0,
    input: int = 0,
    *,
    w: np.ndarray | None = None,
    values: np.ndarray | None = None,
    rtol: float = RTOL,
    max_iter: int = 30,
) -> Peak:
    """∞-norm of one channel of a stable state-space system, certified to `rtol` (module docstring).

    Parameters
    ----------
    sys : control.StateSpace
        Continuous (dt = 0) or discrete; the channel's poles must be stable (inside the unit
        circle / left half plane: the norm of an unstable system is infinite and is not checked).
    output, input : int, optional
        The channel.
    w : ndarray, optional
        Starting grid [rad/s]; default 400 log-spaced points from 0.01 Hz to the Nyquist frequency
        (discrete) or 10⁴ Hz (continuous).
    values : ndarray, optional
        |G| on `w`, when the caller already has it.
    rtol : float, optional
        The true norm is in [value, value·(1 + 2·rtol)].
    max_iter : int, optional
        Bruinsma–Steinbuch iterations (quadratic convergence: a handful suffice).

    Returns
    -------
    Peak
        value: the norm [unit of the channel]; w: where |G| attains it [rad/s].
    """
    return _hinf(*_channel(sys, output, input), w=w, values=values, rtol=rtol, max_iter=max_iter)


def _hinf(a, b, c, d, dt: float, *, w=None, values=None, rtol: float = RTOL, max_iter: int = 30) -> Peak:
    """`hinf_norm` of the SISO (a, b, c, d, dt) given as arrays (no python-control object)."""
    if w is None:
        top = np.pi / dt * (1.0 - 1e-6) if dt else 2.0 * np.pi * 1e4
        w = np.geomspace(2.0 * np.pi * 0.01, top, 400)
    w = np.asarray(w, dtype=float)
    w_top = np.pi / dt if dt else np.inf

    def mag(x):
        return np.abs(_response(a, b, c, d, dt, x))

    y = mag(w) if values is None else np.abs(np.asarray(values, dtype=float))
    i = int(np.argmax(y))
    best = Peak(float(y[i]), float(w[i]))
    if 0 < i < w.size - 1 and np.all(y[i - 1 : i + 2] > 0):
        # a parabola through log|G| at the grid maximum and its neighbours (in ln ω): one more
        # point, usually close enough to the peak that the first certificate holds
        lx, ly = np.log(w[i - 1 : i + 2]), np.log(y[i - 1 : i + 2])
        den = (lx[0] - lx[1]) * (lx[0] - lx[2]) * (lx[1] - lx[2])
        a2 = (lx[2] * (ly[1] - ly[0]) + lx[1] * (ly[0] - ly[2]) + lx[0] * (ly[2] - ly[1])) / den
        a1 = (
            lx[2] ** 2 * (ly[0] - ly[1]) + lx[1] ** 2 * (ly[2] - ly[0]) + lx[0] ** 2 * (ly[1] - ly[2])
        ) / den
        if a2 < 0:
            wp = float(np.exp(np.clip(-a1 / (2 * a2), lx[0], lx[2])))
            vp = float(mag(np.array([wp]))[0])
            if vp > best.value:
                best = Peak(vp, wp)
    dc = float(mag(np.array([0.0]))[0])
    if dc > best.value:
        best = Peak(dc, 0.0)
    if a.shape[0] == 0 or not np.isfinite(best.value) or best.value == 0.0:
        return best
    a, b, c, d = _balanced(a, b, c, d)
    for _ in range(max_iter):
        gamma = (1.0 + 2.0 * rtol) * best.value
        cross = _crossings(a, b, c, d, gamma, dt, w_top)
        if cross.size == 0:
            return best
        # |G| − γ changes sign at every crossing: the peak lies in one of the intervals between
        # them; the midpoints' largest |G| is the new lower bound (quadratic convergence)
        edges = np.concatenate(([0.0], cross, [w_top if np.isfinite(w_top) else 10.0 * cross[-1]]))
        mids = 0.5 * (edges[:-1] + edges[1:])
        vals = mag(mids)
        j = int(np.argmax(vals))
        if not vals[j] > best.value:
            return best
        best = Peak(float(vals[j]), float(mids[j]))
    return best
