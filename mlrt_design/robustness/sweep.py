"""Parameter sweeps: the design conditions (and optionally experiments) over a grid of keys.

Each point of the grid (`axes`) is the configuration with the point's keys set; the controller
is designed for that configuration and every design condition of `design.run_checks` is
evaluated (the ``mlrt-design check`` gate: margins, sampled stability with the observer, the ILC
norms of Theorem 1, Γ's rank and conditioning). With `experiments`, the chosen controllers also
run the chosen experiments on the point's simulated table, giving e_RMS and e_M.

A sweep is a study (`mlrt_design.study`) over a list of points: it runs in chunks on the local
pool or a Dask cluster, appends one Parquet file per finished chunk to ``out/rows``, resumes,
and gives the same table whatever the workers (a point draws nothing at random; the simulated
table's imperfections come from ``simulation.seed`` of the point's configuration).

Row columns: ``index``; ``set.<key>`` the swept values; ``m.<check>`` each check's value;
``margin.<check>`` its margin relative to the limit (dimensionless, negative fails; `relative_margin`);
``pass.<check>``; ``m.min_margin`` and ``binding`` (the smallest relative margin over the checks
with a continuous value — Γ's rank is a count — and its check); ``error`` (why no design could
be made at the point — a target no PID meets — else ""; every check of such a point fails);
with experiments ``m.<controller>.<experiment>.e_rms`` / ``.e_max`` [m or rad] and
``pass.<controller>.<experiment>.converged`` (the run did not diverge; the Monte Carlo's name);
``passed`` (every check).
"""

from __future__ import annotations

import html
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mlrt_design._validate import fail, one_of
from mlrt_design.config import Config
from mlrt_design.errors import MlrtInputError
from mlrt_design.robustness.axes import _plain, point_config, validate_grid
from mlrt_design.study import Study, run_study
from mlrt_design.study.store import StudyStore
from mlrt_design.study.summary import summarize, write_summary

__all__ = [
    "SweepPlan",
    "SweepResult",
    "check_row",
    "relative_margin",
    "resume_sweep",
    "run_sweep",
    "sweep_point",
]

#: the study task's name in study.json; a sweep folder is recognised by it
KIND = "sweep"


def relative_margin(value: Any, limit: Any, sense: str) -> float:
    """How far `value` is inside its limit, relative to the limit (dimensionless).

    Positive inside, negative outside, 0 on the limit (which passes a closed limit, ``<=``,
    ``>=``, ``in``, and fails a strict one).

    ``"<"``/``"<="``: (limit − value)/|limit|; ``">"``/``">="``: (value − limit)/|limit|;
    ``"in"`` [low, high]: the distance to the nearer end over the half width. NaN when the value
    is missing (None or not finite), so a missing value never counts as a margin.
    """
    if value is None:
        return math.nan
    value = float(value)
    if not math.isfinite(value):
        return math.nan
    if sense == "in":
        low, high = float(limit[0]), float(limit[1])
        return min(value - low, high - value) / (0.5 * (high - low))
    limit = float(limit)
    scale = abs(limit) or 1.0
    return (limit - value) / scale if sense in ("<", "<=") else (value - limit) / scale


def check_row(report) -> dict[str, Any]:
    """Every design condition of a `CheckReport` as flat row columns (see the module docstring).

    The one place that turns the design gate into a sweep's columns; a check added to
    `run_checks` (another ILC law's norm, say) becomes columns here without a change.
    """
    row: dict[str, Any] = {}
    worst, binding = math.inf, ""
    for c in report.checks:
        value = math.nan if c.value is None else float(c.value)
        margin = relative_margin(c.value, c.limit, c.sense)
        row[f"m.{c.name}"] = value
        row[f"margin.{c.name}"] = margin
        row[f"pass.{c.name}"] = bool(c.passed)
        # an integer value (Γ's rank) is a count at its bound, not a distance to it
        counted = not isinstance(c.value, int) or isinstance(c.value, bool)
        if counted and not math.isnan(margin) and margin < worst:
            worst, binding = margin, c.name
    row["m.min_margin"] = worst if math.isfinite(worst) else math.nan
    row["binding"] = binding
    return row


