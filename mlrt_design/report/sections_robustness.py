"""The robustness section (``mlrt-design report --montecarlo N``): built tables under the nominal design.

From a finished Monte-Carlo study (`robustness.run_montecarlo`, run by `collect`): the yield with
its confidence interval; each metric's distribution over the built tables against its limit
(a metric evaluated on every axis shown once, on its worst axis); the checks that fail and the
tolerances that drive them (Spearman's ρ); and, when nothing fails, the tolerances that drive
the metrics nearest their limits. Everything shown is in the study's summary.json; nothing is
computed here.
"""

from __future__ import annotations

from typing import Any

from mlrt_design.report.document import Limit, Prose, Quantity, Section, Table, Text
from mlrt_design.report.labels import AXIS_LABELS

__all__ = ["metric_families", "robustness_section"]

_UNITS = {"deg": "°", "-": "", "A": "A"}
#: metrics ranked when no check fails: the families whose worst sample is nearest its limit
N_NEAR_LIMIT = 3
_DISPLAY = {"m": ("µm", 1e6), "rad": ("mrad", 1e3)}


def _split(column: str) -> tuple[str, str]:
    """``m.z.pid_pm`` → (``z``, ``pid_pm``); ``m.wrench_map.condition_number`` → ("", itself)."""
    body = column.removeprefix("m.")
    head, _, rest = body.partition(".")
    return (head, rest) if head in AXIS_LABELS and rest else ("", body)


def _limit_of(family: str, limits: dict[str, Any]) -> dict[str, Any] | None:
    return limits.get(family) or limits.get(family.rsplit(".", 1)[-1])


def _badness(value: float | None, meta: dict[str, Any] | None) -> float:
    """Larger is worse: how a worst sample compares with its limit, in the check's sense."""
    if value is None:
        return float("-inf")
    if meta is None:
        return value
    sense, limit = meta["sense"], meta["limit"]
    if sense == "in":
        mid = 0.5 * (limit[0] + limit[1])
        return abs(value - mid)
    return value if sense in ("<", "<=") else -value


def metric_families(summary: dict[str, Any]) -> list[dict[str, Any]]:
    """One entry per metric family: its worst axis's column, the quantiles, worst sample and limit.

    Returns ``[{"family", "axis", "column", "quantiles", "worst", "limit"}]`` in the summary's
    order; ``axis`` is "" for a machine-wide metric. The worst axis is the one whose worst sample
    is farthest on the wrong side (towards or past the limit).
    """
    limits = summary.get("limits", {})
    groups: dict[str, list[tuple[str, str]]] = {}
    for column in summary.get("metrics", {}):
        axis, family = _split(column)
        groups.setdefault(family, []).append((axis, column))
    out = []
    for family, members in groups.items():
        meta = _limit_of(family, limits)

        def worst_value(column: str) -> float | None:
            w = summary.get("worst", {}).get(column) or []
            return w[0]["value"] if w else None

        axis, column = max(members, key=lambda m: _badness(worst_value(m[1]), meta))
        worst = (summary.get("worst", {}).get(column) or [None])[0]
        out.append(
            {
                "family": family,
                "axis": axis,
                "column": column,
                "quantiles": summary["metrics"][column]["quantiles"],
                "worst": worst,
                "limit": meta,
            }
        )
    return out


def _display(family: str, meta: dict[str, Any] | None) -> tuple[str, float]:
    if family.endswith((".e_rms", ".e_max")):
        from mlrt_design.sim import get_scenario

        scenario = family.split(".")[-2]
        return _DISPLAY[get_scenario(scenario).unit]
    return (_UNITS.get(meta.get("unit", ""), meta.get("unit", "")) if meta else ""), 1.0


def _q(value: float | None, unit: str, factor: float) -> Quantity:
    return Quantity(None if value is None else value * factor, unit)


def _limit_cell(meta: dict[str, Any] | None, unit: str) -> Limit | Text:
    if not meta:
        return Text("—")
    limit = meta["limit"]
    if meta["sense"] == "in":
        return Limit("in", (Quantity(limit[0], unit), Quantity(limit[1], unit)))
    return Limit(meta["sense"], Quantity(limit, unit))


