"""The `mlrt-design` command line: a thin shell over the public API.

Exit codes: 0 success, 1 a design check failed (or a run diverged), 2 bad input.

Bad input is refused by validation before any work (`mlrt_design.config`). What validation
cannot see, a numerical failure of a computation on a valid but extreme configuration (a
singular matrix, an overflow, numpy's floating-point warnings, an allocation that does not
fit), still ends as one line and exit 2, naming where it failed and the sections it reads:
`numerical_failure`.
Each command lives in its own module exposing `add_arguments(parser)` and
`run(args) -> int`; command modules import the heavy libraries inside `run` so that
`--help` and quick commands start fast.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import traceback
import warnings

from mlrt_design.errors import MlrtInputError, SimulationDiverged

#: command name → (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "config": ("mlrt_design.cli.config_cmd", "print the configuration (defaults or --config) as TOML"),
    "check": ("mlrt_design.cli.check_cmd", "design every axis and evaluate the design conditions"),
    "simulate": ("mlrt_design.cli.simulate_cmd", "run one controller on one experiment"),
    "paper": ("mlrt_design.cli.paper_cmd", "run all 32 controller × scenario combinations"),
    "report": ("mlrt_design.cli.report_cmd", "write the stability report (the main job)"),
    "tune": (
        "mlrt_design.cli.tune_cmd",
        "synthesise the observer and the learning law; write the tuned TOML",
    ),
    "calibrate": (
        "mlrt_design.cli.calibrate_cmd",
        "fit the simulated table to measured indices; write the calibrated TOML",
    ),
    "sweep": ("mlrt_design.cli.sweep_cmd", "the design conditions over a grid of configuration keys"),
    "montecarlo": ("mlrt_design.cli.montecarlo_cmd", "the yield of built tables under the nominal design"),
    "frf": (
        "mlrt_design.cli.frf_cmd",
        "identify the plant's frequency response on the simulated table, or read one",
    ),
    "export": ("mlrt_design.cli.export_cmd", "the designed controller as C99 sources (and an FMI 2.0 FMU)"),
}


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every available command."""
    from mlrt_design import __version__

    parser = argparse.ArgumentParser(
        prog="mlrt-design",
        description="Design, analyse and validate the LPIDDC controller of a magnetically levitated rotary table.",
    )
    parser.add_argument("--version", action="version", version=f"mlrt-design {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, (module_name, help_text) in COMMANDS.items():
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            if exc.name != module_name:
                raise
            continue
        command = sub.add_parser(name, help=help_text, description=help_text)
        module.add_arguments(command)
        command.set_defaults(_run=module.run)
    return parser


#: module of the package → the configuration sections its computation reads (for the one line of
#: `numerical_failure`); the first prefix that matches the innermost frame of the package wins
_SECTIONS_READ = (
    ("mlrt_design.design.pid", "[pid], [mass]"),
    ("mlrt_design.design.observer", "[observer]"),
    ("mlrt_design.design.dob", "[observer]"),
    ("mlrt_design.design.ilc", "[ilc]"),
    ("mlrt_design.design.convergence", "[ilc], [pid]"),
    ("mlrt_design.design", "[pid], [observer], [ilc], [mass], [actuation]"),
    ("mlrt_design.dynamics", "[mass], [magnets], [coils], [working_range]"),
    ("mlrt_design.magnetics", "[magnets], [coils], [working_range], [quadrature]"),
    ("mlrt_design.sim", "[simulation], [actuation]"),
)


def _numerical_errors() -> tuple[type[BaseException], ...]:
    import numpy as np

    # RuntimeWarning: numpy's overflow/invalid-value warnings, raised as errors by `main`
    return (np.linalg.LinAlgError, ArithmeticError, RuntimeWarning)


def numerical_failure(exc: BaseException) -> str:
    """The one line for a numerical failure on a validated configuration: what failed, in which
    module, and which configuration sections that module reads (the likely cause)."""
    frames = [f for f in traceback.extract_tb(exc.__traceback__) if "mlrt_design" in f.filename]
    module = ""
    if frames:
        path = frames[-1].filename.replace(os.sep, "/")
        module = "mlrt_design." + path.rsplit("mlrt_design/", 1)[-1].removesuffix(".py").replace("/", ".")
    sections = next((s for prefix, s in _SECTIONS_READ if module.startswith(prefix)), "")
    if isinstance(exc, MemoryError):
        what = "needs more memory than this machine has"
        hint = "shorten the run: simulation.n_trials, simulation.circle_trials"
    else:
        what = "failed numerically on this configuration"
        hint = f"a value of {sections} is likely outside what it can handle" if sections else ""
    detail = " ".join(str(exc).split())[:120]
    where = f" in {module}" if module else ""
    line = f"the computation {what}; {type(exc).__name__}{where}: {detail}"
    return line + (f" ({hint})" if hint else "")


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with warnings.catch_warnings():
            # an overflow or invalid value in a computation means its numbers are garbage: end the
            # command with one line (`numerical_failure`), not with results built on them
            warnings.simplefilter("error", RuntimeWarning)
            return int(args._run(args))
    except MlrtInputError as exc:
        print(f"mlrt-design {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except SimulationDiverged as exc:
        print(f"mlrt-design {args.command}: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"mlrt-design {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader went away (`mlrt-design paper | head`): not an error of ours; keep Python
        # from reporting the failed flush of stdout at exit
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except MemoryError as exc:
        print(f"mlrt-design {args.command}: error: {numerical_failure(exc)}", file=sys.stderr)
        return 2
    except Exception as exc:
        if not isinstance(exc, _numerical_errors()):
            raise
        print(f"mlrt-design {args.command}: error: {numerical_failure(exc)}", file=sys.stderr)
        return 2


def add_executor_options(parser: argparse.ArgumentParser, what: str = "the study") -> None:
    """`--workers N`, `--scheduler ADDRESS` and `--connect-timeout SECONDS`: where `what` runs
    (`study.make_executor`)."""
    parser.add_argument(
        "--workers",
        metavar="N",
        type=int,
        default=None,
        help=f"local processes for {what} (default: the CPUs)",
    )
    parser.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        default=None,
        help=f"a Dask scheduler for {what} (default: $DASK_SCHEDULER_ADDRESS)",
    )
    parser.add_argument(
        "--connect-timeout",
        metavar="SECONDS",
        type=float,
        default=None,
        help="seconds to wait for the Dask scheduler to answer (default: study.DEFAULT_CONNECT_TIMEOUT, 10)",
    )


def add_config_option(parser: argparse.ArgumentParser) -> None:
    """The `--config FILE` option every command shares."""
    parser.add_argument(
        "--config", metavar="FILE", default=None, help="TOML configuration (default: the embedded defaults)"
    )


def add_as_measured_option(parser: argparse.ArgumentParser) -> None:
    """The `--as-measured` switch of the commands that report tracking indices."""
    parser.add_argument(
        "--as-measured",
        action="store_true",
        help="run as the [dataset] section says the measured data were taken (its controller assumptions, "
        "indices of its index_signal: the sensor signal by default), so the indices compare with "
        "measured ones and with `calibrate`'s; without it, the configured controller's true-position indices",
    )


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
