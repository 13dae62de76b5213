"""`mlrt-design sweep`: the design conditions (and optionally experiments) over a grid of keys.

Exit 0 when the sweep completes (whatever is feasible); 1 when ``--min-feasible F`` is given and
fewer than that fraction of the points pass every check; 2 on bad input (a key or value the
configuration rejects, named), an unreachable scheduler included.
"""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from mlrt_design.cli import add_config_option, add_executor_options

    add_config_option(parser)
    parser.add_argument(
        "--set",
        metavar="KEY=SPEC",
        action="append",
        default=[],
        dest="axes_set",
        help="an axis: KEY=start:stop:num (linspace), KEY=start:stop:num:log (geomspace) or KEY=a,b,c; "
        "repeat for a grid, e.g. --set observer.sigma=200:2000:10 --set ilc.k_p=0.05,0.2,0.5",
    )
    parser.add_argument("--axes", metavar="FILE", default=None, help="a TOML file with an [axes] table")
    parser.add_argument(
        "--experiments",
        metavar="LIST",
        default="",
        help="comma-separated experiments run at every point (e.g. track1-complex,circle); default none",
    )
    parser.add_argument(
        "--controllers", metavar="LIST", default="M4", help="controllers of the experiments (default M4)"
    )
    parser.add_argument(
        "--out", metavar="DIR", default=None, help="the study folder (required unless --resume)"
    )
    parser.add_argument("--resume", metavar="DIR", default=None, help="finish the sweep in DIR")
    add_executor_options(parser, "the sweep's points")
    parser.add_argument("--chunk-size", metavar="N", type=int, default=None, help="points per chunk")
    parser.add_argument(
        "--min-feasible",
        metavar="F",
        type=float,
        default=None,
        help="exit 1 when fewer than this fraction of the points pass every check (default: no condition)",
    )
    parser.add_argument("--no-figures", action="store_true", help="do not draw figures/*.png")
    parser.add_argument(
        "--json", action="store_true", help="print summary.json on stdout instead of the table"
    )


_AXES = ("x", "y", "z", "alpha", "beta", "gamma")


def _list(text: str) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()]


def format_summary(result) -> str:
    """Points, the feasible count, each key's feasible values, and the checks that fail most."""
    s = result.summary
    n = s["samples"]
    lines = [
        f"{n} points over " + " × ".join(f"{k} ({len(v)})" for k, v in result.axes.items()),
        f"feasible (every check passes): {result.feasible} of {n} ({100 * s['yield']['fraction']:.1f} %)",
    ]
    if result.feasible:
        frame = result.to_pandas([f"set.{k}" for k in result.axes] + ["passed"])
        ok = frame[frame["passed"]]
        for key, axis_values in result.axes.items():
            feasible = set(ok[f"set.{key}"].tolist())
            values = [v for v in axis_values if v in feasible]  # in the axis's order
            shown = ", ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in values[:12])
            more = "" if len(values) <= 12 else f", … ({len(values)} values)"
            lines.append(f"  {key}: feasible at {shown}{more}")
    undesignable = s.get("undesignable") or {}
    if undesignable.get("points"):
        first = undesignable["first"]
        lines.append(
            f"no design could be made at {undesignable['points']} points (first, point {first['index']}: "
            f"{first['error']})"
        )
    # a check made on every axis is one line: its name without the axis, and the axes failing
    families: dict[str, tuple[list[str], int]] = {}
    for name, v in s["checks"].items():
        if v["passed"] < n:
            head, _, rest = name.removeprefix("pass.").partition(".")
            axis, family = (head, rest) if head in _AXES and rest else ("", name.removeprefix("pass."))
            axes, worst = families.get(family, ([], 0))
            families[family] = ([*axes, axis] if axis else axes, max(worst, n - v["passed"]))
    if families:
        lines.append("checks that fail somewhere (most points failing on one axis):")
        for family, (axes, worst) in sorted(families.items(), key=lambda kv: -kv[1][1]):
            on = f" on {', '.join(axes)}" if axes else ""
            lines.append(f"  {family}{on}: {worst}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    import json
    import sys

    from mlrt_design._validate import fail, in_range
    from mlrt_design.cli._progress import Progress
    from mlrt_design.config import load_config
    from mlrt_design.robustness import load_axes, parse_set, resume_sweep, run_sweep
    from mlrt_design.study import make_executor

    if args.min_feasible is not None:
        in_range("--min-feasible", args.min_feasible, 0.0, 1.0)
    if args.resume is not None:
        if args.out is not None or args.axes_set or args.axes or args.config:
            fail("--resume", "given alone (the folder holds the sweep's axes and configuration)", args.resume)
        executor = make_executor(args.workers, args.scheduler, timeout=args.connect_timeout)
        result = resume_sweep(args.resume, executor=executor, progress=Progress())
    else:
        if args.out is None:
            fail("--out", "a folder for the sweep (or --resume DIR)", None)
        axes: dict = {}
        if args.axes:
            axes.update(load_axes(args.axes))
        for spec in args.axes_set:
            key, values = parse_set(spec)
            if key in axes:
                fail("--set", "each key once", key)
            axes[key] = values
        if not axes:
            fail("--set", "at least one axis (--set KEY=SPEC or --axes FILE)", None)
        config = load_config(args.config)
        executor = make_executor(args.workers, args.scheduler, timeout=args.connect_timeout)
        result = run_sweep(
            config,
            axes,
            out=args.out,
            experiments=_list(args.experiments),
            controllers=_list(args.controllers),
            executor=executor,
            progress=Progress(),
            chunk_size=args.chunk_size,
        )
    if not args.no_figures:
        from mlrt_design.plotting.sweep import write_sweep_figures

        write_sweep_figures(result, result.out / "figures")
    if args.json:
        print(json.dumps(result.summary, indent=2, allow_nan=False))
    else:
        print(format_summary(result))
    print(
        f"wrote {result.out}/ ({result.computed} points computed, {result.reused} reused, "
        f"{result.elapsed:.1f} s on {result.executor})",
        file=sys.stderr,
    )
    if args.min_feasible is not None and result.summary["yield"]["fraction"] < args.min_feasible:
        print(
            f"mlrt-design sweep: feasible fraction {result.summary['yield']['fraction']:.3f} "
            f"below --min-feasible {args.min_feasible:g}",
            file=sys.stderr,
        )
        return 1
    return 0
