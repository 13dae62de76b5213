"""What a calibration found: estimates with intervals, identifiability, residuals before and after.

`CalibrationResult.to_toml` writes the calibrated configuration: the input configuration with
only the fitted `[simulation]` keys and the data set's controller assumptions (`[dataset]`)
changed, each changed key headed by a comment saying where its value came from.
"""

from __future__ import annotations

import json
import math
import textwrap
from dataclasses import dataclass, field
from typing import Any, ClassVar

from mlrt_design._display import DISPLAY_UNITS, format_value, html_table, records_frame
from mlrt_design.calibration.parameters import apply_parameters, get_parameter
from mlrt_design.config import Config
from mlrt_design.measured.compare import Comparison, compare
from mlrt_design.measured.indices import MeasuredIndices
from mlrt_design.sim.controllers import get_controller
from mlrt_design.sim.scenarios import get_scenario

__all__ = [
    "CalibrationResult",
    "ParameterEstimate",
    "StartRecord",
    "RECONCILED_FACTOR",
    "WEAK_DIRECTION",
    "PERIODIC_CREST",
    "diagnosis",
]

#: a cell is reconciled when simulated and measured agree within this factor (either way)
RECONCILED_FACTOR = 1.5
#: a singular value of the range-scaled whitened Jacobian below this is a direction the data
#: cannot see (the residuals move by less than one model spread across the whole bounds)
WEAK_DIRECTION = 1.0
SIDE_TITLES = {
    "input": "table, input side (the observer sees it)",
    "measurement": "table, measurement side (the observer does not see it)",
    "dataset-controller": "assumption about the data set's controller (not the configured design)",
}


@dataclass(frozen=True)
class ParameterEstimate:
    """One identified parameter: value and 95 % interval [unit], its bounds, and whether the data pin it down.

    Attributes
    ----------
    name : str
        The parameter's short name (`CalibrationParameter.name`).
    key : str
        The dotted configuration key it sets.
    unit : str
        SI unit of the key.
    side : str
        "input", "measurement" or "dataset-controller" (`CalibrationParameter.side`).
    value : float
        The estimate [unit].
    low, high : float
        The 95 % interval, clipped to the bounds [unit]; the bounds when the interval is
        unbounded.
    bound_low, bound_high : float
        The parameter's physical bounds [unit].
    pinned : bool
        Reached, and its interval at most half its bounds' range wide (in the search
        coordinate).
    reached : bool
        Some fitted cell depends on it.
    at_bound : str
        "lower", "upper" or "": the estimate sits on a bound (the data ask for a value the
        bounds do not allow, or, at the lower bound, for as little as possible).
    reason : str
        Why the bounds are what they are.
    display : tuple[float, str]
        (factor, unit) for tables (`shown`).
    """

    name: str
    key: str
    unit: str
    side: str
    value: float
    low: float
    high: float
    bound_low: float
    bound_high: float
    pinned: bool
    reached: bool
    at_bound: str
    reason: str
    display: tuple[float, str]

    def shown(self, value: float) -> str:
        factor, unit = self.display
        return f"{value * factor:.3g} {unit}"

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "key": self.key,
            "unit": self.unit,
            "side": self.side,
            "value": self.value,
            "interval_95": [self.low, self.high],
            "bounds": [self.bound_low, self.bound_high],
            "pinned": self.pinned,
            "reached": self.reached,
            "at_bound": self.at_bound or None,
            "reason": self.reason,
        }


@dataclass(frozen=True)
class StartRecord:
    """One start of the multi-start search: its final search vector x, cost ½Σρ(r²), counts."""

    start: int
    x: tuple[float, ...]
    cost: float
    evaluations: int
    simulations: int
    message: str


#: crest factor e_M / e_RMS below which a measured error is read as mostly periodic: a sinusoid has
#: √2 ≈ 1.41, Gaussian noise over one trial of ~2000 samples ≈ 3–4 (√(2 ln n) for independent samples)
PERIODIC_CREST = 2.0


