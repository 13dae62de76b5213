"""The design-check section: every check of `design.run_checks` as a `CheckView`, per axis and
for the whole machine, the failing ones first."""

from __future__ import annotations

from mlrt_design.report.document import (
    CheckView,
    Flagged,
    Limit,
    Paragraph,
    Prose,
    Quantity,
    Section,
    Table,
    Text,
)
from mlrt_design.report.labels import AXIS_LABELS

__all__ = ["check_view", "check_section"]


def check_view(check) -> CheckView:
    """A `design.Check` as the report shows it; the limit's sense is the check's own `sense`."""
    limit = check.limit
    if check.sense == "in":
        bound = (Quantity(limit[0]), Quantity(limit[1]))
    else:
        bound = Quantity(limit)
    return CheckView(
        check.name, Quantity(check.value), Limit(check.sense, bound), bool(check.passed), check.description
    )


def _row(v: CheckView) -> tuple:
    return (Text(v.name), v.value, v.limit, Text(v.description))


def check_section(data) -> Section:
    """Verdict, failing checks, per-axis and machine-wide checks, notes, diverged runs."""
    report = data.checks
    views = [check_view(c) for c in report.checks]
    failed = [v for v in views if not v.passed]
    sec = Section("Design checks", "checks")
    sec.add(Prose("checks_verdict", {"n_checks": len(views), "n_failed": len(failed)}))
    if failed:
        sec.add(
            Table(
                ("failing check", "value", "limit", "what it checks"),
                tuple(_row(v) for v in failed),
                status=tuple(False for _ in failed),
            )
        )
    diverged = data.paper.diverged
    if diverged:
        sec.add(
            Prose(
                "diverged_runs",
                {
                    "runs": [
                        (r.controller, r.scenario, Quantity(r.diverged_at, "s", 3, fixed=True))
                        for r in diverged
                    ]
                },
            )
        )
    axes = list(report.axes)
    kinds: dict[str, dict[str, CheckView]] = {}
    machine = []
    for v in views:
        head, _, rest = v.name.partition(".")
        if head in report.axes:
            kinds.setdefault(rest, {})[head] = v
        else:
            machine.append(v)
    rows, status = [], []
    for kind, per_axis in kinds.items():
        first = next(iter(per_axis.values()))
        cells = [Text(kind), first.limit]
        for a in axes:
            v = per_axis.get(a)
            cells.append(Quantity(None) if v is None else Flagged(v.value, v.passed))
        cells.append(Text(first.description))
        rows.append(tuple(cells))
        status.append(all(v.passed for v in per_axis.values()))
    sec.add(
        Table(
            ("check", "limit", *(AXIS_LABELS[a] for a in axes), "what it checks"),
            tuple(rows),
            caption="Per-axis checks: the value on each axis (✗ marks a failing axis) against the limit.",
            status=tuple(status),
        )
    )
    if machine:
        sec.add(
            Table(
                ("check", "value", "limit", "what it checks"),
                tuple(_row(v) for v in machine),
                caption="Checks of the whole machine.",
                status=tuple(v.passed for v in machine),
            )
        )
    for note in report.notes:
        sec.add(Paragraph(f"Note: {note}"))
    return sec
