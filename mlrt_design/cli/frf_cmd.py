"""`mlrt-design frf`: the plant's frequency response, identified on the simulated table or read from a file.

Without `--input`: a periodic multisine experiment in closed loop on one axis of the simulated
table (`mlrt_design.sim.identification`), estimated by averaged spectra over the periods
(`mlrt_design.design.frf.estimate_frf`). With `--input FILE`: a measured FRF (CSV: frequency_hz
and re, im or magnitude, phase_deg, optionally coherence and std). Either way the result is
summarised and, with `--output FILE.csv`, written (atomically) for `check --frf`.
"""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from mlrt_design.cli import add_config_option

    add_config_option(parser)
    parser.add_argument("--axis", default="z", metavar="AXIS", help="z (default) or gamma")
    parser.add_argument(
        "--amplitude",
        type=float,
        default=None,
        metavar="A",
        help="RMS of the multisine on the reference [m on z, rad on γ]; default 50 µm / 0.5 mrad; at most 0.5 mm / 0.05 rad",
    )
    parser.add_argument(
        "--periods", type=int, default=32, metavar="N", help="periods run (2 s each), 3 to 500 (default 32)"
    )
    parser.add_argument(
        "--transient-periods",
        type=int,
        default=2,
        metavar="N",
        help="leading periods discarded, 1 to periods − 2 (default 2)",
    )
    parser.add_argument(
        "--f-min", type=float, default=None, metavar="HZ", help="lowest excited line [Hz] (0.5)"
    )
    parser.add_argument(
        "--f-max", type=float, default=None, metavar="HZ", help="highest excited line [Hz] (200)"
    )
    parser.add_argument(
        "--lines-per-decade",
        type=int,
        default=40,
        metavar="N",
        help="excited lines per decade, 1 to 1000 (40)",
    )
    parser.add_argument(
        "--controller",
        default="M2",
        metavar="NAME",
        help="feedback during the experiment: M1 (PID) or M2 (PID + DOB)",
    )
    parser.add_argument(
        "--plant",
        default="table",
        metavar="KIND",
        help="table: the simulated table with its force map (default); model: θ·q̈ = u with the true θ",
    )
    parser.add_argument("--input", metavar="FILE", default=None, help="read a measured FRF (CSV) instead")
    parser.add_argument("--output", metavar="FILE.csv", default=None, help="write the FRF as CSV")
    parser.add_argument("--json", action="store_true", help="print the FRF as JSON")


def run(args: argparse.Namespace) -> int:
    import json

    import numpy as np

    from mlrt_design._validate import one_of
    from mlrt_design.cli._paths import require_output_file
    from mlrt_design.config import load_config
    from mlrt_design.design.frf import read_frf

    if args.output is not None:
        require_output_file(args.output, "--output", ".csv")
    if args.input is not None:
        frf = read_frf(args.input)
    else:
        from mlrt_design.sim.identification import identify_frf

        one_of("--plant", args.plant, ("table", "model"))
        config = load_config(args.config)
        frf = identify_frf(
            config,
            args.axis,
            amplitude=args.amplitude,
            periods=args.periods,
            transient_periods=args.transient_periods,
            f_min_hz=args.f_min,
            f_max_hz=args.f_max,
            lines_per_decade=args.lines_per_decade,
            controller=args.controller,
            force_map=args.plant == "table",
        )
    if args.output is not None:
        frf.to_csv(args.output)
    if args.json:
        print(json.dumps(frf.to_dict(), indent=2, allow_nan=False))
        return 0
    f = frf.frequencies_hz
    print(f"FRF of axis {frf.axis}: {f.size} points, {f[0]:.4g}–{f[-1]:.4g} Hz")
    print(f"  {frf.quantity}")
    if frf.info.get("estimator"):
        print(f"  estimator: {frf.info['estimator']}")
    if frf.coherence is not None:
        ok = frf.coherence >= 0.9
        print(
            f"  coherence ≥ 0.9 at {int(ok.sum())} of {f.size} points"
            + (f" ({f[ok][0]:.4g}–{f[ok][-1]:.4g} Hz)" if ok.any() else "")
        )
        if ok.any() and frf.std is not None:
            print(
                f"  95 % bounds there: magnitude ≤ {100 * np.max(frf.magnitude_bound()[ok]):.3g} %, "
                f"phase ≤ {np.max(frf.phase_bound_deg()[ok]):.3g}°"
            )
    if frf.info.get("limit_fraction"):
        print(
            f"  warning: the current limit was active on {100 * frf.info['limit_fraction']:.2g} % of the samples"
        )
    if args.output is not None:
        print(f"wrote {args.output}")
    return 0
