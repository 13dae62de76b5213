"""Measured against simulated indices, cell by cell: the residual table of the calibration."""

from __future__ import annotations

import html
import math
from collections.abc import Mapping
from dataclasses import dataclass

from mlrt_design._display import DISPLAY_UNITS
from mlrt_design.measured.indices import MeasuredIndices
from mlrt_design.sim.results import SimulationResult

__all__ = ["Residual", "Comparison", "compare"]


@dataclass(frozen=True)
class Residual:
    """One cell: measured and simulated value [SI `unit`], ratio = simulated / measured, log_ratio = ln(ratio).

    Attributes
    ----------
    controller : str
        The controller, "M1"–"M4".
    scenario : str
        The experiment.
    index : str
        The index's name.
    trial : int or None
        The trial the index is taken on; None: the last trial.
    unit : str
        SI unit of the values, "m" or "rad".
    measured : float
        The measured value [unit].
    simulated : float or None
        The simulated value [unit]; None unless status is "ok".
    uncertainty : float or None
        The measured value's uncertainty, ± on it [unit]; None: not stated.
    status : str
        "ok"; "not simulated" (no run of that cell); "diverged"; "no value" (the run lacks
        the index, e.g. a trial it did not reach).
    ratio : float or None
        simulated / measured [-]; None unless status is "ok" (a property).
    log_ratio : float or None
        ln(ratio) [-]; None also when a value is 0 (a property).
    """

    controller: str
    scenario: str
    index: str
    trial: int | None
    unit: str
    measured: float
    simulated: float | None
    uncertainty: float | None
    status: str

    @property
    def ratio(self) -> float | None:
        if self.simulated is None or self.measured == 0:
            return None
        return self.simulated / self.measured

    @property
    def log_ratio(self) -> float | None:
        ratio = self.ratio
        return math.log(ratio) if ratio is not None and ratio > 0 else None


@dataclass(frozen=True)
class Comparison:
    """Residuals of every measured cell, in the measured file's order."""

    residuals: tuple[Residual, ...]
    source: str = ""

    def __len__(self) -> int:
        return len(self.residuals)

    def get(self, controller: str, scenario: str, index: str, trial: int | None = None) -> Residual:
        for r in self.residuals:
            if (r.controller, r.scenario, r.index, r.trial) == (controller, scenario, index, trial):
                return r
        raise KeyError(f"{controller} {scenario} {index}")

    @property
    def log_ratios(self) -> list[float]:
        """ln(simulated / measured) of every comparable cell (the calibration's residual vector)."""
        return [r.log_ratio for r in self.residuals if r.log_ratio is not None]

    def to_pandas(self):
        """One row per cell (SI): controller, scenario, index, trial, unit, measured, simulated,
        uncertainty, ratio, log_ratio, status."""
        import pandas as pd

        keys = ("controller", "scenario", "index", "trial", "unit", "measured", "simulated", "uncertainty")
        rows = [
            {
                **{k: getattr(r, k) for k in keys},
                "ratio": r.ratio,
                "log_ratio": r.log_ratio,
                "status": r.status,
            }
            for r in self.residuals
        ]
        return pd.DataFrame(rows, columns=[*keys, "ratio", "log_ratio", "status"])

    def to_dict(self) -> dict:
        """JSON-safe residual table (SI): {"source": …, "residuals": [{controller, …, ratio, log_ratio, status}]}."""
        keys = (
            "controller",
            "scenario",
            "index",
            "trial",
            "unit",
            "measured",
            "simulated",
            "uncertainty",
            "status",
        )
        return {
            "source": self.source,
            "residuals": [
                {**{k: getattr(r, k) for k in keys}, "ratio": r.ratio, "log_ratio": r.log_ratio}
                for r in self.residuals
            ],
        }

    def plot(self, fig=None):
        """simulated / measured per cell on a log axis, with the factor-1.5 band (matplotlib Figure)."""
        from mlrt_design.plotting.measured import plot_comparison

        return plot_comparison(self, fig=fig)

    def to_markdown(self) -> str:
        """The residual table as Markdown (µm or mrad; ratio = simulated / measured)."""
        lines = [
            "| controller | experiment | index | measured | simulated | simulated / measured |",
            "|---|---|---|---|---|---|",
        ]
        for r in self.residuals:
            name, factor = DISPLAY_UNITS[r.unit]
            sim = r.status if r.simulated is None else f"{r.simulated * factor:.4g} {name}"
            index = r.index + ("" if r.trial is None else f" (trial {r.trial})")
            ratio = "—" if r.ratio is None else f"{r.ratio:.3g}"
            lines.append(
                f"| {r.controller} | {r.scenario} | {index} | {r.measured * factor:.4g} {name} | {sim} | {ratio} |"
            )
        return "\n".join(lines) + "\n"

    def _repr_html_(self) -> str:
        head = "".join(
            f"<th>{h}</th>"
            for h in ("controller", "experiment", "index", "measured", "simulated", "simulated / measured")
        )
        body = []
        for r in self.residuals:
            name, factor = DISPLAY_UNITS[r.unit]
            sim = r.status if r.simulated is None else f"{r.simulated * factor:.4g} {name}"
            index = r.index + ("" if r.trial is None else f" (trial {r.trial})")
            cells = [
                r.controller,
                r.scenario,
                index,
                f"{r.measured * factor:.4g} {name}",
                sim,
                "—" if r.ratio is None else f"{r.ratio:.3g}",
            ]
            body.append("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in cells) + "</tr>")
        cap = html.escape(f"Measured ({self.source or 'data set'}) against simulated")
        return f"<table><caption>{cap}</caption><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def _simulated(run: SimulationResult, index: str, trial: int | None) -> float | None:
    if trial is not None:
        if index == "e_rms":
            return run.trial_e_rms[trial - 1] if trial <= len(run.trial_e_rms) else None
        return None  # e_max of one trial is not kept by a SimulationResult
    return getattr(run, index)


def compare(measured: MeasuredIndices, simulated) -> Comparison:
    """Residual table of measured against simulated indices, for every measured cell.

    Parameters
    ----------
    measured : MeasuredIndices
        From `read_indices` (or `LogIndices.to_measured`).
    simulated : PaperResult, iterable of SimulationResult or LogIndices, or mapping
        The simulated runs (`mlrt_design.sim.run_paper`), or the indices of simulated logs
        (`log_indices(log_from_result(run))`, the measured logs' code path), or a mapping
        (controller, scenario) → either of those or None for a run that diverged (as
        `calibration.problem.simulate_cells` returns); cells without a run are kept, status
        "not simulated".

    Returns
    -------
    Comparison
        Per cell: measured, simulated [SI], ratio simulated / measured and its natural log.
    """
    if isinstance(simulated, Mapping):
        by_cell = dict(simulated)
    else:
        by_cell = {(r.controller, r.scenario): r for r in getattr(simulated, "runs", simulated)}
    residuals = []
    for m in measured:
        key = (m.controller, m.scenario)
        run = by_cell.get(key)
        value, status = None, "ok"
        if key not in by_cell:
            status = "not simulated"
        elif run is None or getattr(run, "diverged", False):
            status = "diverged"
        else:
            value = _simulated(run, m.index, m.trial)
            status = "ok" if value is not None else "no value"
        residuals.append(
            Residual(
                m.controller,
                m.scenario,
                m.index,
                m.trial,
                m.unit,
                m.value,
                None if value is None else float(value),
                m.uncertainty,
                status,
            )
        )
    return Comparison(tuple(residuals), measured.source)