def _crest_note(crest: float | None) -> str:
    if crest is None or crest >= PERIODIC_CREST:
        return ""
    return (
        f"; its measured e_M/e_RMS = {crest:.2f} is that of a mostly periodic error (a sinusoid has 1.41, "
        "noise over one trial 3–4), so the missing part repeats every trial"
    )


def _term(names, name: str, missing: str, fitted: str) -> str:
    """`missing` when `name` is not among the fitted `names` (or they are unknown), else `fitted`."""
    return fitted if names is not None and name in names else missing


def diagnosis(
    controller: str,
    scenario: str,
    ratio: float | None,
    crest: float | None = None,
    fitted: tuple[str, ...] | None = None,
) -> str:
    """Which term a cell that no parameter in bounds reconciles points at (a reading of the
    residual's experiment and sign, and of the measured crest factor e_M / e_RMS of the same run
    when the data give both, not a fit). `fitted`: the parameters of the fit, so that a term the
    family has but the fit left out is named as such ("fit periodic_force_1, …")."""
    if ratio is None:
        return (
            "the run diverged on the calibrated table: the family's terms are too large for this controller"
        )
    scen, ctrl = get_scenario(scenario), get_controller(controller)
    harmonics = {"z": ("periodic_force_1", "periodic_force_2")}.get(
        scen.axis, ("periodic_torque_1", "periodic_torque_2")
    )
    periodic = (
        " (the trial-synchronous "
        + ("force" if scen.axis == "z" else "torque")
        + (
            " is fitted: its first two harmonics are not enough)"
            if fitted is not None and all(h in fitted for h in harmonics)
            else ": fit " + ", ".join(h for h in harmonics if fitted is None or h not in fitted) + ")"
        )
    )
    if ctrl.ilc and not scen.disturbances and not scen.contour:
        return (
            "the learning law the data set ran with: the learning controller removes less (or more) of "
            "the repeatable error than simulated"
            + _term(
                fitted,
                "learning_gain_scale",
                " (fit learning_gain_scale)",
                " (learning_gain_scale is fitted: the law itself differs)",
            )
            + ", or a repeatable error the family lacks"
            + periodic
        )
    if ratio > 1:
        return (
            "simulated too large where other cells needed the same terms: the experiment's own "
            "disturbance model (assumed) is too strong, or the terms differ between experiments"
        )
    axis_filter = "observer_lowpass_z" if scen.axis == "z" else "observer_lowpass_gamma"
    if scen.disturbed_by("step") and ctrl.dc:
        return (
            "the data set's observer: its D̂ (σ, filtering) rejects the step less than the simulated one"
            + _term(
                fitted,
                axis_filter,
                f" (fit {axis_filter}: one D̂ filter need not serve both axes)",
                f" ({axis_filter} is fitted: its bounds do not reach it, so σ itself differs)",
            )
        )
    if scen.disturbed_by("step"):
        return "the loop gain the data set ran with (the step peak of M1/M3 is set by the PID alone)"
    if scen.contour:
        lateral = ("lateral_radial", "lateral_anisotropic")
        if fitted is not None and all(k in fitted for k in lateral):
            force_map = (
                "an x–y force-map error beyond the first order the family has (its radial and "
                "anisotropic parts are fitted: a rotational part or higher harmonics of the position)"
            )
        else:
            force_map = (
                "an x–y force-map error (fit "
                + ", ".join(k for k in lateral if fitted is None or k not in fitted)
                + ": K·(x, y) reaches the circle)"
            )
        return (
            "a repeatable x–y error: "
            + force_map
            + ", or the lateral loops' tracking lag (the data set's gains may not be the stated ones)"
            + _crest_note(crest)
        )
    if scen.disturbed_by("complex") or scen.disturbed_by("polyfoam"):
        return (
            "the experiment's disturbance model, which is assumed (Sect. 4): its size or its spectrum"
            + _crest_note(crest)
        )
    return (
        "a repeatable error at the reference frequency, which no noise in bounds produces: the "
        "loop's tracking lag (the data set's PID gains may not be the stated ones) or a force-map "
        "error larger than assumed" + periodic + _crest_note(crest)
    )


