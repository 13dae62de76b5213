"""The trial-to-trial map of repeated operation: trials back to back, the loop's state carried over.

The lifted check (`design.convergence.lifted_norm`, `design.lifted_laws.lifted_law_norms`) treats
every trial as starting from rest. On the table, and in the simulation, trial k+1 starts in the
state where trial k ended: the change of the ILC input at the boundary excites the loop, and the
transient is carried into the next trial. With the loop's sampled closed loop x⁺ = A·x + B·r,
y = C·x + D·r (r the reference plus the ILC input u, `design.loops.closed_loop`) over an n-sample
trial, and deviations from the periodic steady state without learning (error e0):

    e_k     = e0 − T·u_k − O·δx_k                 T: lifted N_r (Markov parameters), O = [C; C·A; …; C·A^(n−1)]
    δx_k+1  = A^n·δx_k + W·u_k                    W = [A^(n−1)·B, …, A·B, B]
    u_k+1   = F(u_k, e_k)                         the law's update (`design.laws`, `axis_update`)

so z_k = [u_k; δx_k] evolves by the affine map z_k+1 = A_c·z_k + [F(0, e0); 0],

    A_c = [[M, −F(0, O·)], [W, A^n]],   M = F(·, −T·) the from-rest lifted map.

Only the part of δx that the output sees over a trial matters (the unobservable part is
A-invariant and never reaches e or u): with O = U_r·Σ_r·V_rᵀ (singular values above 1e-12 of the
largest) the state is ξ = Σ_r·V_rᵀ·δx, whose 2-norm is that of the free response it makes over one
trial, ‖O·δx‖ [m or rad], and

    A_c = [[M, −F(0, U_r·)], [W̄, Ā]],   Ā = Σ_r V_rᵀ A^n V_r Σ_r⁻¹,  W̄ = Σ_r V_rᵀ W.

The state norm ‖z‖² = ‖u‖² + ‖ξ‖² is then in units of the error. The map's spectral radius ρ(A_c)
decides convergence of back-to-back trials (and the per-trial contraction after the first
trials); its worst-case transient growth max_{k≥1} ‖A_c^k‖ bounds how much larger the input and
the carried state can get than where they started before they shrink. It is computed exactly by
the stopping rule of submultiplicativity: once ‖A_c^j‖ < 1, ‖A_c^k‖ ≤ max_{1≤i≤j} ‖A_c^i‖ for every
k > j (k = q·j + i, ‖A_c^k‖ ≤ ‖A_c^j‖^q·‖A_c^i‖).

For Eq. 18 every operator but T is circulant (the filters act on the stored trial as one period)
and T = C_N − U_r·(I − Ā)⁻¹·W̄ (C_N the circulant of the periodic steady state: N_r at the n
DFT bins), so in the unitary DFT basis A_c is diagonal plus rank-2r and costs O(n·r) to apply
(`eq18_carried_map`). Other laws are applied in the time domain (`carried_map`).

References
----------
.. [1] F. Xu, K. Zhang, X. Xu, Sensors 22 (2022) 4270, Sect. 3, Eq. 17-18.
.. [2] D. A. Bristow, M. Tharayil, A. G. Alleyne, "A survey of iterative learning control",
   IEEE Control Systems 26 (2006) 96-114, Sect. "Lifted-system representation" (the trial-to-trial
   map; here with the carried initial state instead of a reset).
.. [3] L. N. Trefethen, M. Embree, "Spectra and Pseudospectra", Princeton 2005, Ch. 14-15
   (transient growth max_k ‖A^k‖ of a non-normal map against its spectral radius).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse.linalg as spla

from mlrt_design import _validate as v
from mlrt_design.config import Config
from mlrt_design.design._freq import ss_response
from mlrt_design.design.convergence import _closed
from mlrt_design.design.ilc import eq18_bins
from mlrt_design.design.lifted_laws import LiftedLoop

__all__ = [
    "CarriedLoop",
    "carried_loop",
    "CarriedTrialMap",
    "carried_map",
    "eq18_carried_map",
    "carried_trial_errors",
]

#: singular values of O below this fraction of the largest are dropped (the state directions the
#: output does not see over a trial)
_RANK_RTOL = 1e-12
#: at most this many trials for the transient growth (reported as reached when it is)
_GROWTH_TRIALS = 30
#: restarts of ARPACK before the power iteration takes over, its steps and the averaging window
_ARPACK_RESTARTS = 15
_POWER_STEPS = 2000
_POWER_WINDOW = 250


@dataclass(frozen=True, eq=False)
class CarriedLoop:
    """The carried-state pieces of one sampled loop over an n-sample trial (module docstring).

    Attributes
    ----------
    n : int
        Trial length [samples].
    basis : numpy.ndarray
        U_r, shape (n, r), orthonormal: the free responses of the state over a trial.
    a_bar : numpy.ndarray
        Ā, shape (r, r).
    w_bar : numpy.ndarray
        W̄, shape (r, n).
    n_bins : numpy.ndarray
        N_r at the n DFT bins, complex, shape (n,): the periodic steady state [-].
    """

    n: int
    basis: np.ndarray = field(repr=False)
    a_bar: np.ndarray = field(repr=False)
    w_bar: np.ndarray = field(repr=False)
    n_bins: np.ndarray = field(repr=False)

    @property
    def r(self) -> int:
        """Dimension of the carried state ξ."""
        return int(self.a_bar.shape[0])


def loop_is_stable(config: Config, axis: str, *, observer: bool = False, theta_scale: float = 1.0) -> bool:
    """Whether the sampled closed loop of `carried_loop` is stable (every pole inside the unit circle).

    An unstable loop's state grows within every trial whatever the learning law does: its
    back-to-back map has no finite spectral radius (and its free responses overflow)."""
    sys = _closed(config, axis, True, bool(observer), float(theta_scale))
    return bool(np.max(np.abs(np.linalg.eigvals(np.asarray(sys.A)))) < 1.0)


@functools.lru_cache(maxsize=64)
def carried_loop(
    config: Config, axis: str, n: int, *, observer: bool = False, theta_scale: float = 1.0
) -> CarriedLoop:
    """`CarriedLoop` of the sampled closed loop of `design.lifted_laws.lifted_loop` (r → y)."""
    v.positive_int("n", n, minimum=2)
    sys = _closed(config, axis, True, bool(observer), float(theta_scale))
    a, b, c = np.asarray(sys.A), np.asarray(sys.B[:, 0]), np.asarray(sys.C[0])
    nx = a.shape[0]
    obs = np.empty((n, nx))
    ctr = np.empty((nx, n))
    row, col = c.copy(), b.copy()
    for j in range(n):
        obs[j] = row
        ctr[:, n - 1 - j] = col
        row, col = row @ a, a @ col
    a_n = np.linalg.matrix_power(a, n)
    u, s, vt = np.linalg.svd(obs, full_matrices=False)
    r = int(np.sum(s > _RANK_RTOL * s[0])) if s.size and s[0] > 0 else 0
    ur, vr, sr = u[:, :r], vt[:r].T, s[:r]
    a_bar = (sr[:, None] * (vr.T @ a_n @ vr)) / sr[None, :]
    w_bar = sr[:, None] * (vr.T @ ctr)
    w = 2.0 * np.pi * np.arange(n) / (n * config.actuation.sample_time)
    n_bins = ss_response(sys, w)
    for x in (ur, a_bar, w_bar, n_bins):
        x.setflags(write=False)
    return CarriedLoop(int(n), ur, a_bar, w_bar, n_bins)


@dataclass(frozen=True, eq=False)
class CarriedTrialMap:
    """A_c, the trial-to-trial map of [u_k; ξ_k] with the loop's state carried (module docstring).

    Attributes
    ----------
    n : int
        Trial length [samples].
    r : int
        Dimension of the carried state ξ.
    operator : scipy.sparse.linalg.LinearOperator
        A_c, of dimension n + r (matvec and rmatvec; complex in the DFT basis of
        `eq18_carried_map`), in coordinates where the 2-norm is ‖u‖² + ‖ξ‖².
    method : str
        How the operator is applied.
    """

    n: int
    r: int
    operator: spla.LinearOperator = field(repr=False)
    method: str

    @functools.cached_property
    def spectral_radius(self) -> float:
        """ρ(A_c) [-]: back-to-back trials converge iff < 1; the asymptotic per-trial contraction.

        ARPACK (the largest in modulus, tol 1e-8, at most `_ARPACK_RESTARTS` restarts). Where it
        does not converge (moduli clustered, as
        Eq. 18's low-frequency bins are on long trials), the power iteration's growth rate: the
        mean of log ‖A_c·z‖/‖z‖ over windows of `_POWER_WINDOW` steps until two windows agree to
        1e-7 (at most `_POWER_STEPS` steps), within the spread of the clustered moduli (1e-4 for
        the default design's 2000-sample trials). Tested against LAPACK's dense eigenvalues
        (tests/test_back_to_back.py).
        """
        op = self.operator
        dim = op.shape[0]
        v0 = (np.ones(dim) + np.linspace(0.0, 1.0, dim)).astype(op.dtype)
        v0 /= np.linalg.norm(v0)
        for k, ncv in ((1, 24),):
            try:
                ev = spla.eigs(
                    op,
                    k=k,
                    ncv=min(dim - 1, ncv),
                    which="LM",
                    tol=1e-8,
                    v0=v0,
                    maxiter=_ARPACK_RESTARTS,
                    return_eigenvectors=False,
                )
                return float(np.max(np.abs(ev)))
            except spla.ArpackNoConvergence:
                pass
        return _power_rate(op, v0)

    @functools.cached_property
    def transient(self) -> tuple[float, int, bool]:
        """(max_{k≥1} ‖A_c^k‖ [-], the k where it is reached, exact): the worst-case growth of
        ‖[u; ξ]‖ over the trials (module docstring for the stopping rule; exact False when
        ‖A_c^k‖ stays ≥ 1 up to `_GROWTH_TRIALS`, the figure then a lower bound; inf when
        ρ(A_c) ≥ 1)."""
        if not self.spectral_radius < 1.0:
            return float("inf"), 0, True  # the powers grow without bound
        op = self.operator
        dim = op.shape[0]
        start = np.ones(dim, dtype=op.dtype) / np.sqrt(dim)
        best, where = 0.0, 1
        for k in range(1, _GROWTH_TRIALS + 1):
            power = _power(op, k)
            _, s, vh = spla.svds(power, k=1, v0=start, tol=1e-8, return_singular_vectors="vh")
            start = np.conj(vh[0]) if np.iscomplexobj(vh) else vh[0]
            if s[0] > best:
                best, where = float(s[0]), k
            if s[0] < 1.0:
                return best, where, True
        return best, where, False

    @property
    def transient_growth(self) -> float:
        """max_{k≥1} ‖A_c^k‖ [-] (`transient`)."""
        return self.transient[0]

    def to_dict(self) -> dict:
        growth, at, exact = self.transient
        return {
            "n": self.n,
            "carried_state_dimension": self.r,
            "spectral_radius": self.spectral_radius,
            "transient_growth": growth,
            "transient_growth_trial": at,
            "transient_growth_exact": exact,
            "method": self.method,
        }


def _power_rate(op: spla.LinearOperator, z: np.ndarray) -> float:
    """exp of the mean log growth per step over the last window (`CarriedTrialMap.spectral_radius`)."""
    last = None
    for _ in range(_POWER_STEPS // _POWER_WINDOW):
        total = 0.0
        for _ in range(_POWER_WINDOW):
            z = op.matvec(z)
            size = float(np.linalg.norm(z))
            if size == 0.0:
                return 0.0
            total += np.log(size)
            z = z / size
        rate = total / _POWER_WINDOW
        if last is not None and abs(rate - last) < 1e-7:
            break
        last = rate
    return float(np.exp(rate))


def _power(op: spla.LinearOperator, k: int) -> spla.LinearOperator:
    def mv(x):
        for _ in range(k):
            x = op.matvec(x)
        return x

    def rmv(y):
        for _ in range(k):
            y = op.rmatvec(y)
        return y

    return spla.LinearOperator(op.shape, matvec=mv, rmatvec=rmv, dtype=op.dtype)


def carried_map(
    loop: CarriedLoop,
    trial_map: spla.LinearOperator,
    update: Callable[[np.ndarray, np.ndarray], np.ndarray],
) -> CarriedTrialMap:
    """A_c of any linear law, in the time domain: M = `trial_map` (from rest, on the loop's plant),
    F(0, U_r·) from `update` (the law's u_{k+1} = F(u_k, e_k)); r applications of `update`."""
    n, r = loop.n, loop.r
    zero = np.zeros(n)
    b1 = np.column_stack([update(zero, loop.basis[:, j]) for j in range(r)]) if r else np.zeros((n, 0))
    a_bar, w_bar = loop.a_bar, loop.w_bar

    def matvec(z):
        z = np.ravel(z)
        u, xi = z[:n], z[n:]
        return np.concatenate([trial_map.matvec(u) - b1 @ xi, a_bar @ xi + w_bar @ u])

    def rmatvec(y):
        y = np.ravel(y)
        p, q = y[:n], y[n:]
        return np.concatenate([trial_map.rmatvec(p) + w_bar.T @ q, -b1.T @ p + a_bar.T @ q])

    op = spla.LinearOperator((n + r, n + r), matvec=matvec, rmatvec=rmatvec, dtype=float)
    return CarriedTrialMap(n, r, op, "time domain: the law's lifted map and r updates of the free responses")


def _full_bins(half: np.ndarray, n: int) -> np.ndarray:
    """The n DFT-bin gains of the real circulant operator irfft(half·rfft(·)) (Hermitian extension,
    the Nyquist bin's real part for even n, as irfft takes it)."""
    full = np.empty(n, dtype=complex)
    m = half.shape[0]
    full[:m] = half
    if n % 2 == 0:
        full[m - 1] = half[m - 1].real
    full[m:] = np.conj(half[1 : n - m + 1][::-1])
    return full


def eq18_carried_map(config: Config, loop: CarriedLoop) -> CarriedTrialMap:
    """A_c of Eq. 18 (config.ilc on `loop`'s trial length) in the unitary DFT basis (module docstring).

    û⁺ = Q·(1 − G·N)⊙û + Q·G⊙(Û_r·(I − Ā)⁻¹·Ŵ·û − Û_r·ξ),  ξ⁺ = Ŵ·û + Ā·ξ, Û_r = Φ·U_r, Ŵ = W̄·Φᴴ.
    """
    n, r = loop.n, loop.r
    q_half, g_half = eq18_bins(config, n)
    q = _full_bins(q_half, n)
    qg = _full_bins(q_half * g_half, n)
    lam = q - qg * loop.n_bins
    ub = np.fft.fft(loop.basis, axis=0, norm="ortho")  # Û_r (n, r)
    wb = np.conj(np.fft.fft(np.conj(loop.w_bar.T), axis=0, norm="ortho")).T  # Ŵ = W̄·Φᴴ (r, n)
    a_bar = loop.a_bar
    p = np.linalg.solve(np.eye(r) - a_bar, wb) if r else wb  # (I − Ā)⁻¹·Ŵ
    ub_h, wb_h, p_h = np.conj(ub.T), np.conj(wb.T), np.conj(p.T)

    def matvec(z):
        z = np.ravel(z)
        u, xi = z[:n], z[n:]
        return np.concatenate([lam * u + qg * (ub @ (p @ u - xi)), wb @ u + a_bar @ xi])

    def rmatvec(y):
        y = np.ravel(y)
        a, b = y[:n], y[n:]
        s = ub_h @ (np.conj(qg) * a)
        return np.concatenate([np.conj(lam) * a + p_h @ s + wb_h @ b, -s + a_bar.T @ b])

    op = spla.LinearOperator((n + r, n + r), matvec=matvec, rmatvec=rmatvec, dtype=complex)
    return CarriedTrialMap(
        n, r, op, "unitary DFT basis: Eq. 18's bin gains plus the rank-2r boundary coupling"
    )


def carried_trial_errors(
    loop: CarriedLoop,
    plant: LiftedLoop,
    update: Callable[[np.ndarray, np.ndarray], np.ndarray],
    e0: np.ndarray,
    first_trial: np.ndarray,
    trials: int,
) -> np.ndarray:
    """Trials 0…`trials` of back-to-back operation by iterating the carried map [m or rad].

    Trial 0 runs without learning from the loop at rest: its error `first_trial` differs from the
    periodic e0 by the free response of the start state, U_r·ξ_0 = e0 − first_trial (ξ_0 by least
    squares on the orthonormal U_r). Then e_k = e0 − T·u_k − U_r·ξ_k, u_k+1 = update(u_k, e_k),
    ξ_k+1 = Ā·ξ_k + W̄·u_k, T = `plant` (the same loop's `lifted_laws.lifted_loop`).

    Returns
    -------
    ndarray, shape (trials + 1, n)
    """
    e0 = np.asarray(e0, dtype=float)
    first = np.asarray(first_trial, dtype=float)
    v.positive_int("trials", trials, minimum=0)
    n = loop.n
    xi = loop.basis.T @ (e0 - first)
    u = np.zeros(n)
    out = [first]
    for _ in range(trials):
        u_next = update(u, out[-1])
        xi = loop.a_bar @ xi + loop.w_bar @ u
        u = u_next
        out.append(e0 - plant.apply(u) - loop.basis @ xi)
    return np.array(out)
