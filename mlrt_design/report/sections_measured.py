"""The "model against measurement" section (``mlrt-design report --measured FILE [--calibrated]``).

From `report.measured.MeasurementData`: the measured cells against the default simulated table and,
when calibrated, the identified parameters with their intervals, the calibrated table's cells, the
cells no parameter in bounds reconciles with what each points at, and the calibrated model's
predictions of M1–M4 on every experiment beside the default model's own. Nothing is computed here.
"""

from __future__ import annotations

from mlrt_design._display import DISPLAY_UNITS
from mlrt_design.config.experiments import result_tables
from mlrt_design.report.document import Prose, Quantity, Section, Table, Text

__all__ = ["measurement_section"]


def _range(ratios) -> tuple[Quantity, Quantity]:
    values = [r for r in ratios if r]
    if not values:
        return Quantity(None), Quantity(None)
    return Quantity(min(values), digits=3), Quantity(max(values), digits=3)


def _e_rms(indices, unit: str) -> Quantity | Text:
    if indices is None:
        return Text("diverged")
    return Quantity(indices.e_rms * DISPLAY_UNITS[unit][1], digits=3, fixed=True)


def measurement_section(data, figures: dict) -> Section | None:
    """The section, or None when the report was collected without measured data."""
    m = getattr(data, "measurement", None)
    if m is None:
        return None
    from mlrt_design.calibration.problem import MODEL_SPREAD
    from mlrt_design.calibration.result import RECONCILED_FACTOR

    sec = Section("The model against measurement", "measurement")
    cal = m.calibration
    default_low, default_high = _range(r.ratio for r in m.default.residuals)
    context = {
        "n_cells": len(m.measured),
        "source": m.measured.source,
        "signal": "median-filtered sensor signal the controller saw"
        if data.config.dataset.index_signal == "sensor"
        else "true position (config.dataset.index_signal)",
        "default_low": default_low,
        "default_high": default_high,
        "calibrated": cal is not None,
        "factor": Quantity(RECONCILED_FACTOR, digits=2),
        "spread": Quantity(100 * MODEL_SPREAD, "%", 2),
    }
    if cal is not None:
        cells = cal.cells()
        fitted = [c for c in cells if c["used"] == "fitted"]
        low, high = _range(c["ratio_calibrated"] for c in fitted)
        m1_missed = [c for c in fitted if c["controller"] == "M1" and not c["reconciled"]]
        context.update(
            n_parameters=len(cal.estimates),
            method=cal.to_dict()["method"],
            seconds=Quantity(data.timing.get("measurement"), "s", 3),
            n_fitted=len(fitted),
            fitted_low=low,
            fitted_high=high,
            n_reconciled=sum(1 for c in fitted if c["reconciled"]),
            target_met=not m1_missed,
            missed=", ".join(f"{c['scenario']} {c['index']}" for c in m1_missed),
            chi2=Quantity(cal.residual_variance, digits=3),
            dof=cal.dof,
            not_pinned=", ".join(f"`{e.key}`" for e in cal.estimates if not e.pinned),
        )
    sec.add(Prose("measured", context))
    if cal is not None:
        sec.add(
            Table(
                tuple(cal.PARAMETER_HEADER),
                tuple(tuple(Text(str(c)) for c in row) for row in cal.parameter_rows()),
                caption="Identified parameters: configured and calibrated values, 95 % intervals (conditional on "
                "the cells' spread), and whether the data pin each down. The data set's controller assumptions "
                "are kept in `[dataset]` and never change the configured design.",
            )
        )
        sec.add(
            Table(
                tuple(cal.CELL_HEADER),
                tuple(tuple(Text(str(c)) for c in row) for row in cal.cell_rows()),
                caption="Every measured cell against the default and the calibrated simulated table (µm or mrad); "
                "fitted cells are in the fit, held-out ones only predicted.",
                status=tuple(c["reconciled"] for c in cells),
            )
        )
        bad = cal.unreconciled()
        if bad:
            sec.add(
                Table(
                    ("controller", "experiment", "index", "calibrated / measured", "points at"),
                    tuple(
                        (
                            Text(c["controller"]),
                            Text(c["scenario"]),
                            Text(c["index"]),
                            Quantity(c["ratio_calibrated"], digits=3),
                            Text(c["points_at"]),
                        )
                        for c in bad
                    ),
                    caption=f"Cells no parameter in bounds brings within a factor {RECONCILED_FACTOR:g}, and the "
                    "term each residual points at (read from the experiment and the residual's sign).",
                )
            )
    else:
        rows = []
        for r in m.default.residuals:
            name, factor = DISPLAY_UNITS[r.unit]
            rows.append(
                (
                    Text(r.controller),
                    Text(r.scenario),
                    Text(r.index),
                    Quantity(r.measured * factor, name, 4),
                    Quantity(None if r.simulated is None else r.simulated * factor, name, 4),
                    Quantity(r.ratio, digits=3),
                )
            )
        sec.add(
            Table(
                ("controller", "experiment", "index", "measured", "default model", "simulated / measured"),
                tuple(rows),
                caption="Every measured cell against the default simulated table.",
            )
        )
    sec.add(figures.get("measured_calibration"), figures.get("measured_comparison"))
    sec.add(*(figures[k] for k in sorted(figures) if k.startswith("measured_overlay_")))
    if cal is not None and m.predicted and m.default_indices:
        _prediction_tables(sec, data, m)
    return sec


def _prediction_tables(sec: Section, data, m) -> None:
    measured_cells = {
        (c.controller, c.scenario) for c in m.measured if c.index == "e_rms" and c.trial is None
    }
    controllers = list(dict.fromkeys(c for c, _ in m.predicted))
    for _key, title, scenarios in result_tables():
        present = [s for s in scenarios if any(s == sc for _, sc in m.predicted)]
        if not present:
            continue
        unit = data.paper.get(controllers[0], present[0]).unit
        header = ["controller"]
        for s in present:
            header += [
                f"{s} default [{DISPLAY_UNITS[unit][0]}]",
                f"{s} calibrated [{DISPLAY_UNITS[unit][0]}]",
            ]
        body = []
        for c in controllers:
            row: list = [Text(c)]
            for s in present:
                predicted = _e_rms(m.predicted.get((c, s)), unit)
                if (c, s) not in measured_cells and isinstance(predicted, Quantity):
                    predicted = Text(f"{predicted} (prediction)")
                row += [_e_rms(m.default_indices.get((c, s)), unit), predicted]
            body.append(tuple(row))
        sec.add(
            Table(
                tuple(header),
                tuple(body),
                caption=f"{title}: last-trial e_RMS from the sensor signal, the default model's own claim and the "
                "calibrated model's; cells whose e_RMS the data set does not contain are predictions (marked).",
            )
        )
