"""Calibration: identify the simulated table's parameters from measured indices.

`calibrate(config, measured)` fits the parameters of `calibration.parameters` to the measured
cells with scipy's `least_squares` (trust-region reflective, bounds, the ``soft_l1`` robust loss
with f_scale = 1, i.e. cells more than one model spread off count linearly rather than
quadratically; forward-difference Jacobian with the structural sparsity of which parameter reaches
which cell) on the whitened log-residuals of `problem.CalibrationProblem`. The search runs from
several starts — the best of the configured values and a scrambled Sobol sample of the bounds
(seeded from config.simulation.seed) by their cost — in this process or as a study on any `study` executor (a local pool, a
Dask cluster), one start per sample. The best start is kept.

Identifiability is read off the Jacobian J of the whitened residuals at the optimum, in the search
coordinates (log10 of a magnitude, the latency in s): the singular values of J·diag(range) (one
range of each parameter's bounds: a singular value below `WEAK_DIRECTION` moves the residuals by
less than one model spread over the whole range), and the Gauss–Newton covariance
C = (JᵀJ)⁻¹ of the whitened residuals (each cell's spread: its stated uncertainty and the model
spread), giving 95 % intervals with Student's t on m − n degrees of freedom. The intervals are
conditional on the cells scattering by that spread; the reduced χ² = SSR/(m − n) says how far the
fit is from it, and the cells no parameter in bounds reconciles are listed, not folded in. A parameter is
*not pinned down* when its interval covers more than half its bounds' range or its column of J is
zero (no fitted cell reaches it); a parameter that no fitted cell can reach at all (by the
structure of `CalibrationParameter.affects`: the learning-gain scale without an M3/M4 cell) is
*not identified*, left as configured and reported with the cells that would reach it.

Model selection: with the whitened residuals' spread known (not estimated), −2 ln L = SSR + a
constant the same for every model fitted to the same cells, so the fit reports (`criteria`)

    AIC = SSR + 2k,   AICc = AIC + 2k(k + 1)/(m − k − 1),   BIC = SSR + k·ln m

(k fitted parameters, m fitted cells): of two fits to the same cells, the lower value is the
better model, a difference above ~2 (AIC) or ~6 (BIC) a clear preference. Beside them, per
fitted term, ΔAIC of returning that term alone to its configured value with the others held at
the optimum (`term_tests`): a quick screen that errs in the term's favour (a refit of the others
would recover part of the loss); a term with ΔAIC < 0 does not earn its place even so.
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Callable

import numpy as np
from scipy import optimize, stats

from mlrt_design._validate import fail
from mlrt_design.calibration.parameters import (
    DEFAULT_PARAMETERS,
    get_parameter,
    needed_cells,
    parameter_values,
    reaches,
)
from mlrt_design.calibration.problem import CalibrationProblem
from mlrt_design.calibration.result import CalibrationResult, ParameterEstimate, StartRecord
from mlrt_design.config import Config
from mlrt_design.config.experiments import experiment_names
from mlrt_design.measured.indices import MeasuredIndices
from mlrt_design.sim.controllers import CONTROLLER_NAMES
from mlrt_design.study.seeding import Sample

__all__ = ["calibrate", "information_criteria", "DEFAULT_STARTS", "DEFAULT_SCREEN", "MAX_STARTS"]

#: local searches of the multi-start search, from the best points of the screen
DEFAULT_STARTS = 2
#: scrambled Sobol points of the screen (a power of 2 keeps Sobol's balance), plus the configured values
DEFAULT_SCREEN = 16
MAX_STARTS = 64
#: evaluations of the residuals per start (each a re-simulation of the runs that changed)
MAX_EVALUATIONS = 30
#: forward-difference step in the normalised coordinate (a fraction of the bounds' range)
DIFF_STEP = 0.01


def _check_holdout(holdout) -> tuple[str, ...]:
    names = tuple(holdout or ())
    allowed = set(CONTROLLER_NAMES) | set(experiment_names())
    for name in names:
        if name not in allowed:
            fail(
                "holdout", "controller names (" + ", ".join(CONTROLLER_NAMES) + ") or experiment names", name
            )
    return names


class _Normalised:
    """The problem in u ∈ [0, 1]ⁿ (u = 0 the lower bound, 1 the upper) for `least_squares`."""

    def __init__(self, problem: CalibrationProblem):
        self.problem = problem
        self.low, self.high = problem.bounds

    def to_x(self, u):
        return self.low + np.clip(u, 0.0, 1.0) * (self.high - self.low)

    def to_u(self, x):
        return np.clip((np.asarray(x) - self.low) / (self.high - self.low), 0.0, 1.0)

    def __call__(self, u):
        return self.problem.residuals(self.to_x(u))


def _solve(problem: CalibrationProblem, u0: np.ndarray) -> dict:
    """One start: least_squares from u0; the final point, cost and counts."""
    fun = _Normalised(problem)
    before = problem.evaluations
    res = optimize.least_squares(
        fun,
        np.clip(u0, 0.0, 1.0),
        bounds=(np.zeros(u0.size), np.ones(u0.size)),
        method="trf",
        loss="soft_l1",
        f_scale=1.0,
        diff_step=DIFF_STEP,
        jac_sparsity=problem.sparsity() if u0.size > 1 else None,
        x_scale=1.0,
        xtol=3e-3,
        ftol=1e-3,
        gtol=1e-6,
        max_nfev=MAX_EVALUATIONS,
    )
    return {
        "u": res.x.tolist(),
        "cost": float(res.cost),
        "nfev": int(res.nfev),
        "simulations": problem.evaluations - before,
        "status": int(res.status),
        "message": str(res.message),
    }


def start_task(plan: CalibrationProblem, sample) -> dict:
    """Study task: one start of the multi-start search (the point holds u0 as u0, u1, ...)."""
    u0 = np.array([sample.point[f"u{i}"] for i in range(len(plan.names))])
    row = _solve(plan, u0)
    out = {f"u{i}": v for i, v in enumerate(row.pop("u"))}
    return {**out, **row}


def _soft_l1_cost(problem: CalibrationProblem, u: np.ndarray) -> float:
    """Σ ρ(r²) with least_squares' soft_l1 ρ(z) = 2(√(1 + z) − 1), at the normalised point u."""
    z = _Normalised(problem)(u) ** 2
    return float(np.sum(2.0 * (np.sqrt(1.0 + z) - 1.0)))


