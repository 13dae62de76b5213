"""Norm-optimal ILC in lifted form: closed form, per-direction contraction, prediction, family check.

The ILC input u (added to the reference of the PID(DC) loop, Eq. 17-18) reaches the measured
output through N_r, the sampled closed loop with the median lag, lifted over one n-sample trial:
the lower-triangular Toeplitz matrix of its Markov parameters,
`design.convergence.lifted_loop_matrix`. With a repetitive disturbance the next trial's error is
e_{k+1} = e_k − N_r·(u_{k+1} − u_k). The norm-optimal law minimises, per trial,

    J = w_e·‖e_{k+1}‖² + w_Δ·‖u_{k+1} − u_k‖² + w_u·‖u_{k+1}‖²      (config.ilc.norm_optimal)

Closed form, H = w_e·N_rᵀN_r + (w_Δ + w_u)·I:

    u_{k+1} = Q_u·u_k + L·e_k,   L = w_e·H⁻¹N_rᵀ,   Q_u = H⁻¹(w_e·N_rᵀN_r + w_Δ·I)

(Q_u = I for w_u = 0: u_{k+1} = u_k + L·e_k). With N_r = U·Σ·Vᵀ, on the nominal loop the error
of singular direction i (column i of U, singular value σ_i) obeys

    ẽ_{k+1,i} − ẽ_{∞,i} = λ_i·(ẽ_{k,i} − ẽ_{∞,i}),   λ_i = w_Δ/(w_e·σ_i² + w_Δ + w_u),
    ẽ_{∞,i} = ρ_i·ẽ_{0,i},                           ρ_i = w_u/(w_e·σ_i² + w_u),

and the input deviation the same λ_i along V (the trial-to-trial map Q_u − L·N_r = w_Δ·H⁻¹).
`NormOptimalDesign` holds σ_i, λ_i and ρ_i.

Robustness filter (config.ilc.norm_optimal.q_filter, on by default): u_{k+1} = Q·(Q_u·u_k + L·e_k)
with config.ilc's Q (the filter of Eq. 18). The law inverts N_r wherever w_e·σ² ≫ w_Δ, also at
the 100-150 Hz peaks where the observer loops of the family differ most from the nominal one
(|N_m| up to 3.9 against 0.55 for θ×0.7 with one more sample of delay): unfiltered, σ̄ of the
trial-to-trial map on that member is 4.9; with Q it is below 0.75 on every member. λ_i and ρ_i
above are exact without the filter and hold where |Q| ≈ 1 (below its cut-off) with it; the
lifted prediction (`design.laws.predicted_trial_errors`) iterates the exact map either way.

On a family member N_m the map is M_m = Q·(Q_u − L·N_m); `lifted_law_norms` gives σ̄(M_m) over
`design.family.plant_family` and every trial length (monotonic convergence of the input in the
2-norm iff < 1).

The constrained law (`design.constrained_ilc`) minimises the same J as a QP per trial that
keeps the predicted controller command within the amplifiers' range.

H is applied matrix-free (N_r and N_rᵀ by FFT convolution with the Markov parameters) and H⁻¹ by
conjugate gradients preconditioned with the circulant approximation of H: a 2000-sample trial
costs milliseconds instead of the seconds of a dense factorisation.

References
----------
.. [1] F. Xu, K. Zhang, X. Xu, Sensors 22 (2022) 4270, Sect. 3 (Eq. 17-18).
.. [2] N. Amann, D. H. Owens, E. Rogers, "Iterative learning control for discrete-time systems
   with exponential rate of convergence", IEE Proc. Control Theory Appl. 143 (1996) 217-224.
.. [3] D. A. Bristow, M. Tharayil, A. G. Alleyne, "A survey of iterative learning control",
   IEEE Control Systems 26 (2006) 96-114, Sect. "Norm-optimal ILC" and "Constrained ILC".
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
import scipy.sparse.linalg as spla

from mlrt_design import _validate as v
from mlrt_design.config import Config
from mlrt_design.design._freq import markov_parameters as impulse
from mlrt_design.design.convergence import _closed

__all__ = [
    "LiftedLoop",
    "lifted_loop",
    "NormOptimalLaw",
    "norm_optimal_law",
    "NormOptimalDesign",
    "norm_optimal_design",
    "norm_optimal_trial_map",
    "LiftedLawNorms",
    "lifted_law_norms",
]

#: relative residual at which the conjugate-gradient solve of H·x = b stops
_CG_RTOL = 1e-13
_OUTPUTS = {"y": 0, "u": 1}


@dataclass(frozen=True, eq=False)
class LiftedLoop:
    """A lifted causal LTI channel over one trial, by its Markov parameters h (n,).

    As a matrix: ``scipy.linalg.toeplitz(h, zeros)`` (each trial from rest), which for the
    reference → measured-output channel is `design.convergence.lifted_loop_matrix`.
    """

    h: np.ndarray
    _spec: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        object.__setattr__(self, "_spec", np.fft.rfft(self.h, 2 * self.n))

    @property
    def n(self) -> int:
        """Samples of one trial."""
        return int(self.h.shape[0])

    def apply(self, x: np.ndarray) -> np.ndarray:
        """N·x for x of shape (n,) or (n, m) (linear convolution truncated to the trial)."""
        n = self.n
        spec = self._spec if x.ndim == 1 else self._spec[:, None]
        return np.fft.irfft(spec * np.fft.rfft(x, 2 * n, axis=0), 2 * n, axis=0)[:n]

    def apply_t(self, y: np.ndarray) -> np.ndarray:
        """Nᵀ·y (Nᵀ = J·N·J, J the reversal)."""
        return self.apply(y[::-1])[::-1]

    def matrix(self) -> np.ndarray:
        """The dense n×n lower-triangular Toeplitz matrix."""
        return sla.toeplitz(self.h, np.zeros_like(self.h))


@functools.lru_cache(maxsize=64)
def _markov(config: Config, axis: str, n: int, observer: bool, theta_scale: float, output: int) -> np.ndarray:
    h = impulse(_closed(config, axis, True, observer, theta_scale), n, output=output, input=0)
    h.setflags(write=False)
    return h


def lifted_loop(
    config: Config,
    axis: str,
    n: int,
    *,
    observer: bool = False,
    theta_scale: float = 1.0,
    output: str = "y",
) -> LiftedLoop:
    """The lifted sampled closed loop from the ILC input (the reference) of one n-sample trial.

    Parameters
    ----------
    config : Config
        The design model (PID, observer, delay, the median lag of config.simulation.noise).
    axis : str
        One of `dynamics.AXES`.
    n : int
        Samples of one trial (`ilc.trial_lengths`).
    observer : bool, default False
        The loop with the disturbance observer (M4) or without (M3).
    theta_scale : float, default 1
        Factor on the axis's θ (a member of the robustness family).
    output : {"y", "u"}
        "y": the measured output, N_r [m/m or rad/rad] (`lifted_loop_matrix`); "u": the
        controller's command [N/m or N·m/rad], which the currents must realise.

    Returns
    -------
    LiftedLoop
    """
    v.positive_int("n", n, minimum=2)
    v.one_of("output", output, tuple(_OUTPUTS))
    return LiftedLoop(_markov(config, axis, int(n), bool(observer), float(theta_scale), _OUTPUTS[output]))


def _cg(apply_h, precondition, b: np.ndarray) -> np.ndarray:
    """Preconditioned conjugate gradients for the SPD system H·x = b (b of shape (n,))."""
    x = np.zeros_like(b)
    r = b.copy()
    norm_b = float(np.linalg.norm(b))
    if norm_b == 0.0:
        return x
    z = precondition(r)
    p = z.copy()
    rz = float(r @ z)
    for _ in range(10 * b.shape[0]):
        hp = apply_h(p)
        alpha = rz / float(p @ hp)
        x += alpha * p
        r -= alpha * hp
        if np.linalg.norm(r) <= _CG_RTOL * norm_b:
            return x
        z = precondition(r)
        rz_next = float(r @ z)
        p = z + (rz_next / rz) * p
        rz = rz_next
    return x  # not reached for the well-conditioned H (cond ≤ 1 + w_e·σ̄²/(w_Δ + w_u))


@dataclass(frozen=True, eq=False)
class NormOptimalLaw:
    """u_{k+1} = Q_u·u_k + L·e_k of one axis (module docstring), resolved once.

    Attributes
    ----------
    loop : LiftedLoop
        N_r of the nominal design loop.
    weight_error, weight_change, weight_input : float
        The weights w_e, w_Δ, w_u [-].
    q : numpy.ndarray or None
        The robustness filter's gains at the n-point rfft bins (config.ilc's Q, periodic as in
        Eq. 18) [-]; None: no filter.
    """

    loop: LiftedLoop
    weight_error: float
    weight_change: float
    weight_input: float
    q: np.ndarray | None = None
    _pre: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        # circulant approximation of H in the n-point DFT: the preconditioner of the CG solve
        g = np.fft.rfft(self.loop.h)
        object.__setattr__(
            self, "_pre", 1.0 / (self.weight_error * np.abs(g) ** 2 + self.weight_change + self.weight_input)
        )

    def _apply_h(self, x: np.ndarray) -> np.ndarray:
        lp = self.loop
        return self.weight_error * lp.apply_t(lp.apply(x)) + (self.weight_change + self.weight_input) * x

    def _precondition(self, r: np.ndarray) -> np.ndarray:
        return np.fft.irfft(self._pre * np.fft.rfft(r), self.loop.n)

    def solve(self, b: np.ndarray) -> np.ndarray:
        """H⁻¹·b, b of shape (n,)."""
        return _cg(self._apply_h, self._precondition, np.asarray(b, dtype=float))

    def step(self, u: np.ndarray, e: np.ndarray) -> np.ndarray:
        """The minimiser Δu = u_{k+1} − u_k of J: H·Δu = w_e·N_rᵀ·e_k − w_u·u_k [m or rad]."""
        return self.solve(self.weight_error * self.loop.apply_t(e) - self.weight_input * u)

    def filtered(self, x: np.ndarray, *, adjoint: bool = False) -> np.ndarray:
        """Q·x (or Qᵀ·x), the identity without a robustness filter."""
        if self.q is None:
            return x
        q = np.conj(self.q) if adjoint else self.q
        return np.fft.irfft(q * np.fft.rfft(x), self.loop.n)

    def update(self, u: np.ndarray, e: np.ndarray) -> np.ndarray:
        """u_{k+1} = Q·(u_k + Δu) from the trial's ILC input u_k and measured error e_k (n,) [m or rad]."""
        u = np.asarray(u, dtype=float)
        return self.filtered(u + self.step(u, np.asarray(e, dtype=float)))

    def trial_map(self, plant: LiftedLoop):
        """M = Q·(Q_u − L·N_m), the trial-to-trial map of the input on plant N_m (LinearOperator)."""
        n = self.loop.n

        def matvec(x):
            x = np.ravel(x)
            return self.filtered(x + self.step(x, -plant.apply(x)))

        def rmatvec(y):
            # Mᵀ = (I − (w_e·N_mᵀN + w_u)·H⁻¹)·Qᵀ (H symmetric)
            qy = self.filtered(np.ravel(y), adjoint=True)
            hy = self.solve(qy)
            return qy - self.weight_error * plant.apply_t(self.loop.apply(hy)) - self.weight_input * hy

        return spla.LinearOperator((n, n), matvec=matvec, rmatvec=rmatvec, dtype=float)