def _ranking_rows(name: str, ranking: list[dict[str, Any]], top: int = 3) -> list[tuple]:
    rows = []
    for r in [r for r in ranking if r["rho"] is not None][:top]:
        rows.append(
            (
                Text(name),
                Text(r["input"].removeprefix("tol.")),
                Quantity(r["rho"], digits=2),
                Quantity(r["pvalue"], digits=2),
                Quantity(r["n"]),
            )
        )
    return rows


def robustness_section(data, figures: dict) -> Section | None:
    """The section, or None when the report ran no Monte-Carlo study."""
    result = getattr(data, "robustness", None)
    if result is None:
        return None
    s = result.summary
    y = s["yield"]
    n = s["samples"]
    failing = [(k, v) for k, v in s["checks"].items() if v["passed"] < n]
    failing.sort(key=lambda kv: kv[1]["passed"])
    sec = Section("Robustness: built tables", "robustness")
    sec.add(
        Prose(
            "robustness",
            {
                "n": n,
                "passed": y["passed"],
                "fraction": Quantity(100 * y["fraction"], "%", 3),
                "low": Quantity(100 * y["low"], "%", 3),
                "high": Quantity(100 * y["high"], "%", 3),
                "confidence": Quantity(100 * y["confidence"], "%", 2),
                "method": "Wilson score" if y["method"] == "wilson" else "Clopper–Pearson",
                "n_failing": len(failing),
                "folder": str(result.out.name),
            },
        )
    )
    if failing:
        sec.add(
            Table(
                ("failing check", "tables passing", "fraction"),
                tuple(
                    (
                        Text(k.removeprefix("pass.")),
                        Quantity(v["passed"]),
                        Quantity(100 * v["fraction"], "%", 3),
                    )
                    for k, v in failing
                ),
                caption="Checks that fail on at least one built table.",
                status=tuple(False for _ in failing),
            )
        )
    rows = []
    for fam in metric_families(s):
        unit, factor = _display(fam["family"], fam["limit"])
        q = fam["quantiles"]
        worst = fam["worst"]
        rows.append(
            (
                Text(fam["family"]),
                Text(AXIS_LABELS.get(fam["axis"], "—") if fam["axis"] else "—"),
                _q(q.get("0.05"), unit, factor),
                _q(q.get("0.5"), unit, factor),
                _q(q.get("0.95"), unit, factor),
                _q(None if worst is None else worst["value"], unit, factor),
                Quantity(None if worst is None else int(worst["index"])),
                _limit_cell(fam["limit"], unit),
            )
        )
    sec.add(
        Table(
            ("metric", "worst axis", "5 %", "median", "95 %", "worst", "worst sample", "limit"),
            tuple(rows),
            caption=f"Distributions over the {n} built tables: quantiles of each metric on its worst axis, "
            "the worst sample and the index that reproduces it.",
        )
    )
    ranking_rows: list[tuple] = []
    for check, entry in s.get("sensitivity", {}).items():
        ranking_rows.extend(_ranking_rows(check.removeprefix("pass."), entry["ranking"]))
    caption = (
        "Tolerances that drive each failing check: Spearman's rank correlation ρ with its margin (top 3)."
    )
    if not ranking_rows:
        from mlrt_design.robustness.sweep import relative_margin  # (pyarrow only with a study)

        # nothing fails: the watched metrics' rankings (summary "sensitivity_metrics"), for the
        # worst axis of the families nearest their limits
        watched = s.get("sensitivity_metrics") or {}
        near = sorted(
            (relative_margin(f["worst"]["value"], f["limit"]["limit"], f["limit"]["sense"]), f["column"])
            for f in metric_families(s)
            if f["column"] in watched and f["limit"] and f["worst"] is not None
        )
        for _, column in near[:N_NEAR_LIMIT]:
            ranking_rows.extend(_ranking_rows(column.removeprefix("m."), watched[column]))
        caption = (
            "No check fails, so no failure can be ranked: the tolerances that drive the metrics nearest "
            "their limits instead (Spearman's ρ, top 3)."
        )
    if ranking_rows:
        sec.add(
            Table(
                ("metric or check", "tolerance", "ρ", "p-value", "tables"),
                tuple(ranking_rows),
                caption=caption,
            )
        )
    for key in ("robustness_distributions", "robustness_sensitivity"):
        if key in figures:
            sec.add(figures[key])
    return sec