@dataclass(frozen=True)
class SweepPlan:
    """What every point shares: the base configuration and the experiments to run.

    experiments: (controller, experiment) pairs, e.g. ``(("M4", "track1-complex"),)``.
    """

    config: Config
    experiments: tuple[tuple[str, str], ...] = ()
    checks: tuple[str, ...] = ()
    """names of the gate's checks (of the base configuration): the columns of a point whose
    design cannot be made"""

    def digest(self) -> str:
        runs = ";".join(f"{c}/{s}" for c, s in self.experiments)
        return f"{self.config.digest()}|{runs}|{','.join(self.checks)}"


def _undesignable_row(checks: Sequence[str], reason: str) -> dict[str, Any]:
    """The row of a point the design cannot be made for: every check failed, no value."""
    row: dict[str, Any] = {}
    for name in checks:
        row[f"m.{name}"] = math.nan
        row[f"margin.{name}"] = math.nan
        row[f"pass.{name}"] = False
    row["m.min_margin"] = math.nan
    row["binding"] = "design"
    row["error"] = reason
    return row


def sweep_point(plan: SweepPlan, sample) -> dict[str, Any]:
    """The study task: one grid point's row (design conditions, then experiments)."""
    from mlrt_design.design import run_checks

    config = point_config(plan.config, sample.point)
    row: dict[str, Any] = {f"set.{k}": v for k, v in sample.point.items()}
    try:
        report = run_checks(config)
    except MlrtInputError as exc:
        # a valid configuration whose targets no PID meets (say a 89° phase margin): at that
        # point the design is infeasible, a result of the sweep, not an error in its input
        row.update(_undesignable_row(plan.checks, str(exc)))
        report = None
    if report is not None:
        names = tuple(c.name for c in report.checks)
        if plan.checks and names != plan.checks:
            raise RuntimeError(
                f"sweep point {sample.index}: the design gate gave checks {names} instead of the base "
                f"configuration's {plan.checks}; a sweep's rows must have the same columns"
            )
        row.update(check_row(report))
        row["error"] = ""
    if plan.experiments:
        from mlrt_design.sim import simulate

        for controller, scenario in plan.experiments:
            name = f"{controller}.{scenario}"
            if report is None:
                row[f"m.{name}.e_rms"] = row[f"m.{name}.e_max"] = math.nan
                row[f"pass.{name}.converged"] = False
                continue
            result = simulate(config, controller, scenario, raise_on_divergence=False)
            row[f"m.{name}.e_rms"] = math.nan if result.e_rms is None else float(result.e_rms)
            row[f"m.{name}.e_max"] = math.nan if result.e_max is None else float(result.e_max)
            row[f"pass.{name}.converged"] = not result.diverged
    row["passed"] = all(v for k, v in row.items() if k.startswith("pass."))
    return row


def _experiments(experiments: Sequence[str], controllers: Sequence[str]) -> tuple[tuple[str, str], ...]:
    from mlrt_design.sim import CONTROLLER_NAMES, SCENARIO_NAMES

    if isinstance(experiments, str) or isinstance(controllers, str):
        fail("experiments, controllers", "lists of names (not one string)", (experiments, controllers))
    for name in experiments:
        one_of("--experiments", name, tuple(SCENARIO_NAMES))
    for name in controllers:
        one_of("--controllers", name, tuple(CONTROLLER_NAMES))
    if experiments and not controllers:
        fail("--controllers", "at least one controller when experiments are asked for", list(controllers))
    return tuple((c, s) for c in controllers for s in experiments)


def _limits(config: Config) -> dict[str, dict[str, Any]]:
    from mlrt_design.design import run_checks

    return {
        f"m.{c.name}": {"limit": c.limit, "sense": c.sense, "description": c.description}
        for c in run_checks(config).checks
    }


