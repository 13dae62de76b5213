"""`mlrt-design calibrate`: fit the simulated table to measured indices, write the calibrated TOML.

Prints the identified parameters with their 95 % intervals and the residual table of every
measured cell (fitted and held out), the default model's and the calibrated one's (or --json);
writes the calibrated configuration as a complete commented TOML (atomically) and, with
--figure, the residual figure. Exit 0 calibrated (cells no parameter reconciles are listed, not an
error), 2 bad input (a malformed measured file: one line naming the file, row and column).
"""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from mlrt_design.cli import add_config_option, add_executor_options

    add_config_option(parser)
    parser.add_argument(
        "--measured",
        metavar="FILE",
        default=None,
        help='measured indices (CSV or Parquet: controller, scenario, index, value[, trial]); "publication" '
        "for the shipped data set of the publication (Tables 1-4, Sect. 4.3.1)",
    )
    add_log_option(parser)
    parser.add_argument(
        "--out",
        metavar="FILE",
        default="calibrated.toml",
        help="calibrated configuration (default: calibrated.toml)",
    )
    parser.add_argument("--json", action="store_true", help="print the result as JSON on stdout")
    parser.add_argument(
        "--holdout",
        metavar="NAMES",
        default="",
        help="comma-separated controllers (M1-M4) or experiments whose cells are left out of the fit and predicted",
    )
    parser.add_argument(
        "--parameters",
        metavar="NAMES",
        default="",
        help="comma-separated parameters to identify (default all: noise_position, noise_angle, latency, "
        "vibration_force, vibration_torque, foam_random, observer_lowpass, periodic_force_1, periodic_force_2, "
        "periodic_torque_1, periodic_torque_2, observer_lowpass_z, observer_lowpass_gamma, learning_gain_scale; "
        "those no measured cell reaches are reported as not identified)",
    )
    # the library's defaults (calibration.DEFAULT_STARTS, DEFAULT_SCREEN), not imported here: every
    # command builds this parser, and the calibration package imports the simulator
    parser.add_argument("--starts", type=int, default=2, help="local searches (default 2)")
    parser.add_argument(
        "--screen", type=int, default=16, help="Sobol points screened for the starts (default 16)"
    )
    parser.add_argument("--figure", metavar="FILE", default=None, help="also write the residual figure (PNG)")
    add_executor_options(parser, "the screen and the starts")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def names(text: str) -> tuple[str, ...]:
    return tuple(n.strip() for n in text.split(",") if n.strip())


def add_log_option(parser: argparse.ArgumentParser) -> None:
    """`--log FILE` (repeatable): trial logs whose indices join the measured cells."""
    parser.add_argument(
        "--log",
        metavar="FILE",
        action="append",
        default=[],
        help="a trial log (CSV or Parquet: t, ref.<axis>, pos.<axis>, scenario, controller); its indices, per "
        "trial and of the last trial, join the measured cells (repeatable)",
    )


def load_logs(paths) -> tuple:
    """The trial logs of `--log`, each with its controller label."""
    from mlrt_design._validate import fail
    from mlrt_design.measured import read_log

    logs = tuple(read_log(p) for p in paths)
    for path, log in zip(paths, logs, strict=True):
        if log.controller is None:
            fail("--log", f"a log with a `controller` column ({path} has none)", path)
    return logs


def load_measured(path: str | None, logs: tuple = ()):
    """The measured indices of `--measured` ("publication": the shipped data set; None: none) with
    those of the trial logs `logs` joined."""
    from mlrt_design._validate import fail
    from mlrt_design.measured import MeasuredIndices, log_indices, publication_measurements, read_indices

    parts = [log_indices(log).to_measured() for log in logs]
    if path is not None and path != "none":
        parts.insert(0, publication_measurements() if path == "publication" else read_indices(path))
    if not parts:
        fail("--measured", 'a file of measured indices, "publication", or at least one --log', path)
    return (
        parts[0].combined(*parts[1:]) if len(parts) > 1 else MeasuredIndices(parts[0].rows, parts[0].source)
    )


def format_result(result) -> str:
    def table(header, rows):
        widths = [max(len(str(h)), *(len(str(r[i])) for r in rows)) for i, h in enumerate(header)]
        lines = ["  ".join(f"{h:<{w}}" for h, w in zip(header, widths, strict=True))]
        lines += ["  ".join(f"{c!s:<{w}}" for c, w in zip(r, widths, strict=True)) for r in rows]
        return "\n".join(lines)

    lo, hi = result.fitted_ratio_range()
    parts = [
        "identified parameters (95 % intervals):",
        table(result.PARAMETER_HEADER, result.parameter_rows()),
        "",
        "measured against simulated (µm or mrad):",
        table(result.CELL_HEADER, result.cell_rows()),
        "",
        f"fitted cells: calibrated / measured from {lo:.3g} to {hi:.3g}; reduced chi2 {result.residual_variance:.3g}",
    ]
    if result.criteria:
        parts.append("model selection: " + result.criteria_text())
        parts += ["  " + line for line in result.term_lines()]
    if result.identifiability:
        parts.append("identifiability:")
        parts += ["  " + line for line in result.identifiability_lines()]
    for r in result.unreconciled():
        parts.append(
            f"not reconciled: {r['controller']} {r['scenario']} {r['index']} points at {r['points_at']}"
        )
    return "\n".join(parts)


def run(args: argparse.Namespace) -> int:
    import sys

    from mlrt_design._atomic import write_bytes_atomically
    from mlrt_design.calibration import calibrate
    from mlrt_design.cli._paths import require_output_file
    from mlrt_design.cli._progress import Progress
    from mlrt_design.config import load_config
    from mlrt_design.study import make_executor

    config = load_config(args.config)
    measured = load_measured(args.measured, load_logs(args.log))
    out = require_output_file(args.out, "--out", ".toml")
    figure = require_output_file(args.figure, "--figure", ".png") if args.figure else None
    executor = make_executor(workers=args.workers, scheduler=args.scheduler, timeout=args.connect_timeout)
    serial = args.scheduler is None and args.workers == 1
    with executor:
        result = calibrate(
            config,
            measured,
            parameters=names(args.parameters) or None,
            holdout=names(args.holdout),
            starts=args.starts,
            screen=args.screen,
            executor=None if serial else executor,
            progress=None if args.quiet else Progress(),
        )
    print(result.to_json() if args.json else format_result(result))
    write_bytes_atomically(out, result.to_toml(args.config).encode("utf-8"))
    if figure is not None:
        import io

        buffer = io.BytesIO()
        result.plot().savefig(buffer, format="png", dpi=100)
        write_bytes_atomically(figure, buffer.getvalue())
    print(f"mlrt-design calibrate: wrote {out}" + (f" and {figure}" if figure else ""), file=sys.stderr)
    return 0