def norm_optimal_law(config: Config, axis: str, n: int, *, observer: bool = False) -> NormOptimalLaw:
    """The norm-optimal law of `axis` for n-sample trials, designed on the nominal loop.

    Parameters
    ----------
    config : Config
        Weights from config.ilc.norm_optimal; N_r from the design model (`lifted_loop`).
    axis : str
        One of `dynamics.AXES`.
    n : int
        Samples of one trial.
    observer : bool, default False
        Design on the loop with the observer (M4) or without (M3).

    Returns
    -------
    NormOptimalLaw
    """
    w = config.ilc.norm_optimal
    q = None
    if w.q_filter:
        from mlrt_design.design.ilc import _bins

        q = _bins(config.ilc, config.actuation.sample_time, int(n))[0]
    return NormOptimalLaw(
        lifted_loop(config, axis, n, observer=observer), w.weight_error, w.weight_change, w.weight_input, q
    )


@dataclass(frozen=True)
class NormOptimalDesign:
    """The norm-optimal law's predicted per-trial contraction per singular direction of N_r.

    Exact for the law without its robustness filter (ilc.norm_optimal.q_filter false), each trial
    from rest; with the filter the figures hold where |Q| ≈ 1, below its cut-off (module
    docstring).

    Attributes
    ----------
    axis : str
        The axis.
    n : int
        Trial length [samples].
    observer : bool
        Whether the loop holds the disturbance observer.
    weight_error, weight_change, weight_input : float
        The weights w_e, w_Δ, w_u [-].
    singular_values : numpy.ndarray
        σ_i of N_r, descending [-].
    method : str
        How the figures are computed.
    contraction : numpy.ndarray
        λ_i = w_Δ/(w_e·σ_i² + w_Δ + w_u), the factor by which the error along U_i approaches
        its limit every trial [-] (a property).
    converged_ratio : numpy.ndarray
        ρ_i = w_u/(w_e·σ_i² + w_u), e_∞/e_0 along U_i [-] (a property).
    """

    axis: str
    n: int
    observer: bool
    weight_error: float
    weight_change: float
    weight_input: float
    singular_values: np.ndarray = field(repr=False)
    method: str = (
        "closed form u+ = Q_u·u + L·e (L = w_e·H⁻¹N_rᵀ, H = w_e·N_rᵀN_r + (w_Δ + w_u)·I), H⁻¹ by "
        "circulant-preconditioned conjugate gradients on the FFT-applied Toeplitz N_r; σ_i by LAPACK (svdvals)"
    )

    @property
    def contraction(self) -> np.ndarray:
        """λ_i per singular direction [-]."""
        s2 = self.weight_error * self.singular_values**2
        return self.weight_change / (s2 + self.weight_change + self.weight_input)

    @property
    def converged_ratio(self) -> np.ndarray:
        """ρ_i per singular direction [-]."""
        s2 = self.weight_error * self.singular_values**2
        return self.weight_input / (s2 + self.weight_input) if self.weight_input > 0 else np.zeros_like(s2)

    def error_ratio(self, trials: int) -> np.ndarray:
        """e_K/e_0 along each U_i after K = `trials` updates: ρ_i + λ_i^K·(1 − ρ_i) [-]."""
        v.positive_int("trials", trials, minimum=0)
        rho = self.converged_ratio
        return rho + self.contraction**trials * (1.0 - rho)

    def to_dict(self) -> dict:
        lam = self.contraction
        return {
            "axis": self.axis,
            "n": self.n,
            "observer": self.observer,
            "weights": {"error": self.weight_error, "change": self.weight_change, "input": self.weight_input},
            "sigma_max": float(self.singular_values[0]),
            "sigma_min": float(self.singular_values[-1]),
            "contraction_min": float(lam.min()),
            "contraction_max": float(lam.max()),
            "contraction_median": float(np.median(lam)),
            "method": self.method,
        }

    def _repr_html_(self) -> str:
        d = self.to_dict()
        return (
            f"<b>Norm-optimal ILC</b>, axis {self.axis}, n = {self.n}"
            f"{' (with observer)' if self.observer else ''}: σ(N_r) in [{d['sigma_min']:.3g}, "
            f"{d['sigma_max']:.3g}], per-trial contraction λ in [{d['contraction_min']:.3g}, "
            f"{d['contraction_max']:.3g}] (median {d['contraction_median']:.3g})"
        )