@dataclass(frozen=True)
class SweepResult:
    """A finished sweep: its folder, axes, summary (as in summary.json) and the rows on disk."""

    out: Path
    axes: dict[str, list[Any]]
    summary: dict[str, Any]
    computed: int = 0
    reused: int = 0
    elapsed: float = 0.0
    executor: str = ""
    limits: dict[str, dict[str, Any]] = field(default_factory=dict)

    def table(self, columns=None):
        """The rows (a pyarrow Table, sorted by point index); only `columns` when given."""
        from mlrt_design.study import StudyStore

        return StudyStore(self.out).read_table(columns)

    def to_pandas(self, columns=None):
        """`table` as a pandas DataFrame indexed by the point index."""
        from mlrt_design.study import StudyStore

        return StudyStore(self.out).to_pandas(columns)

    def __repr__(self) -> str:
        # the dataclass's own repr would print the whole summary
        axes = " × ".join(f"{k} ({len(v)})" for k, v in self.axes.items())
        return (
            f"SweepResult(out={str(self.out)!r}, points={self.summary['samples']}, axes={axes}, "
            f"feasible={self.feasible})"
        )

    @property
    def feasible(self) -> int:
        """Points passing every check."""
        return int(self.summary["yield"]["passed"])

    @staticmethod
    def experiment_unit(name: str) -> str:
        """SI unit of experiment `name`'s error indices: "m" or "rad"."""
        from mlrt_design.sim import get_scenario

        return get_scenario(name).unit

    def plot_metrics(self, metrics=None, fig=None):
        """Each metric over the grid, the limit drawn, failing points marked (`plotting.sweep`)."""
        from mlrt_design.plotting.sweep import plot_sweep_metrics

        return plot_sweep_metrics(self, metrics, fig=fig)

    def plot_contour(self, metric: str = "m.min_margin", keys=None, fig=None):
        """A contour map of `metric` over two keys with the feasible region marked (`plotting.sweep`)."""
        from mlrt_design.plotting.sweep import plot_sweep_contour

        return plot_sweep_contour(self, metric, keys=keys, fig=fig)

    def _repr_html_(self) -> str:
        s = self.summary
        axes = ", ".join(f"{html.escape(k)} ({len(v)} values)" for k, v in self.axes.items())
        rows = [
            ("points", f"{s['samples']}"),
            ("axes", axes),
            ("feasible (every check passes)", f"{self.feasible} ({100 * s['yield']['fraction']:.1f} %)"),
        ]
        failing = [(k, v) for k, v in s["checks"].items() if v["passed"] < s["samples"]]
        failing.sort(key=lambda kv: kv[1]["passed"])
        for name, v in failing[:8]:
            rows.append(
                (f"fails: {html.escape(name.removeprefix('pass.'))}", f"{s['samples'] - v['passed']} points")
            )
        body = "".join(f"<tr><th style='text-align:left'>{a}</th><td>{b}</td></tr>" for a, b in rows)
        return f"<table><caption>Sweep in {html.escape(str(self.out))}</caption>{body}</table>"


def _summary(out: Path, axes: Mapping[str, list], limits: Mapping[str, dict]) -> dict[str, Any]:
    store = StudyStore(out).summary_rows()
    columns = store.column_names()
    checks = [c for c in columns if c.startswith("pass.")]
    metrics = [c for c in columns if c.startswith("m.")]
    numeric = [f"set.{k}" for k, v in axes.items() if all(isinstance(x, (int, float)) for x in v)]
    inputs = [c for c in numeric if c in columns and not any(isinstance(x, bool) for x in axes[c[4:]])]
    margins = {c: "margin." + c[5:] for c in checks if "margin." + c[5:] in columns}
    # a low value is worse for a margin (">=" checks, the relative margins), a high one for a
    # norm, |z| or an error
    lower_is_worse = {m: limits.get(m, {}).get("sense", "<") in (">", ">=", "in") for m in metrics}
    lower_is_worse["m.min_margin"] = True
    for m in metrics:
        if m.endswith((".e_rms", ".e_max")):
            lower_is_worse[m] = False
    summary = summarize(
        store, checks=checks, metrics=metrics, inputs=inputs, margins=margins, lower_is_worse=lower_is_worse
    )
    summary["kind"] = KIND
    summary["axes"] = {k: list(v) for k, v in axes.items()}
    summary["limits"] = {k: dict(v) for k, v in limits.items()}
    binding = store.column("binding") if "binding" in columns else []
    passed = store.column("passed")
    counts: dict[str, int] = {}
    for name, ok in zip(binding, passed, strict=True):
        if not ok and name:
            counts[str(name)] = counts.get(str(name), 0) + 1
    summary["binding_when_infeasible"] = dict(sorted(counts.items(), key=lambda kv: (-kv[1], kv[0])))
    errors = store.column("error") if "error" in columns else []
    index = store.column("index") if "error" in columns else []
    failed = [(int(i), str(e)) for i, e in zip(index, errors, strict=True) if e]
    summary["undesignable"] = {
        "points": len(failed),
        "first": None if not failed else {"index": failed[0][0], "error": failed[0][1]},
    }
    return summary


