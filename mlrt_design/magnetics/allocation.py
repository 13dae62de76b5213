"""Current allocation (Eq. 6): phase currents from a desired wrench, inside the amplifier limit.

Unconstrained, the minimum-norm currents I = Γ⁺(p)·W reproduce W exactly (Γ has full row
rank 6 over the working range). Each amplifier is limited to ±I_max
(config.actuation.current_limit). When Γ⁺·W exceeds it, clipping would distort the wrench in
every axis; instead a small QP (cvxpy) finds the currents inside the limits that come
closest to W:

    stage 1:  r* = min ‖S·(Γ·I − W)‖²   s.t. |I_k| ≤ I_max
    stage 2:  min ‖I‖²                  s.t. Γ·I = Γ·I₁ (the stage-1 wrench), |I_k| ≤ I_max

S = diag(weights) (default the identity, so 1 N of force error counts as 1 N·m of torque
error, as Eq. 6 has it). Every optimum of stage 1 produces the same wrench Γ·I₁ (the objective
is strictly convex in Γ·I), so stage 2 breaks the tie by the smallest currents without
giving up any accuracy. Solved with Clarabel (else OSQP, SCS) to 1e-10 on data scaled to O(1);
the clipped Γ⁺·W is kept as a floor (where clipping is optimal the solver's tolerance could
otherwise leave the QP a rounding error above it).

For the simulators the unconstrained allocation is also a CasADi expression,
I = Γᵀ·(Γ·Γᵀ)⁻¹·W (`pseudoinverse_allocation`), one 6×6 solve: cheap in generated C, on the
quadrature Γ (`compiled_allocation_function`) or on the surrogate Γ (`fast_allocation_function`).

From Python, `allocate` takes Γ from `gamma.wrench_matrix` (the surrogate for the default
geometry inside its box, else the compiled quadrature); cvxpy is imported only when the limit
binds (it costs ~0.1 s to import).
"""

from __future__ import annotations

import functools
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np
from scipy.linalg.lapack import dposv as _dposv

from mlrt_design import _validate as v
from mlrt_design.config import N_PHASES, Config
from mlrt_design.errors import MlrtInputError
from mlrt_design.magnetics import gamma as _gamma
from mlrt_design.magnetics.compiled import (
    BufferedFunction,
    compile_config_function,
    compiled_wrench_matrix_function,
)
from mlrt_design.magnetics.imperfections import Imperfections
from mlrt_design.magnetics.surrogate import SurrogateSettings, wrench_surrogate_function
from mlrt_design.magnetics.wrench import wrench_matrix_function

if TYPE_CHECKING:
    import cvxpy as cp

__all__ = [
    "AllocationResult",
    "allocate",
    "allocate_with_gamma",
    "allocation_kernel",
    "compiled_allocation_function",
    "fast_allocation_function",
    "pseudoinverse_allocation",
    "allocation_function",
    "resolve_wrench_matrix_function",
]

#: A phase counts as saturated when |I| is within this fraction of the limit (solver tolerance).
_AT_LIMIT = 1e-6


