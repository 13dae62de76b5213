"""Measured tracking indices: the CSV format, its validation, and the typed result `MeasuredIndices`.

Format (one index of one controller on one experiment per row; leading "#" lines are comments)::

    controller,scenario,index,value,trial,uncertainty,source,note
    M1,track1-none,e_rms,3.083e-06,,5e-10,"Sensors 22 (2022) 4270, Tables 1-4",last trial

controller: one of `mlrt_design.sim.CONTROLLER_NAMES`; scenario: a registered experiment (`config.experiments`); index:
``e_rms`` (RMS error), ``e_max`` (largest |error|) of a trial, or ``e_max_all`` (largest |error| of
the whole run after its first 0.5 s); value: SI (m for Track1 and the circle's contour error, rad
for Track2). Optional: trial (1-based trial number; empty means the last trial, the publication's
tables; must be empty for e_max_all), uncertainty (SI, ± on value), source and note (text).

Unit check: an error cannot exceed the amplitude of the experiment's reference (0.5 mm for Track1,
0.1 rad for Track2, the 0.6 mm radius for the circle); a larger value is refused as a unit slip
(3.083 µm written as 3.083 reads 3.083 m; in mm, 0.003083 reads 3.08 mm). Errors below a
thousandth of the amplitude written in mm are not detectable this way.
"""

from __future__ import annotations

import dataclasses
import html
import io
import math
from dataclasses import dataclass
from pathlib import Path

from mlrt_design._display import DISPLAY_UNITS
from mlrt_design.config.experiments import experiment_names
from mlrt_design.measured._files import MeasuredDataError, cell_error, read_table
from mlrt_design.sim.controllers import CONTROLLER_NAMES
from mlrt_design.sim.scenarios import get_scenario

__all__ = [
    "INDEX_NAMES",
    "MeasuredIndex",
    "MeasuredIndices",
    "read_indices",
    "indices_from_frame",
    "error_limit",
    "publication_measurements",
    "PUBLICATION_MEASUREMENTS",
]

#: the indices a measurement file may hold (see the module docstring)
INDEX_NAMES: tuple[str, ...] = ("e_rms", "e_max", "e_max_all")
REQUIRED = ("controller", "scenario", "index", "value")
OPTIONAL = ("trial", "uncertainty", "source", "note")
_TEXT = ("controller", "scenario", "index", "source", "note")

#: the shipped data set (the publication's measurements, see `mlrt_design.measured`)
PUBLICATION_MEASUREMENTS = Path(__file__).resolve().parent.parent / "data" / "publication_measurements.csv"


def error_limit(scenario: str) -> float:
    """Largest plausible error of `scenario` [m or rad]: its reference's amplitude (see module docstring)."""
    return get_scenario(scenario).error_limit


@dataclass(frozen=True)
class MeasuredIndex:
    """One measured index: value and uncertainty in SI.

    Attributes
    ----------
    controller : str
        The controller, "M1"–"M4".
    scenario : str
        The experiment.
    index : str
        The index's name.
    value : float
        The measured value [unit].
    unit : str
        SI unit of the value, "m" or "rad".
    trial : int or None
        The trial the index is taken on; None: the last trial.
    uncertainty : float or None
        The value's uncertainty, ± on it [unit]; None: not stated.
    source : str
        Where the value comes from (text, e.g. the publication's table).
    note : str
        A remark on the value (text).
    """

    controller: str
    scenario: str
    index: str
    value: float
    unit: str
    trial: int | None = None
    uncertainty: float | None = None
    source: str = ""
    note: str = ""

    @property
    def key(self) -> tuple[str, str, str, int | None]:
        return (self.controller, self.scenario, self.index, self.trial)


