"""`mlrt-design export`: the designed controller as C99 sources (and optionally an FMI 2.0 FMU)."""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from mlrt_design.cli import add_config_option

    add_config_option(parser)
    parser.add_argument(
        "--out", required=True, metavar="DIR", help="folder of the sources (written atomically)"
    )
    parser.add_argument(
        "--precision",
        default="double",
        metavar="P",
        help="casadi_real of the generated code: double (default) or single (float)",
    )
    parser.add_argument(
        "--trial-samples",
        type=int,
        default=None,
        metavar="N",
        help="samples of one learning trial (the ILC memory per axis); default: the Track1/Track2 "
        "trial, 2000 at 1 kHz (400 for the circle)",
    )
    parser.add_argument("--fmu", action="store_true", help="also write an FMI 2.0 co-simulation FMU into DIR")
    parser.add_argument("--json", action="store_true", help="print what was exported as JSON")


def run(args: argparse.Namespace) -> int:
    import json

    from mlrt_design.config import load_config
    from mlrt_design.errors import MlrtInputError
    from mlrt_design.export import export_controller

    if args.precision not in ("double", "single"):
        raise MlrtInputError(f"`--precision` must be double or single; got {args.precision!r}")
    config = load_config(args.config)
    info = export_controller(config, args.out, args.precision, fmu=args.fmu, trial_samples=args.trial_samples)
    if args.json:
        print(json.dumps(info, indent=2, allow_nan=False))
    else:
        print(
            f"exported the {len(info['axes'])}-axis controller ({info['precision']}, law {info['learning_law']}) "
            f"to {args.out}: {', '.join(info['files'])}; state {info['state_bytes_lp64']} bytes; "
            "build with make"
        )
    return 0
