"""Trial logs: the column scheme, validation, and the publication's indices computed from a log.

Columns (CSV or Parquet; SI units; one row per controller sample)::

    t            time [s] since the start of the first trial, strictly increasing, uniform step
    ref.<axis>   reference of <axis> [m or rad]
    pos.<axis>   measured position of <axis> [m or rad]
    current.1 … current.8   coil currents [A] (optional)
    scenario     experiment name, the same in every row (optional when given to `read_log`)
    controller   M1–M4, the same in every row (optional)

<axis> is one of x, y, z, alpha, beta, gamma (`mlrt_design.dynamics.AXES`); required are the
tracked axes of the experiment: z (Track1), gamma (Track2), x and y (circle). For a log made from a
simulation (`log_from_result`) pos.<axis> is the simulated table's true position, the one the
simulation's indices use.

Indices (`log_indices`) are those of `mlrt_design.sim.runner.run_plan`, computed with the same
functions (`mlrt_design.sim.metrics`): error r − x on the tracked axis (the circle: the contour
error, distance of (x, y) from the 0.6 mm circle); trials of N = round(period / h) samples from the
first row (period: the scenario's reference period; h: the log's step); e_RMS and e_M over the last
complete trial; e_RMS of every complete trial; e_max_all over t − t₀ ≥ 0.5 s.

Unit checks (a unit slip, e.g. mm or µm where m is required, fails them by a factor ≥ 1000):
|ref| of a tracked axis at most twice the reference's largest value (Track1 z: 3.5 mm, Track2 γ:
0.1 rad, circle x, y: 0.6 mm), and over a log of at least one period half its peak-to-peak value
within a factor 2 of the reference's amplitude (0.5 mm, 0.1 rad, 0.6 mm); |pos − ref| at most the reference's amplitude (0.5 mm, 0.1 rad,
0.6 mm); any other axis at most `TRANSLATION_LIMIT` / `ROTATION_LIMIT`; currents at most
`CURRENT_LIMIT`.
"""

from __future__ import annotations

import dataclasses
import html
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mlrt_design._atomic import write_atomically, write_bytes_atomically
from mlrt_design._display import DISPLAY_UNITS
from mlrt_design._validate import one_of
from mlrt_design.config.experiments import experiment_names
from mlrt_design.dynamics.axes import AXES
from mlrt_design.measured._files import MeasuredDataError, cell_error, read_table
from mlrt_design.measured.indices import MeasuredIndex, MeasuredIndices, error_limit
from mlrt_design.sim.controllers import CONTROLLER_NAMES
from mlrt_design.sim.metrics import contour_error, max_abs, rms, trial_rms, window
from mlrt_design.sim.results import SimulationResult
from mlrt_design.sim.scenarios import get_scenario

__all__ = [
    "TrialLog",
    "LogIndices",
    "read_log",
    "log_from_frame",
    "log_from_result",
    "log_indices",
    "tracked_axes",
    "TIME_JITTER",
    "TRANSLATION_LIMIT",
    "ROTATION_LIMIT",
    "CURRENT_LIMIT",
]

#: largest deviation of a time step from the log's median step [fraction of the step]: the indices
#: take the sample mean as the time average, which needs a uniform step
TIME_JITTER = 0.01
#: largest |value| of an untracked translation [m]: ten times the table's few-mm working range
TRANSLATION_LIMIT = 0.02
#: largest |value| of an untracked rotation [rad] (57°, far beyond any tilt of the levitated table)
ROTATION_LIMIT = 1.0
#: largest |coil current| [A]: far beyond the table's amplifiers (a current in mA would exceed it)
CURRENT_LIMIT = 100.0
#: the index window of e_max_all starts this long after the first sample [s] (as `run_plan`): the
#: publication's experiments' `Experiment.settle`; a log's own experiment's is used
SETTLE = 0.5
N_COILS = 8


def tracked_axes(scenario: str) -> tuple[str, ...]:
    """The axes whose reference and position a log of `scenario` must hold."""
    return get_scenario(scenario).tracked_axes


def _largest_reference(scenario: str) -> float:
    """Largest |reference| of the tracked axes [m or rad] (module docstring)."""
    return get_scenario(scenario).largest_reference


