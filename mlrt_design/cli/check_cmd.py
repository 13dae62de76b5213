"""`mlrt-design check`: design every axis and evaluate the design conditions (the CI gate).

Exit 0 when every check passes, 1 when any fails (each failure named on stderr), 2 on bad input.
"""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from mlrt_design.cli import add_config_option

    add_config_option(parser)
    parser.add_argument("--json", action="store_true", help="print the full report as JSON on stdout")
    parser.add_argument(
        "--frf",
        metavar="FILE",
        default=None,
        help="also evaluate the design on a measured plant FRF (CSV, `frf`)",
    )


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


def format_table(report, lag_s: float | None = None) -> str:
    """The readable summary: per-axis key numbers, then every check with PASS/FAIL.

    lag_s: the sampled loops' measurement lag [s] (`design.measurement_lag`), for the table title."""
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
    lines.extend(_method_table(report, lag_s))
    lines.append("")
    lines.extend(_dob_table(report))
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


def _db(x: float) -> str:
    return f"{x:7.2f}" if x == x and abs(x) != float("inf") else f"{'inf' if x > 0 else '-inf':>7}"


def _method_table(report, lag_s: float | None = None) -> list[str]:
    """Sampled margins of one axis's PID for every discretisation method (the other axes are θ-scaled)."""
    axis = "z" if "z" in report.axes else next(iter(report.axes))
    pid = report.axes[axis].pid
    lag = "" if lag_s is None else f", median-filter lag {1e3 * lag_s:.2g} ms"
    lines = [
        f"PID loop of axis {axis}, continuous and sampled by each method "
        f"(same gains, {pid.delay_samples} samples delay{lag}; configured: {pid.discretization})",
        f"{'method':<15} {'fc [Hz]':>8} {'PM [°]':>7} {'GM+ [dB]':>8} {'GM- [dB]':>8} {'Ms':>6} {'Mt':>6} "
        f"{'DM [ms]':>7} {'OS [%]':>7}",
    ]
    for r in pid.method_table():
        lines.append(
            f"{r['method']:<15} {r['crossover_hz']:8.3f} {r['phase_margin_deg']:7.2f} "
            f"{_db(r['gain_margin_upper_db']):>8} {_db(r['gain_margin_lower_db']):>8} "
            f"{r['sensitivity_peak']:6.3f} {r['complementary_peak']:6.3f} {1e3 * r['delay_margin_s']:7.2f} "
            f"{r['overshoot_pct']:7.1f}"
        )
    return lines


def _sigma(x: float) -> str:
    return "unbounded" if x == float("inf") else f"{x:.4g}"


def _dob_table(report) -> list[str]:
    axis = "z" if "z" in report.axes else next(iter(report.axes))
    dob = report.axes[axis].dob
    c = dob.configured
    lines = [
        f"observer of axis {axis}: σ = {dob.sigma:g} rad/s (σ/2π = {dob.bandwidth_hz:.1f} Hz; effective "
        f"bandwidth D → D̂ with the {dob.velocity_filter_hz:g} Hz velocity filter "
        f"{c.effective_bandwidth_hz:.1f} Hz sampled, {c.effective_bandwidth_continuous_hz:.1f} Hz continuous)",
        "  sampled loop PM / Ms / stable:",
    ]
    for label, m in (("configured delay", c.sampled), ("one more sample", c.sampled_one_delay)):
        lines.append(f"  {label:<17} {m.phase_margin_deg:6.2f}° / {m.sensitivity_peak:6.3f} / {m.stable}")
    lines.append(
        f"  largest σ [rad/s] keeping PM ≥ {dob.min_phase_margin_deg:g}°: {_sigma(c.max_sigma)} "
        f"(+1 sample: {_sigma(c.max_sigma_one_delay)}); keeping Ms ≤ {dob.max_sensitivity:g}: "
        f"{_sigma(c.max_sigma_ms)} (+1 sample: {_sigma(c.max_sigma_ms_one_delay)})"
    )
    return lines


def run(args: argparse.Namespace) -> int:
    import json
    import sys

    from mlrt_design.config import load_config
    from mlrt_design.design import measurement_lag

    config = load_config(args.config)
    frf = _frf_report(config, args.frf)  # a bad file: exit 2 before the design work
    report = _gate(config)
    if args.json:
        d = report.to_dict() if frf is None else {**report.to_dict(), "frf": frf.to_dict()}
        print(json.dumps(d, indent=2, allow_nan=False))
    else:
        print(format_table(report, measurement_lag(config)))
        if frf is not None:
            from mlrt_design.design.frf_checks import format_frf_checks

            print("\n" + format_frf_checks(frf))
    failed = report.failed + (() if frf is None else frf.failed)
    for c in failed:
        print(
            f"mlrt-design check: FAILED {c.name}: value {_fmt(c.value)}, limit {_fmt(c.limit)} ({c.description})",
            file=sys.stderr,
        )
    return 0 if not failed else 1


def _gate(config):
    """`design.run_checks(config)`, kept in the content-addressed result cache (`_resultcache`:
    keyed on the configuration's digest, this package's code and data and the libraries'
    versions, so a changed input is computed again; the loaded report is the pickled one,
    bit-identical). ``MLRT_DESIGN_RESULT_CACHE=off`` computes it every time."""
    from mlrt_design._resultcache import cached
    from mlrt_design.design import run_checks

    return cached("run_checks", lambda: run_checks(config), config)


def _frf_report(config, path):
    """The design conditions on the measured FRF in `path` (`design.frf_checks`), or None."""
    if path is None:
        return None
    from mlrt_design.design.frf import read_frf
    from mlrt_design.design.frf_checks import frf_checks

    return frf_checks(config, read_frf(path))
