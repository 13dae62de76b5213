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

"norm-optimal" (`design.lifted_laws.NormOptimalLaw`): its closed form u_{k+1} = Q·(Q_u·u_k + L·e_k)
has two dense N×N operators per axis (`norm_optimal_storage`: 32 MB each in double for N = 2000);
the toolkit applies it matrix-free instead (N_r by FFT convolution with its N Markov parameters,
H⁻¹ by preconditioned conjugate gradients), an iteration count that depends on the data. Neither
form is generated here. "constrained" solves a QP per trial (cvxpy), which has no generated form.
For both `learning_update_function` raises `ExportUnsupported`, naming the law.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from mlrt_design import _validate as v
from mlrt_design.config import Config
from mlrt_design.design.ilc import q_filter_coefficients
from mlrt_design.design.laws import law_trait, registered_laws
from mlrt_design.export.errors import ExportUnsupported

__all__ = ["exported_laws", "learning_update_function", "norm_optimal_storage", "require_exportable"]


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
    """ "mlrt_ilc_update": (u (N), e (N)) → u_next (N), one axis's update of config.ilc.law.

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
        For config.ilc.law other than "pd" (naming the law and why).

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, Sensors 22 (2022) 4270, Sect. 3, Eq. 18.
    """
    v.positive_int("n", n, minimum=3)
    ilc, ts = config.ilc, config.actuation.sample_time
    require_exportable(config, n)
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
    leaves no Toeplitz structure), 4·N² multiply-adds per axis and update. Matrix-free form (the
    toolkit's): N Markov parameters of N_r and N/2 + 1 preconditioner gains per axis, plus FFTs
    and a conjugate-gradient loop.
    """
    per_matrix = n * n * real_bytes
    return {
        "dense_matrices_per_axis": 2,
        "dense_bytes_per_matrix": per_matrix,
        "dense_bytes_total": 2 * per_matrix * n_axes,
        "dense_multiply_adds_per_update": 4 * n * n * n_axes,
        "matrix_free_bytes_total": (n + n // 2 + 1) * real_bytes * n_axes,
    }


def _unsupported_message(config: Config, n: int) -> str:
    law = config.ilc.law
    if law == "norm-optimal":
        size = norm_optimal_storage(n, 6)
        return (
            "ilc.law = 'norm-optimal' is not exported: its closed form needs two dense "
            f"{n}×{n} operators per axis ({size['dense_bytes_per_matrix'] / 2**20:.1f} MiB each in "
            f"double, {size['dense_bytes_total'] / 2**20:.0f} MiB for six axes) and its matrix-free "
            "form a conjugate-gradient solve of data-dependent length; supported: "
            + ", ".join(exported_laws())
        )
    if law == "constrained":
        return (
            "ilc.law = 'constrained' is not exported: it solves a QP with cvxpy at every trial "
            f"boundary, which has no generated-C form here; supported: {', '.join(exported_laws())}"
        )
    return f"ilc.law = {law!r} is not exported; supported: {', '.join(exported_laws())}"