@dataclass(frozen=True)
class LogIndices:
    """The publication's indices of one log (SI, `unit` m or rad), as `SimulationResult` holds them."""

    controller: str | None
    scenario: str
    unit: str
    e_rms: float
    e_max: float
    trial_e_rms: tuple[float, ...]
    e_max_all: float | None
    sample_time: float
    samples_per_trial: int
    source: str = ""

    #: a log is never a diverged run (lets `compare` take it in place of a `SimulationResult`)
    diverged = False

    def to_measured(self) -> MeasuredIndices:
        """As `MeasuredIndices`: e_rms, e_max of the last trial, e_rms of every trial, e_max_all."""
        if self.controller is None:
            raise MeasuredDataError(
                f"{self.source}: column `controller` must be present to tabulate the indices; got no label"
            )
        c, s, u = self.controller, self.scenario, self.unit
        rows = [MeasuredIndex(c, s, "e_rms", self.e_rms, u), MeasuredIndex(c, s, "e_max", self.e_max, u)]
        rows += [MeasuredIndex(c, s, "e_rms", v, u, trial=k) for k, v in enumerate(self.trial_e_rms, 1)]
        if self.e_max_all is not None:
            rows.append(MeasuredIndex(c, s, "e_max_all", self.e_max_all, u))
        return MeasuredIndices(tuple(rows), self.source)

    def to_dict(self) -> dict:
        """JSON-safe indices (SI): controller, scenario, unit, e_rms, e_max, trial_e_rms, e_max_all, …"""
        out = dataclasses.asdict(self)
        out["trial_e_rms"] = list(self.trial_e_rms)
        return out

    def to_pandas(self):
        """One row per trial: trial, e_rms [SI]; the last-trial indices are `e_rms`, `e_max`."""
        import pandas as pd

        return pd.DataFrame({"trial": range(1, len(self.trial_e_rms) + 1), "e_rms": self.trial_e_rms})

    def _repr_html_(self) -> str:
        name, factor = DISPLAY_UNITS[self.unit]
        rows = [
            ("experiment", self.scenario),
            ("controller", self.controller or "—"),
            (f"e_RMS, last trial [{name}]", f"{self.e_rms * factor:.4g}"),
            (f"e_M, last trial [{name}]", f"{self.e_max * factor:.4g}"),
            (
                f"largest |e| after {get_scenario(self.scenario).settle:g} s [{name}]",
                "—" if self.e_max_all is None else f"{self.e_max_all * factor:.4g}",
            ),
            (f"per-trial e_RMS [{name}]", ", ".join(f"{v * factor:.4g}" for v in self.trial_e_rms)),
        ]
        body = "".join(f"<tr><td>{html.escape(a)}</td><td>{html.escape(b)}</td></tr>" for a, b in rows)
        return (
            f"<table><caption>{html.escape('Indices of ' + (self.source or 'a log'))}</caption>{body}</table>"
        )


