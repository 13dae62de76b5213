"""Constrained ILC: the norm-optimal cost as a QP per trial that keeps the command within the amplifiers.

J = w_e·‖e_{k+1}‖² + w_Δ·‖u_{k+1} − u_k‖² + w_u·‖u_{k+1}‖² (`design.lifted_laws`) subject to
low ≤ c_k + T_u·(u_{k+1} − u_k) ≤ high, with c_k the controller command of the trial just run
[N or N·m] and T_u the lifted channel ILC input → command of the sampled closed loop: the
command the currents must realise, kept inside what the ±actuation.current_limit amplifiers give
along the axis. When the unconstrained (filtered) norm-optimal step keeps the predicted command
inside, it is the solution (the minimiser of J is feasible). Otherwise a piecewise-linear
correction (knots every config.ilc.constrained.knot_spacing samples) of least H-norm brings it
inside; the bounds are soft with an exact ℓ1 penalty, so a bound that cannot be met is violated
least.

Optimiser: cvxpy with Clarabel (an interior-point method for small dense convex problems; OSQP,
SCS and HiGHS selectable) by constraint generation: first the samples whose command is near a
bound, then any sample the solution pushes past one, until none is. A few solves of a QP of ~200
variables instead of one with a dense 2000-row constraint block: 0.14 s against 4 s per trial.

References
----------
.. [1] D. A. Bristow, M. Tharayil, A. G. Alleyne, "A survey of iterative learning control",
   IEEE Control Systems 26 (2006) 96-114, Sect. "Constrained ILC".
.. [2] F. Xu, K. Zhang, X. Xu, Sensors 22 (2022) 4270, Sect. 3 (Eq. 17-18) and Sect. 2 (the ±4 A amplifiers).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from mlrt_design.design.lifted_laws import LiftedLoop, NormOptimalLaw

__all__ = ["ConstrainedLaw"]

#: the constrained QP starts from the samples whose unconstrained command is within this share of
#: the command range of a bound, and adds violated samples for at most _MAX_ROUNDS solves
_NEAR = 0.1
_MAX_ROUNDS = 20


@dataclass(frozen=True, eq=False)
class ConstrainedLaw:
    """The norm-optimal step, or the QP that keeps the predicted command within [low, high].

    Attributes
    ----------
    law : NormOptimalLaw
        The unconstrained norm-optimal law.
    command : LiftedLoop
        The lifted channel ILC input → controller command (``lifted_loop(..., output="u")``).
    low, high : float
        Bounds on the command [N or N·m].
    knot_spacing : int
        Spacing of the knots of the piecewise-linear correction (config.ilc.constrained)
        [samples].
    violation_weight : float
        Weight of the ℓ1-soft bound violation (config.ilc.constrained) [-].
    solver : str
        The cvxpy solver (config.ilc.constrained).
    method : str
        How the step is computed, readable.
    """

    law: NormOptimalLaw
    command: LiftedLoop
    low: float
    high: float
    knot_spacing: int
    violation_weight: float
    solver: str
    _basis: dict = field(default_factory=dict, init=False, repr=False)
    method: str = field(
        default=(
            "closed-form norm-optimal step when its predicted command is within bounds, else a cvxpy QP "
            "(piecewise-linear correction of least H-norm, ℓ1-soft bounds) by constraint generation"
        ),
        init=False,
    )

    def _blocked(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(B, chol(BᵀHB), T_u·Q·B): piecewise-linear hat functions, knots every knot_spacing."""
        if not self._basis:
            n = self.law.loop.n
            knots = np.unique(np.r_[np.arange(0, n, self.knot_spacing), n - 1])
            b = np.column_stack(
                [np.interp(np.arange(n), knots, np.eye(knots.size)[j]) for j in range(knots.size)]
            )
            hb = np.column_stack([self.law._apply_h(b[:, j]) for j in range(b.shape[1])])
            r = sla.cholesky(0.5 * (b.T @ hb + hb.T @ b), lower=False)
            qb = np.column_stack([self.law.filtered(b[:, j]) for j in range(b.shape[1])])
            self._basis.update(b=b, r=r, tb=self.command.apply(qb))
        return self._basis["b"], self._basis["r"], self._basis["tb"]

    def update(self, u: np.ndarray, e: np.ndarray, command: np.ndarray) -> np.ndarray:
        """u_{k+1} from u_k, the error e_k and the controller command of trial k (n,) [N or N·m].

        The command of trial k+1 is predicted as command_k + T_u·Δu (linear loop, repetitive
        disturbance). If the QP fails the input is held (u_{k+1} = u_k).
        """
        import cvxpy as cp

        u, e, command = (np.asarray(a, dtype=float) for a in (u, e, command))
        filt = self.law.filtered
        du = filt(u + self.law.step(u, e)) - u  # the norm-optimal update, robustness filter included
        predicted = command + self.command.apply(du)
        if np.all(predicted <= self.high) and np.all(predicted >= self.low):
            return u + du  # the minimiser of J is feasible: it is the QP's solution
        b, r, tb = self._blocked()
        # scaled so the solver sees O(1) numbers: z in units of the step, the command in units of
        # its range
        scale = max(float(np.max(np.abs(du))), 1e-12)
        span = self.high - self.low
        pred0, gain = predicted / span, tb * (scale / span)
        hi, lo = self.high / span, self.low / span
        # constraint generation: the QP on the samples near or past a bound, then every sample
        # it pushes past one added, until none is; the other samples' bounds then hold at the
        # solution, so it solves the full QP (after _MAX_ROUNDS the last solution is used)
        rows = np.flatnonzero((pred0 > hi - _NEAR) | (pred0 < lo + _NEAR))
        z_value = np.zeros(b.shape[1])
        for _ in range(_MAX_ROUNDS):
            z = cp.Variable(b.shape[1])
            slack = cp.Variable(rows.size, nonneg=True)
            pred = pred0[rows] + gain[rows] @ z
            cost = cp.sum_squares(r @ z) / r.shape[0] + self.violation_weight * cp.sum(slack) / pred0.size
            problem = cp.Problem(cp.Minimize(cost), [pred <= hi + slack, pred >= lo - slack])
            try:
                problem.solve(solver=self.solver)
            except cp.error.SolverError:
                return u
            if problem.status not in ("optimal", "optimal_inaccurate") or z.value is None:
                return u
            z_value = z.value
            full = pred0 + gain @ z_value
            excess = np.maximum(full - hi, lo - full)
            # samples still past a bound that are not yet constrained (past by more than rounding)
            new = np.setdiff1d(np.flatnonzero(excess > 1e-9), rows)
            if new.size == 0:
                break
            rows = np.union1d(rows, new)
        return u + du + scale * filt(b @ z_value)