@dataclass(frozen=True, eq=False)
class AllocationResult:
    """Phase currents for a desired wrench (Eq. 6) and how the amplifier limit affected them."""

    currents: np.ndarray
    """phase currents I (8,) [A], phase k = 0..7"""
    limited: bool
    """True when the pseudoinverse Γ⁺·W exceeded the limit and the QP was solved"""
    saturated_phases: tuple[int, ...]
    """phases (0-based) whose current sits at ±current_limit"""
    wrench_error: np.ndarray
    """Γ·I − W (6,) [N, N·m]: zero when the limit does not bind"""
    method: str
    """"pseudoinverse" or "qp\""""
    wrench: np.ndarray
    """the desired wrench W (6,) [N, N·m]"""
    unconstrained_currents: np.ndarray
    """Γ⁺·W (8,) [A], what the allocation would command without the limit"""
    current_limit: float
    """amplifier limit I_max [A]"""

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict (lists of floats)."""
        return {
            "currents": [float(c) for c in self.currents],
            "limited": bool(self.limited),
            "saturated_phases": [int(k) for k in self.saturated_phases],
            "wrench_error": [float(e) for e in self.wrench_error],
            "method": self.method,
            "wrench": [float(w) for w in self.wrench],
            "unconstrained_currents": [float(c) for c in self.unconstrained_currents],
            "current_limit": float(self.current_limit),
        }


def _vector(value: Any, name: str, size: int, what: str) -> np.ndarray:
    if type(value) is np.ndarray and value.shape == (size,) and value.dtype == np.float64:
        if np.isfinite(value).all():  # the common case, without the conversions below
            return value
        v.fail(name, what, value)
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        v.fail(name, what, value)
    if arr.shape not in ((size,), (size, 1)) or not np.all(np.isfinite(arr)):
        v.fail(name, what, value)
    return arr.reshape(size)


def _wrench_array(wrench: Any) -> np.ndarray:
    return _vector(wrench, "wrench", 6, "6 finite numbers (F_x, F_y, F_z [N], T_x, T_y, T_z [N·m])")


def _pose_array(pose: Any) -> np.ndarray:
    return _vector(pose, "pose", 6, "6 finite numbers (x, y, z [m], α, β, γ [rad])")


def resolve_wrench_matrix_function(config: Config, wrench_matrix: ca.Function | None) -> ca.Function:
    """The Γ function to use: `wrench_matrix` if given, else `magnetics.wrench_matrix_function(config)`.

    `wrench_matrix` must map the pose (6×1) to Γ (6×8, [N/A, N·m/A]) as its first output.
    """
    if wrench_matrix is None:
        return compiled_wrench_matrix_function(config)
    if (
        not isinstance(wrench_matrix, ca.Function)
        or wrench_matrix.n_in() != 1
        or wrench_matrix.size_in(0) != (6, 1)
        or wrench_matrix.n_out() < 1
        or wrench_matrix.size_out(0) != (6, N_PHASES)
    ):
        v.fail("wrench_matrix", "a casadi.Function from the pose (6×1) to Γ (6×8)", wrench_matrix)
    return wrench_matrix


def _config(params: Config | None) -> Config:
    if params is None:
        return _gamma.DEFAULT_CONFIG
    if not isinstance(params, Config):
        v.fail("params", "a mlrt_design.config.Config or None (the defaults)", type(params).__name__)
    return params


def allocate(
    wrench: Any,
    pose: Any,
    params: Config | None = None,
    *,
    wrench_matrix: ca.Function | None = None,
    current_limit: float | None = None,
    weights: Any = None,
    exact: bool = False,
) -> AllocationResult:
    """Phase currents [A] that produce `wrench` at `pose` inside the amplifier limit (Eq. 6).

    Parameters
    ----------
    wrench : array_like
        (F_x, F_y, F_z [N], T_x, T_y, T_z [N·m]) on the mover, stator frame, torque about the
        pose origin, shape (6,).
    pose : array_like
        (x, y, z [m], α, β, γ [rad]), shape (6,).
    params : Config, optional
        The configuration (default `Config()`).
    wrench_matrix : casadi.Function, optional
        A Γ function to use instead of the magnetic model (tests).
    current_limit : float, optional
        Overrides config.actuation.current_limit [A].
    weights : array_like, optional
        (6,) positive weights S of the wrench error in the QP (default all 1).
    exact : bool
        True: Γ from the quadrature model even where the surrogate would answer.

    Returns
    -------
    AllocationResult
        Currents, whether the limit bound, and Γ·I − W for the Γ used.

    Notes
    -----
    Γ is `gamma.wrench_matrix(pose, params, exact=exact)`: for the default geometry inside
    the surrogate box the surrogate (within `gamma.SURROGATE_ACCURACY` = 1e-3 of each block's
    largest entry of the quadrature Γ; the currents are then exact for the surrogate Γ and
    produce on the quadrature Γ a wrench off by at most 1e-3·max|Γ_block|·Σ|I_k| per row),
    ~30–45 µs per call while the limit does not bind; else the compiled quadrature (~0.4 ms).
    A binding limit adds the QP (~ms).

    References
    ----------
    F. Xu, K. Zhang, X. Xu, Sensors 22 (2022) 4270, Sect. 3, Eq. (6).
    """
    w = _wrench_array(wrench)
    p = _pose_array(pose)
    if params is None:
        config = _gamma.DEFAULT_CONFIG
    elif isinstance(params, Config):
        config = params
    else:
        config = _config(params)  # raises the input error
    limit = config.actuation.current_limit if current_limit is None else current_limit
    v.positive("current_limit", limit)
    if wrench_matrix is None:
        g = _gamma.gamma_one(p, params, exact)
    else:
        g = np.array(resolve_wrench_matrix_function(config, wrench_matrix)(p), dtype=float)
        _check_gamma(g, wrench_matrix)
    return _allocate(w, g, float(limit), _weights(weights))


def allocate_with_gamma(
    wrench: Any, gamma: Any, current_limit: float, *, weights: Any = None
) -> AllocationResult:
    """`allocate` for a given Γ (6, 8) [N/A, N·m/A]: the kernel, without the magnetic model."""
    w = _wrench_array(wrench)
    try:
        g = np.asarray(gamma, dtype=float)
    except (TypeError, ValueError):
        g = None
    _check_gamma(g, gamma)
    v.positive("current_limit", current_limit)
    return _allocate(w, g, float(current_limit), _weights(weights))


def _check_gamma(g: np.ndarray | None, value: Any) -> None:
    if g is None or g.shape != (6, N_PHASES) or not np.all(np.isfinite(g)):
        v.fail("gamma", "a finite (6, 8) array", value)


def _weights(weights: Any) -> np.ndarray | None:
    if weights is None:
        return None
    s = _vector(weights, "weights", 6, "6 finite numbers > 0")
    if np.any(s <= 0):
        v.fail("weights", "6 finite numbers > 0", weights)
    return s


def _allocate(w: np.ndarray, g: np.ndarray, current_limit: float, s: np.ndarray | None) -> AllocationResult:
    """The allocation for validated W (6,), Γ (6, 8), limit and weights (None: all 1)."""
    unconstrained, error = _min_norm(g, w)
    peak = np.abs(unconstrained).max()
    if peak <= current_limit:
        near = peak >= current_limit * (1.0 - _AT_LIMIT)
        return AllocationResult(
            currents=unconstrained,
            limited=False,
            saturated_phases=_at_limit(unconstrained, current_limit) if near else (),
            wrench_error=error,
            method="pseudoinverse",
            wrench=w,
            unconstrained_currents=unconstrained,
            current_limit=current_limit,
        )
    s = np.ones(6) if s is None else s
    currents = _bounded_allocation(s[:, None] * g, s * w, current_limit)
    return AllocationResult(
        currents=currents,
        limited=True,
        saturated_phases=_at_limit(currents, current_limit),
        wrench_error=g @ currents - w,
        method="qp",
        wrench=w,
        unconstrained_currents=unconstrained,
        current_limit=current_limit,
    )


def _min_norm(g: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(Γ⁺·W, Γ·Γ⁺·W − W): the minimum-norm least-squares currents and their wrench error.

    First I = Γᵀ·y with (Γ·Γᵀ)·y = W (one 6×6 Cholesky solve, ~4× faster than an SVD): every I of the
    form Γᵀ·y lies in Γ's row space, so when it reproduces W it is the minimum-norm solution.
    Where it does not (a rank-deficient or ill-conditioned Γ) lstsq's SVD gives Γ⁺·W."""
    # Cholesky solve straight from LAPACK (dposv): np.linalg.solve's wrapper costs ~10 µs here
    _, y, info = _dposv(g @ g.T, w)
    if info == 0:
        currents = g.T @ y
        error = g @ currents - w
        # rounding of a well-conditioned solve is ~1e-15 relative; 1e-10 leaves room for κ ~ 1e4
        # (2-norms: dot products cost less than reductions here)
        if error @ error <= 1e-20 * (w @ w):
            return currents, error
    currents = np.linalg.lstsq(g, w, rcond=None)[0]
    return currents, g @ currents - w


