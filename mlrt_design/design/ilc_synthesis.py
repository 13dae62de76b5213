"""Synthesis of the PD / phase-lead learning law (Eq. 18 with lead) and its Q filter.

The law and its figures (learning factor λ, converged error, noise gain): `design.pd_law`.
Problem solved (per lead ℓ = 0 … `MAX_LEAD`, an integer outer loop):

    minimise   max_{f ∈ [0, band], m ∈ family} |λ_m(f)|                 (slowest learning in the band)
    over       k_ip ∈ [0, 1.5], k_id ∈ [−5, 5] ms, Q cut-off ∈ [max(band, 1 Hz), 0.45·f_s]
    subject to max_{f ≤ f_s/2, m} |λ_m(f)| ≤ 1 − synthesis_margin          (sampled ∞-norm)
               max_{f, m} noise_gain_m(f) ≤ noise_gain_max
               max_{f ∈ band, m} |e_∞/e_0|_m(f) ≤ converged_error_max      (Q must not forget)

over the family of `design.family.plant_family` (θ ± plant_range, one more sample of delay,
with and without the observer, the median-filter lag in every loop), on 23 band points and
239 log-spaced points to Nyquist. Without the converged-error bound the optimum is a Q with
its cut-off at the band edge: |λ| is then small because Q forgets what was learned, not
because the error is learned (|e_∞/e_0| = 0.49 at the band edge for the default design). The
Q order and damping stay the configured second-order filter: at a given |Q| at the band edge,
the converged error there is the same for any order. The optimum is then evaluated on the check's own grid (`pd_metrics`: 3000
points, refined peak) and the lifted σ̄ of every member for every trial length the experiments
use (`lifted_norm`) verified, and so is the spectral radius of the back-to-back map of every
member and trial length (the loop's state carried across the trial boundary, `design.carried`);
if any exceeds 1 − margin the sampled bound is tightened by 0.02 and the problem solved again
(at most 4 times). The noise gain and the converged error in the band are verified the same
way, on their refined peaks over the family (`pd_metrics`, every grid maximum refined by
`hinf.peak_gain`); above its bound, that grid's bound is tightened by the shortfall and the
problem solved again.

Optimiser: scipy's differential evolution (vectorised over the population, seeded) on
(k_ip, k_id, log₁₀ cut-off) for each ℓ, then SLSQP on the epigraph form (min t, t ≥ |λ| on the
band points) from the two best leads' optima. Why: the objective and constraints are maxima
over frequency, hence non-smooth, and non-convex in the cut-off and the lead, so a local
gradient method alone can stop on a ridge; three continuous variables make a global population
search cheap (a candidate costs a few thousand complex multiplications on precomputed N_r), and
SLSQP then lands on the active constraints. CasADi's nlpsol would need the max as smooth
constraints on every grid point for the same answer; the problem is not convex, so cvxpy does
not apply. `LearningSynthesis.binding` names the active constraints and where the minimax
objective is levelled.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.optimize as so

from mlrt_design._json import json_safe
from mlrt_design.config import Config
from mlrt_design.design.pd_law import (
    METRIC_KEYS,
    FamilyResponses,
    PdMetrics,
    converged_ratio,
    family_responses,
    learning_band_hz,
    metric_dict,
    noise_gain,
    pd_factors,
    pd_metrics,
    significant_band_hz,
)

__all__ = [
    "LearningSynthesis",
    "synthesize_learning",
    "MAX_LEAD",
    # the PD law's figures, defined in design.pd_law and re-exported here (first published here)
    "METRIC_KEYS",
    "PdMetrics",
    "pd_metrics",
    "learning_band_hz",
    "significant_band_hz",
    "noise_gain",
]

MAX_LEAD = 10
"""largest lead ℓ the synthesis tries [samples] (10 ms at 1 kHz, far beyond the loop's lag)"""
_KP_BOUNDS = (0.0, 1.5)
_KD_BOUNDS = (-5e-3, 5e-3)
_ACTIVE = 2e-3  # a constraint is reported as binding when its slack is below this
_FEASIBLE = 1e-6  # violations below this are the optimiser's rounding, not a failed bound


def _grids(grid) -> tuple[FamilyResponses, ...]:
    """The family's responses as a tuple of grids: the model's, then any measured (`tune --frf`)."""
    return grid if isinstance(grid, tuple) else (grid,)


def _evaluate(grid, x: np.ndarray, lead: int):
    """Per candidate (S,): slowest learning in the band, sampled ∞-norm, noise gain and converged
    error in the band; worst over the family (every grid of `grid`: the model's members on their
    frequencies, a measured FRF's on its points)."""
    out = None
    for g in _grids(grid):
        lam, qlnr, q = pd_factors(g, x, lead)
        s = lam.shape[0]
        nb = g.n_band
        zero = np.zeros(s)
        band = np.abs(lam[:, :, :nb]).reshape(s, -1).max(1) if nb else zero
        mag = np.abs(lam).reshape(s, -1).max(1)
        noise = noise_gain(lam, qlnr).reshape(s, -1).max(1)
        rho = converged_ratio(q[:, :, :nb], qlnr[:, :, :nb]).reshape(s, -1).max(1) if nb else zero
        r = (band, mag, noise, rho)
        out = r if out is None else tuple(np.maximum(a, b) for a, b in zip(out, r, strict=True))
    return out


# -- the optimisation ---------------------------------------------------------------------------


def _bounds(config: Config, band: float) -> list[tuple[float, float]]:
    lo = max(band, 1.0)
    return [_KP_BOUNDS, _KD_BOUNDS, (math.log10(lo), math.log10(0.45 * config.actuation.sample_rate))]


def _penalised(grid, lead: int, norm_max: float, noise_max: float, rho_max: float):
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
    grid,
    lead: int,
    x0: np.ndarray,
    bounds,
    norm_max: float,
    noise_max: float,
    rho_max: float,
):
    """SLSQP on the epigraph form: min t s.t. t ≥ |λ| on the band, the two bounds; from x0."""

    def cons(y):
        out = []
        for g in _grids(grid):
            lam, qlnr, q = pd_factors(g, y[:3, None], lead)
            nb = g.n_band
            mag, noise = np.abs(lam[0]), noise_gain(lam, qlnr)[0]
            out += [y[3] - mag[:, :nb].ravel(), norm_max - mag.max(axis=0)]
            out += [noise_max - np.minimum(noise, 1e3).max(axis=0)]
            if nb:
                rho = converged_ratio(q[:, :, :nb], qlnr[:, :, :nb])[0]
                out.append(rho_max - rho.max(axis=0))
        return np.concatenate(out)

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


