"""`mlrt-design simulate`: run one controller (M1–M4) on one experiment of the publication."""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from mlrt_design.cli import add_as_measured_option, add_config_option

    parser.add_argument(
        "--controller", required=True, metavar="NAME", help="M1 (PID), M2 (PIDDC), M3 (LPID) or M4 (LPIDDC)"
    )
    from mlrt_design.config.experiments import experiment_names

    *names, last = experiment_names()
    parser.add_argument(
        "--scenario",
        required=True,
        metavar="NAME",
        help=f"{', '.join(names)} or {last}" if names else last,  # the registered experiments
    )
    add_config_option(parser)
    add_as_measured_option(parser)
    parser.add_argument("--json", action="store_true", help="print the result as JSON (SI units)")
    parser.add_argument(
        "--plot", metavar="FILE.png", default=None, help="save error-against-time and per-trial e_RMS"
    )


def run(args: argparse.Namespace) -> int:
    import json
    from pathlib import Path

    from mlrt_design.cli._paths import require_output_file
    from mlrt_design.config import load_config
    from mlrt_design.errors import MlrtInputError, SimulationDiverged
    from mlrt_design.sim import get_controller, get_scenario, simulate

    get_controller(args.controller)  # bad names: one line, exit 2, before any work
    get_scenario(args.scenario)
    if args.plot is not None:
        require_output_file(args.plot, "--plot", ".png")  # before the run, not after it
    config = load_config(args.config)
    result = simulate(
        config, args.controller, args.scenario, raise_on_divergence=False, as_measured=args.as_measured
    )
    if args.json:
        print(json.dumps(result.to_dict(), indent=2, allow_nan=False))
    else:
        print(result.summary())
        if result.trial_e_rms:
            from mlrt_design._display import DISPLAY_UNITS

            name, factor = DISPLAY_UNITS[result.unit]
            print(f"per-trial e_RMS [{name}]: " + ", ".join(f"{x * factor:.4g}" for x in result.trial_e_rms))
        print(f"indices: {result.basis}")
    if args.plot is not None:
        from mlrt_design._atomic import write_atomically

        path = Path(args.plot)
        fig = result.plot()
        try:
            write_atomically(path, lambda handle: fig.savefig(handle, format="png", dpi=120))
        except OSError as exc:
            raise MlrtInputError(
                f"`--plot` must be a writable file; got {str(path)!r} ({exc.strerror})"
            ) from None
    if result.diverged:
        raise SimulationDiverged(result.summary(), time=result.diverged_at)
    return 0