@dataclass(frozen=True)
class TrialLog:
    """A validated trial log (module docstring): time [s], per-axis reference and position [m, rad]."""

    scenario: str
    controller: str | None
    time: np.ndarray = field(repr=False)
    reference: dict[str, np.ndarray] = field(repr=False)
    position: dict[str, np.ndarray] = field(repr=False)
    currents: np.ndarray | None = field(default=None, repr=False)
    source: str = ""

    @property
    def unit(self) -> str:
        return get_scenario(self.scenario).unit

    @property
    def contour(self) -> bool:
        """Whether its error is a contour error (its experiment's, `Experiment.contour`)."""
        return get_scenario(self.scenario).contour

    @property
    def sample_time(self) -> float:
        """The median time step [s]."""
        return float(np.median(np.diff(self.time)))

    @property
    def error(self) -> np.ndarray:
        """The experiment's error [m, rad] per sample: r − x on the tracked axis, the contour error for the circle."""
        scenario = get_scenario(self.scenario)
        if scenario.contour:
            return contour_error(self.position["x"], self.position["y"], scenario.contour_radius)
        axis = get_scenario(self.scenario).axis
        return self.reference[axis] - self.position[axis]

    def indices(self) -> LogIndices:
        """The publication's indices of this log (see `log_indices`)."""
        return log_indices(self)

    @property
    def trial_e_rms(self) -> tuple[float, ...]:
        """e_RMS of every complete trial [m or rad] (`log_indices`), as `SimulationResult` has it."""
        return log_indices(self).trial_e_rms

    def plot(self, simulated=None, fig=None):
        """This log's error and per-trial e_RMS, over a simulated run's when given (a
        `SimulationResult`, read as its log by `log_from_result`, or a `TrialLog`; matplotlib Figure)."""
        from mlrt_design.plotting.measured import plot_overlay

        if isinstance(simulated, SimulationResult):
            simulated = log_from_result(simulated)
        return plot_overlay(self, simulated, fig=fig)

    def to_pandas(self):
        """The log in its file's column scheme as a `pandas.DataFrame`."""
        import pandas as pd

        columns = {"t": self.time}
        for axis in AXES:
            if axis in self.reference:
                columns[f"ref.{axis}"] = self.reference[axis]
                columns[f"pos.{axis}"] = self.position[axis]
        if self.currents is not None:
            columns.update({f"current.{i + 1}": row for i, row in enumerate(self.currents)})
        frame = pd.DataFrame(columns)
        frame["scenario"] = self.scenario
        if self.controller is not None:
            frame["controller"] = self.controller
        return frame

    def write(self, path) -> Path:
        """Write the log as CSV, or Parquet when `path` ends in ".parquet" or ".pq" (floats round-trip
        exactly), all or nothing (`mlrt_design._atomic`)."""
        path = Path(path)
        frame = self.to_pandas()
        if path.suffix.lower() in (".parquet", ".pq"):
            return write_atomically(path, lambda handle: frame.to_parquet(handle, index=False))
        text = frame.to_csv(index=False, float_format="%.17g", lineterminator="\n")
        return write_bytes_atomically(path, text.encode("utf-8"))


def _label(frame, column: str, allowed: tuple[str, ...], source: str) -> str | None:
    if column not in frame.columns:
        return None
    values = frame[column].astype(str).str.strip().to_numpy()
    for i, v in enumerate(values, start=1):
        if v not in allowed:
            raise cell_error(source, i, column, "one of " + ", ".join(allowed), v)
        if v != values[0]:
            raise cell_error(source, i, column, f"the same in every row ({values[0]!r} in row 1)", v)
    return str(values[0])


def _numbers(frame, column: str, source: str, limit: float, what: str) -> np.ndarray:
    """The column as floats; the first non-numeric, NaN, infinite or |value| > limit cell is refused."""
    import pandas as pd

    raw = frame[column]
    values = pd.to_numeric(raw, errors="coerce").to_numpy(dtype=float)
    bad = ~np.isfinite(values)
    if bad.any():
        i = int(np.argmax(bad))
        raise cell_error(source, i + 1, column, "a finite number", raw.iloc[i])
    over = np.abs(values) > limit
    if over.any():
        i = int(np.argmax(over))
        raise cell_error(source, i + 1, column, what, float(values[i]))
    return values


def _time(frame, source: str) -> np.ndarray:
    t = _numbers(frame, "t", source, np.inf, "")
    if t.size < 2:
        raise cell_error(source, "all rows", "t", "at least 2 samples", t.size)
    dt = np.diff(t)
    if np.any(dt <= 0):
        i = int(np.argmax(dt <= 0))
        raise cell_error(
            source, i + 2, "t", f"strictly increasing (row {i + 1}: {t[i]!r} s)", float(t[i + 1])
        )
    h = float(np.median(dt))
    off = np.abs(dt - h) > TIME_JITTER * h
    if np.any(off):
        i = int(np.argmax(off))
        raise cell_error(
            source,
            i + 2,
            "t",
            f"uniform: a step within {100 * TIME_JITTER:g} % of the median step {h:g} s (step from row {i + 1})",
            float(t[i + 1]),
        )
    return t


