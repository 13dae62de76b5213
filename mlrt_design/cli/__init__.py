"""The `mlrt-design` command line: a thin shell over the public API.

Exit codes: 0 success, 1 a design check failed (or a run diverged), 2 bad input.
Each command lives in its own module exposing `add_arguments(parser)` and
`run(args) -> int`; command modules import the heavy libraries inside `run` so that
`--help` and quick commands start fast.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from mlrt_design.errors import MlrtInputError, SimulationDiverged

#: command name → (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "config": ("mlrt_design.cli.config_cmd", "print the configuration (defaults or --config) as TOML"),
    "check": ("mlrt_design.cli.check_cmd", "design every axis and evaluate the design conditions"),
    "simulate": ("mlrt_design.cli.simulate_cmd", "run one controller on one experiment"),
    "paper": ("mlrt_design.cli.paper_cmd", "run all 32 controller × scenario combinations"),
    "report": ("mlrt_design.cli.report_cmd", "write the stability report (the main job)"),
    "sweep": ("mlrt_design.cli.sweep_cmd", "the design conditions over a grid of configuration keys"),
    "montecarlo": ("mlrt_design.cli.montecarlo_cmd", "the yield of built tables under the nominal design"),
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


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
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


def add_config_option(parser: argparse.ArgumentParser) -> None:
    """The `--config FILE` option every command shares."""
    parser.add_argument(
        "--config", metavar="FILE", default=None, help="TOML configuration (default: the embedded defaults)"
    )


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