def _at_limit(currents: np.ndarray, limit: float) -> tuple[int, ...]:
    at = np.abs(currents) >= limit * (1.0 - _AT_LIMIT)
    return tuple(int(k) for k in np.flatnonzero(at)) if at.any() else ()


@functools.lru_cache(maxsize=1)
def _qp_problems() -> tuple:
    """The two QPs of the bounded allocation, built once with cvxpy parameters (DPP: re-solves skip
    the canonicalisation)."""
    import cvxpy as cp

    a = cp.Parameter((6, N_PHASES), name="A")
    b = cp.Parameter(6, name="b")
    target = cp.Parameter(6, name="target")
    limit = cp.Parameter(nonneg=True, name="limit")
    i1 = cp.Variable(N_PHASES, name="I")
    stage1 = cp.Problem(cp.Minimize(cp.sum_squares(a @ i1 - b)), [cp.abs(i1) <= limit])
    i2 = cp.Variable(N_PHASES, name="I")
    stage2 = cp.Problem(cp.Minimize(cp.sum_squares(i2)), [a @ i2 == target, cp.abs(i2) <= limit])
    return (a, b, target, limit), (stage1, i1), (stage2, i2)


#: Solvers in order of preference, with tolerances below the ~1e-8 defaults (the data are scaled
#: to O(1), so 1e-10 is a wrench error of ~1e-9 of the largest force a phase can make; tighter
#: and Clarabel sometimes stops "inaccurate" on these tiny problems).
_SOLVERS = {
    "CLARABEL": {"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10, "tol_feas": 1e-10},
    "OSQP": {"eps_abs": 1e-10, "eps_rel": 1e-10, "polish": True, "max_iter": 100_000},
    "SCS": {"eps": 1e-10, "max_iters": 100_000},
}


def _solver() -> tuple[str, dict]:
    import cvxpy as cp

    installed = cp.installed_solvers()
    for name, options in _SOLVERS.items():
        if name in installed:
            return name, options
    raise RuntimeError("no QP solver installed for cvxpy (need Clarabel, OSQP or SCS)")


def _bounded_allocation(a: np.ndarray, b: np.ndarray, limit: float) -> np.ndarray:
    """min ‖I‖² over argmin_{|I| ≤ limit} ‖A·I − b‖² (two QPs, module docstring)."""
    import cvxpy as cp

    (pa, pb, ptarget, plimit), (stage1, i1), (stage2, i2) = _qp_problems()
    # scale so the data are O(1): the solvers' tolerances are absolute
    scale = float(np.max(np.abs(a))) * limit
    pa.value = a / np.max(np.abs(a))
    pb.value = b / scale
    plimit.value = 1.0
    solver, options = _solver()
    _solve(stage1, solver, options)
    if stage1.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) or i1.value is None:
        raise RuntimeError(f"bounded allocation QP failed ({solver}: {stage1.status})")
    first = np.clip(i1.value, -1.0, 1.0)
    ptarget.value = pa.value @ first
    try:
        _solve(stage2, solver, options)
        ok = stage2.status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) and i2.value is not None
    except cp.SolverError:
        ok = False

    def error(u):
        return float(np.sum((pa.value @ u - pb.value) ** 2))

    # stage 2 only re-distributes currents along Γ's null space; if the solver cannot (a box
    # vertex leaves no room) the stage-1 currents are already optimal for the wrench error
    best = np.clip(i2.value, -1.0, 1.0) if ok else first
    if error(best) > error(first) + 1e-12:
        best = first
    # safeguard: the solvers stop at a tolerance, so where clipping Γ⁺·W is itself optimal (every
    # phase saturated the same way) the QP may land a rounding error above it; never return worse
    clipped = np.clip(np.linalg.lstsq(pa.value, pb.value, rcond=None)[0], -1.0, 1.0)
    if error(clipped) < error(best):
        best = clipped
    return best * limit