def log_from_frame(
    frame, source: str = "<table>", *, scenario: str | None = None, controller: str | None = None
) -> TrialLog:
    """A `TrialLog` from a DataFrame of the column scheme, validated as `read_log` does."""
    frame = frame.rename(columns=lambda c: str(c).strip())  # a copy: the caller's frame is left alone
    if len(frame) == 0:
        raise MeasuredDataError(f"{source}: the log must hold data rows; got none")
    label = _label(frame, "scenario", experiment_names(), source)
    if scenario is not None and label is not None and label != scenario:
        raise cell_error(source, 1, "scenario", f"the scenario given ({scenario!r})", label)
    scenario = scenario or label
    if scenario is None:
        raise cell_error(
            source, None, "scenario", "present (or the scenario given to read_log)", list(frame.columns)
        )
    get_scenario(scenario)
    label = _label(frame, "controller", CONTROLLER_NAMES, source)
    if controller is not None and label is not None and label != controller:
        raise cell_error(source, 1, "controller", f"the controller given ({controller!r})", label)
    if controller is not None and controller not in CONTROLLER_NAMES:
        raise MeasuredDataError(
            f"`controller` must be one of {', '.join(CONTROLLER_NAMES)}; got {controller!r}"
        )
    controller = controller or label
    tracked = tracked_axes(scenario)
    required = ["t"] + [f"{kind}.{a}" for a in tracked for kind in ("ref", "pos")]
    for column in required:
        if column not in frame.columns:
            raise cell_error(
                source, None, column, "present (required: " + ", ".join(required) + ")", list(frame.columns)
            )
    time = _time(frame, source)
    unit = get_scenario(scenario).unit
    name, factor = DISPLAY_UNITS[unit]
    reference, position = {}, {}
    # n samples of step h cover n·h seconds (the last sample holds until t_end + h)
    covers_period = time[-1] - time[0] + float(np.median(np.diff(time))) >= get_scenario(scenario).period * (
        1 - 1e-9
    )
    big, amp = _largest_reference(scenario), error_limit(scenario)
    for axis in AXES:
        if f"ref.{axis}" not in frame.columns and f"pos.{axis}" not in frame.columns:
            continue
        for kind in ("ref", "pos"):
            if f"{kind}.{axis}" not in frame.columns:
                raise cell_error(
                    source, None, f"{kind}.{axis}", "present beside its pair", list(frame.columns)
                )
        if axis in tracked:
            limit = 2.0 * big
            what = (
                f"SI {unit}, |value| <= {limit:g} (twice the reference's largest {big * factor:g} {name}; "
                f"a larger value is a unit slip, e.g. mm or µm)"
            )
        else:
            rotation = axis in ("alpha", "beta", "gamma")
            limit = ROTATION_LIMIT if rotation else TRANSLATION_LIMIT
            what = f"SI {'rad' if rotation else 'm'}, |value| <= {limit:g} (a larger value is a unit slip)"
        reference[axis] = _numbers(frame, f"ref.{axis}", source, limit, what)
        position[axis] = _numbers(frame, f"pos.{axis}", source, limit, what)
        if axis in tracked and covers_period:
            # a whole period of the reference spans its full amplitude; far less is a wrong unit or experiment
            half_span = 0.5 * float(np.ptp(reference[axis]))
            if not 0.5 * amp <= half_span <= 2.0 * amp:
                raise cell_error(
                    source,
                    "all rows",
                    f"ref.{axis}",
                    f"a reference of amplitude {amp * factor:g} {name} within a factor 2 (SI {unit}; "
                    "half its peak-to-peak value over the log)",
                    half_span,
                )
        if axis in tracked:
            gap = np.abs(position[axis] - reference[axis]) > amp
            if np.any(gap):
                i = int(np.argmax(gap))
                raise cell_error(
                    source,
                    i + 1,
                    f"pos.{axis}",
                    f"within {amp * factor:g} {name} (the reference's amplitude) of ref.{axis} = "
                    f"{reference[axis][i]!r}; a larger error is a unit slip between the columns",
                    float(position[axis][i]),
                )
    names = [f"current.{i}" for i in range(1, N_COILS + 1)]
    present = [c for c in names if c in frame.columns]
    currents = None
    if present:
        if len(present) != N_COILS:
            missing = next(c for c in names if c not in frame.columns)
            raise cell_error(source, None, missing, "present with the other coil currents", present)
        what = f"a current in A, |value| <= {CURRENT_LIMIT:g} (a larger value is a unit slip, e.g. mA)"
        currents = np.vstack([_numbers(frame, c, source, CURRENT_LIMIT, what) for c in names])
    return TrialLog(scenario, controller, time, reference, position, currents, source)