def screen_task(plan: CalibrationProblem, sample) -> dict:
    """Study task: the robust cost at one screen point (the point holds u as u0, u1, ...)."""
    u = np.array([sample.point[f"u{i}"] for i in range(len(plan.names))])
    return {"cost": _soft_l1_cost(plan, u)}


def _starts(problem: CalibrationProblem, n: int, seed: int, screen: int, executor=None) -> np.ndarray:
    """The n best of the configured values and `screen` scrambled Sobol points (seeded), by the
    robust cost at each: a coarse global screen, so that the local searches do not all begin on
    a plateau (a magnitude at its lower bound moves no cell, and its gradient there is 0). With an
    executor the screen runs as a study on it."""
    norm = _Normalised(problem)
    configured = norm.to_u(problem.search_vector(parameter_values(problem.config, problem.names)))
    candidates = np.vstack(
        [configured, stats.qmc.Sobol(d=len(problem.names), scramble=True, seed=seed).random(screen)]
    )
    if n >= len(candidates):
        return candidates
    if executor is None:
        costs = [_soft_l1_cost(problem, u) for u in candidates]
    else:
        costs = [
            row["cost"] for row in _as_study(problem, screen_task, candidates, seed, executor, None, "screen")
        ]
    return candidates[np.argsort(costs, kind="stable")[:n]]


def _jacobian(problem: CalibrationProblem, x: np.ndarray) -> np.ndarray:
    """Forward-difference Jacobian of the whitened residuals in the search coordinates at x."""
    low, high = problem.bounds
    r0 = problem.residuals(x)
    jac = np.zeros((r0.size, x.size))
    for j in range(x.size):
        step = DIFF_STEP * (high[j] - low[j])
        if x[j] + step > high[j]:
            step = -step
        xj = x.copy()
        xj[j] += step
        jac[:, j] = (problem.residuals(xj) - r0) / step
    return jac


