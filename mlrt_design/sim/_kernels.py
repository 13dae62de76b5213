"""Small CasADi/numpy kernels of the simulation: Chebyshev tables, median, current limit, RK4.

Everything here builds SX expressions that end up in one per-sample closed-loop
`casadi.Function` (run over a trial with `mapaccum`), so it avoids calls into other
Functions and data-dependent indexing.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np


@dataclass(frozen=True)
class ChebyshevTable:
    """Chebyshev interpolant of a smooth vector function of one coordinate on [low, high].

    coefficients: (degree + 1, n_outputs); error_estimate: max |coefficient| of the last
    quarter of the series relative to the largest value, a standard a-posteriori bound on
    the interpolation error of an analytic function (its coefficients decay geometrically).
    """

    low: float
    high: float
    coefficients: np.ndarray
    error_estimate: float

    @property
    def degree(self) -> int:
        return self.coefficients.shape[0] - 1

    def basis(self, q):
        """T_0..T_n at q (SX or float), q clamped to [low, high] (tables do not extrapolate)."""
        mid, half = 0.5 * (self.high + self.low), 0.5 * (self.high - self.low)
        s = ca.fmin(1.0, ca.fmax(-1.0, (q - mid) / half))
        out = [1.0, s]
        for _ in range(self.degree - 1):
            out.append(2.0 * s * out[-1] - out[-2])
        return out[: self.degree + 1]

    def __call__(self, q):
        """All outputs at q: SX column (n_outputs,) for SX q, numpy array for float q."""
        t = self.basis(q)
        if isinstance(q, ca.SX):
            return ca.mtimes(ca.horzcat(*t), ca.DM(self.coefficients)).T
        t = np.array([float(x) for x in t])
        return t @ self.coefficients


def chebyshev_table(
    func: Callable[[float], np.ndarray], low: float, high: float, *, tol: float = 1e-7, max_degree: int = 128
) -> ChebyshevTable:
    """Interpolate `func` (float → 1-D array) at Chebyshev points, doubling the degree until converged.

    Converged when the last quarter of the coefficients is below `tol` times the largest
    |value| (relative); raises `RuntimeError` if `max_degree` is reached first.
    """

    def batch(q: np.ndarray) -> np.ndarray:
        return np.array([np.atleast_1d(func(float(x))) for x in q])

    return chebyshev_table_batched(batch, low, high, tol=tol, max_degree=max_degree)


def chebyshev_at_degree(
    func: Callable[[np.ndarray], np.ndarray], low: float, high: float, degree: int
) -> ChebyshevTable:
    """The Chebyshev interpolant of degree `degree` on [low, high] of `func` ((n,) → (n, n_outputs),
    all nodes at once); its error estimate is the largest coefficient of the last quarter relative
    to the largest value."""
    k = np.arange(degree + 1)
    nodes = np.cos(np.pi * (k + 0.5) / (degree + 1))  # Chebyshev points of the first kind
    values = np.asarray(func(0.5 * (high + low) + 0.5 * (high - low) * nodes), dtype=float)
    values = values.reshape(degree + 1, -1)
    # discrete cosine transform: c_j = 2/(n+1) Σ_k f(x_k) T_j(x_k), c_0 halved
    basis = np.cos(np.outer(np.arange(degree + 1), np.pi * (k + 0.5) / (degree + 1)))
    coef = 2.0 / (degree + 1) * basis @ values
    coef[0] *= 0.5
    scale = max(float(np.max(np.abs(values))), 1e-300)
    tail = float(np.max(np.abs(coef[-(degree + 1) // 4 :]))) / scale
    return ChebyshevTable(float(low), float(high), coef, tail)


def chebyshev_table_batched(
    func: Callable[[np.ndarray], np.ndarray],
    low: float,
    high: float,
    *,
    tol: float = 1e-7,
    max_degree: int = 128,
) -> ChebyshevTable:
    """As `chebyshev_table`, with `func` evaluating all nodes at once: (n,) → (n, n_outputs)."""
    degree = 8
    while True:
        table = chebyshev_at_degree(func, low, high, degree)
        tail = table.error_estimate
        if tail < tol:
            return table
        if degree >= max_degree:
            raise RuntimeError(
                f"Chebyshev table did not converge to {tol:g} with degree {degree} (tail {tail:.2e})"
            )
        degree *= 2


def median(values: list) -> ca.SX:
    """Median of an odd number of SX scalars by a compare–exchange sorting network."""
    x = list(values)
    n = len(x)
    if n % 2 == 0:
        raise ValueError("median of an even count is not defined here")
    for i in range(n):  # odd–even transposition sort: n rounds make it sorted
        for j in range(i % 2, n - 1, 2):
            lo, hi = ca.fmin(x[j], x[j + 1]), ca.fmax(x[j], x[j + 1])
            x[j], x[j + 1] = lo, hi
    return x[n // 2]


def hermite(q0, v0, q1, v1, h: float, tau: float):
    """Cubic Hermite interpolation of a position at t_k + tau·h from (q, q̇) at both sample ends.

    Exact for polynomials of degree ≤ 3 (the motion under a constant force is a quadratic); error
    O(h⁴·q⁽⁴⁾) otherwise.
    """
    h00 = 2 * tau**3 - 3 * tau**2 + 1
    h10 = tau**3 - 2 * tau**2 + tau
    h01 = -2 * tau**3 + 3 * tau**2
    h11 = tau**3 - tau**2
    return h00 * q0 + h10 * h * v0 + h01 * q1 + h11 * h * v1


def hermite_rate(q0, v0, q1, v1, h: float, tau: float):
    """d/dt of `hermite` at t_k + tau·h: the interpolated velocity [m/s or rad/s]."""
    d00 = (6 * tau**2 - 6 * tau) / h
    d10 = 3 * tau**2 - 4 * tau + 1
    d01 = (-6 * tau**2 + 6 * tau) / h
    d11 = 3 * tau**2 - 2 * tau
    return d00 * q0 + d10 * v0 + d01 * q1 + d11 * v1


def new_raw_samples(window: int, oversampling: int) -> int:
    """Raw sensor samples per controller sample that can reach the median window."""
    return min(window, oversampling)


def sensor_buffer_next(
    buffer: list, q0, v0, q1, v1, h: float, oversampling: int, noise: list, latency=0.0
) -> list:
    """The median filter's raw-sample window after one controller sample.

    buffer: the last W raw samples (oldest first, the newest taken at t_k); the sensor samples
    every h/oversampling; the samples at t_k + j·h/oversampling (j = 1..oversampling, the last
    at t_k+1) are the true position (Hermite-interpolated from the sample ends) plus `noise`
    (one value per new sample that can reach the window, oldest first). A sensor latency τ [s]
    (`config.simulation.measurement.latency`) reports x(t − τ) ≈ x(t) − τ·ẋ(t) instead.
    """
    m, w = oversampling, len(buffer)
    n_new = new_raw_samples(w, m)
    fresh = [
        hermite(q0, v0, q1, v1, h, j / m) - latency * hermite_rate(q0, v0, q1, v1, h, j / m) + noise[i]
        for i, j in enumerate(range(m - n_new + 1, m + 1))
    ]
    return (list(buffer) + fresh)[-w:]


def limit_currents(i_hold, i_command, limit: float):
    """Scale the commanded currents so every phase stays within ±limit, the holding part first.

    i_hold, i_command: SX columns (8,) [A] — the gravity-holding and the controller parts
    of the minimum-norm allocation. Returns (s, currents): s ∈ [0, 1] the largest factor
    with |i_hold + s·i_command| ≤ limit per phase (direction-preserving: the realised
    wrench is hold + s·command, not a clipped, distorted one), and the currents [A].
    If the hold alone exceeds the limit, s = 0 and the hold is clipped.
    """
    big = 1e30
    s = 1.0
    for j in range(i_command.shape[0]):
        c, h = i_command[j], i_hold[j]
        up = (limit - h) / ca.fmax(c, 1e-30)
        down = (-limit - h) / ca.fmin(c, -1e-30)
        sj = ca.if_else(c > 1e-30, up, ca.if_else(c < -1e-30, down, big))
        s = ca.fmin(s, sj)
    s = ca.fmax(0.0, s)
    currents = ca.fmin(limit, ca.fmax(-limit, i_hold + s * i_command))
    return s, currents


class NumpyCall:
    """`fn` evaluated on numpy arrays through its zero-copy buffer (`casadi.Function.buffer`).

    The usual call converts every numpy input to a DM and every DM output back, which costs more
    than the compiled arithmetic of a 2000-sample trial (~3 ms of ~4 ms); here the Function reads
    and writes the arrays' memory directly, with the same numbers. One instance serves one thread
    (the buffer holds the pointers of one call); a Function with a sparse input or output is
    called the usual way.
    """

    def __init__(self, fn: ca.Function):
        self.fn = fn
        self._in = [(fn.size1_in(i), fn.size2_in(i)) for i in range(fn.n_in())]
        self._out = [(fn.size1_out(i), fn.size2_out(i)) for i in range(fn.n_out())]
        dense = all(fn.sparsity_in(i).is_dense() for i in range(fn.n_in())) and all(
            fn.sparsity_out(i).is_dense() for i in range(fn.n_out())
        )
        self._buffer, self._evaluate = fn.buffer() if dense else (None, None)

    def __call__(self, *args) -> tuple[np.ndarray, ...]:
        """The outputs as float arrays of the Function's shapes (rows, columns)."""
        if self._buffer is None:
            return tuple(
                out.full() for out in self.fn.call([ca.DM(np.asarray(a, dtype=float)) for a in args])
            )
        held = []  # the flattened inputs stay referenced until the evaluation has read them
        for i, (arg, shape) in enumerate(zip(args, self._in, strict=True)):
            a = np.asarray(arg, dtype=float)
            if a.size != shape[0] * shape[1] or (a.ndim == 2 and a.shape != shape):
                raise ValueError(f"input {i} of {self.fn.name()}: shape {a.shape}, expected {shape}")
            flat = np.ascontiguousarray(a.reshape(-1, order="F"))  # CasADi's column-major order
            held.append(flat)
            self._buffer.set_arg(i, memoryview(flat))
        outs = [np.empty(rows * cols) for rows, cols in self._out]
        for i, out in enumerate(outs):
            self._buffer.set_res(i, memoryview(out))
        self._evaluate()
        del held
        return tuple(o.reshape(shape, order="F") for o, shape in zip(outs, self._out, strict=True))