def read_log(path, *, scenario: str | None = None, controller: str | None = None) -> TrialLog:
    """Read and validate a trial log (CSV or Parquet; column scheme in the module docstring).

    Parameters
    ----------
    path : str or Path
        The file; at most `MAX_MEASURED_BYTES`.
    scenario, controller : str, optional
        Labels of the log when it has no `scenario` / `controller` column (must agree when it has).

    Returns
    -------
    TrialLog

    Raises
    ------
    MeasuredDataError
        A missing column, unknown scenario or controller, a value that is not a finite number,
        fails the unit checks, or a time that is not strictly increasing and uniform: the message
        names the file, the row (1-based, header not counted) and the column.
    """
    frame, _ = read_table(path, text_columns=("scenario", "controller"))
    return log_from_frame(frame, str(path), scenario=scenario, controller=controller)


def log_from_result(result: SimulationResult, signal: str = "position") -> TrialLog:
    """The log of a simulated run: what a table's logger would have recorded.

    Parameters
    ----------
    result : SimulationResult
        A run that did not diverge.
    signal : {"position", "sensor"}, default "position"
        pos.<axis> of the log: the true position (the one the result's own indices use), or the
        median-filtered sensor measurement the controller saw (what a real table logs, with its
        noise and latency; `config.dataset.index_signal`).

    Returns
    -------
    TrialLog
        Time, reference and position of the tracked axes; `log_indices` of it gives the result's
        indices (signal "position") or the indices a logger of the sensors would report ("sensor").
    """
    one_of("signal", signal, ("position", "sensor"))
    if result.diverged:
        raise MeasuredDataError(
            f"`result` must be a run that did not diverge; got {result.controller} {result.scenario} "
            f"diverged at t = {result.diverged_at:.3f} s"
        )
    axes = tracked_axes(result.scenario)
    ref = np.atleast_2d(np.asarray(result.reference, dtype=float))
    pos = np.atleast_2d(np.asarray(result.position if signal == "position" else result.measured, dtype=float))
    return TrialLog(
        result.scenario,
        result.controller,
        np.asarray(result.time, dtype=float),
        {a: ref[i] for i, a in enumerate(axes)},
        {a: pos[i] for i, a in enumerate(axes)},
        None,
        f"simulation {result.controller} {result.scenario}" + ("" if signal == "position" else " (sensor)"),
    )


def log_indices(log: TrialLog) -> LogIndices:
    """The publication's indices of a log, with the simulation's windows and functions (module docstring).

    Parameters
    ----------
    log : TrialLog
        From `read_log` or `log_from_result`; at least one complete trial.

    Returns
    -------
    LogIndices
        e_rms, e_max over the last complete trial, trial_e_rms of every complete trial, e_max_all
        after 0.5 s (None when the log is shorter) [m or rad].

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, Sensors 22 (2022) 4270, Sect. 4 (the indices e_RMS, e_M).
    """
    scenario = get_scenario(log.scenario)
    h = log.sample_time
    n = int(round(scenario.period / h))
    trials = log.time.size // n
    if trials < 1:
        raise cell_error(
            log.source,
            "all rows",
            "t",
            f"at least one trial of {scenario.period:g} s ({n} samples)",
            log.time.size,
        )
    error = log.error
    last = slice((trials - 1) * n, trials * n)
    after = window(log.time - log.time[0], scenario.settle, np.inf, h)
    return LogIndices(
        controller=log.controller,
        scenario=log.scenario,
        unit=scenario.unit,
        e_rms=rms(error[last]),
        e_max=max_abs(error[last]),
        trial_e_rms=tuple(trial_rms(error, n)),
        e_max_all=max_abs(error[after]) if np.any(after) else None,
        sample_time=h,
        samples_per_trial=n,
        source=log.source,
    )