@dataclass(frozen=True)
class MeasuredIndices:
    """Measured indices of one data set, in SI; `source` names the file, `comments` its header lines."""

    rows: tuple[MeasuredIndex, ...]
    source: str = ""
    comments: tuple[str, ...] = ()

    def __len__(self) -> int:
        return len(self.rows)

    def __iter__(self):
        return iter(self.rows)

    @property
    def cells(self) -> tuple[tuple[str, str], ...]:
        """The (controller, scenario) cells present, in file order."""
        return tuple(dict.fromkeys((r.controller, r.scenario) for r in self.rows))

    def combined(self, *others: MeasuredIndices) -> MeasuredIndices:
        """These rows and those of `others` (for example the indices of trial logs,
        `LogIndices.to_measured`) as one data set; a cell given twice is refused, naming both sources."""
        rows, seen = list(self.rows), {r.key: self.source for r in self.rows}
        for other in others:
            for r in other.rows:
                if r.key in seen:
                    raise MeasuredDataError(
                        f"measured cell {r.controller} {r.scenario} {r.index}"
                        + ("" if r.trial is None else f" trial {r.trial}")
                        + f" is given twice: in {seen[r.key] or 'the indices'} and in {other.source or 'a log'}"
                    )
                seen[r.key] = other.source
                rows.append(r)
        source = " + ".join(s for s in (self.source, *(o.source for o in others)) if s)
        return MeasuredIndices(tuple(rows), source, self.comments)

    def get(self, controller: str, scenario: str, index: str, trial: int | None = None) -> MeasuredIndex:
        """The row of (controller, scenario, index, trial); KeyError when absent."""
        for r in self.rows:
            if r.key == (controller, scenario, index, trial):
                return r
        raise KeyError(f"{controller} {scenario} {index}" + ("" if trial is None else f" trial {trial}"))

    def value(self, controller: str, scenario: str, index: str, trial: int | None = None) -> float:
        """The measured value [m or rad] of one cell (see `get`)."""
        return self.get(controller, scenario, index, trial).value

    def to_dict(self) -> dict:
        """JSON-safe: {"source": …, "comments": […], "rows": [{controller, scenario, index, trial, value, unit, …}]}."""
        return {
            "source": self.source,
            "comments": list(self.comments),
            "rows": [dataclasses.asdict(r) for r in self.rows],
        }

    def to_pandas(self):
        """One row per index as a `pandas.DataFrame` (SI; columns as the file plus "unit")."""
        import pandas as pd

        columns = [
            "controller",
            "scenario",
            "index",
            "trial",
            "value",
            "unit",
            "uncertainty",
            "source",
            "note",
        ]
        return pd.DataFrame([{c: getattr(r, c) for c in columns} for r in self.rows], columns=columns)

    def to_csv(self) -> str:
        """The indices in the file format of `read_indices` (comments kept as "#" lines)."""
        frame = self.to_pandas().drop(columns="unit")
        frame["trial"] = frame["trial"].astype("Int64")
        head = "".join(f"# {c}\n" for c in self.comments)
        buf = io.StringIO()
        frame.to_csv(buf, index=False, lineterminator="\n", float_format="%.17g")
        return head + buf.getvalue()

    def _repr_html_(self) -> str:
        """The indices in µm or mrad (Jupyter's rich display)."""
        head = "".join(
            f"<th>{h}</th>" for h in ("controller", "experiment", "index", "trial", "value", "±", "note")
        )
        body = []
        for r in self.rows:
            name, factor = DISPLAY_UNITS[r.unit]
            unc = "" if r.uncertainty is None else f"{r.uncertainty * factor:.3g}"
            cells = [
                r.controller,
                r.scenario,
                r.index,
                "last" if r.trial is None else str(r.trial),
                f"{r.value * factor:.4g} {name}",
                unc,
                r.note,
            ]
            body.append("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in cells) + "</tr>")
        cap = html.escape(f"Measured indices ({len(self.rows)} rows) from {self.source or 'memory'}")
        return f"<table><caption>{cap}</caption><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def _number(text, source: str, row: int, column: str, what: str) -> float:
    try:
        number = float(text)
    except (TypeError, ValueError):
        raise cell_error(source, row, column, what, text) from None
    if not math.isfinite(number):
        raise cell_error(source, row, column, what, text)
    return number


def _text(value) -> str:
    return "" if value is None or (isinstance(value, float) and math.isnan(value)) else str(value).strip()


def indices_from_frame(frame, source: str = "<table>", comments: tuple[str, ...] = ()) -> MeasuredIndices:
    """`MeasuredIndices` from a DataFrame of the file format (validated as `read_indices` does)."""
    missing = [c for c in REQUIRED if c not in frame.columns]
    if missing:
        raise cell_error(
            source, None, missing[0], "present (required: " + ", ".join(REQUIRED) + ")", list(frame.columns)
        )
    if len(frame) == 0:
        raise MeasuredDataError(f"{source}: the table must hold at least one data row; got none")
    rows, seen = [], {}
    for i, rec in enumerate(frame.to_dict("records"), start=1):
        controller, scenario, index = (_text(rec[c]) for c in ("controller", "scenario", "index"))
        if controller not in CONTROLLER_NAMES:
            raise cell_error(source, i, "controller", "one of " + ", ".join(CONTROLLER_NAMES), controller)
        if scenario not in experiment_names():
            raise cell_error(source, i, "scenario", "one of " + ", ".join(experiment_names()), scenario)
        if index not in INDEX_NAMES:
            raise cell_error(source, i, "index", "one of " + ", ".join(INDEX_NAMES), index)
        unit = get_scenario(scenario).unit
        limit = error_limit(scenario)
        shown_limit = f"{limit * DISPLAY_UNITS[unit][1]:g} {DISPLAY_UNITS[unit][0]}"
        what = (
            f"a finite number in [0, {limit:g}] {unit} (SI; at most the reference's amplitude "
            f"{shown_limit}: a larger value is a unit slip, µm or mm where {unit} is required)"
        )
        value = _number(rec["value"], source, i, "value", what)
        if not 0.0 <= value <= limit:
            raise cell_error(source, i, "value", what, value)
        trial = None
        raw_trial = _text(rec.get("trial"))
        if raw_trial:
            number = _number(raw_trial, source, i, "trial", "empty or a trial number >= 1")
            if number < 1 or number != int(number):
                raise cell_error(source, i, "trial", "empty or a trial number >= 1", raw_trial)
            if index == "e_max_all":
                raise cell_error(
                    source, i, "trial", "empty for e_max_all (the whole run after 0.5 s)", raw_trial
                )
            trial = int(number)
        uncertainty = None
        raw_unc = _text(rec.get("uncertainty"))
        if raw_unc:
            uncertainty = _number(raw_unc, source, i, "uncertainty", f"empty or in [0, {limit:g}] {unit}")
            if not 0.0 <= uncertainty <= limit:
                raise cell_error(source, i, "uncertainty", f"empty or in [0, {limit:g}] {unit}", uncertainty)
        row = MeasuredIndex(
            controller,
            scenario,
            index,
            value,
            unit,
            trial,
            uncertainty,
            _text(rec.get("source")),
            _text(rec.get("note")),
        )
        if row.key in seen:
            raise cell_error(
                source,
                i,
                "index",
                f"given once per controller, scenario and trial (also in row {seen[row.key]})",
                index,
            )
        seen[row.key] = i
        rows.append(row)
    return MeasuredIndices(tuple(rows), source, tuple(comments))


def read_indices(path) -> MeasuredIndices:
    """Read a measured-indices CSV (or Parquet) file (format: module docstring).

    Parameters
    ----------
    path : str or Path
        The file; at most `MAX_MEASURED_BYTES`.

    Returns
    -------
    MeasuredIndices
        The rows in SI units (m, rad).

    Raises
    ------
    MeasuredDataError
        A missing column, unknown controller, scenario or index, a value that is not a finite number
        in [0, the reference's amplitude], a bad trial number or a duplicate row: the message names
        the file, the row (1-based, header not counted) and the column.
    """
    frame, comments = read_table(path, text_columns=_TEXT)
    return indices_from_frame(frame, str(path), tuple(comments))


def publication_measurements() -> MeasuredIndices:
    """The shipped data set: the publication's M1 table entries and the step experiments' peak errors.

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, Sensors 22 (2022) 4270, Tables 1-4 and Sect. 4.3.1.
    """
    data = read_indices(PUBLICATION_MEASUREMENTS)
    # named by its place in the package, not this machine's path (reports and calibrated files cite it)
    return dataclasses.replace(data, source="mlrt_design/data/publication_measurements.csv")