def _estimates(problem: CalibrationProblem, x: np.ndarray, jac: np.ndarray, r: np.ndarray):
    low, high = problem.bounds
    m, n = jac.shape
    dof = m - n
    ssr = float(r @ r)
    # intervals on the whitening's own spread (covariance (JᵀJ)⁻¹, s² = 1): how far a parameter can
    # move before the cells it reaches move by more than their spread; the misfit of cells no
    # parameter reaches is reported apart (reduced χ² = SSR / dof), not folded in
    quantile = float(stats.t.ppf(0.975, dof)) if dof > 0 else 1.96
    reached = np.linalg.norm(jac, axis=0) > 1e-12
    cov = np.full((n, n), np.inf)
    if reached.any():
        sub = jac[:, reached]
        idx = np.flatnonzero(reached)
        # columns scaled to unit norm first: pinv's cut-off is relative to the largest singular
        # value, and a parameter that barely moves any cell (a tiny column, not a collinear one)
        # would otherwise have its direction cut and come out with zero variance, "pinned down"
        norms = np.linalg.norm(sub, axis=0)
        scaled = np.linalg.pinv((sub / norms).T @ (sub / norms), rcond=1e-12)
        cov[np.ix_(idx, idx)] = scaled / np.outer(norms, norms)
    _, singular, vt = np.linalg.svd(jac * (high - low)[None, :], full_matrices=False)
    out = []
    for j, p in enumerate(problem.parameters):
        sd = math.sqrt(cov[j, j]) if np.isfinite(cov[j, j]) and cov[j, j] >= 0 else math.inf
        half = quantile * sd
        lo_x, hi_x = max(x[j] - half, low[j]), min(x[j] + half, high[j])
        # pinned down: an interval no wider than half the bounds' range
        pinned = reached[j] and math.isfinite(half) and 2 * half <= 0.5 * (high[j] - low[j])
        at = (
            "lower"
            if x[j] <= low[j] + 1e-3 * (high[j] - low[j])
            else ("upper" if x[j] >= high[j] - 1e-3 * (high[j] - low[j]) else "")
        )
        out.append(
            ParameterEstimate(
                name=p.name,
                key=p.key,
                unit=p.unit,
                side=p.side,
                value=p.from_search(x[j]),
                low=p.from_search(lo_x) if math.isfinite(half) else p.low,
                high=p.from_search(hi_x) if math.isfinite(half) else p.high,
                bound_low=p.low,
                bound_high=p.high,
                pinned=bool(pinned),
                reached=bool(reached[j]),
                at_bound=at,
                reason=p.reason,
                display=p.display,
            )
        )
    directions = [
        {p.name: float(vt[k, j]) for j, p in enumerate(problem.parameters)} for k in range(vt.shape[0])
    ]
    return out, singular, directions, (ssr / dof if dof > 0 else math.nan), dof


def information_criteria(ssr: float, m: int, k: int) -> dict[str, float]:
    """AIC, AICc and BIC of a fit with k parameters to m whitened residuals of sum of squares
    `ssr` (module docstring; AICc is inf when m ≤ k + 1), with χ² = ssr, m and k."""
    aic = ssr + 2.0 * k
    aicc = aic + 2.0 * k * (k + 1) / (m - k - 1) if m - k - 1 > 0 else math.inf
    return {"chi2": ssr, "cells": m, "parameters": k, "aic": aic, "aicc": aicc, "bic": ssr + k * math.log(m)}


