"""The calibration's least-squares problem: measured cells, simulated cells, whitened log-residuals.

For parameter values θ the data set is reproduced run by run: each (controller, experiment) the
data set has a cell of is simulated on the table `apply_parameters(config, θ)` with the data set's
controller (`dataset_config`), logged as the data set's sensors would have logged it
(`config.dataset.index_signal`) and reduced to the publication's indices with the same windows
as every measured log (`measured.log_indices`). The residual of cell i is

    r_i = ln(simulated_i / measured_i) / s_i,   s_i = sqrt((u_i / measured_i)² + MODEL_SPREAD²)

(u_i: the cell's stated uncertainty). A log-residual weighs a 2× error the same on a 3 µm and on
a 60 µm cell. A run that diverges, or a cell the run cannot give, is `DIVERGED_RESIDUAL` / s_i.

Runs are memoised on the values of the parameters that affect them (`CalibrationParameter.affects`),
so a finite-difference step in the γ noise re-runs only the Track2 experiments.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from mlrt_design.calibration.parameters import apply_parameters, get_parameter, reaches
from mlrt_design.config import Config
from mlrt_design.config.dataset import dataset_config
from mlrt_design.measured.indices import MeasuredIndex, MeasuredIndices
from mlrt_design.measured.logs import LogIndices, log_from_result, log_indices

__all__ = [
    "MODEL_SPREAD",
    "DIVERGED_RESIDUAL",
    "CalibrationProblem",
    "dataset_config",
    "simulate_cells",
    "cell_value",
]

#: relative spread of one simulated cell that is not a model error [-]: a cell is one realisation
#: of the seeded noise over one trial (e_RMS of 2000 samples of a 20 Hz band-limited signal
#: scatters by ~5 %, e_M by ~10 % between seeds), so a fit closer than this is not meaningful
MODEL_SPREAD = 0.1
#: log-residual given to a cell whose run diverged (a factor e³ ≈ 20 off)
DIVERGED_RESIDUAL = 3.0


def cell_value(indices: LogIndices | None, cell: MeasuredIndex) -> float | None:
    """The simulated value of `cell` from a run's indices (None: diverged or not available)."""
    if indices is None:
        return None
    if cell.trial is not None:
        if cell.index != "e_rms" or cell.trial > len(indices.trial_e_rms):
            return None
        return float(indices.trial_e_rms[cell.trial - 1])
    value = getattr(indices, cell.index)
    return None if value is None else float(value)


def simulate_cells(
    config: Config, runs: tuple[tuple[str, str], ...]
) -> dict[tuple[str, str], LogIndices | None]:
    """Indices of every (controller, scenario) in `runs` as the data set would have logged them
    (None for a run that diverged)."""
    from mlrt_design.sim.plan import build_plan
    from mlrt_design.sim.runner import run_plan
    from mlrt_design.sim.scenarios import get_scenario

    signal = config.dataset.index_signal
    out = {}
    for controller, scenario in runs:
        run_config = dataset_config(config, get_scenario(scenario).axis)
        result = run_plan(build_plan(run_config, controller, scenario), raise_on_divergence=False)
        out[(controller, scenario)] = (
            None if result.diverged else log_indices(log_from_result(result, signal))
        )
    return out


def _scale(cell: MeasuredIndex) -> float:
    relative = (cell.uncertainty or 0.0) / abs(cell.value) if cell.value else 0.0
    return math.sqrt(relative**2 + MODEL_SPREAD**2)