def trial_function(step: ca.Function, n: int, out_rows: list[int] | None = None) -> ca.Function:
    """`step` (x, w) → (x_next, out) mapped over n samples: (x0, W (·, n)) → (x_n, OUT (rows, n)).

    Only the final state and the selected output rows leave the function (what a trial needs),
    which keeps the numeric data passed back to Python small.
    """
    x0 = ca.MX.sym("x0", step.size1_in(0))
    w = ca.MX.sym("w", step.size1_in(1), n)
    xs, out = step.mapaccum(n)(x0, w)
    if out_rows is not None:
        out = out[out_rows, :]
    return ca.Function(f"{step.name()}_trial{n}", [x0, w], [xs[:, n - 1], out], ["x0", "w"], ["x_end", "out"])


def rk4(f: Callable, x, t, h: float, n_steps: int):
    """`n_steps` classical Runge–Kutta steps of ẋ = f(x, t) over [t, t + h] (SX expressions)."""
    dt = h / n_steps
    for i in range(n_steps):
        ti = t + i * dt
        k1 = f(x, ti)
        k2 = f(x + 0.5 * dt * k1, ti + 0.5 * dt)
        k3 = f(x + 0.5 * dt * k2, ti + 0.5 * dt)
        k4 = f(x + dt * k3, ti + dt)
        x = x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x