@functools.lru_cache(maxsize=8)
def norm_optimal_design(config: Config, axis: str, n: int, *, observer: bool = False) -> NormOptimalDesign:
    """σ_i of the lifted N_r and the law's per-trial contraction λ_i and limit ρ_i (module docstring).

    The singular values cost a dense O(n³) decomposition (seconds for n = 2000); the law itself
    (`norm_optimal_law`) does not need them.
    """
    w = config.ilc.norm_optimal
    s = sla.svdvals(lifted_loop(config, axis, n, observer=observer).matrix())
    return NormOptimalDesign(axis, int(n), bool(observer), w.weight_error, w.weight_change, w.weight_input, s)


@dataclass(frozen=True)
class LiftedLawNorms:
    """σ̄ of the lifted trial-to-trial map of the configured lifted law on every family member.

    Attributes
    ----------
    axis : str
        The axis.
    law : str
        The lifted law (config.ilc.law).
    norms : dict[tuple[str, int], float]
        ``{(member name, n): σ̄(Q_u − L·N_m)}`` over the family and the trial lengths [-].
    limit : float
        config.checks.ilc_norm_max [-]: monotonic convergence iff `worst` < limit.
    method : str
        How the norms are computed.
    worst : float
        The largest of `norms` [-] (a property).
    worst_case : tuple[str, int]
        Its key, (member name, n) (a property).
    """

    axis: str
    law: str
    norms: dict
    limit: float
    method: str = (
        "law designed on the nominal loop (with the member's observer setting); σ̄ by ARPACK "
        "(scipy svds) on the matrix-free map, H⁻¹ by preconditioned conjugate gradients"
    )

    @property
    def worst_case(self) -> tuple[str, int]:
        """(member name, n) of the largest σ̄."""
        return max(self.norms, key=self.norms.get)

    @property
    def worst(self) -> float:
        """The largest σ̄ over the family and the trial lengths [-]."""
        return float(self.norms[self.worst_case])

    @property
    def passed(self) -> bool:
        """Monotonic convergence on every member: worst < limit."""
        return self.worst < self.limit

    def _repr_html_(self) -> str:
        member, n = self.worst_case
        verdict = "converges monotonically on every member" if self.passed else "fails"
        return (
            f"<b>Lifted law check</b>, axis {self.axis} ({self.law}): worst σ̄ = {self.worst:.4g} "
            f"(limit {self.limit:g}) on {member}, n = {n}; {verdict} ({len(self.norms)} member × length pairs)"
        )

    def to_dict(self) -> dict:
        return {
            "axis": self.axis,
            "law": self.law,
            "norms": [{"member": m, "n": n, "norm": x} for (m, n), x in self.norms.items()],
            "worst": self.worst,
            "worst_case": list(self.worst_case),
            "limit": self.limit,
            "passed": self.passed,
            "method": self.method,
        }