def _term_tests(problem: CalibrationProblem, x: np.ndarray, r: np.ndarray) -> list[dict]:
    """Per fitted parameter: ΔSSR and ΔAIC = ΔSSR − 2 of setting it alone back to its configured
    value, the others held at x (module docstring)."""
    configured = problem.search_vector(parameter_values(problem.config, problem.names))
    ssr = float(r @ r)
    out = []
    for j, p in enumerate(problem.parameters):
        xj = x.copy()
        xj[j] = configured[j]
        if abs(xj[j] - x[j]) <= 1e-12:
            delta = 0.0
        else:
            rj = problem.residuals(xj)
            delta = float(rj @ rj) - ssr
        out.append(
            {
                "name": p.name,
                "configured": float(p.from_search(configured[j])),
                "delta_chi2": delta,
                "delta_aic": delta - 2.0,
                "earns_its_place": delta - 2.0 > 0.0,
            }
        )
    return out


def _identifiability(problem: CalibrationProblem, requested, estimates) -> list[dict]:
    """Per requested parameter: pinned down / not pinned down / not identified, with the fitted
    cells that reach it (or, when none does, the cells that would)."""
    by_name = {e.name: e for e in estimates}
    out = []
    for name in requested:
        p = get_parameter(name)
        cells = sorted(
            {
                f"{c.controller} {c.scenario}"
                for c in problem.fitted
                if reaches(p, (c.controller, c.scenario), tuple(requested), problem.config)
            }
        )
        e = by_name.get(name)
        if e is None or not e.reached:
            status = "not identified"
            note = "no fitted cell reaches it; left as configured; it needs " + needed_cells(
                p, tuple(requested), problem.config
            )
        else:
            status = "pinned down" if e.pinned else "not pinned down"
            note = ""
        out.append({"name": name, "key": p.key, "status": status, "reached_by": cells, "note": note})
    return out


