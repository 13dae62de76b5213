"""Synthesis of the PD / phase-lead learning law (Eq. 18 with lead) and its Q filter.

The law: u_k = Q·(u_{k−1} + L·e_{k−1}), L = (k_ip + k_id·δ)·z^ℓ (δ the configured difference,
ℓ samples of lead on the stored trial; `design.ilc`). Per frequency and family member the
deviation from the converged input contracts by λ = Q(1 − L·N_r) per trial (Eq. 25).

Problem solved (per lead ℓ = 0 … `MAX_LEAD`, an integer outer loop):

    minimise   max_{f ∈ [0, band], m ∈ family} |λ_m(f)|               (slowest learning in the band)
    over       k_ip ∈ [0, 1.5], k_id ∈ [−5, 5] ms, Q cut-off ∈ [max(band, 1 Hz), 0.45·f_s]
    subject to max_{f ≤ f_s/2, m} |λ_m(f)| ≤ 1 − margin                 (sampled ∞-norm, family)
               max_{f, m} noise_gain_m(f) ≤ noise_gain_max                (`noise_gain`)

with the family of `design.family.plant_family` (θ ± plant_range, one more sample of delay,
with and without the observer, the median-filter lag in every loop). The lifted σ̄ of every
member for every trial length the experiments use (`lifted_norm`) is verified on the optimum;
if it exceeds 1 − margin the sampled bound is tightened by 0.02 and the problem solved again.

Optimiser: scipy's differential evolution (vectorised over the population, fixed seed) on
(k_ip, k_id, log₁₀ cut-off) for each ℓ, then SLSQP on the epigraph form (min t, t ≥ |λ| on the
band) from the best point. Why: the objective and constraints are maxima over frequency, hence
non-smooth, and non-convex in the cut-off and the lead, so a local gradient method alone can
stop on a ridge; three continuous variables make a global population search cheap (every
candidate is a few thousand complex multiplications on precomputed N_r), and SLSQP then puts
the optimum exactly on the active constraints. CasADi's nlpsol would need the max as smooth
constraints on every grid point (thousands) for the same answer; the problem is not convex, so
cvxpy does not apply.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
import scipy.optimize as so

from mlrt_design import _validate as v
from mlrt_design.config import Config
from mlrt_design.config.experiments import HARMONIC_FRACTION, LEARNING_BAND_HZ
from mlrt_design.design._json import json_safe
from mlrt_design.design.analysis import _norm  # the check's own refined ∞-norm
from mlrt_design.design.convergence import lifted_norm
from mlrt_design.design.family import plant_family
from mlrt_design.design.ilc import trial_lengths

__all__ = [
    "LearningSynthesis",
    "PdMetrics",
    "synthesize_learning",
    "pd_metrics",
    "learning_band_hz",
    "significant_band_hz",
    "noise_gain",
    "METRIC_KEYS",
    "MAX_LEAD",
]

MAX_LEAD = 10
"""largest lead ℓ the synthesis tries [samples] (10 ms at 1 kHz, far beyond the loop's lag)"""
METRIC_KEYS = (
    "learning_factor_band",
    "trials_to_10x",
    "sampled_norm_family",
    "lifted_norm_family",
    "noise_gain",
)
_AXIS = "z"  # every axis's loop is the same up to θ (the PID scales with θ): one is representative
_KP_BOUNDS = (0.0, 1.5)
_KD_BOUNDS = (-5e-3, 5e-3)
_ACTIVE = 2e-3  # a constraint is reported as binding when its slack is below this
_FEASIBLE = 1e-6  # violations below this are the optimiser's rounding, not a failed bound


def learning_band_hz(config: Config, band_hz: float | None = None) -> float:
    """Upper edge of the learning band [Hz]: `band_hz`, else config.ilc.band_hz, else the
    experiments' significant harmonics (`mlrt_design.config.experiments.LEARNING_BAND_HZ`)."""
    if band_hz is None:
        band_hz = config.ilc.band_hz or LEARNING_BAND_HZ
    v.positive("band_hz", band_hz)
    nyquist = 0.5 * config.actuation.sample_rate
    if not band_hz < nyquist:
        v.fail("band_hz", f"below the Nyquist frequency {nyquist:g} Hz", band_hz)
    return float(band_hz)


def significant_band_hz(
    signals: Mapping[str, np.ndarray], periods: Mapping[str, float], fraction: float = HARMONIC_FRACTION
) -> float:
    """Highest significant harmonic [Hz] of periodic signals sampled over one period each.

    A harmonic k/period of a signal is significant when its amplitude is at least `fraction` of
    the signal's largest non-constant harmonic. Returns the largest such frequency over the
    signals (the derivation of `LEARNING_BAND_HZ`).
    """
    top = 0.0
    for name, x in signals.items():
        amp = np.abs(np.fft.rfft(np.asarray(x, dtype=float)))[1:]
        k = np.nonzero(amp >= fraction * amp.max())[0]
        top = max(top, (int(k.max()) + 1) / float(periods[name]))
    return top


# -- the frequency-domain kernel ---------------------------------------------------------------


@dataclass(frozen=True)
class _Grid:
    """N_r of every family member on the band (first `n_band` points) and up to Nyquist."""

    names: tuple[str, ...]
    f: np.ndarray
    nr: np.ndarray  # (members, points)
    n_band: int
    sample_time: float
    damping: float
    zero_phase: bool


@functools.lru_cache(maxsize=8)
def _grid(config: Config, band: float) -> _Grid:
    fam = plant_family(config, _AXIS)
    nyq = 0.5 * config.actuation.sample_rate * (1 - 1e-9)
    f_band = np.linspace(0.0, band, 23)
    f = np.concatenate([f_band, np.geomspace(band, nyq, 240)[1:]])
    return _Grid(
        tuple(m.name for m in fam),
        f,
        np.array([m.reference_response(_AXIS, f) for m in fam]),
        f_band.size,
        config.actuation.sample_time,
        config.ilc.q_damping,
        config.ilc.filtering == "zero-phase",
    )


def _factors(grid: _Grid, x: np.ndarray, lead: int):
    """(λ, Q·L·N_r) for candidates x = (k_ip, k_id, log₁₀ f_q) of shape (3, S), on the grid:
    arrays (S, members, points). The formulas of `design.ilc` (Tustin-prewarped second-order Q,
    difference δ, lead z^ℓ), vectorised over candidates."""
    kp, kd, fq = x[0][:, None], x[1][:, None], 10.0 ** x[2][:, None]
    t = grid.sample_time
    w = 2.0 * np.pi * grid.f[None, :]
    wq = 2.0 * np.pi * fq
    k = wq / np.tan(wq * t / 2.0)  # prewarped 2/T
    zi = np.exp(-1j * w * t)
    den = wq**2 + 2.0 * grid.damping * wq * k + k**2
    den = den + 2.0 * (wq**2 - k**2) * zi + (k**2 - 2.0 * grid.damping * wq * k + wq**2) * zi**2
    q = wq**2 * (1.0 + zi) ** 2 / den
    if grid.zero_phase:
        q = np.abs(q) ** 2 + 0j
        deriv = 1j * np.sin(w * t) / t
    else:
        deriv = (1.0 - zi) / t
    qlnr = (q * (kp + kd * deriv) * np.exp(1j * w * lead * t))[:, None, :] * grid.nr[None]
    q = q[:, None, :]
    return q - qlnr, qlnr, q


def converged_ratio(q: np.ndarray, ql_nr: np.ndarray) -> np.ndarray:
    """|e_∞/e_0| = |1 − Q| / |1 − Q + Q·L·N_r| per frequency [-]: the error the converged law
    leaves of the error without learning (`convergence.ilc_error_ratio` with K → ∞)."""
    one_q = 1.0 - q
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.abs(one_q) / np.abs(one_q + ql_nr)


def noise_gain(lam: np.ndarray, ql_nr: np.ndarray) -> np.ndarray:
    """Per-frequency noise gain of a learning law: √(1 + |Q·L·N_r|² / (1 − |λ|²)) [-].

    A non-repetitive error n_k (independent from trial to trial, in the measured error) drives
    the update u_{k+1} = λ·u_k + Q·L·n_k; in stationarity the ILC input holds |QL|²/(1 − |λ|²)
    times its variance, and the tracking error e_k = n_k − N_r·u_k (u_k independent of n_k) 1 +
    |N_r|² times that. The ratio of the error's standard deviation with learning to without it;
    1: the learning adds nothing. Infinite where |λ| ≥ 1.
    """
    m2 = np.abs(lam) ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.sqrt(1.0 + np.abs(ql_nr) ** 2 / (1.0 - m2))
    return np.where(m2 < 1.0, out, np.inf)


def _evaluate(grid: _Grid, x: np.ndarray, lead: int):
    """Per candidate (S,): slowest learning in the band, sampled ∞-norm, noise gain; worst over
    the family, and the flat indices (member·points + point) where each is attained."""
    lam, qlnr, q = _factors(grid, x, lead)
    s = lam.shape[0]
    nb = grid.n_band
    mag = np.abs(lam).reshape(s, -1)
    band = np.abs(lam[:, :, :nb]).reshape(s, -1)
    noise = noise_gain(lam, qlnr).reshape(s, -1)
    rho = converged_ratio(q[:, :, :nb], qlnr[:, :, :nb]).reshape(s, -1)
    return band.max(1), mag.max(1), noise.max(1), rho.max(1)


# -- the optimisation ---------------------------------------------------------------------------


def _bounds(config: Config, band: float) -> list[tuple[float, float]]:
    lo = max(band, 1.0)
    return [_KP_BOUNDS, _KD_BOUNDS, (math.log10(lo), math.log10(0.45 * config.actuation.sample_rate))]


def _penalised(grid: _Grid, lead: int, norm_max: float, noise_max: float, rho_max: float):
    def fun(x):
        x = np.asarray(x, dtype=float)
        one = x.ndim == 1
        band, norm, noise, rho = _evaluate(grid, x[:, None] if one else x, lead)
        # feasibility first: any violation costs more than the whole objective range [0, 1]
        viol = (
            np.maximum(norm - norm_max, 0.0)
            + np.maximum(np.minimum(noise, 1e3) - noise_max, 0.0)
            + np.maximum(rho - rho_max, 0.0)
        )
        out = band + 10.0 * viol + np.where(viol > _FEASIBLE, 1.0, 0.0)
        return float(out[0]) if one else out

    return fun


def _polish(
    grid: _Grid, lead: int, x0: np.ndarray, bounds, norm_max: float, noise_max: float, rho_max: float
):
    """SLSQP on the epigraph form: min t s.t. t ≥ |λ| on the band, the two bounds; from x0."""

    def parts(y):
        lam, qlnr, q = _factors(grid, y[:3, None], lead)
        nb = grid.n_band
        return np.abs(lam[0]), noise_gain(lam, qlnr)[0], converged_ratio(q[:, :, :nb], qlnr[:, :, :nb])[0]

    def cons(y):
        mag, noise, rho = parts(y)
        return np.concatenate(
            [
                y[3] - mag[:, : grid.n_band].ravel(),
                norm_max - mag.max(axis=0),
                noise_max - np.minimum(noise, 1e3).max(axis=0),
                rho_max - rho.max(axis=0),
            ]
        )

    band0 = float(_evaluate(grid, x0[:, None], lead)[0][0])
    res = so.minimize(
        lambda y: y[3],
        np.append(x0, band0),
        jac=lambda y: np.array([0.0, 0.0, 0.0, 1.0]),
        method="SLSQP",
        bounds=[*bounds, (0.0, 2.0)],
        constraints=[{"type": "ineq", "fun": cons}],
        options={"maxiter": 200, "ftol": 1e-10},
    )
    y = np.clip(res.x[:3], [b[0] for b in bounds], [b[1] for b in bounds])
    return y


def _solve_lead(grid: _Grid, lead: int, bounds, limits: tuple[float, float, float], seed: int):
    fun = _penalised(grid, lead, *limits)
    de = so.differential_evolution(
        fun,
        bounds,
        popsize=6,
        maxiter=30,
        tol=1e-4,
        rng=seed,
        polish=False,
        vectorized=True,
        updating="deferred",
    )
    return de.x, float(de.fun)


# -- metrics of a PD law over the family ----------------------------------------------------------


@dataclass(frozen=True)
class PdMetrics:
    """Figures of merit of the configured PD law (the keys of `METRIC_KEYS` and more).

    learning_factor_band: max |λ| over [0, band] on the nominal loop [-];
    learning_factor_band_family: the same, worst family member [-];
    trials_to_10x: least K with |e_K/e_0| ≤ 0.1 over the band, nominal loop (inf if never);
    sampled_norm_family: sampled ∞-norm of λ, worst member (`sampled_norm_member`, at
    `sampled_norm_peak_hz`) [-]; lifted_norm_family: lifted σ̄, worst member and trial length
    (`lifted_norm_member`) [-], NaN when not computed; noise_gain: `noise_gain`, worst frequency
    and member [-]; converged_error_band: |e_∞/e_0| worst over band and family [-].
    """

    band_hz: float
    learning_factor_band: float
    learning_factor_band_family: float
    trials_to_10x: float
    sampled_norm_family: float
    sampled_norm_member: str
    sampled_norm_peak_hz: float
    lifted_norm_family: float
    lifted_norm_member: str
    noise_gain: float
    converged_error_band: float
    members: dict[str, float] = field(default_factory=dict)
    """sampled ∞-norm of every family member, by name [-]"""

    def to_dict(self) -> dict:
        return json_safe(dataclasses.asdict(self))


def _trials_to(ratio: np.ndarray, lam: np.ndarray, target: float = 0.1, most: int = 10_000) -> float:
    """Least K with max |ρ∞ + λ^K (1 − ρ∞)| ≤ target (Eq. 25 per frequency), inf if none ≤ most."""
    lo = 1.0 - ratio
    for k in range(most + 1):
        if float(np.max(np.abs(ratio + lam**k * lo))) <= target:
            return float(k)
        if k > 50 and np.all(np.abs(lam) ** k < 1e-12):
            break
    return math.inf


def pd_metrics(config: Config, band_hz: float | None = None, *, lifted: bool = True) -> PdMetrics:
    """Figures of merit of `config`'s PD law (k_ip, k_id, lead, Q) over the plant family.

    Parameters
    ----------
    config : Config
        The design; its [ilc] PD parameters are evaluated whatever ``ilc.law`` says.
    band_hz : float, optional
        Upper edge of the band [Hz]; default `learning_band_hz(config)`.
    lifted : bool
        Compute the lifted σ̄ of every member for every trial length (`lifted_norm`; ~3 s).

    Returns
    -------
    PdMetrics
        Sampled ∞-norms on 3000 log-spaced points to Nyquist, the peak refined by a bounded
        scalar search (`analysis.analyse_ilc`'s method); band figures on 111 points.
    """
    band = learning_band_hz(config, band_hz)
    ts = config.actuation.sample_time
    f_band = np.linspace(0.0, band, 111)
    f_full = np.geomspace(1e-3, 0.5 / ts * (1 - 1e-9), 3000)
    fam = plant_family(config, _AXIS)
    ilc = config.ilc
    x = np.array([[ilc.k_p], [ilc.k_d], [math.log10(ilc.q_cutoff_hz)]])
    norms: dict[str, tuple[float, float]] = {}
    lam_band, rho_band, noise = [], [], 0.0
    for m in fam:
        nm = _norm(m.config, _AXIS, f_full, sampled=True, observer=m.observer, theta_scale=m.theta_scale)[0]
        norms[m.name] = (nm.norm, nm.peak_hz)
        for f in (f_band, f_full):
            g = _Grid(
                (m.name,),
                f,
                m.reference_response(_AXIS, f)[None],
                f.size,
                ts,
                ilc.q_damping,
                ilc.filtering == "zero-phase",
            )
            lam, qlnr, q = _factors(g, x, ilc.lead)
            noise = max(noise, float(noise_gain(lam, qlnr).max()))
            if f is f_band:
                lam_band.append(lam[0, 0])
                rho_band.append((1.0 - q[0, 0]) / (1.0 - q[0, 0] + qlnr[0, 0]))
    worst = max(norms, key=lambda k: norms[k][0])
    lifted_worst, lifted_member = math.nan, ""
    if lifted:
        lifted_worst = -math.inf
        for m in fam:
            for trial, n in trial_lengths(config).items():
                s = lifted_norm(m.config, _AXIS, n, observer=m.observer, theta_scale=m.theta_scale)
                if s > lifted_worst:
                    lifted_worst, lifted_member = s, f"{m.name}, {trial} N = {n}"
    lam_b = np.array(lam_band)
    return PdMetrics(
        band_hz=band,
        learning_factor_band=float(np.abs(lam_b[0]).max()),
        learning_factor_band_family=float(np.abs(lam_b).max()),
        trials_to_10x=_trials_to(rho_band[0], lam_b[0]),
        sampled_norm_family=norms[worst][0],
        sampled_norm_member=worst,
        sampled_norm_peak_hz=norms[worst][1],
        lifted_norm_family=float(lifted_worst),
        lifted_norm_member=lifted_member,
        noise_gain=noise,
        converged_error_band=float(np.abs(np.array(rho_band)).max()),
        members={k: val[0] for k, val in norms.items()},
    )


def _metric_dict(m: PdMetrics) -> dict[str, float]:
    return {k: getattr(m, k) for k in METRIC_KEYS}


# -- the synthesis ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class LearningSynthesis:
    """Result of `synthesize_learning`.

    config: the input configuration with the tuned [ilc] PD law (law "pd"), or the input itself
    when infeasible; feasible: every constraint met; binding: the constraints active at the
    optimum (or, if infeasible, the one violated most), readable; before/after: `METRIC_KEYS`
    of the input's and the tuned PD law; method: the optimiser and why; per_lead: the optimum's
    objective for every lead tried (inf: infeasible).
    """

    config: Config
    feasible: bool
    binding: str
    before: dict
    after: dict
    method: str
    band_hz: float
    limits: dict
    per_lead: dict
    before_metrics: PdMetrics
    after_metrics: PdMetrics

    @property
    def parameters(self) -> dict:
        """The tuned PD law: k_p [-], k_d [s], lead [samples], q_cutoff_hz [Hz]."""
        ilc = self.config.ilc
        return {"k_p": ilc.k_p, "k_d": ilc.k_d, "lead": ilc.lead, "q_cutoff_hz": ilc.q_cutoff_hz}

    def to_dict(self) -> dict:
        return json_safe(
            {
                "feasible": self.feasible,
                "binding": self.binding,
                "parameters": self.parameters,
                "before": self.before,
                "after": self.after,
                "method": self.method,
                "band_hz": self.band_hz,
                "limits": self.limits,
                "per_lead": self.per_lead,
                "before_detail": self.before_metrics.to_dict(),
                "after_detail": self.after_metrics.to_dict(),
            }
        )

    def _repr_html_(self) -> str:
        rows = "".join(
            f"<tr><td>{k}</td><td>{self.before[k]:.4g}</td><td>{self.after[k]:.4g}</td></tr>"
            for k in METRIC_KEYS
        )
        p = self.parameters
        return (
            f"<p><b>PD learning-law synthesis</b> ({'feasible' if self.feasible else 'infeasible'}; "
            f"band 0–{self.band_hz:g} Hz): k_p = {p['k_p']:.4g}, k_d = {p['k_d']:.4g} s, "
            f"lead = {p['lead']} samples, Q cut-off = {p['q_cutoff_hz']:.4g} Hz. Binding: "
            f"{self.binding}</p><table><tr><th></th><th>before</th><th>after</th></tr>{rows}</table>"
        )


_METHOD = (
    "scipy.optimize.differential_evolution (vectorised, seed 0) on (k_ip, k_id, log10 Q cut-off) "
    "for each lead 0..{max_lead}, then SLSQP on the epigraph form from the best two leads' optima; "
    "lifted σ̄ verified on the optimum (sampled bound tightened by 0.02 and re-solved if it fails). "
    "Why: the objective and constraints are maxima over frequency (non-smooth) and non-convex in "
    "the cut-off and the lead, so a global population search over three variables comes first "
    "(cheap on precomputed N_r); SLSQP then lands on the active constraints. Not convex: no cvxpy."
)


def _binding(grid: _Grid, x: np.ndarray, lead: int, bounds, limits, lifted: tuple[float, str] | None) -> str:
    """Readable list of the constraints active (slack < _ACTIVE) at x."""
    norm_max, noise_max, rho_max = limits
    lam, qlnr, q = _factors(grid, x[:, None], lead)
    mag = np.abs(lam[0])
    noise = noise_gain(lam, qlnr)[0]
    nb = grid.n_band
    rho = converged_ratio(q[:, :, :nb], qlnr[:, :, :nb])[0]
    out = []

    def where(a):
        i, j = np.unravel_index(int(np.argmax(a)), a.shape)
        return f"{grid.names[i]}, {grid.f[j]:.3g} Hz"

    if norm_max - mag.max() < _ACTIVE:
        out.append(f"sampled ∞-norm over the family = {mag.max():.3f} ≤ {norm_max:.3f} ({where(mag)})")
    if noise_max - noise.max() < _ACTIVE * noise_max:
        out.append(f"noise gain = {noise.max():.3f} ≤ {noise_max:g} ({where(noise)})")
    if rho_max - rho.max() < _ACTIVE * rho_max * 10:
        out.append(f"converged error |e_∞/e_0| = {rho.max():.4f} ≤ {rho_max:g} in the band ({where(rho)})")
    if lifted is not None:
        out.append(f"lifted σ̄ over the family = {lifted[0]:.3f} ({lifted[1]})")
    names = ("k_p", "k_d", "Q cut-off")
    for name, val, (lo, hi) in zip(names, x, bounds, strict=True):
        scale = 10.0**val if name == "Q cut-off" else val
        if val - lo < 1e-6 * max(1.0, abs(lo)):
            out.append(f"{name} at its lower bound {10.0**lo if name == 'Q cut-off' else lo:g}")
        elif hi - val < 1e-6 * max(1.0, abs(hi)):
            out.append(f"{name} at its upper bound {10.0**hi if name == 'Q cut-off' else hi:g} ({scale:.4g})")
    if lead == MAX_LEAD:
        out.append(f"lead at its largest value tried, {MAX_LEAD} samples")
    return "; ".join(out) if out else "none: interior optimum of the band's learning factor"


def synthesize_learning(
    config: Config,
    *,
    band_hz: float | None = None,
    progress: Callable[[int, int, str], None] | None = None,
) -> LearningSynthesis:
    """Synthesise the PD / phase-lead learning law and its Q filter (module docstring).

    Parameters
    ----------
    config : Config
        The design; [ilc] plant_range, synthesis_margin, noise_gain_max, converged_error_max,
        q_damping and filtering set the problem (the PID and observer are taken as they are).
    band_hz : float, optional
        Upper edge of the learning band [Hz]; default `learning_band_hz(config)`.
    progress : callable, optional
        ``progress(done, total, label)``, called per lead and at the end.

    Returns
    -------
    LearningSynthesis
        The tuned configuration (ilc.law = "pd"; k_p, k_d, lead, q_cutoff_hz), what binds, and
        the figures before and after (`METRIC_KEYS`).

    References
    ----------
    Publication Eq. 18 (the update) and Eq. 25 (the convergence condition ‖Q(1 − N_r·G_ILC)‖∞ < 1).
    """
    band = learning_band_hz(config, band_hz)
    ilc = config.ilc
    grid = _grid(config, band)
    bounds = _bounds(config, band)
    margin = ilc.synthesis_margin
    norm_max = 1.0 - margin
    limits = (norm_max, ilc.noise_gain_max, ilc.converged_error_max)
    before_m = pd_metrics(config, band)
    total = MAX_LEAD + 2
    lifted_note = None
    for _attempt in range(4):
        results = {}
        for lead in range(MAX_LEAD + 1):
            if progress is not None:
                progress(lead, total, f"learning law: lead {lead}")
            results[lead] = _solve_lead(grid, lead, bounds, limits, seed=lead)
        best_lead, best_x, best_f = None, None, math.inf
        for lead in sorted(results, key=lambda k: results[k][1])[:2]:
            x = _polish(grid, lead, results[lead][0], bounds, *limits)
            fx = _penalised(grid, lead, *limits)(x)
            if fx > results[lead][1]:
                x, fx = results[lead]
            if fx < best_f:
                best_lead, best_x, best_f = lead, x, fx
        tuned = config.replace(
            ilc={
                "law": "pd",
                "k_p": float(best_x[0]),
                "k_d": float(best_x[1]),
                "lead": int(best_lead),
                "q_cutoff_hz": float(10.0 ** best_x[2]),
            }
        )
        if progress is not None:
            progress(MAX_LEAD + 1, total, "learning law: lifted check over the family")
        after_m = pd_metrics(tuned, band)
        verified = (
            after_m.lifted_norm_family <= 1.0 - margin and after_m.sampled_norm_family <= 1.0 - margin + 1e-3
        )
        if best_f >= 1.0 or verified:
            break
        lifted_note = (after_m.lifted_norm_family, after_m.lifted_norm_member)
        limits = (limits[0] - 0.02, *limits[1:])
    feasible = bool(best_f < 1.0 and verified)
    if feasible:
        binding = _binding(grid, best_x, best_lead, bounds, limits, lifted_note)
    else:
        band_v, norm_v, noise_v, rho_v = (float(a[0]) for a in _evaluate(grid, best_x[:, None], best_lead))
        over = {
            f"sampled ∞-norm over the family {norm_v:.3f} > {limits[0]:.3f}": norm_v / limits[0],
            f"noise gain {noise_v:.3f} > {limits[1]:g}": noise_v / limits[1],
            f"converged error {rho_v:.4f} > {limits[2]:g} in the band": rho_v / limits[2],
            f"lifted σ̄ over the family {after_m.lifted_norm_family:.3f} > {1 - margin:.3f} "
            f"({after_m.lifted_norm_member})": after_m.lifted_norm_family / (1 - margin),
        }
        binding = max(over, key=over.get)
    if progress is not None:
        progress(total, total, "learning law: done")
    return LearningSynthesis(
        config=tuned if feasible else config,
        feasible=feasible,
        binding=binding,
        before=_metric_dict(before_m),
        after=_metric_dict(after_m),
        method=_METHOD.format(max_lead=MAX_LEAD),
        band_hz=band,
        limits={
            "sampled_norm_max": limits[0],
            "lifted_norm_max": 1.0 - margin,
            "noise_gain_max": limits[1],
            "converged_error_max": limits[2],
        },
        per_lead={lead: (r[1] if r[1] < 1.0 else math.inf) for lead, r in results.items()},
        before_metrics=before_m,
        after_metrics=after_m,
    )
