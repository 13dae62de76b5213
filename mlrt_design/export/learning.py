"""The trial-boundary update of the learning law as a CasADi Function, for the generated C.

"pd" (Eq. 18): u_k = Q·(u_{k−1} + G_ILC·e_{k−1}) over the stored N-sample trial, the trial one
period of a periodic signal (the edge handling of `design.ilc`, whose DFT-domain operator
`sim.learning.Eq18Learning` applies). Here the same circulant operator is written in the time
domain, as a target runs it (O(N) operations, no FFT, no N×N matrix):

- G_ILC·e = k_p·e[n + ℓ] + k_d·D e[n + ℓ], D the central difference (e[n+1] − e[n−1])/(2T) for
  "zero-phase" filtering, the backward one (e[n] − e[n−1])/T for "causal", indices mod N;
- Q_d the Tustin-prewarped biquad of `design.ilc.q_filter_discrete`, run in its periodic steady
  state: one pass from rest gives the state s_N⁰ after the trial; the periodic initial state is
  s₀ = (I − A^N)⁻¹·s_N⁰ (A the biquad's state matrix, the matrix precomputed); a second pass
  from s₀ gives the circular convolution exactly. "zero-phase" runs it forward, then backward
  over the reversed result (|Q_d|²); "causal" forward only.

Each pass is one Function of the trial (`_biquad_pass`: blocks of straight-line C), called four times.

"norm-optimal" (`design.lifted_laws.NormOptimalLaw`): the simulation's update u_{k+1} = Q·(u_k + Δu),
H·Δu = w_e·N_rᵀ·e_k − w_u·u_k (H = w_e·N_rᵀN_r + (w_Δ + w_u)·I, solved there by preconditioned
CG to 1e-13), is linear in (u_k, e_k): u_{k+1} = M_u·u_k + M_e·e_k with the dense N×N operators
M_u = Q·(I − w_u·H⁻¹) and M_e = w_e·Q·H⁻¹·N_rᵀ (`norm_optimal_matrices`, by Cholesky; H⁻¹ has no
Toeplitz structure, Q is circulant). Per axis the exporter stacks them as W = [M_u  M_e] (N×2N)
and writes W's rows, row-major, into a binary file (`write_learning_data`); the generated
"mlrt_ilc_row" (x (2N), w (2N)) → x·w, x = [u_k; e_k], takes one row of W as an input (the
matrices are data, not compiled-in constants) and the C computes row k of every axis just before
sample k of the next trial uses it: 2N multiply-adds per axis and sample instead of 4N² at the
boundary. "mlrt_ilc_update" (u, e, w (2N×N)) → u_{k+1} is the same row Function mapped over the
N rows, for the check in Python. Both designs are stored, M3's loop (without the observer) and
M4's (with it), as the simulation designs them. "constrained" solves a QP per trial (cvxpy),
which has no generated form: `learning_update_function` raises `ExportUnsupported`, naming it.
"""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import scipy.linalg as sla

from mlrt_design import _validate as v
from mlrt_design.config import Config
from mlrt_design.design.ilc import q_filter_coefficients
from mlrt_design.design.laws import law_trait, registered_laws
from mlrt_design.export.errors import ExportUnsupported

__all__ = [
    "exported_laws",
    "learning_update_function",
    "learning_row_function",
    "norm_optimal_matrices",
    "write_learning_data",
    "LEARNING_FILE",
    "LEARNING_LOOPS",
    "norm_optimal_storage",
    "require_exportable",
]

#: the binary file of the norm-optimal operators beside the sources
LEARNING_FILE = "mlrt_learning.bin"
#: the designs the file holds, in order: (controller, observer in the design loop)
LEARNING_LOOPS: tuple[tuple[str, bool], ...] = (("M3", False), ("M4", True))


def exported_laws() -> tuple[str, ...]:
    """The registered learning laws whose trial-boundary update the exporter generates (those
    declaring the `exported` trait in `design.laws`)."""
    return tuple(name for name in registered_laws() if law_trait(name, "exported"))


#: samples a biquad block unrolls: straight-line C for the block, one call per block
BLOCK = 100


def _block_size(n: int) -> int:
    return max(b for b in range(1, min(BLOCK, n) + 1) if n % b == 0)


