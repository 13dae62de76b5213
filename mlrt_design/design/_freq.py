"""Fast frequency responses of small state-space systems (used inside searches; tested against ct)."""

from __future__ import annotations

import control as ct
import numpy as np

__all__ = ["points", "ss_response", "markov_parameters"]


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


def markov_parameters(sys: ct.StateSpace, n: int, output: int = 0, input: int = 0) -> np.ndarray:
    """Markov parameters h[0..n−1] of one channel of a discrete `sys`: h[0] = D, h[k] = C·A^(k−1)·B.

    The impulse response of the channel (and, as the lower-triangular Toeplitz matrix of h, its
    lifted map over an n-sample trial from rest). [B, AB, …] is built by doubling, A^m squared at
    each step: about log2(n) matrix products instead of n matrix-vector products. An unstable
    `sys` whose parameters grow past float range within n samples gives NaN from there on
    (unbounded, of unknown sign), without floating-point warnings.

    Parameters
    ----------
    sys : control.StateSpace
        A discrete system (dt > 0).
    n : int
        Number of parameters (≥ 1).
    output, input : int, optional
        The channel.

    Returns
    -------
    h : ndarray, shape (n,)
        [output unit per input unit].
    """
    a, b, c = sys.A, sys.B[:, input : input + 1], sys.C[output : output + 1]
    h = np.empty(n)
    h[0] = sys.D[output, input]
    if n == 1:
        return h
    cols, power = b, a
    with np.errstate(over="ignore", invalid="ignore"):
        while cols.shape[1] < n - 1:
            cols = np.hstack([cols, power @ cols])
            if cols.shape[1] < n - 1:  # the last square would be unused (and may overflow)
                power = power @ power
        h[1:] = (c @ cols[:, : n - 1])[0]
    bad = ~np.isfinite(h)
    if bad.any():
        h[int(np.argmax(bad)) :] = np.nan
    return h