def calibrate(
    config: Config,
    measured: MeasuredIndices,
    *,
    parameters: tuple[str, ...] | None = None,
    holdout: tuple[str, ...] = (),
    starts: int = DEFAULT_STARTS,
    screen: int = DEFAULT_SCREEN,
    executor=None,
    progress: Callable[[int, int, str], None] | None = None,
) -> CalibrationResult:
    """Identify the simulated table's parameters (and the data set's controller assumptions) from
    measured indices.

    Parameters
    ----------
    config : Config
        The configuration whose `[simulation]` table is calibrated; its controller is the one the
        data set is reproduced with (plus `config.dataset`'s assumptions).
    measured : MeasuredIndices
        The measured cells (`measured.read_indices`, `measured.publication_measurements`); only
        these are simulated and fitted.
    parameters : tuple of str, optional
        Names from `calibration.PARAMETER_NAMES`; default all of them.
    holdout : tuple of str
        Controller names (M1–M4) or experiment names whose cells are left out of the fit and
        only predicted.
    starts : int
        Local searches of the multi-start search, 1 to `MAX_STARTS`: from the best of the configured
        values and `screen` Sobol points of the bounds.
    screen : int
        Sobol points of the coarse screen, 0 to `MAX_STARTS` (at least `starts` are drawn).
    executor : study.Executor, optional
        Runs the screen and the starts as studies (one point per sample); default this process.
    progress : callable, optional
        ``progress(done, total, label)`` after each start.

    Returns
    -------
    CalibrationResult
        The estimates with their intervals, the identifiability, the residual tables before and
        after, the starts, and `to_toml` for the calibrated configuration.

    Raises
    ------
    MlrtInputError
        Unknown parameter or holdout names, `starts` out of range, or no cell left to fit.

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, Sensors 22 (2022) 4270, Sect. 4 and Tables 1–4 (the indices).
    """
    names = tuple(dict.fromkeys(parameters if parameters is not None else DEFAULT_PARAMETERS))
    if not names:
        fail("parameters", "at least one name", parameters)
    for name in names:
        get_parameter(name)
    if isinstance(starts, bool) or not isinstance(starts, int) or not 1 <= starts <= MAX_STARTS:
        fail("starts", f"an integer from 1 to {MAX_STARTS}", starts)
    if isinstance(screen, bool) or not isinstance(screen, int) or not 0 <= screen <= MAX_STARTS:
        fail("screen", f"an integer from 0 to {MAX_STARTS}", screen)
    holdout = _check_holdout(holdout)
    requested = names
    problem = CalibrationProblem(config, measured, names, holdout)
    if not problem.fitted:
        fail("holdout", "leaving at least one measured cell to fit", ",".join(holdout))
    unreached = [
        p.name for p in problem.parameters if not problem.sparsity()[:, problem.names.index(p.name)].any()
    ]
    if unreached:
        # a parameter no fitted cell depends on stays as configured and is reported as such
        names = tuple(n for n in names if n not in unreached)
        if not names:
            fail("parameters", "at least one that a fitted cell depends on", ",".join(unreached))
        problem = CalibrationProblem(config, measured, names, holdout)

    if executor is None:
        u0s = _starts(problem, starts, config.simulation.seed, max(screen, starts))
        records = []
        for i, u0 in enumerate(u0s):
            row = start_task(
                problem, Sample(i, config.simulation.seed, {f"u{k}": float(v) for k, v in enumerate(u0)})
            )
            records.append(_record(problem, i, row))
            if progress is not None:
                progress(i + 1, len(u0s), f"start {i + 1}/{len(u0s)}: cost {row['cost']:.3g}")
    else:
        # one open executor for both studies: the starts run on the workers that ran the screen,
        # with the loops they built for it
        with executor:
            u0s = _starts(problem, starts, config.simulation.seed, max(screen, starts), executor)
            rows = _as_study(problem, start_task, u0s, config.simulation.seed, executor, progress, "starts")
        records = [_record(problem, int(row["index"]), row) for row in rows]
    # simulations run elsewhere: the starts' on the executor, and the screen's (one per point) there
    elsewhere = (
        0
        if executor is None
        else sum(r.simulations for r in records)
        + (1 + max(screen, starts) if starts < 1 + max(screen, starts) else 0)
    )

    best = min(records, key=lambda r: r.cost)
    x = np.array(best.x)
    values = problem.values(x)
    r = problem.residuals(x)
    jac = _jacobian(problem, x)
    estimates, singular, directions, s2, dof = _estimates(problem, x, jac, r)
    criteria = information_criteria(float(r @ r), int(r.size), len(names))
    terms = _term_tests(problem, x, r)
    identifiability = _identifiability(problem, requested, estimates)
    configured = parameter_values(config, names)
    return CalibrationResult.build(
        config=config,
        measured=measured,
        problem=problem,
        values=values,
        configured=configured,
        estimates=tuple(estimates),
        singular_values=tuple(float(s) for s in singular),
        directions=tuple(directions),
        residual_variance=s2,
        dof=dof,
        starts=tuple(records),
        unreached=tuple(unreached),
        simulations_elsewhere=elsewhere,
        criteria=criteria,
        terms=tuple(terms),
        identifiability=tuple(identifiability),
    )


def _as_study(problem, task, points_u, seed, executor, progress, kind: str) -> list[dict]:
    """Rows of `task` over the normalised points `points_u`, run as a study on `executor`, in order."""
    from mlrt_design.study import Study, run_study

    points = [{f"u{i}": float(v) for i, v in enumerate(u)} for u in points_u]
    study = Study(
        task=task,
        plan=problem,
        points=points,
        seed=seed,
        chunk_size=1,
        definition={"config": problem.config.digest(), "parameters": list(problem.names), "kind": kind},
        plan_digest=problem.config.digest() + ",".join(problem.names) + ",".join(problem.holdout),
    )
    with tempfile.TemporaryDirectory(prefix=f"mlrt-calibrate-{kind}-") as folder:
        result = run_study(study, folder, executor=executor, progress=progress)
        rows = result.table().to_pylist()
    return sorted(rows, key=lambda r: r["index"])


def _record(problem: CalibrationProblem, index: int, row: dict) -> StartRecord:
    """The StartRecord of one `start_task` row (its end point back in the search coordinates)."""
    u = np.array([row[f"u{k}"] for k in range(len(problem.names))])
    return StartRecord(
        index,
        tuple(_Normalised(problem).to_x(u)),
        float(row["cost"]),
        int(row["nfev"]),
        int(row["simulations"]),
        str(row["message"]),
    )
