"""`mlrt-design check`: design every axis and evaluate the design conditions (the CI gate).

Exit 0 when every check passes, 1 when any fails (each failure named on stderr), 2 on bad input.
"""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from mlrt_design.cli import add_config_option

    add_config_option(parser)
    parser.add_argument("--json", action="store_true", help="print the full report as JSON on stdout")


def _fmt(x) -> str:
    if isinstance(x, bool) or x is None:
        return str(x)
    if isinstance(x, int):
        return str(x)
    if isinstance(x, float):
        return f"{x:.4g}"
    if isinstance(x, (list, tuple)):
        return "[" + ", ".join(_fmt(v) for v in x) + "]"
    return str(x)


def format_table(report) -> str:
    """The readable summary: per-axis key numbers, then every check with PASS/FAIL."""
    lines = []
    head = f"{'axis':<6} {'fc [Hz]':>8} {'PM [°]':>7} {'PM_s [°]':>8} {'fc_s [Hz]':>9} {'DOB [Hz]':>8} "
    head += f"{'DOB st.':>7} {'ILC':>7} {'ILC_s':>7} {'lifted':>7}"
    lines.append(head)
    for axis, d in report.axes.items():
        lines.append(
            f"{axis:<6} {d.pid.continuous.crossover_hz:8.3f} {d.pid.continuous.phase_margin_deg:7.2f} "
            f"{d.pid.sampled.phase_margin_deg:8.2f} {d.pid.sampled.crossover_hz:9.3f} "
            f"{d.dob.bandwidth_hz:8.2f} {str(d.dob.sampled_stable):>7} {d.ilc.continuous.norm:7.4f} "
            f"{d.ilc.sampled.norm:7.4f} {d.ilc.lifted_norm:7.4f}"
        )
    lines.append("")
    width = max(len(c.name) for c in report.checks)
    for c in report.checks:
        status = "PASS" if c.passed else "FAIL"
        lines.append(f"{status}  {c.name:<{width}}  value {_fmt(c.value):>12}  limit {_fmt(c.limit)}")
    for note in report.notes:
        lines.append(f"note: {note}")
    n_fail = len(report.failed)
    lines.append("")
    lines.append(
        "all design checks passed" if report.ok else f"{n_fail} of {len(report.checks)} checks FAILED"
    )
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    import json
    import sys

    from mlrt_design.config import load_config
    from mlrt_design.design import run_checks

    config = load_config(args.config)
    report = run_checks(config)
    if args.json:
        print(json.dumps(report.to_dict(), indent=2, allow_nan=False))
    else:
        print(format_table(report))
    for c in report.failed:
        print(
            f"mlrt-design check: FAILED {c.name}: value {_fmt(c.value)}, limit {_fmt(c.limit)} ({c.description})",
            file=sys.stderr,
        )
    return 0 if report.ok else 1
