"""Fast frequency responses of small state-space systems (used inside searches; tested against ct)."""

from __future__ import annotations

import control as ct
import numpy as np


def points(w: np.ndarray, dt: float) -> np.ndarray:
    """s = jω (dt = 0) or z = e^{jωT} at angular frequencies w [rad/s]."""
    w = np.asarray(w, dtype=float)
    return 1j * w if not dt else np.exp(1j * w * dt)


def ss_response(sys: ct.StateSpace, w: np.ndarray, output: int = 0, input: int = 0) -> np.ndarray:
    """Complex response of one channel of `sys` at angular frequencies w [rad/s], shape (nw,)."""
    a, b, c, d = sys.A, sys.B[:, input : input + 1], sys.C[output : output + 1], sys.D[output, input]
    s = points(w, sys.dt or 0.0)
    n = a.shape[0]
    if n == 0:
        return np.full(s.shape, complex(d))
    m = s[:, None, None] * np.eye(n) - a
    x = np.linalg.solve(m, np.broadcast_to(b, (s.size, n, 1)))
    return (c @ x)[:, 0, 0] + d


def impulse(sys: ct.StateSpace, n: int, output: int = 0, input: int = 0) -> np.ndarray:
    """Markov parameters h[0..n−1] of one channel of a discrete `sys` (h[0] = D).

    An unstable `sys` whose parameters grow past float range within n samples gives NaN from
    there on (unbounded, of unknown sign), without floating-point warnings.
    """
    a, b, c = sys.A, sys.B[:, input], sys.C[output]
    h = np.empty(n)
    h[0] = sys.D[output, input]
    x = b.copy()
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(1, n):
            h[k] = c @ x
            x = a @ x
            if not np.isfinite(x).all():
                h[k + 1 :] = np.nan
                break
    return h
