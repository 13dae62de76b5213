"""Run everything the stability report shows, once, and keep the result objects.

Stages (each timed; the coupling analysis runs in a second process meanwhile): the design
checks (`design.run_checks`, which also evaluates Γ's rank and conditioning over the working
range), the magnetic model's force constants, its measured accuracy and Γ over one electrical
turn, the experiment suite (`sim.run_paper`), the predicted-against-simulated ILC convergence
(its own clean runs), the cross-axis coupling left after allocation
(`dynamics.coupling_analysis`), the provenance and, when asked for, a Monte-Carlo study of
built tables (`robustness.run_montecarlo`, its folder kept beside the report) and, when asked for, the
exported C controller (`report.deployment`: its export, equivalence in the loop, timing, size). After
`collect` nothing is designed,
analysed or simulated: the report's sections only select and convert these results.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from mlrt_design.config import Config
from mlrt_design.config.experiments import experiments
from mlrt_design.report.options import ReportOptions, report_options

__all__ = ["ReportData", "collect", "last_trial_windows"]

Progress = Callable[[int, int, str], None]


@dataclass
class ReportData:
    """Every result the report presents (objects, not numbers copied out of them)."""

    config: Config
    checks: Any  # design.CheckReport
    force_constants: Any  # magnetics.force_constants(config) result
    coupling: Any  # dynamics.CouplingResult
    paper: Any  # sim.PaperResult
    timing: dict[str, float] = field(default_factory=dict)
    comparisons: list = field(default_factory=list)  # report.convergence.ConvergenceComparison
    turn_sweep: Any = None  # magnetics.turn_sweep(config) result
    field_accuracy: Any = None  # report.accuracy.FieldAccuracy
    provenance: dict = field(default_factory=dict)  # report.provenance.provenance(config)
    windows: dict[str, tuple[float, float]] = field(default_factory=dict)  # last_trial_windows
    step_table: Any = None  # PaperResult.step_table(step interval): (header, rows) or None
    tuning: Any = None  # report.tuned.TuningData (collect(..., tuned=True)), else None
    robustness: Any = None  # robustness.MonteCarloResult, or None without --montecarlo
    measurement: Any = None  # report.measured.MeasurementData, or None without measured data
    frf: Any = None  # report.frf.FrfData (collect(..., frf=...)), or None without a measured FRF
    deployment: Any = None  # report.deployment.DeploymentData (collect(..., deployment=True)), else None
    options: ReportOptions = field(default_factory=ReportOptions)  # what was asked for

    @property
    def passed(self) -> bool:
        """Every design check passed, and every check on the measured FRF when one was given."""
        return bool(self.checks.ok) and (self.frf is None or self.frf.ok)


def last_trial_windows(config: Config) -> dict[str, tuple[float, float]]:
    """Experiment name → (start, end) [s] of its last trial, where the indices are taken:
    ((n − 1)·period, n·period) with n the experiment's trial count in `config`
    (`Experiment.last_trial_window`), for every registered experiment."""
    return {e.name: e.last_trial_window(config) for e in experiments()}


def run_robustness(config: Config, n: int, out, *, executor=None, progress: Progress | None = None):
    """The report's Monte-Carlo study of `n` built tables (`robustness.montecarlo_study`) in `out`.

    The folder is the report's own: the same study there (same digest: configuration, size,
    seed) is finished (resumed), not recomputed; another study there is replaced (only the
    engine's files: ``study.json``, ``summary.json``, ``rows/chunk-*.parquet``).
    """
    from pathlib import Path

    from mlrt_design.robustness import montecarlo_study, summarize_montecarlo
    from mlrt_design.study import StudyStore, run_study

    study = montecarlo_study(config, n)
    store = StudyStore(out)
    stored = store.read_manifest() if Path(out).is_dir() else None
    same = stored is not None and stored.get("digest") == study.digest()
    if stored is not None and not same:
        for path in store.done_chunks().values():
            path.unlink()
        store.summary_path.unlink(missing_ok=True)
        store.manifest_path.unlink()
    ran = run_study(study, out, executor=executor, progress=progress, resume=same)
    return summarize_montecarlo(ran.out, config, executor_name=ran.executor)


def _coupling_cached(config: Config) -> bool:
    from mlrt_design._resultcache import is_cached

    return is_cached("coupling_analysis", config)


def _timed_coupling(config: Config):
    """(`dynamics.coupling_analysis(config)`, its wall time [s]); kept in the result cache (`_resultcache`)."""
    from mlrt_design._resultcache import cached
    from mlrt_design.dynamics import coupling_analysis

    t = time.perf_counter()
    result = cached("coupling_analysis", lambda: coupling_analysis(config), config)
    return result, time.perf_counter() - t


def collect(
    config: Config,
    options: ReportOptions | None = None,
    *,
    progress: Progress | None = None,
    montecarlo_out=None,
    **fields,
) -> ReportData:
    """Design, check and simulate `config`; `progress(done, total, label)` is told each stage.

    `options` (`report.ReportOptions`, default none of the optional sections) says what else to
    run; its fields may be given as keywords instead (or on top: they replace those of
    `options`). They are:

    `controllers`/`scenarios` select a part of the experiment suite (default: every registered
    experiment, the publication's 32 runs).
    `parallel`: run the coupling analysis (the longest single stage) in a second, spawned
    process while this one designs and simulates (None: when the machine has more than one
    CPU). The results are the same either way. Off by default, because a spawned process
    re-imports the calling script, which then needs an `if __name__ == "__main__":` guard;
    `mlrt-design report` turns it on. `tuned`: also tune the design (`design.tuning.tune`) and run
    the suite on the tuned configuration for the comparison section (`report.tuned`; about 35 s
    more on 2 cores).

    `montecarlo`: the number of built tables of a Monte-Carlo study (`run_robustness`) run into
    the folder `montecarlo_out` on `executor` (`study.make_executor`; default this process);
    None runs none.

    `measured`: a `measured.MeasuredIndices` data set for the "model against measurement" section
    (`report.measured`); with `calibrate`, the simulated table is calibrated against it
    (`calibration.calibrate`, its screen and starts on `executor`; 80–100 s on 2 cores) and the
    calibrated model predicts M1–M4 on every experiment. `logs`: trial logs (`measured.TrialLog`) drawn
    over the simulated runs of the same controller and experiment (their indices belong in `measured`).

    `frf`: a measured plant FRF (`design.frf.MeasuredFrf`): the design's checks on it
    (`check --frf`), the model's response and the family's envelope there (`report.frf`).
    `deployment`: export the controller to C and measure it (`report.deployment.collect_deployment`:
    about 26 s on 2 shared cores, so off by default); a learning law the exporter refuses raises
    `export.ExportUnsupported` before anything runs.
    """
    import concurrent.futures
    import multiprocessing
    import os

    from mlrt_design.design import run_checks
    from mlrt_design.magnetics import force_constants, turn_sweep
    from mlrt_design.report.accuracy import field_accuracy
    from mlrt_design.report.convergence import convergence_comparisons
    from mlrt_design.report.provenance import provenance
    from mlrt_design.sim import run_paper

    opts = report_options(options, fields)
    controllers, scenarios, parallel = opts.controllers, opts.scenarios, opts.parallel
    tuned, montecarlo, executor = opts.tuned, opts.montecarlo, opts.executor
    measured, logs, calibrate = opts.measured, opts.logs, opts.calibrate
    frf, deployment = opts.frf, opts.deployment
    if deployment:
        from mlrt_design.export.learning import require_exportable

        require_exportable(config)  # refuse an unsupported law before the long stages
    if parallel is None:
        parallel = (os.cpu_count() or 1) > 1
    if parallel and _coupling_cached(config):
        parallel = False  # loaded in milliseconds: a second process would only cost its start
    timing: dict[str, float] = {}
    scenarios = tuple(e.name for e in experiments()) if scenarios is None else tuple(scenarios)
    n_runs = len(controllers) * len(scenarios)
    total = (
        4
        + n_runs
        + (1 + n_runs if tuned else 0)
        + (montecarlo is not None)
        + (measured is not None)
        + deployment
    )

    def stage(done: int, label: str) -> float:
        if progress is not None:
            progress(done, total, label)
        return time.perf_counter()

    pool = (
        concurrent.futures.ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"))
        if parallel
        else None
    )
    try:
        pending = pool.submit(_timed_coupling, config) if pool is not None else None

        t = stage(0, "design checks")
        checks = run_checks(config)
        timing["design_checks"] = time.perf_counter() - t
        frf_data = None
        if frf is not None:
            from mlrt_design.report.frf import collect_frf

            t = time.perf_counter()
            frf_data = collect_frf(config, frf)
            timing["frf_checks"] = time.perf_counter() - t

        t = stage(1, "force constants")
        constants = force_constants(config)
        sweep = turn_sweep(config)
        accuracy = field_accuracy(config, constants.pose)
        timing["force_constants"] = time.perf_counter() - t

        t = time.perf_counter()

        def suite_progress(done: int, runs: int, label: str) -> None:
            if progress is not None and done < runs:
                progress(2 + done, total, label)

        paper = run_paper(config, progress=suite_progress, controllers=controllers, scenarios=scenarios)
        step = config.simulation.step
        step_table = paper.step_table(step_interval=(step.start, step.end))
        timing["experiments"] = time.perf_counter() - t

        t = stage(2 + n_runs, "ILC convergence, predicted and simulated")
        comparisons = convergence_comparisons(config, paper)
        timing["ilc_convergence"] = time.perf_counter() - t

        tuning = None
        if tuned:
            from mlrt_design.report.tuned import collect_tuning

            t = stage(3 + n_runs, "tuned design: observer and learning synthesis")

            def tuned_progress(done: int, runs: int, label: str) -> None:
                if progress is not None and done < runs:
                    progress(4 + n_runs + done, total, f"tuned {label}")

            tuning = collect_tuning(
                config, progress=tuned_progress, controllers=controllers, scenarios=scenarios
            )
            timing.update(tuning.timing)

        measurement = None
        if measured is not None:
            from mlrt_design.report.measured import collect_measurement

            label = "model against measurement" + (": calibration" if calibrate else "")
            t = stage(total - 2 - (montecarlo is not None) - deployment, label)

            def cal_progress(done: int, starts: int, text: str) -> None:
                if progress is not None:
                    progress(total - 2 - (montecarlo is not None) - deployment, total, f"calibration {text}")

            measurement = collect_measurement(
                config,
                paper,
                measured,
                logs=logs,
                calibrate=calibrate,
                executor=executor,
                progress=cal_progress,
            )
            timing["measurement"] = time.perf_counter() - t

        deployed = None
        if deployment:
            from mlrt_design.report.deployment import collect_deployment

            t = stage(total - 2 - (montecarlo is not None), "deployment: the exported C controller")
            deployed = collect_deployment(config)
            timing["deployment"] = time.perf_counter() - t

        t = stage(total - 1 - (montecarlo is not None), "coupling over the working range")
        coupling, timing["coupling"] = pending.result() if pending is not None else _timed_coupling(config)
        timing["coupling_wait"] = time.perf_counter() - t

        robustness = None
        if montecarlo is not None:
            if montecarlo_out is None:
                from mlrt_design._validate import fail

                fail("montecarlo_out", "a folder for the Monte-Carlo study", None)
            t = stage(total - 1, f"Monte Carlo: {montecarlo} built tables")

            def mc_progress(done: int, samples: int, label: str) -> None:
                if progress is not None and done < samples:
                    progress(total - 1, total, f"Monte Carlo {done}/{samples}: {label}")

            robustness = run_robustness(
                config, montecarlo, montecarlo_out, executor=executor, progress=mc_progress
            )
            timing["montecarlo"] = time.perf_counter() - t
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)
    return ReportData(
        config,
        checks,
        constants,
        coupling,
        paper,
        timing,
        comparisons=comparisons,
        turn_sweep=sweep,
        field_accuracy=accuracy,
        provenance=provenance(config),
        windows=last_trial_windows(config),
        step_table=step_table,
        tuning=tuning,
        robustness=robustness,
        measurement=measurement,
        frf=frf_data,
        deployment=deployed,
        options=opts,
    )
