"""Monte-Carlo tolerance analysis: the yield of built tables under the nominal design.

The controller is designed once on the nominal configuration. Each sample is one built table
(`table.draw_table`: its own magnet and coil errors, mass properties, air-gap offset, sensor
noise and latency, from ``config.tolerances``) and evaluates the design conditions on it
(`conditions.design_conditions`) and, optionally, simulated experiments of chosen controllers
(e_RMS and e_M with that table's Γ_true and mass properties). The study engine
(`mlrt_design.study`) runs the samples in chunks on any executor with identical rows, and
writes one row per sample (``index``, ``tol.*``, ``m.*``, ``pass.*``, ``passed``) and a
summary.json: the yield with its confidence interval, quantiles, worst samples and a
rank-correlation sensitivity ranking per failing check.

Poses. Γ_true is evaluated at a reduced set of the working range's poses (`study_poses`): the
nominal levitation pose, and the poses where the nominal Γ is worst conditioned or weakest
(largest κ, smallest σ_min) over `magnetics.conditioning.working_range_poses`. Errors of a few
per cent move κ by a few per cent, not its worst pose far, so these poses carry the extremes.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mlrt_design import _validate as v
from mlrt_design.config import Config
from mlrt_design.robustness.conditions import NominalModel, design_conditions
from mlrt_design.robustness.table import TableSample, draw_table, true_gamma_at

__all__ = [
    "MonteCarloPlan",
    "MonteCarloResult",
    "montecarlo_study",
    "montecarlo_task",
    "nominal_model",
    "resume_montecarlo",
    "run_montecarlo",
    "summarize_montecarlo",
    "study_poses",
]

#: poses kept from the working range besides the nominal one: the worst κ and the weakest σ_min
N_WORST_POSES = 8


def study_poses(config: Config, gamma_model: np.ndarray | None = None) -> np.ndarray:
    """The measured poses (N, 6) [m, rad] a sample evaluates Γ at (module docstring).

    Parameters
    ----------
    config : Config
        The nominal configuration.
    gamma_model : ndarray, optional
        Γ_model at `working_range_poses(config)`; when omitted, the quadrature model's at those
        poses as the design check has them (`magnetics.tables.quadrature_gamma`: shipped for the
        default geometry, else compiled once and cached on disk).
    """
    from mlrt_design.magnetics.conditioning import torque_radius, working_range_poses, wrench_scaling
    from mlrt_design.magnetics.tables import quadrature_gamma

    grid = working_range_poses(config)
    g = quadrature_gamma(config, grid) if gamma_model is None else gamma_model
    sv = np.linalg.svd(wrench_scaling(torque_radius(config)) @ g, compute_uv=False)
    kappa, weakest = sv[:, 0] / sv[:, -1], sv[:, -1]
    nominal = np.array([0.0, 0.0, config.working_range.nominal_gap, 0.0, 0.0, 0.0])
    chosen = [
        *np.argsort(-kappa, kind="stable")[:N_WORST_POSES],
        *np.argsort(weakest, kind="stable")[:N_WORST_POSES],
    ]
    rest = np.unique(grid[chosen], axis=0)
    rest = rest[~np.all(np.isclose(rest, nominal, atol=1e-15), axis=1)]
    return np.vstack([nominal, rest])


def nominal_model(config: Config, *, fast: bool = True) -> NominalModel:
    """Γ_model and its pseudoinverse at `study_poses(config)`, with the nominal configuration.

    fast: also the `magnetics.perturbation.GammaBasis` at those poses (built once per geometry,
    disk-cached), so that a sample's Γ_true costs a contraction instead of a field fit.
    """
    from mlrt_design.magnetics import wrench_matrix_function
    from mlrt_design.magnetics.conditioning import evaluate_gamma, torque_radius
    from mlrt_design.magnetics.perturbation import gamma_basis

    poses = study_poses(config)
    gm = evaluate_gamma(wrench_matrix_function(config), poses)
    basis = gamma_basis(config, poses) if fast else None
    start = None
    if fast:
        from mlrt_design.design import closed_loop, loop_parts, markov_parameters
        from mlrt_design.design.ilc import trial_lengths
        from mlrt_design.robustness.conditions import lifted_norm_from

        # every axis's nominal loop is the same dimensionless loop (gains ∝ θ): one vector per length
        lengths = sorted(set(trial_lengths(config).values()))
        h = markov_parameters(closed_loop(loop_parts(config, "z", sampled=True)), lengths[-1])
        start = {n: lifted_norm_from(config, h[:n])[1] for n in lengths}
    return NominalModel(config, poses, gm, np.linalg.pinv(gm), float(torque_radius(config)), basis, start)


@dataclass(frozen=True)
class MonteCarloPlan:
    """What every sample shares: the nominal model and the experiments to run."""

    model: NominalModel
    experiments: tuple[str, ...] = ()
    controllers: tuple[str, ...] = ("M4",)
    lifted: bool = True
    fast_experiments: bool = True
    """the experiments' Γ_true tables by `_sample_table` (the configuration's table structure,
    `magnetics.parametric`); False: `_exact_table` (the reference: adaptive tables of the
    quadrature Γ of the sample's own field model, ~10× slower)"""

    def digest(self) -> str:
        """Fingerprint: the configuration's digest, the poses and the experiments."""
        h = hashlib.sha256(self.model.config.digest().encode())
        h.update(np.ascontiguousarray(self.model.poses).tobytes())
        h.update(b"fast" if self.model.basis is not None else b"exact")
        h.update(repr((self.experiments, self.controllers, self.lifted)).encode())
        if self.experiments and self.fast_experiments:
            h.update(b"sample-tables")
        return h.hexdigest()


def _vm_gamma(fn):
    """`fn` behind a CasADi Callback: the simulation's tables then evaluate it in the virtual
    machine instead of compiling it to C — ~20 s of compilation per table, for ~100 evaluations
    of ~10 ms (CasADi warns once that the Callback cannot be code-generated)."""
    import casadi as ca

    class _Gamma(ca.Callback):
        def __init__(self):
            ca.Callback.__init__(self)
            self.construct("true_gamma_vm", {})

        def get_n_in(self):
            return 1

        def get_n_out(self):
            return 1

        def get_sparsity_in(self, i):
            return ca.Sparsity.dense(6, 1)

        def get_sparsity_out(self, i):
            return ca.Sparsity.dense(6, 8)

        def eval(self, arg):
            return [fn(arg[0])]

    return _Gamma()


def _exact_table(config: Config, sample: TableSample):
    """(table, callback): the reference simulated table of `sample`, Γ_true the quadrature Γ of
    its own field model (`wrench_matrix_function`) evaluated in the VM by the adaptive tables of
    `sim`; hold the callback while the table is used (CasADi does not keep it alive)."""
    import casadi as ca

    from mlrt_design.magnetics import wrench, wrench_matrix_function
    from mlrt_design.sim.truth import SimulatedTable

    true_fn = wrench.wrench_matrix_function.__wrapped__(config, sample.imperfections)
    callback = _vm_gamma(true_fn)
    pose = ca.MX.sym("pose", 6)
    # the true table at the measured pose sits gap_offset higher (the sensors' zero)
    offset = ca.DM([0.0, 0.0, sample.gap_offset, 0.0, 0.0, 0.0])
    shifted = ca.Function("wrench_matrix", [pose], [callback(pose + offset)], ["pose"], ["gamma"])
    mass, inertia = sample.true_mass(config)
    return SimulatedTable(mass, inertia, wrench_matrix_function(config), shifted, None), callback


def _sample_table(config: Config, sample: TableSample):
    """The simulated table of `sample` with its force-map tables at the configuration's structure
    (`sim.sample_tables`), Γ_true from `magnetics.parametric` (the reference's Γ to rounding),
    seen ``gap_offset`` higher than measured."""
    from mlrt_design.magnetics import wrench_matrix_function
    from mlrt_design.magnetics.parametric import gamma_at_poses, table_parameters
    from mlrt_design.sim.sample_tables import SampleForceMaps
    from mlrt_design.sim.truth import SimulatedTable

    parameters = table_parameters(config, sample.imperfections)
    offset = np.array([0.0, 0.0, sample.gap_offset, 0.0, 0.0, 0.0])

    def gamma_at(poses):
        return gamma_at_poses(config, parameters, np.atleast_2d(poses) + offset)

    true_gamma = _vm_gamma(lambda pose: gamma_at(np.asarray(pose, dtype=float).reshape(1, 6))[0])
    mass, inertia = sample.true_mass(config)
    return SimulatedTable(
        mass, inertia, wrench_matrix_function(config), true_gamma, None, SampleForceMaps(gamma_at)
    )


def _experiments(plan: MonteCarloPlan, sample: TableSample) -> dict[str, Any]:
    """e_RMS and e_M [m or rad] of each controller on each experiment, on this table.

    The simulated table: Γ_true of this ring, turns and coil offsets (its own field model, the
    quadrature Γ), seen ``gap_offset`` higher than measured; this table's mass properties; the
    sensor noise times ``noise_factor``. The controller is the nominal one (built from the
    nominal configuration). Not modelled here: the latency (the simulation's delay is whole
    samples, actuation.computation_delay_samples). The force-map tables: `_sample_table`
    (``plan.fast_experiments``) or `_exact_table`.
    """
    from mlrt_design.sim import build_plan, run_plan

    config = plan.model.config
    noise = config.simulation.noise
    run_config = config.replace(
        simulation={
            "noise": {
                "position": noise.position * sample.noise_factor,
                "angle": noise.angle * sample.noise_factor,
            }
        }
    )
    table, _held = (
        (_sample_table(config, sample), None) if plan.fast_experiments else _exact_table(config, sample)
    )
    row: dict[str, Any] = {}
    for controller in plan.controllers:
        for scenario in plan.experiments:
            result = run_plan(
                build_plan(run_config, controller, scenario, table=table), raise_on_divergence=False
            )
            key = f"{controller}.{scenario}"
            row[f"m.{key}.e_rms"] = None if result.e_rms is None else float(result.e_rms)
            row[f"m.{key}.e_max"] = None if result.e_max is None else float(result.e_max)
            row[f"pass.{key}.converged"] = not result.diverged
    if not plan.fast_experiments:
        from mlrt_design.magnetics import field

        field.field_model.cache_clear()  # the sample's field model (`_exact_table`)
    return row


def montecarlo_task(plan: MonteCarloPlan, sample) -> dict[str, Any]:
    """One sample: draw the table, evaluate the design conditions (and experiments) on it."""
    model = plan.model
    table = draw_table(model.config, sample.rng)
    gamma_true = true_gamma_at(model.config, table, model.poses, basis=model.basis)
    row: dict[str, Any] = {
        **table.values(),
        **design_conditions(model, table, gamma_true, lifted=plan.lifted),
    }
    if plan.experiments:
        row.update(_experiments(plan, table))
    row["passed"] = all(bool(v_) for k, v_ in row.items() if k.startswith("pass."))
    return row


def _margins(checks: Sequence[str]) -> dict[str, str]:
    """Each check's metric column, for the sensitivity ranking (a margin carries more than pass/fail)."""
    out = {}
    for name in checks:
        body = name[len("pass.") :]
        axis, _, rest = body.partition(".")
        metric = {
            "pid.sampled.phase_margin": "pid_pm",
            "pid.sampled_stable": "pid_pole",
            "dob.sampled_stable": "dob_pole",
            "ilc.sampled.convergence_norm": "ilc_norm",
            "ilc.sampled_with_dob.convergence_norm": "ilc_norm_dob",
            "ilc.lifted_norm": "ilc_lifted",
            "gain_error": "theta_scale",
        }.get(rest)
        if metric:
            out[name] = f"m.{axis}.{metric}"
        elif body == "wrench_map.condition_number":
            out[name] = "m.wrench_map.condition_number"
        elif body == "levitation_current":
            out[name] = "m.levitation_current"
    return out


#: metrics where a high value is bad (norms, poles, currents, errors); the others (margins) low
_HIGH_IS_WORSE = (
    "pole",
    "ilc_norm",
    "condition_number",
    "current",
    "gain_error",
    "coupling",
    "e_rms",
    "e_max",
)


@dataclass(frozen=True)
class MonteCarloResult:
    """A finished Monte-Carlo study: its folder, summary and rows (read from the folder)."""

    out: Path
    summary: dict[str, Any]
    limits: dict[str, dict[str, Any]]

    def table(self, columns=None):
        """Every row as a pyarrow Table, sorted by index."""
        from mlrt_design.study import StudyStore

        return StudyStore(self.out).read_table(columns)

    def column_names(self) -> list[str]:
        """Names of the study's columns (from the stored rows' schema)."""
        from mlrt_design.study import StudyStore

        return StudyStore(self.out).column_names()

    def to_pandas(self, columns=None):
        """Every row as a pandas DataFrame indexed by sample index."""
        from mlrt_design.study import StudyStore

        return StudyStore(self.out).to_pandas(columns)

    @property
    def yield_fraction(self) -> float:
        return float(self.summary["yield"]["fraction"])

    def plot_distributions(self, metrics=None, fig=None):
        """Histograms of the metrics with their limits drawn (a Figure)."""
        from mlrt_design.plotting.montecarlo import plot_distributions

        return plot_distributions(self, metrics=metrics, fig=fig)

    def plot_sensitivity(self, fig=None):
        """The sensitivity ranking of each failing check (a Figure)."""
        from mlrt_design.plotting.montecarlo import plot_sensitivity

        return plot_sensitivity(self, fig=fig)

    def _repr_html_(self) -> str:
        y = self.summary["yield"]
        rows = "".join(
            f"<tr><td>{k}</td><td>{c['passed']}/{self.summary['samples']}</td></tr>"
            for k, c in self.summary["checks"].items()
            if c["passed"] < self.summary["samples"]
        )
        return (
            f"<p>Monte Carlo, {self.summary['samples']} built tables: yield {y['fraction']:.3f} "
            f"({y['confidence']:.0%} CI {y['low']:.3f}–{y['high']:.3f})</p>"
            f"<table><thead><tr><th>failing check</th><th>passed</th></tr></thead><tbody>{rows}</tbody></table>"
        )


def _limits(config: Config) -> dict[str, dict[str, Any]]:
    """Metric-suffix → limit and sense, for figures and the summary."""
    c = config.checks
    return {
        "pid_pm": {"limit": c.sampled_phase_margin_min_deg, "sense": ">=", "unit": "deg"},
        "pid_pole": {"limit": 1.0, "sense": "<", "unit": "-"},
        "dob_pole": {"limit": 1.0, "sense": "<", "unit": "-"},
        "ilc_norm": {"limit": c.ilc_norm_max, "sense": "<", "unit": "-"},
        "ilc_norm_dob": {"limit": c.ilc_norm_max, "sense": "<", "unit": "-"},
        "ilc_lifted": {"limit": c.ilc_norm_max, "sense": "<", "unit": "-"},
        "theta_scale": {
            "limit": [1 - config.ilc.plant_range, 1 + config.ilc.plant_range],
            "sense": "in",
            "unit": "-",
        },
        "condition_number": {"limit": c.condition_number_max, "sense": "<", "unit": "-"},
        "levitation_current": {"limit": config.actuation.current_limit, "sense": "<=", "unit": "A"},
    }


def montecarlo_study(
    config: Config,
    n: int,
    *,
    experiments: Sequence[str] = (),
    controllers: Sequence[str] = ("M4",),
    seed: int | None = None,
    chunk_size: int | None = None,
    lifted: bool = True,
):
    """The `study.Study` of a Monte-Carlo run (arguments as `run_montecarlo`), not yet run."""
    from mlrt_design.config.controllers import check_runs
    from mlrt_design.study import Study

    if not isinstance(config, Config):
        v.fail("config", "a mlrt_design.config.Config", type(config).__name__)
    v.positive_int("n", n)
    check_runs(experiments, controllers)
    seed = config.simulation.seed if seed is None else seed
    plan = MonteCarloPlan(nominal_model(config), tuple(experiments), tuple(controllers), bool(lifted))
    definition = {
        "kind": "montecarlo",
        "config": _json(config.to_dict()),
        "experiments": list(experiments),
        "controllers": list(controllers),
        "lifted": bool(lifted),
    }
    return Study(montecarlo_task, plan, n=n, seed=seed, chunk_size=chunk_size, definition=definition)


def summarize_montecarlo(out: str | Path, config: Config, *, executor_name: str = "") -> MonteCarloResult:
    """Summarise the rows in `out` (`study.summarize`) and write summary.json atomically.

    Adds to the engine's summary: ``limits`` (metric suffix → limit, sense, unit) and
    ``sensitivity_metrics`` (the ranking against the metrics of the conditions nearest their
    limits: the levitation current, Γ's condition number, every axis's plant-gain error).
    """
    from mlrt_design.study import StudyStore, sensitivity, summarize, write_summary

    store = StudyStore(out).summary_rows()
    manifest = store.read_manifest() or {}
    columns = store.column_names()
    checks = [c for c in columns if c.startswith("pass.")]
    metrics = [c for c in columns if c.startswith("m.") and not c.endswith(".rank")]
    inputs = [c for c in columns if c.startswith("tol.")]
    worse_low = {m: not any(s in m for s in _HIGH_IS_WORSE) for m in metrics}
    summary = summarize(
        store,
        checks=checks,
        metrics=metrics,
        inputs=inputs,
        margins=_margins(checks),
        lower_is_worse=worse_low,
    )
    watched = [c for c in ("m.levitation_current", "m.wrench_map.condition_number") if c in columns]
    watched += [c for c in columns if c.endswith(".theta_scale")]
    summary["sensitivity_metrics"] = sensitivity(store, inputs, watched) if inputs and watched else {}
    limits = _limits(config)
    summary["limits"] = limits
    summary["study"] = {
        "seed": manifest.get("seed"),
        "size": manifest.get("size"),
        "executor": executor_name,
        "tolerances": config.to_dict().get("tolerances", {}),
    }
    write_summary(store, summary)
    return MonteCarloResult(Path(store.root), summary, limits)


def run_montecarlo(
    config: Config,
    n: int,
    *,
    out: str | Path,
    experiments: Sequence[str] = (),
    controllers: Sequence[str] = ("M4",),
    seed: int | None = None,
    chunk_size: int | None = None,
    lifted: bool = True,
    executor=None,
    progress=None,
    resume: bool = False,
) -> MonteCarloResult:
    """Run a Monte-Carlo study of `n` built tables of `config` into `out`.

    Parameters
    ----------
    config : Config
        The nominal configuration: the controller is designed from it; ``config.tolerances``
        gives the spreads of the tables.
    n : int
        Number of samples.
    out : path
        The study folder (Parquet rows per chunk, study.json, summary.json).
    experiments : sequence of str
        Simulated experiments per sample (names of `sim.SCENARIO_NAMES`); none by default.
    controllers : sequence of str
        Controllers of the experiments (M1–M4).
    seed : int, optional
        Seed of the samples' streams; default ``config.simulation.seed``.
    chunk_size : int, optional
        Samples per chunk (`study.default_chunk_size`).
    lifted : bool
        Evaluate the lifted ILC norm per axis (about 0.1 s per axis and sample).
    executor : Executor, optional
        Where the chunks run (`study.make_executor`); default this process.
    progress : callable, optional
        ``progress(done, total, label)``.
    resume : bool
        Finish a study already in `out`.

    Returns
    -------
    MonteCarloResult
    """
    from mlrt_design.study import run_study

    study = montecarlo_study(
        config,
        n,
        experiments=experiments,
        controllers=controllers,
        seed=seed,
        chunk_size=chunk_size,
        lifted=lifted,
    )
    result = run_study(study, out, executor=executor, progress=progress, resume=resume)
    return summarize_montecarlo(result.out, config, executor_name=result.executor)


def resume_montecarlo(out: str | Path, *, executor=None, progress=None) -> MonteCarloResult:
    """Finish the Monte-Carlo study in `out`, rebuilt from its study.json, without recomputing its chunks."""
    from mlrt_design.errors import MlrtInputError
    from mlrt_design.study import StudyStore, run_study

    manifest = StudyStore(out).read_manifest()
    definition = (manifest or {}).get("definition") or {}
    if definition.get("kind") != "montecarlo":
        raise MlrtInputError(
            f"`--resume` must be a Monte-Carlo study folder (with study.json); got {str(out)!r}"
        )
    config = Config.from_dict(definition["config"])
    study = montecarlo_study(
        config,
        int(manifest["size"]),
        experiments=definition.get("experiments", ()),
        controllers=definition.get("controllers", ("M4",)),
        seed=int(manifest["seed"]),
        chunk_size=int(manifest["chunk_size"]),
        lifted=bool(definition.get("lifted", True)),
    )
    result = run_study(study, out, executor=executor, progress=progress, resume=True)
    return summarize_montecarlo(result.out, config, executor_name=result.executor)


def _json(value):
    """Config dicts may hold inf/NaN-free floats only; tuples become lists."""
    if isinstance(value, dict):
        return {k: _json(x) for k, x in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json(x) for x in value]
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return value
