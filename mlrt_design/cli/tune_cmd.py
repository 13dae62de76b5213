"""`mlrt-design tune`: synthesise the observer and the learning law, write the tuned configuration.

Prints a before/after table per axis (or --json), writes the tuned configuration as a
complete commented TOML file (atomically: a temporary file in the same folder, then a rename).
With `--frf FILE` a measured plant FRF (`frf`, CSV) joins the family both syntheses constrain
(on its measured points) and the tuned design must pass `check --frf` on it.
Exit 0 tuned, 1 no design meets the constraints (the binding one named on stderr, no file
written), 2 bad input.
"""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from mlrt_design.cli import add_config_option

    add_config_option(parser)
    parser.add_argument(
        "--out",
        metavar="FILE",
        default="tuned.toml",
        help="tuned configuration to write (default: tuned.toml)",
    )
    parser.add_argument("--json", action="store_true", help="print the result as JSON on stdout")
    parser.add_argument(
        "--band-hz",
        type=float,
        default=None,
        metavar="HZ",
        help="upper edge of the learning band [Hz] (default: ilc.band_hz, else the experiments' harmonics)",
    )
    parser.add_argument(
        "--frf",
        metavar="FILE",
        default=None,
        help="a measured plant FRF (CSV, `frf`) the tuned design must also satisfy (`check --frf`)",
    )


def _fmt(x) -> str:
    if x is None:
        return "-"
    if isinstance(x, bool):
        return str(x)
    if isinstance(x, int):
        return str(x)
    if isinstance(x, float):
        return "inf" if x == float("inf") else f"{x:.4g}"
    return str(x)


def format_table(result) -> str:
    """Before/after per axis: the learning law's and the observer's figures, then what binds."""
    rows = result.table()
    width = max(len(f"{r['label']} [{r['unit']}]") for r in rows)
    lines = []
    for axis in dict.fromkeys(r["axis"] for r in rows):
        lines.append(f"axis {axis}")
        lines.append(f"  {'quantity':<{width}}  {'before':>10}  {'after':>10}")
        for r in rows:
            if r["axis"] == axis:
                label = f"{r['label']} [{r['unit']}]"
                lines.append(f"  {label:<{width}}  {_fmt(r['before']):>10}  {_fmt(r['after']):>10}")
        lines.append("")
    for key, a, b in result.changed():
        lines.append(f"tuned {key}: {_fmt(a)} -> {_fmt(b)}")
    lines.append(f"binding: {result.binding}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    import json
    import sys

    from mlrt_design import _validate as v
    from mlrt_design._atomic import write_bytes_atomically
    from mlrt_design.cli._paths import require_output_file
    from mlrt_design.cli._progress import Progress
    from mlrt_design.config import load_config
    from mlrt_design.design.tuning import tune

    config = load_config(args.config)
    if args.band_hz is not None:
        v.positive("--band-hz", args.band_hz)
    out = require_output_file(args.out, "--out", ".toml")
    frf = None
    if args.frf is not None:  # a bad file: exit 2 before the synthesis
        from mlrt_design.design.frf import read_frf
        from mlrt_design.design.frf_checks import usable_points

        frf = read_frf(args.frf)
        usable_points(config, frf)
    result = tune(config, progress=Progress(), band_hz=args.band_hz, frf=frf)
    if args.json:
        print(json.dumps(result.to_dict(), indent=2, allow_nan=False))
    else:
        print(format_table(result))
        if result.frf is not None:
            from mlrt_design.design.frf_checks import format_frf_checks

            print("\n" + format_frf_checks(result.frf))
    if not result.feasible:
        print(f"mlrt-design tune: no design meets the constraints; {result.binding}", file=sys.stderr)
        return 1
    write_bytes_atomically(out, result.to_toml(args.config).encode("utf-8"))
    print(f"mlrt-design tune: wrote {out}", file=sys.stderr)
    return 0