@dataclass
class CalibrationProblem:
    """The fit of `names` to the cells of `measured` on the table of `config`.

    Picklable (no compiled objects): a study worker rebuilds its own loops.

    Attributes
    ----------
    config : Config
        The configuration whose table is fitted.
    measured : MeasuredIndices
        The measured cells.
    names : tuple[str, ...]
        The parameters fitted (`CalibrationParameter.name`).
    holdout : tuple[str, ...]
        Controllers or experiments whose cells are left out of the objective.
    evaluations : int
        Simulation batches run so far (runs found in the memo cost none).
    parameters : tuple[CalibrationParameter, ...]
        The parameters of `names`, in order (set on construction).
    fitted : tuple[MeasuredIndex, ...]
        The cells in the objective.
    held_out : tuple[MeasuredIndex, ...]
        The cells left out (`holdout`), evaluated only.
    runs : tuple[tuple[str, str], ...]
        The (controller, experiment) runs the cells need.
    scales : numpy.ndarray
        Relative scale of each fitted cell's residual, √(u² + s²) with u the cell's relative
        uncertainty and s = `MODEL_SPREAD` [-].
    """

    config: Config
    measured: MeasuredIndices
    names: tuple[str, ...]
    holdout: tuple[str, ...] = ()
    evaluations: int = 0
    _memo: dict = field(default_factory=dict, repr=False)

    def __post_init__(self):
        self.parameters = tuple(get_parameter(n) for n in self.names)
        held = set(self.holdout)
        self.fitted = tuple(c for c in self.measured if c.controller not in held and c.scenario not in held)
        self.held_out = tuple(c for c in self.measured if c.controller in held or c.scenario in held)
        self.runs = tuple(dict.fromkeys((c.controller, c.scenario) for c in self.measured))
        self.scales = np.array([_scale(c) for c in self.fitted])

    def __getstate__(self):
        state = dict(self.__dict__)
        state["_memo"] = {}
        return state

    # -- coordinates ----------------------------------------------------------------
    def values(self, x: np.ndarray) -> dict[str, float]:
        """Parameter values [SI] of the search vector x."""
        return {p.name: p.from_search(float(xi)) for p, xi in zip(self.parameters, x, strict=True)}

    def search_vector(self, values: dict[str, float]) -> np.ndarray:
        """Search vector of `values` [SI], each clipped into its bounds first (a configured 0 of a
        log-searched magnitude becomes its lower bound)."""
        return np.array([p.to_search(min(max(values[p.name], p.low), p.high)) for p in self.parameters])

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        low, high = zip(*(p.search_bounds for p in self.parameters), strict=True)
        return np.array(low), np.array(high)

    def reaches(self, p, run: tuple[str, str]) -> bool:
        """Whether parameter `p` changes the run (controller, scenario) in this fit
        (`parameters.reaches`: a fitted or set per-axis D̂ filter overrides the shared one)."""
        return reaches(p, run, self.names, self.config)

    def sparsity(self) -> np.ndarray:
        """(n_cells, n_parameters) 0/1: which fitted cell each parameter can change."""
        return np.array(
            [
                [1 if self.reaches(p, (c.controller, c.scenario)) else 0 for p in self.parameters]
                for c in self.fitted
            ]
        ).reshape(len(self.fitted), len(self.parameters))

    # -- simulation -------------------------------------------------------------------
    def indices(self, values: dict[str, float]) -> dict[tuple[str, str], LogIndices | None]:
        """Every run's indices at `values`, each run re-simulated only when a parameter affecting
        it changed."""
        config = apply_parameters(self.config, values)
        out, todo = {}, []
        for run in self.runs:
            key = (run, tuple(round(values[p.name], 15) for p in self.parameters if self.reaches(p, run)))
            if key in self._memo:
                out[run] = self._memo[key]
            else:
                todo.append((run, key))
        if todo:
            self.evaluations += 1
            fresh = simulate_cells(config, tuple(run for run, _ in todo))
            for run, key in todo:
                self._memo[key] = out[run] = fresh[run]
        return out

    def simulated(self, values: dict[str, float], cells) -> list[float | None]:
        runs = self.indices(values)
        return [cell_value(runs[(c.controller, c.scenario)], c) for c in cells]

    def residuals(self, x: np.ndarray) -> np.ndarray:
        """Whitened log-residuals of the fitted cells at search vector x (module docstring)."""
        sim = self.simulated(self.values(x), self.fitted)
        raw = np.array(
            [
                math.log(s / c.value) if s is not None and s > 0 and c.value > 0 else DIVERGED_RESIDUAL
                for s, c in zip(sim, self.fitted, strict=True)
            ]
        )
        return raw / self.scales
