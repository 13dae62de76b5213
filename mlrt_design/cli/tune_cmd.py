"""`mlrt-design tune`: synthesise the observer and the learning law, write the tuned configuration.

Prints a before/after table per axis (or --json), writes the tuned configuration as a
complete commented TOML file (atomically: a temporary file in the same folder, then a rename).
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
    result = tune(config, progress=Progress(), band_hz=args.band_hz)
    if args.json:
        print(json.dumps(result.to_dict(), indent=2, allow_nan=False))
    else:
        print(format_table(result))
    if not result.feasible:
        print(f"mlrt-design tune: no design meets the constraints; {result.binding}", file=sys.stderr)
        return 1
    write_bytes_atomically(out, result.to_toml(args.config).encode("utf-8"))
    print(f"mlrt-design tune: wrote {out}", file=sys.stderr)
    return 0
