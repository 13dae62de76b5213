"""The data of the report's "model against measurement" section (`collect(..., measured=...)`).

The measured cells are compared with the default (configured, uncalibrated) simulated table as the
data set's sensors would have logged it (`config.dataset.index_signal`), from the report's own 32
runs where the data set's controller is the configured one (no extra simulation), else re-run.
With `calibrate`, the table is calibrated (`calibration.calibrate`) and the calibrated model
predicts M1–M4 on every experiment — the cells the data set does not contain included — beside
the default model's own claims, both from the sensor signal.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = ["MeasurementData", "collect_measurement", "indices_rows", "sensor_indices"]


@dataclass(frozen=True)
class MeasurementData:
    """The report's measured-data section.

    Attributes
    ----------
    measured : MeasuredIndices
        The measured cells.
    default : Comparison
        The cells against the default model.
    calibration : CalibrationResult or None
        The calibration; None without calibrate.
    default_indices : dict or None
        (controller, scenario) → `LogIndices` of every run on the default table, from the
        sensor signal (None: diverged).
    predicted : dict or None
        The same on the calibrated table; None without calibrate.
    logs : tuple
        The measured trial logs.
    runs : dict or None
        (controller, scenario) → simulated `TrialLog` (sensor signal) of the table the
        overlays compare with.
    """

    measured: Any
    default: Any
    calibration: Any = None
    default_indices: dict | None = None
    predicted: dict | None = None
    logs: tuple = ()
    runs: dict | None = None

    def overlays(self) -> list[tuple[Any, Any]]:
        """(measured log, simulated log of the same controller and experiment, from the sensor
        signal, on the calibrated table when there is one) for every log that has a run."""
        return [
            (log, self.runs[(log.controller, log.scenario)])
            for log in self.logs
            if self.runs and self.runs.get((log.controller, log.scenario)) is not None
        ]

    def to_dict(self) -> dict:
        return {
            "source": self.measured.source,
            "default": self.default.to_dict(),
            "calibration": None if self.calibration is None else self.calibration.to_dict(),
            "default_sensor_indices": indices_rows(self.default_indices),
            "calibrated_predictions": indices_rows(self.predicted),
        }


def indices_rows(table: dict | None) -> list[dict] | None:
    """results.json rows of a (controller, scenario) → LogIndices table (None: diverged)."""
    if table is None:
        return None
    return [
        {
            "controller": c,
            "scenario": s,
            **(
                {"diverged": True}
                if v is None
                else {"e_rms": v.e_rms, "e_max": v.e_max, "e_max_all": v.e_max_all}
            ),
        }
        for (c, s), v in table.items()
    ]


def sensor_indices(paper, signal: str) -> dict:
    """(controller, scenario) → the indices of each run of `paper` as its sensors logged them."""
    from mlrt_design.measured.logs import log_from_result, log_indices

    return {
        (r.controller, r.scenario): None if r.diverged else log_indices(log_from_result(r, signal))
        for r in paper.runs
    }


def _sensor_logs(paper, signal: str) -> dict:
    from mlrt_design.measured.logs import log_from_result

    return {
        (r.controller, r.scenario): None if r.diverged else log_from_result(r, signal) for r in paper.runs
    }


def collect_measurement(
    config, paper, measured, *, logs: tuple = (), calibrate: bool = False, executor=None, progress=None
):
    """The section's data (module docstring); `paper`: the report's runs on `config`."""
    from mlrt_design._resultcache import cached
    from mlrt_design.calibration import calibrate as run_calibration
    from mlrt_design.calibration.problem import simulate_cells
    from mlrt_design.config.dataset import dataset_differs
    from mlrt_design.measured.compare import compare
    from mlrt_design.sim import get_scenario, run_paper

    signal = config.dataset.index_signal
    scenarios = tuple(dict.fromkeys(r.scenario for r in paper.runs))
    default_indices = (
        None
        if dataset_differs(config, {get_scenario(s).axis for s in scenarios})
        else sensor_indices(paper, signal)
    )
    cells = tuple(dict.fromkeys((c.controller, c.scenario) for c in measured))
    if default_indices is not None and all(cell in default_indices for cell in cells):
        by_cell = {cell: default_indices[cell] for cell in cells}
    else:
        by_cell = simulate_cells(config, cells)
    default = compare(measured, by_cell)
    if not calibrate:
        runs = _sensor_logs(paper, signal) if logs else None
        return MeasurementData(measured, default, None, default_indices, None, tuple(logs), runs)
    # the same calibration on any executor (seeded from the configuration); only its count of the
    # simulations run elsewhere tells this process from an executor, so that is in the key
    result = cached(
        "calibrate",
        lambda: run_calibration(config, measured, executor=executor, progress=progress),
        config,
        measured,
        executor is None,
    )
    controllers = tuple(dict.fromkeys(r.controller for r in paper.runs))
    predicted_paper = run_paper(
        result.calibrated_config, controllers=controllers, scenarios=scenarios, as_measured=True
    )
    return MeasurementData(
        measured,
        default,
        result,
        default_indices,
        sensor_indices(predicted_paper, signal),
        tuple(logs),
        _sensor_logs(predicted_paper, signal) if logs else None,
    )