@dataclass(frozen=True)
class CalibrationResult:
    """The outcome of `calibrate` (module docstring)."""

    config: Config
    calibrated_config: Config
    measured: MeasuredIndices
    names: tuple[str, ...]
    fitted_keys: frozenset
    holdout: tuple[str, ...]
    estimates: tuple[ParameterEstimate, ...]
    configured: dict
    singular_values: tuple[float, ...]
    directions: tuple[dict, ...]
    residual_variance: float
    dof: int
    starts: tuple[StartRecord, ...]
    unreached: tuple[str, ...]
    before: Comparison
    after: Comparison
    #: simulations of the data set's runs (each re-running the runs whose parameters changed), in
    #: this process and on the executor
    simulations: int
    #: the identifiability threshold of `weak_directions` and the figure (`WEAK_DIRECTION`)
    weak_direction: ClassVar[float] = WEAK_DIRECTION
    #: χ², AIC, AICc, BIC of the fit, with the cells m and the parameters k (`fit.information_criteria`)
    criteria: dict = field(default_factory=dict)
    #: per fitted parameter, ΔAIC of returning it alone to its configured value (`fit` docstring)
    terms: tuple = ()
    #: per requested parameter: "pinned down", "not pinned down" or "not identified", the fitted
    #: cells that reach it, and what would reach it when none does
    identifiability: tuple = ()

    @classmethod
    def build(
        cls,
        *,
        config,
        measured,
        problem,
        values,
        configured,
        estimates,
        singular_values,
        directions,
        residual_variance,
        dof,
        starts,
        unreached,
        simulations_elsewhere: int = 0,
        criteria: dict | None = None,
        terms: tuple = (),
        identifiability: tuple = (),
    ) -> CalibrationResult:
        from mlrt_design.calibration.problem import simulate_cells

        calibrated = apply_parameters(config, values)
        source = f"mlrt-design calibrate against {measured.source or 'measured indices'}: " + ", ".join(
            f"{get_parameter(n).key} = {values[n]:.4g}" for n in problem.names
        )
        calibrated = calibrated.replace(dataset={"source": source[:2000]})
        before = compare(measured, simulate_cells(config, problem.runs))
        after = compare(measured, problem.indices(values))
        keys = frozenset((c.controller, c.scenario, c.index, c.trial) for c in problem.fitted)
        return cls(
            config,
            calibrated,
            measured,
            problem.names,
            keys,
            problem.holdout,
            estimates,
            configured,
            singular_values,
            directions,
            residual_variance,
            dof,
            starts,
            unreached,
            before,
            after,
            problem.evaluations + simulations_elsewhere,
            dict(criteria or {}),
            tuple(terms),
            tuple(identifiability),
        )

    # -- queries ------------------------------------------------------------------
    def estimate(self, name: str) -> ParameterEstimate:
        for e in self.estimates:
            if e.name == name:
                return e
        raise KeyError(name)

    def is_fitted(self, residual) -> bool:
        return (residual.controller, residual.scenario, residual.index, residual.trial) in self.fitted_keys

    def cells(self) -> list[dict]:
        """One row per measured cell: measured, before and after [SI], ratios, fitted or held out,
        reconciled (within `RECONCILED_FACTOR`), and for a cell that is not, what it points at."""
        crest = self.measured_crest_factors()
        rows = []
        for b, a in zip(self.before.residuals, self.after.residuals, strict=True):
            ok = a.ratio is not None and 1 / RECONCILED_FACTOR <= a.ratio <= RECONCILED_FACTOR
            rows.append(
                {
                    "controller": a.controller,
                    "scenario": a.scenario,
                    "index": a.index + ("" if a.trial is None else f" (trial {a.trial})"),
                    "unit": a.unit,
                    "measured": a.measured,
                    "default": b.simulated,
                    "calibrated": a.simulated,
                    "ratio_default": b.ratio,
                    "ratio_calibrated": a.ratio,
                    "used": "fitted" if self.is_fitted(a) else "held out",
                    "reconciled": ok,
                    "points_at": ""
                    if ok
                    else diagnosis(
                        a.controller, a.scenario, a.ratio, crest.get((a.controller, a.scenario)), self.names
                    ),
                }
            )
        return rows

    def measured_crest_factors(self) -> dict[tuple[str, str], float]:
        """(controller, scenario) → measured e_M / e_RMS of the last trial, where the data give both."""
        values = {(c.controller, c.scenario, c.index): c.value for c in self.measured if c.trial is None}
        return {
            (c, s): values[(c, s, "e_max")] / v
            for (c, s, index), v in values.items()
            if index == "e_rms" and v > 0 and (c, s, "e_max") in values
        }

    def unreconciled(self) -> list[dict]:
        return [r for r in self.cells() if not r["reconciled"]]

    def fitted_ratio_range(self) -> tuple[float, float]:
        """(smallest, largest) calibrated / measured over the fitted cells."""
        ratios = [
            r["ratio_calibrated"] for r in self.cells() if r["used"] == "fitted" and r["ratio_calibrated"]
        ]
        return (min(ratios), max(ratios)) if ratios else (math.nan, math.nan)

    def weak_directions(self, threshold: float | None = None) -> list[dict]:
        """Parameter combinations the data cannot see: right singular vectors whose singular value
        is below `WEAK_DIRECTION`, as {parameter: weight} with the largest weights first."""
        limit = WEAK_DIRECTION if threshold is None else threshold
        out = []
        for s, d in zip(self.singular_values, self.directions, strict=False):
            if s < limit:
                out.append(
                    {"singular_value": s, "direction": dict(sorted(d.items(), key=lambda kv: -abs(kv[1])))}
                )
        return out

    # -- output -------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        lo, hi = self.fitted_ratio_range()
        return {
            "method": "scipy.optimize.least_squares (trf, soft_l1 loss, f_scale 1) on whitened log-residuals, "
            f"{len(self.starts)} starts",
            "measured": self.measured.source,
            "parameters": [e.to_dict() for e in self.estimates],
            "not_reached": list(self.unreached),
            "singular_values": list(self.singular_values),
            "weak_directions": self.weak_directions(),
            "residual_variance": self.residual_variance,
            "degrees_of_freedom": self.dof,
            "information_criteria": dict(self.criteria),
            "term_tests": [dict(t) for t in self.terms],
            "identifiability": [dict(i) for i in self.identifiability],
            "holdout": list(self.holdout),
            "fitted_ratio_range": [lo, hi],
            "cells": self.cells(),
            "starts": [
                {
                    "start": s.start,
                    "x": list(s.x),
                    "cost": s.cost,
                    "evaluations": s.evaluations,
                    "simulations": s.simulations,
                    "message": s.message,
                }
                for s in self.starts
            ],
            "simulations": self.simulations,
        }

    def to_json(self) -> str:
        from mlrt_design._json import json_safe

        return json.dumps(json_safe(self.to_dict()), indent=2, allow_nan=False)

    def to_pandas(self):
        """The residual table, one row per measured cell (SI units)."""
        return records_frame(self.cells())

    def parameters_frame(self):
        return records_frame([e.to_dict() for e in self.estimates])

    def parameter_rows(self) -> list[list[str]]:
        """Display rows: parameter, kind, configured, calibrated, 95 % interval, pinned down, note."""
        rows = []
        for e in self.estimates:
            configured = self.configured.get(e.name)
            interval = f"{e.shown(e.low)} – {e.shown(e.high)}" if e.reached else "—"
            note = {"lower": "at the lower bound", "upper": "at the upper bound"}.get(e.at_bound, "")
            if not e.pinned:
                note = (note + "; " if note else "") + "not pinned down by these data"
            configured_text = (
                "as configured (off)"
                if (
                    e.key.startswith("dataset.observer_lowpass_hz")
                    and self.config.dataset.observer_lowpass_for(
                        {"observer_lowpass_z": "z", "observer_lowpass_gamma": "gamma"}.get(e.name)
                    )
                    == 0
                    and self.config.observer.lowpass_hz == 0
                )
                else (e.shown(configured) if configured is not None else "—")
            )
            rows.append(
                [
                    e.key,
                    SIDE_TITLES[e.side],
                    configured_text,
                    e.shown(e.value),
                    interval,
                    "yes" if e.pinned else "no",
                    note,
                ]
            )
        return rows

    def criteria_text(self) -> str:
        """χ², AIC, AICc, BIC in one line ("" before any fit)."""
        c = self.criteria
        if not c:
            return ""
        return (
            f"chi2 {c['chi2']:.4g} over {c['cells']} cells, {c['parameters']} parameters: "
            f"AIC {c['aic']:.4g}, AICc {c['aicc']:.4g}, BIC {c['bic']:.4g} (lower is better, same cells only)"
        )

    def identifiability_lines(self) -> list[str]:
        """One line per requested parameter: its status and the fitted cells that reach it."""
        lines = []
        for i in self.identifiability:
            where = ", ".join(i["reached_by"]) if i["reached_by"] else "no fitted cell"
            lines.append(
                f"{i['name']}: {i['status']} (reached by {where})" + (f"; {i['note']}" if i["note"] else "")
            )
        return lines

    def term_lines(self) -> list[str]:
        """One line per fitted term: ΔAIC of dropping it back to its configured value."""
        return [
            f"{t['name']}: dropping it (back to {t['configured']:.4g}) raises chi2 by {t['delta_chi2']:.4g}, "
            f"AIC by {t['delta_aic']:.4g}: "
            + ("earns its place" if t["earns_its_place"] else "does not earn its place")
            for t in self.terms
        ]

    def cell_rows(self) -> list[list[str]]:
        """Display rows of `cells` (µm or mrad)."""
        rows = []
        for r in self.cells():
            name, factor = DISPLAY_UNITS[r["unit"]]

            def shown(v, factor=factor):
                return "diverged" if v is None else f"{v * factor:.4g}"

            rows.append(
                [
                    r["controller"],
                    r["scenario"],
                    r["index"],
                    f"{r['measured'] * factor:.4g} {name}",
                    shown(r["default"]),
                    format_value(r["ratio_default"], 3),
                    shown(r["calibrated"]),
                    format_value(r["ratio_calibrated"], 3),
                    r["used"],
                    "yes" if r["reconciled"] else "no",
                ]
            )
        return rows

    CELL_HEADER = (
        "controller",
        "experiment",
        "index",
        "measured",
        "default model",
        "default / measured",
        "calibrated model",
        "calibrated / measured",
        "cell",
        f"within {RECONCILED_FACTOR}×",
    )
    PARAMETER_HEADER = ("key", "kind", "configured", "calibrated", "95 % interval", "pinned down", "note")

    def to_markdown(self) -> str:
        def table(header, rows):
            lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
            lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
            return "\n".join(lines) + "\n"

        parts = [
            "**Identified parameters**\n",
            table(self.PARAMETER_HEADER, self.parameter_rows()),
            "\n**Measured against simulated**\n",
            table(self.CELL_HEADER, self.cell_rows()),
        ]
        if self.criteria:
            parts.append("\n**Model selection**: " + self.criteria_text() + "\n\n")
            parts += [f"- {line}\n" for line in self.term_lines()]
        if self.identifiability:
            parts.append("\n**Identifiability**\n\n")
            parts += [f"- {line}\n" for line in self.identifiability_lines()]
        bad = self.unreconciled()
        if bad:
            parts.append("\n**Not reconciled by any parameter in bounds**\n")
            parts += [
                f"- {r['controller']} {r['scenario']} {r['index']}: points at {r['points_at']}\n" for r in bad
            ]
        return "".join(parts)

    def _repr_html_(self) -> str:
        lo, hi = self.fitted_ratio_range()
        return html_table(
            self.PARAMETER_HEADER, self.parameter_rows(), caption="Calibration: identified parameters"
        ) + html_table(
            self.CELL_HEADER,
            self.cell_rows(),
            caption="Measured against simulated",
            notes=[f"fitted cells: calibrated / measured from {lo:.3g} to {hi:.3g}"],
        )

    def to_toml(self, config_source: str | None = None) -> str:
        """The calibrated configuration as a complete commented TOML document (module docstring)."""
        lo, hi = self.fitted_ratio_range()
        fitted = sum(1 for r in self.cells() if r["used"] == "fitted")
        head = [
            f"Calibrated by `mlrt-design calibrate` against {self.measured.source or 'measured indices'} "
            f"({fitted} cells fitted"
            + (f", {len(self.cells()) - fitted} held out: {', '.join(self.holdout)}" if self.holdout else "")
            + f") from {config_source or 'the embedded defaults'}.",
            "Only the [simulation] keys below and the data set's controller assumptions in [dataset] "
            "differ from the input; the configured controller is unchanged.",
            f"Fit: scipy.optimize.least_squares (trf, soft_l1) on log-residuals, {len(self.starts)} starts; "
            f"fitted cells within a factor {lo:.3g}–{hi:.3g} of the measurements.",
        ]
        if self.criteria:
            head.append("Model selection: " + self.criteria_text() + ".")
        missing = [i for i in self.identifiability if i["status"] == "not identified"]
        if missing:
            head.append(
                "Not identified (no fitted cell reaches them; left as configured): "
                + "; ".join(
                    f"{i['key']}, which needs {i['note'].rsplit('it needs ', 1)[-1]}" for i in missing
                )
                + "."
            )
        lines = ["# " + w for t in head for w in textwrap.wrap(t, 94)]
        lines.append("# Calibrated keys (configured -> calibrated, 95 % interval):")
        notes = {}
        for e in self.estimates:
            flag = "" if e.pinned else " (not pinned down by these data)"
            text = (
                f"{e.key}: {self.configured.get(e.name, float('nan')):.4g} -> {e.value:.4g} {e.unit}, "
                f"[{e.low:.3g}, {e.high:.3g}]{flag}"
            )
            lines.append("#   " + text)
            notes[e.key] = (
                f"CALIBRATED against {self.measured.source or 'measured indices'}: {e.value:.4g} {e.unit}, "
                f"95 % interval [{e.low:.3g}, {e.high:.3g}]{flag}; {SIDE_TITLES[e.side]}"
            )
        body = _annotate(self.calibrated_config.to_toml(), notes)
        return "\n".join(lines) + "\n" + body

    def plot(self, fig=None):
        from mlrt_design.plotting.calibration import plot_calibration

        return plot_calibration(self, fig=fig)


def _annotate(text: str, notes: dict[str, str]) -> str:
    """`text` with a comment line above each dotted key of `notes`."""
    out, section = [], ""
    for line in text.splitlines():
        stripped = line.strip()
        if stripped.startswith("[") and stripped.endswith("]"):
            section = stripped[1:-1]
        elif " = " in line and not stripped.startswith("#"):
            key = (
                f"{section}.{line.split(' = ', 1)[0].strip()}" if section else line.split(" = ", 1)[0].strip()
            )
            if key in notes:
                out.extend("# " + w for w in textwrap.wrap(notes[key], 94))
        out.append(line)
    return "\n".join(out) + "\n"