def _solve(problem: cp.Problem, solver: str, options: dict) -> None:
    """problem.solve, with cvxpy's "may be inaccurate" warning silenced: the caller checks the
    status and the safeguards in `_bounded_allocation` bound what an inaccurate stop can cost."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Solution may be inaccurate", category=UserWarning)
        problem.solve(solver=solver, **options)


def pseudoinverse_allocation(gamma: ca.SX | ca.MX, wrench: ca.SX | ca.MX) -> ca.SX | ca.MX:
    """I = Γᵀ·(Γ·Γᵀ)⁻¹·W (Eq. 6): minimum-norm currents (8×1) for Γ (6×8) of full row rank."""
    if gamma.shape != (6, N_PHASES) or wrench.shape != (6, 1):
        raise MlrtInputError(
            f"`gamma` must be 6×{N_PHASES} and `wrench` 6×1; got {gamma.shape} and {wrench.shape}"
        )
    return ca.mtimes(gamma.T, ca.solve(ca.mtimes(gamma, gamma.T), wrench))


def allocation_function(
    config: Config | None = None, *, wrench_matrix: ca.Function | None = None
) -> ca.Function:
    """casadi.Function "allocation": ("pose" 6×1, "wrench" 6×1) → ("currents" 8×1, "gamma" 6×8).

    The unconstrained minimum-norm allocation (no current limit), built on the magnetic model of
    `config` (or `wrench_matrix`); SX when Γ is, so it generates compact C
    (`magnetics.compiled.compiled_allocation_function`).
    """
    config = _config(config)
    if wrench_matrix is None:
        wrench_matrix = wrench_matrix_function(config)
    gamma_fn = resolve_wrench_matrix_function(config, wrench_matrix)
    sym = ca.SX if gamma_fn.is_a("SXFunction") else ca.MX
    pose = sym.sym("pose", 6)
    wrench = sym.sym("wrench", 6)
    gamma = gamma_fn(pose)
    currents = _pinv_function()(gamma, wrench)
    return ca.Function(
        "allocation", [pose, wrench], [currents, gamma], ["pose", "wrench"], ["currents", "gamma"]
    )


@functools.lru_cache(maxsize=1)
def _pinv_function() -> ca.Function:
    """SX Function (Γ, W) → Γᵀ(ΓΓᵀ)⁻¹W: the 6×6 solve expanded to scalar operations, so it
    generates plain C inside an MX Γ as well (an MX linear-solver node would not)."""
    gamma = ca.SX.sym("gamma", 6, N_PHASES)
    wrench = ca.SX.sym("wrench", 6)
    return ca.Function(
        "pseudoinverse_allocation",
        [gamma, wrench],
        [pseudoinverse_allocation(gamma, wrench)],
        ["gamma", "wrench"],
        ["currents"],
    )


@functools.lru_cache(maxsize=8)
def _compiled_allocation(config: Config) -> tuple[ca.Function, str]:
    return compile_config_function("allocation", config, lambda: allocation_function(config))


def compiled_allocation_function(config: Config | None = None) -> tuple[ca.Function, str]:
    """(Function "allocation", backend): ("pose", "wrench") → ("currents" 8×1 [A], "gamma" 6×8).

    The unconstrained minimum-norm allocation I = Γᵀ(ΓΓᵀ)⁻¹W (Eq. 6) of `config` (default
    `Config()`) on the quadrature Γ, as compiled C ("c") or, without a compiler, CasADi's VM
    ("vm", with a warning).
    """
    return _compiled_allocation(_gamma.DEFAULT_CONFIG if config is None else config)


@functools.lru_cache(maxsize=8)
def allocation_kernel(config: Config | None = None) -> BufferedFunction:
    """`compiled_allocation_function(config)` behind buffers: kernel(pose (6,), wrench (6,)) →
    (currents (8,) [A], Γ (6, 8) [N/A, N·m/A]), unconstrained minimum-norm (Eq. 6)."""
    return BufferedFunction(*compiled_allocation_function(config))


@functools.lru_cache(maxsize=16)
def fast_allocation_function(
    config: Config | None = None,
    imperfections: Imperfections | None = None,
    settings: SurrogateSettings | None = None,
) -> ca.Function:
    """casadi.Function "allocation_surrogate": ("pose" 6×1, "wrench" 6×1) → ("currents" 8×1 [A],
    "gamma" 6×8): I = Γᵀ(ΓΓᵀ)⁻¹W (Eq. 6, no current limit) with the surrogate Γ."""
    config = _config(config)
    inner = allocation_function(
        config, wrench_matrix=wrench_surrogate_function(config, imperfections, settings)
    )
    pose, wrench = ca.MX.sym("pose", 6), ca.MX.sym("wrench", 6)
    currents, gamma = inner(pose, wrench)
    return ca.Function(
        "allocation_surrogate", [pose, wrench], [currents, gamma], ["pose", "wrench"], ["currents", "gamma"]
    )