def run_sweep(
    config: Config,
    axes: Mapping[str, Sequence[Any]],
    *,
    out: str | Path,
    experiments: Sequence[str] = (),
    controllers: Sequence[str] = ("M4",),
    executor=None,
    progress=None,
    resume: bool = False,
    chunk_size: int | None = None,
) -> SweepResult:
    """Evaluate the design conditions (and experiments) at every point of a grid of keys.

    Parameters
    ----------
    config : Config
        The base configuration; each point sets its keys in it.
    axes : mapping of str to sequence
        Dotted configuration key → its values (`axes.parse_set`, `axes.load_axes`); the grid
        is their Cartesian product, the last key fastest. Validated through the configuration.
    out : path
        The study folder: ``study.json``, ``rows/chunk-*.parquet``, ``summary.json``.
    experiments : sequence of str
        Experiments (`sim.SCENARIO_NAMES`) each of `controllers` runs at every point; none by
        default (design conditions only).
    controllers : sequence of str
        Controllers (`sim.CONTROLLER_NAMES`) of the experiments.
    executor : study.Executor, optional
        Where the chunks run (`study.make_executor`); default this process.
    progress : callable, optional
        ``progress(done, total, label)`` after each chunk (rate and time left in the label).
    resume : bool
        Finish the same sweep already in `out` without recomputing its chunks.
    chunk_size : int, optional
        Points per chunk; default `study.default_chunk_size`.

    Returns
    -------
    SweepResult
        The summary (also written to ``out/summary.json``) and access to the rows.

    Raises
    ------
    MlrtInputError
        A key or value the configuration rejects, an unknown experiment or controller, or an
        `out` holding another study.

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, Sensors 22 (2022) 4270, Sect. 3 (PID, observer, Theorem 1)
       and Sect. 4 (the experiments, e_RMS and e_M).
    """
    if not isinstance(config, Config):
        fail("config", "a Config", type(config).__name__)
    points = validate_grid(config, axes)
    axes = {k: [_plain(v) for v in list(values)] for k, values in axes.items()}
    runs = _experiments(tuple(experiments), tuple(controllers))
    limits = _limits(config)
    plan = SweepPlan(config, runs, tuple(name.removeprefix("m.") for name in limits))
    definition = {
        "kind": KIND,
        "config": config.to_dict(),
        "axes": axes,
        "experiments": list(experiments),
        "controllers": list(controllers),
    }
    study = Study(sweep_point, plan, points=points, seed=0, chunk_size=chunk_size, definition=definition)
    ran = run_study(study, out, executor=executor, progress=progress, resume=resume)
    summary = _summary(ran.out, axes, limits)
    write_summary(ran.out, summary)
    return SweepResult(
        ran.out, dict(axes), summary, ran.computed, ran.reused, ran.elapsed, ran.executor, limits
    )


def resume_sweep(out: str | Path, *, executor=None, progress=None) -> SweepResult:
    """Finish the sweep in `out` (rebuilt from its study.json) without recomputing its chunks."""
    from mlrt_design.errors import MlrtInputError
    from mlrt_design.study import StudyStore

    manifest = StudyStore(out).read_manifest() if Path(out).is_dir() else None
    definition = (manifest or {}).get("definition") or {}
    if definition.get("kind") != KIND:
        raise MlrtInputError(f"`--resume` must be a sweep folder (study.json of a sweep); got {str(out)!r}")
    config = Config.from_dict(definition["config"])
    return run_sweep(
        config,
        definition["axes"],
        out=out,
        experiments=definition["experiments"],
        controllers=definition["controllers"],
        executor=executor,
        progress=progress,
        resume=True,
        chunk_size=manifest["chunk_size"],
    )
