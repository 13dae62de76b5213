"""`mlrt-design report`: the stability report (the main job).

Runs the design, the design checks and the 32 experiment runs on the configuration and writes
stability_report.html (self-contained), stability_report.md with figures/*.png and
results.json into --out (default reports/), all or nothing. With ``--montecarlo N`` it also runs
a Monte-Carlo study of N built tables (into DIR/montecarlo/, on --workers or --scheduler) and
adds a robustness section: the yield, the metrics' distributions against their limits and the
sensitivity ranking. Exit 0 when every check passes, 1 when a design check fails or a run
diverges (the report is still written, the failure at its top), 2 on bad input. The yield
does not change the exit code (`mlrt-design montecarlo --min-yield` gates on it). By default the
report also confronts the simulated table with the shipped measurements of the publication and
calibrates it against them (`--measured`, `--no-calibrated`); the configured design is unchanged.
With ``--deployment`` it exports the controller to C and adds a Deployment section (equivalence
with the simulation, timing, size); a learning law the exporter refuses is exit 2, before any run.
"""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from mlrt_design.cli import add_config_option, add_executor_options
    from mlrt_design.cli.calibrate_cmd import add_log_option

    add_config_option(parser)
    parser.add_argument("--out", metavar="DIR", default="reports", help="output folder (default: reports)")
    parser.add_argument(
        "--no-tuned",
        dest="tuned",
        action="store_false",
        help="leave out the section comparing the design with the one `mlrt-design tune` makes "
        "(it costs about 35 s)",
    )
    parser.add_argument(
        "--montecarlo",
        metavar="N",
        type=int,
        default=None,
        help="add a robustness section from a Monte-Carlo study of N built tables (kept in DIR/montecarlo/)",
    )
    parser.add_argument(
        "--measured",
        metavar="FILE",
        default="publication",
        help='measured indices (CSV or Parquet) for "the model against measurement"; "publication" (default): '
        'the shipped data set (Tables 1-4, Sect. 4.3.1); "none": leave the section out',
    )
    add_log_option(parser)
    parser.add_argument(
        "--calibrated",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="calibrate the simulated table against the measured data and add the calibrated model's "
        "parameters, residuals and predictions (default; about 80-100 s on 2 cores); --no-calibrated: "
        "the default model against the data only",
    )
    parser.add_argument(
        "--frf",
        metavar="FILE",
        default=None,
        help="add a section with the design's checks on a measured plant FRF (CSV, `frf`; as `check --frf`)",
    )
    parser.add_argument(
        "--deployment",
        action="store_true",
        help="add a Deployment section: the controller exported to C, its equivalence with the "
        "simulation, per-sample timing and size (about 26 s on 2 cores)",
    )
    add_executor_options(parser, "the Monte-Carlo study and the calibration")


def run(args: argparse.Namespace) -> int:
    import sys

    from mlrt_design import _validate as v
    from mlrt_design.cli._progress import Progress
    from mlrt_design.config import load_config
    from mlrt_design.report import ReportOptions, write_report

    executor = None
    calibrate = args.calibrated and (args.measured != "none" or bool(args.log))
    if args.montecarlo is not None or calibrate:
        from mlrt_design.study import make_executor

        if args.montecarlo is not None:
            v.positive_int("--montecarlo", args.montecarlo)
        executor = make_executor(args.workers, args.scheduler, timeout=args.connect_timeout)
    elif args.workers is not None or args.scheduler is not None:
        v.fail(
            "--workers/--scheduler", "given with --montecarlo N or --calibrated (they run its study)", None
        )
    config = load_config(args.config)
    frf = None
    if args.frf is not None:  # a bad file: exit 2 before any work
        from mlrt_design.design.frf import read_frf
        from mlrt_design.design.frf_checks import usable_points

        frf = read_frf(args.frf)
        usable_points(config, frf)
    measured, logs = None, ()
    if args.measured != "none" or args.log:
        from mlrt_design.cli.calibrate_cmd import load_logs, load_measured

        logs = load_logs(args.log)
        measured = load_measured(args.measured, logs)
    # the report's learning section compares the trials after the first with the prediction
    v.positive_int(
        "simulation.n_trials",
        config.simulation.n_trials,
        minimum=2,
        hint="the report compares trials 2 onwards",
    )
    source = f"`{args.config}`" if args.config else "the embedded defaults"
    options = ReportOptions(
        parallel=None,
        tuned=args.tuned,
        montecarlo=args.montecarlo,
        executor=executor,
        measured=measured,
        logs=logs,
        calibrate=calibrate,
        frf=frf,
        deployment=args.deployment,
    )
    outcome = write_report(config, args.out, options, config_source=source, progress=Progress())
    html = next(p for p in outcome.paths if p.name == "stability_report.html")
    checks = outcome.data.checks
    print(f"wrote {len(outcome.paths)} files to {args.out}/ in {outcome.wall_time:.1f} s; open {html}")
    if outcome.passed:
        print(f"all {len(checks.checks)} design checks passed")
    if outcome.data.robustness is not None:
        y = outcome.data.robustness.summary["yield"]
        print(
            f"Monte Carlo: yield {y['passed']}/{y['n']} = {y['fraction']:.3f} "
            f"({100 * y['confidence']:.0f} % CI {y['low']:.3f}–{y['high']:.3f})"
        )
    frf_failed = () if outcome.data.frf is None else outcome.data.frf.report.failed
    for c in (*checks.failed, *frf_failed):
        print(f"mlrt-design report: FAILED {c.name}: value {c.value}, limit {c.limit}", file=sys.stderr)
    for name in outcome.diverged:
        print(f"mlrt-design report: run diverged: {name}", file=sys.stderr)
    return 0 if outcome.passed and not outcome.diverged else 1