def _sigma_max(op) -> float:
    v0 = np.ones(op.shape[0]) / np.sqrt(op.shape[0])
    return float(spla.svds(op, k=1, which="LM", return_singular_vectors=False, v0=v0, tol=1e-6)[0])


def norm_optimal_trial_map(config: Config, axis: str, n: int, member) -> spla.LinearOperator:
    """M_m = Q·(Q_u − L·N_m): the norm-optimal law designed on the nominal loop with the member's
    observer setting, on the lifted loop N_m of `member` (a `design.family.FamilyMember`)."""
    law = norm_optimal_law(config, axis, n, observer=member.observer)
    plant = lifted_loop(member.config, axis, n, observer=member.observer, theta_scale=member.theta_scale)
    return law.trial_map(plant)


@functools.lru_cache(maxsize=16)
def lifted_law_norms(config: Config, axis: str, trial_map=None) -> LiftedLawNorms:
    """Robust monotonic convergence of the lifted law over the plant family (module docstring).

    Parameters
    ----------
    config : Config
        The configuration; its law's weights (config.ilc.norm_optimal) whatever config.ilc.law is.
    axis : str
        One of `dynamics.AXES`.
    trial_map : callable, optional
        ``trial_map(config, axis, n, member) -> LinearOperator``, the lifted trial map of another
        law (`design.laws.LiftedLaw.trial_map`); default `norm_optimal_trial_map`.

    Returns
    -------
    LiftedLawNorms
        σ̄(Q_u − L·N_m) for every member N_m of `design.family.plant_family(config, axis)` (θ
        scaled, one more sample of delay, with and without the observer, the median lag in
        every loop) and every trial length of `ilc.trial_lengths(config)`; the law is designed on
        the nominal loop with the member's observer setting (M3's law on PID members, M4's on
        DOB members). The constrained law is this map wherever its bounds do not bind (where they
        bind, they keep the input from growing beyond what the amplifiers give).
    """
    from mlrt_design.design.family import plant_family
    from mlrt_design.design.ilc import trial_lengths

    norms = {}
    for n in sorted(set(trial_lengths(config).values())):
        for member in plant_family(config, axis):
            norms[(member.name, n)] = _sigma_max(
                (trial_map or norm_optimal_trial_map)(config, axis, n, member)
            )
    return LiftedLawNorms(axis, config.ilc.law, norms, config.checks.ilc_norm_max)