def _biquad_pass(num: np.ndarray, den: np.ndarray, n: int) -> tuple[ca.Function, np.ndarray]:
    """("mlrt_q_pass": (s0 (2), x (1×n)) → (s_n (2), y (1×n)), state matrix A) of the transposed
    direct form II biquad y = b0·x + s1, s1' = b1·x − a1·y + s2, s2' = b2·x − a2·y (den[0] = 1).

    The samples are unrolled in blocks of `_block_size(n)` (≤ `BLOCK`) and the blocks mapped with
    `mapaccum`: about 7 flops a sample in straight-line C, one call per block (a call per sample
    made the update ~4× slower; the whole trial unrolled compiles for minutes)."""
    b0, b1, b2 = (float(c) for c in num)
    a1, a2 = float(den[1]), float(den[2])
    size = _block_size(n)
    s_in = ca.SX.sym("s", 2)
    x = ca.SX.sym("x", size)
    s1, s2 = s_in[0], s_in[1]
    ys = []
    for k in range(size):
        y = b0 * x[k] + s1
        s1, s2 = b1 * x[k] - a1 * y + s2, b2 * x[k] - a2 * y
        ys.append(y)
    block = ca.Function(
        "mlrt_q_block", [s_in, x], [ca.vertcat(s1, s2), ca.vertcat(*ys)], ["s", "x"], ["s_next", "y"]
    )
    blocks = block.mapaccum("mlrt_q_blocks", n // size)
    s0 = ca.MX.sym("s0", 2)
    xr = ca.MX.sym("x", 1, n)
    states, yb = blocks(s0, ca.reshape(xr, size, n // size))
    fn = ca.Function(
        "mlrt_q_pass", [s0, xr], [states[:, -1], ca.reshape(yb, 1, n)], ["s0", "x"], ["s_n", "y"]
    )
    return fn, np.array([[-a1, 1.0], [-a2, 0.0]])


def _periodic_pass(q_pass: ca.Function, periodic: np.ndarray, x: ca.MX) -> ca.MX:
    """The biquad's periodic steady-state response to the row x (1×n): two passes (module docstring)."""
    s_end, _ = q_pass(ca.DM.zeros(2, 1), x)
    _, y = q_pass(ca.mtimes(ca.DM(periodic), s_end), x)
    return y


def _circular(row: ca.MX, shift: int, n: int) -> ca.MX:
    """(row shifted)[k] = row[(k + shift) mod n] for the 1×n row."""
    shift %= n
    if shift == 0:
        return row
    return ca.horzcat(row[:, shift:], row[:, :shift])


def require_exportable(config: Config, n: int | None = None) -> None:
    """Raise `ExportUnsupported` (naming the law and why) unless config.ilc.law is in `exported_laws()`;
    n: the trial's samples the message sizes the norm-optimal matrices for (default 2000)."""
    if not law_trait(config.ilc.law, "exported"):
        raise ExportUnsupported(_unsupported_message(config, 2000 if n is None else n))


def learning_update_function(config: Config, n: int) -> ca.Function:
    """ "mlrt_ilc_update": (u (N), e (N)) → u_next (N), one axis's update of config.ilc.law; for
    "norm-optimal" a third input w (2N×N): the axis's W = [M_u  M_e] transposed (column j = row j,
    `norm_optimal_matrices`).

    Parameters
    ----------
    config : Config
        config.ilc (law, k_p, k_d, lead, Q cut-off and damping, filtering) and the sample time.
    n : int
        Samples of one trial (2000 for Track1/Track2 at 1 kHz).

    Returns
    -------
    casadi.Function
        Inputs "u" (the trial's ILC input) and "e" (its stored error r − y) [m, rad], output
        "u_next" [m, rad]; the same for every axis.

    Raises
    ------
    ExportUnsupported
        For a law not in `exported_laws()` (naming the law and why).

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, Sensors 22 (2022) 4270, Sect. 3, Eq. 18.
    """
    v.positive_int("n", n, minimum=3)
    ilc, ts = config.ilc, config.actuation.sample_time
    require_exportable(config, n)
    if ilc.law == "norm-optimal":
        row = learning_row_function(n)
        u, e, w = ca.MX.sym("u", n), ca.MX.sym("e", n), ca.MX.sym("w", 2 * n, n)
        out = row.map(n)(ca.vertcat(u, e), w)
        return ca.Function("mlrt_ilc_update", [u, e, w], [out.T], ["u", "e", "w"], ["u_next"])
    u = ca.MX.sym("u", 1, n)
    e = ca.MX.sym("e", 1, n)
    lead = _circular(e, ilc.lead, n)
    if ilc.filtering == "zero-phase":
        deriv = (_circular(lead, 1, n) - _circular(lead, -1, n)) / (2.0 * ts)
    else:
        deriv = (lead - _circular(lead, -1, n)) / ts
    v_in = u + ilc.k_p * lead + ilc.k_d * deriv
    num, den = q_filter_coefficients(ilc.q_cutoff_hz, ilc.q_damping, ts)
    q_pass, a = _biquad_pass(num, den, n)
    periodic = np.linalg.inv(np.eye(2) - np.linalg.matrix_power(a, n))
    out = _periodic_pass(q_pass, periodic, v_in)
    if ilc.filtering == "zero-phase":
        reverse = list(range(n - 1, -1, -1))
        out = _periodic_pass(q_pass, periodic, out[:, reverse])[:, reverse]
    return ca.Function("mlrt_ilc_update", [u.T, e.T], [out.T], ["u", "e"], ["u_next"])


def norm_optimal_storage(n: int, n_axes: int, real_bytes: int = 8) -> dict:
    """Bytes the norm-optimal law needs on a target for n-sample trials, in its two forms.

    Dense closed form: u_{k+1} = Q·(Q_u·u_k + L·e_k) (`design.lifted_laws.NormOptimalLaw`) with two
    dense N×N operators per axis (Q_u and L with Q folded in; H⁻¹ = (w_e·N_rᵀN_r + (w_Δ+w_u)·I)⁻¹
    leaves no Toeplitz structure), 2·N² multiply-adds per axis and update. Matrix-free form (the
    toolkit's): N Markov parameters of N_r and N/2 + 1 preconditioner gains per axis, plus FFTs
    and a conjugate-gradient loop.
    """
    per_matrix = n * n * real_bytes
    return {
        "dense_matrices_per_axis": 2,
        "dense_bytes_per_matrix": per_matrix,
        "dense_bytes_total": 2 * per_matrix * n_axes,
        "dense_multiply_adds_per_update": 2 * n * n * n_axes,
        "matrix_free_bytes_total": (n + n // 2 + 1) * real_bytes * n_axes,
    }


def learning_row_function(n: int) -> ca.Function:
    """ "mlrt_ilc_row": (x (2N), w (2N)) → y = Σ_j x_j·w_j, in the order j = 0…2N−1 (casadi_dot):
    one row of u_{k+1} = W·[u_k; e_k] with the row w of W an input."""
    v.positive_int("n", n, minimum=3)
    x, w = ca.MX.sym("x", 2 * n), ca.MX.sym("w", 2 * n)
    return ca.Function("mlrt_ilc_row", [x, w], [ca.dot(x, w)], ["x", "w"], ["y"])


def norm_optimal_matrices(config: Config, axes: tuple[str, ...], n: int, *, observer: bool) -> np.ndarray:
    """W = [M_u  M_e] of each axis, shape (n_axes, N, 2N), the simulation's norm-optimal update
    u_{k+1} = Q·(u_k + H⁻¹(w_e·N_rᵀ·e_k − w_u·u_k)) as a matrix (module docstring).

    The law's own pieces (`design.lifted_laws.norm_optimal_law`): N_r from its Markov parameters,
    Q its robustness filter's gains at the rfft bins (applied to the identity), H by Cholesky.
    """
    from mlrt_design.design.lifted_laws import norm_optimal_law

    out = np.empty((len(axes), n, 2 * n))
    eye = np.eye(n)
    for i, a in enumerate(axes):
        law = norm_optimal_law(config, a, n, observer=observer)
        nr = law.loop.matrix()
        we, wd, wu = law.weight_error, law.weight_change, law.weight_input
        h = we * (nr.T @ nr) + (wd + wu) * eye
        h_inv = sla.cho_solve(sla.cho_factor(h), eye)
        q = eye if law.q is None else np.fft.irfft(law.q[:, None] * np.fft.rfft(eye, axis=0), n, axis=0)
        q_h = q @ h_inv
        out[i, :, :n] = q - wu * q_h
        out[i, :, n:] = we * (q_h @ nr.T)
    return out


def write_learning_data(
    config: Config, axes: tuple[str, ...], n: int, path, precision: str = "double"
) -> dict:
    """Write the norm-optimal operators of `LEARNING_LOOPS` to `path`; returns the layout, size and SHA-256.

    Layout: little-endian IEEE 754 (float64 for "double", float32 for "single"), no header,
    value [loop][axis][row i][j] at index ((loop·n_axes + axis)·N + i)·2N + j, j < N: M_u[i, j],
    j ≥ N: M_e[i, j − N] (row i of W = [M_u  M_e], row-major); loop 0 is M3's design, 1 M4's.
    """
    import hashlib

    dtype = "<f8" if precision == "double" else "<f4"
    digest = hashlib.sha256()
    with open(path, "wb") as f:
        for _, observer in LEARNING_LOOPS:
            block = norm_optimal_matrices(config, axes, n, observer=observer).astype(dtype).tobytes()
            digest.update(block)
            f.write(block)
    real = 8 if precision == "double" else 4
    per_loop = len(axes) * n * 2 * n
    return {
        "file": Path(path).name,
        "sha256": digest.hexdigest(),
        "bytes": len(LEARNING_LOOPS) * per_loop * real,
        "bytes_per_loop": per_loop * real,
        "values_per_loop": per_loop,
        "dtype": f"little-endian IEEE 754 {'float64' if real == 8 else 'float32'}",
        "loops": [{"controller": c, "observer": o} for c, o in LEARNING_LOOPS],
        "layout": "no header; value [loop][axis][row i][j] at ((loop*n_axes + axis)*N + i)*2N + j; "
        "row i of W = [M_u M_e]: j < N M_u[i][j], j >= N M_e[i][j - N]; u_next[i] = "
        "sum_j W[i][j]*x[j], x = [u_k; e_k]; loop 0 M3 (design without the observer), 1 M4",
    }


def _unsupported_message(config: Config, n: int) -> str:
    law = config.ilc.law
    if law == "constrained":
        return (
            "ilc.law = 'constrained' is not exported: it solves a QP with cvxpy at every trial "
            f"boundary, which has no generated-C form here; supported: {', '.join(exported_laws())}"
        )
    return f"ilc.law = {law!r} is not exported; supported: {', '.join(exported_laws())}"