def _solve_lead(grid, lead: int, bounds, limits: tuple[float, float, float], seed: int):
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


# -- the synthesis ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class LearningSynthesis:
    """Result of `synthesize_learning`.

    Attributes
    ----------
    config : Config
        The input configuration with the tuned [ilc] PD law (law "pd"; k_p, k_d, lead,
        q_cutoff_hz), or the input itself when infeasible.
    feasible : bool
        Every constraint met.
    binding : str
        The constraints active at the optimum and where the minimax objective is levelled
        (or, if infeasible, the constraint violated most), readable.
    before : dict[str, float]
        `METRIC_KEYS` of the input's PD law, by key (units as in `PdMetrics`).
    after : dict[str, float]
        `METRIC_KEYS` of the tuned PD law, by key (units as in `PdMetrics`).
    method : str
        The optimiser and why (module docstring).
    band_hz : float
        Upper edge of the learning band [Hz].
    limits : dict[str, float]
        The bounds the problem was last solved with [-]: sampled_norm_max (1 −
        synthesis_margin, less 0.02 per retry after a failed lifted or carried check),
        lifted_norm_max and carried_radius_max (1 − synthesis_margin), noise_gain_max and
        converged_error_max (the configured [ilc] bounds).
    per_lead : dict[int, float]
        The optimum's objective, max |λ| over the band and the family [-], for every lead
        tried [samples]; inf where infeasible.
    before_metrics : PdMetrics
        All figures of the input's PD law.
    after_metrics : PdMetrics
        All figures of the tuned PD law.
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
    measured: dict = field(default_factory=dict)
    """with a measured FRF (`tune --frf`): its points and band edge, and max |λ| over them (the
    sampled norm on the measurement, worst of M3/M4) before and after [-]; empty without"""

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
                "measured": self.measured,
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
    "lifted σ̄ and the back-to-back spectral radius over the family verified on the optimum (sampled "
    "bound tightened by 0.02 and re-solved if either fails), and the noise gain and converged error "
    "on their refined peaks (the grid's bound tightened by its shortfall and re-solved if above). "
    "Why: the objective and constraints are maxima over frequency (non-smooth) and non-convex in "
    "the cut-off and the lead, so a global population search over three variables comes first "
    "(cheap on precomputed N_r); SLSQP then lands on the active constraints. Not convex: no cvxpy."
)


def _binding(grid, x: np.ndarray, lead: int, bounds, limits, lifted: tuple[float, str] | None) -> str:
    """Readable list of the constraints active (slack < _ACTIVE) at x (over every grid of `grid`);
    where the band's minimax is levelled: on the model's grid."""
    norm_max, noise_max, rho_max = limits
    worst: dict[str, tuple[float, str]] = {}
    for g in _grids(grid):
        lam, qlnr, q = pd_factors(g, x[:, None], lead)
        nb = g.n_band
        figs = {"mag": np.abs(lam[0]), "noise": noise_gain(lam, qlnr)[0]}
        if nb:
            figs["rho"] = converged_ratio(q[:, :, :nb], qlnr[:, :, :nb])[0]
        for k, a in figs.items():
            i, j = np.unravel_index(int(np.argmax(a)), a.shape)
            if k not in worst or a[i, j] > worst[k][0]:
                worst[k] = (float(a[i, j]), f"{g.names[i]}, {g.f[j]:.3g} Hz")
    grid = _grids(grid)[0]
    lam = pd_factors(grid, x[:, None], lead)[0]
    mag = np.abs(lam[0])
    nb = grid.n_band
    out = []
    (m_max, m_at), (n_max, n_at), (r_max, r_at) = worst["mag"], worst["noise"], worst["rho"]

    if norm_max - m_max < _ACTIVE:
        out.append(f"sampled ∞-norm over the family = {m_max:.3f} ≤ {norm_max:.3f} ({m_at})")
    if noise_max - n_max < _ACTIVE * noise_max:
        out.append(f"noise gain = {n_max:.3f} ≤ {noise_max:g} ({n_at})")
    if rho_max - r_max < _ACTIVE * rho_max * 10:
        out.append(f"converged error |e_∞/e_0| = {r_max:.4f} ≤ {rho_max:g} in the band ({r_at})")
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
    band = mag[:, :nb].max(axis=0)
    on = band >= band.max() - _ACTIVE  # where the minimax objective is levelled
    edges = np.flatnonzero(np.diff(np.concatenate([[0], on.astype(int), [0]])))
    f_b = grid.f[:nb]
    where_band = ", ".join(
        f"{f_b[i]:.3g}" if j - 1 == i else f"{f_b[i]:.3g}–{f_b[j - 1]:.3g}"
        for i, j in zip(edges[::2], edges[1::2], strict=True)
    )
    head = "; ".join(out) if out else "no constraint active (interior optimum)"
    return f"{head} — the band's learning factor {band.max():.3f} is attained at {where_band} Hz"


def synthesize_learning(
    config: Config,
    *,
    band_hz: float | None = None,
    progress: Callable[[int, int, str], None] | None = None,
    frf=None,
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
    frf : design.frf.MeasuredFrf, optional
        A measured plant: its loops with and without the observer (`frf_checks.loop_responses`)
        join the family as two members on its usable points (`frf_checks.usable_points`), under
        the same objective and bounds (`tune --frf`).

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
    grid = family_responses(config, band)
    if frf is not None:
        from mlrt_design.design.frf_checks import measured_learning_responses

        measured_grid = measured_learning_responses(config, frf, band)
        grid = (grid, measured_grid)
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
        after_m = pd_metrics(tuned, band, carried=True)
        # the refined peaks (`pd_metrics`), not the 263-point grid's, must meet their bounds
        noise_ok = after_m.noise_gain <= ilc.noise_gain_max * (1.0 + _FEASIBLE)
        rho_ok = after_m.converged_error_band <= ilc.converged_error_max * (1.0 + _FEASIBLE)
        verified = (
            after_m.lifted_norm_family <= 1.0 - margin
            and after_m.sampled_norm_family <= 1.0 - margin + 1e-3
            and after_m.carried_radius_family <= 1.0 - margin
            and noise_ok
            and rho_ok
        )
        if best_f >= 1.0 or verified:
            break
        if noise_ok and rho_ok:
            lifted_note = (after_m.lifted_norm_family, after_m.lifted_norm_member)
            limits = (limits[0] - 0.02, *limits[1:])
        else:  # a grid's bound tightened by the grid's shortfall, and solved again
            noise_scale = min(1.0, ilc.noise_gain_max / after_m.noise_gain * (1.0 - 1e-3))
            rho_scale = min(1.0, ilc.converged_error_max / after_m.converged_error_band * (1.0 - 1e-3))
            limits = (limits[0], limits[1] * noise_scale, limits[2] * rho_scale)
    feasible = bool(best_f < 1.0 and verified)
    if feasible:
        binding = _binding(grid, best_x, best_lead, bounds, limits, lifted_note)
    else:
        band_v, norm_v, noise_v, rho_v = (float(a[0]) for a in _evaluate(grid, best_x[:, None], best_lead))
        over = {
            f"sampled ∞-norm over the family {norm_v:.3f} > {limits[0]:.3f}": norm_v / limits[0],
            f"noise gain {max(noise_v, after_m.noise_gain):.3f} > {ilc.noise_gain_max:g}": max(
                noise_v / limits[1], after_m.noise_gain / ilc.noise_gain_max
            ),
            f"converged error {rho_v:.4f} > {limits[2]:g} in the band": rho_v / limits[2],
            f"lifted σ̄ over the family {after_m.lifted_norm_family:.3f} > {1 - margin:.3f} "
            f"({after_m.lifted_norm_member})": after_m.lifted_norm_family / (1 - margin),
            f"back-to-back spectral radius over the family {after_m.carried_radius_family:.3f} > "
            f"{1 - margin:.3f} ({after_m.carried_radius_member})": after_m.carried_radius_family
            / (1 - margin),
        }
        binding = max(over, key=over.get)
    measured = {}
    if frf is not None:
        x0 = np.array([ilc.k_p, ilc.k_d, math.log10(ilc.q_cutoff_hz)])
        measured = {
            "points": int(measured_grid.f.size),
            "band_points": int(measured_grid.n_band),
            "norm_before": float(_evaluate(measured_grid, x0[:, None], ilc.lead)[1][0]),
            "norm_after": float(_evaluate(measured_grid, best_x[:, None], best_lead)[1][0]),
        }
    if progress is not None:
        progress(total, total, "learning law: done")
    return LearningSynthesis(
        config=tuned if feasible else config,
        feasible=feasible,
        binding=binding,
        before=metric_dict(before_m),
        after=metric_dict(after_m),
        method=_METHOD.format(max_lead=MAX_LEAD),
        band_hz=band,
        limits={
            "sampled_norm_max": limits[0],
            "lifted_norm_max": 1.0 - margin,
            "carried_radius_max": 1.0 - margin,
            "noise_gain_max": limits[1],
            "converged_error_max": limits[2],
        },
        per_lead={lead: (r[1] if r[1] < 1.0 else math.inf) for lead, r in results.items()},
        before_metrics=before_m,
        after_metrics=after_m,
        measured=measured,
    )
