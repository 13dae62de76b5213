"""Result objects of the time-domain runs: one run, and the publication's suite with its tables."""

from __future__ import annotations

import csv
import html
import io
import json
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mlrt_design._display import DISPLAY_UNITS
from mlrt_design._validate import one_of
from mlrt_design.config.experiments import (
    get_experiment,
    result_tables,
    step_experiments,
    undisturbed_experiment,
)
from mlrt_design.sim.scenarios import RECOVERY_FACTOR, STEP_TABLE_TITLE

__all__ = ["SimulationResult", "PaperResult"]


#: the signals indices can be taken from (`run_plan(index_signal=...)`)
INDEX_SIGNALS = ("position", "sensor")


def index_basis(index_signal: str, dataset: str) -> str:
    """A label saying what indices are: the signal, and whether the [dataset] assumptions were applied."""
    signal = "true position" if index_signal == "position" else "median-filtered sensor signal"
    if dataset:
        return f"{signal}, as measured ([dataset] applied: {dataset})"
    return f"{signal} of the configured controller; the [dataset] assumptions were not applied (as_measured / --as-measured applies them)"


def _opt(x: float | None) -> float | None:
    return None if x is None else float(x)


def _pandas():
    """pandas, imported on first use (an optional dependency of the result objects)."""
    try:
        import pandas
    except ImportError as exc:  # pragma: no cover - pandas is in the dev environment
        raise ImportError("to_pandas() needs pandas: python -m pip install pandas") from exc
    return pandas


def _html_table(header: list[str], rows: list[list[str]], caption: str = "") -> str:
    """A small HTML table of already formatted cells (escaped)."""
    cap = f"<caption>{html.escape(caption)}</caption>" if caption else ""
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>" for row in rows)
    return f"<table>{cap}<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


@dataclass(frozen=True)
class SimulationResult:
    """One controller on one experiment.

    Indices (SI, `unit` m or rad), of `index_signal` ("position": the true position, the default;
    "sensor": the median-filtered measurement, as a table logs it), with the [dataset] assumptions
    `dataset` applied when it is not empty (`simulate(..., as_measured=True)`; `basis` in words):
    e_rms, e_max over the last trial (Track1/2: 22–24 s; circle:
    4.4–4.8 s, contour error); trial_e_rms one value per completed trial; e_max_all the largest
    |error| after the first 0.5 s. `diverged_at` [s] is set (and the indices are None) when the
    run left the divergence bounds. Series (time [s], reference, position, measured [unit],
    u_applied [N, N·m], error [unit]) are kept for plots; `to_dict()` leaves them out.
    For the circle reference/position/measured are (2, n) arrays of x, y.
    """

    controller: str
    scenario: str
    unit: str
    e_rms: float | None
    e_max: float | None
    trial_e_rms: tuple[float, ...]
    e_max_all: float | None
    sample_time: float
    samples_per_trial: int
    model: str
    diverged_at: float | None = None
    limit_fraction: float = 0.0
    time: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    reference: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    position: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    measured: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    u_applied: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    error: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    info: dict[str, Any] = field(default_factory=dict, repr=False)
    index_signal: str = "position"
    dataset: str = ""

    @property
    def basis(self) -> str:
        """What the indices are: of which signal, and whether the [dataset] assumptions were applied."""
        return index_basis(self.index_signal, self.dataset)

    @property
    def diverged(self) -> bool:
        return self.diverged_at is not None

    @property
    def contour(self) -> bool:
        """Whether its error is a contour error (its experiment's, `Experiment.contour`)."""
        return get_experiment(self.scenario).contour

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe summary with the keys other checks read (SI units)."""
        out = {
            "controller": self.controller,
            "scenario": self.scenario,
            "e_rms": _opt(self.e_rms),
            "e_max": _opt(self.e_max),
            "unit": self.unit,
            "trial_e_rms": [float(x) for x in self.trial_e_rms],
            "e_max_all": _opt(self.e_max_all),
            "diverged": self.diverged,
            "diverged_at": _opt(self.diverged_at),
            "model": self.model,
            "limit_fraction": float(self.limit_fraction),
            "index_signal": self.index_signal,
            "dataset_applied": bool(self.dataset),
            "basis": self.basis,
        }
        out.update(self.info)
        return out

    def summary(self) -> str:
        """One human-readable line (display units µm or mrad)."""
        name, factor = DISPLAY_UNITS[self.unit]
        if self.diverged:
            return self.info.get(
                "divergence", f"{self.controller} {self.scenario}: diverged at t = {self.diverged_at:.3f} s"
            )
        line = (
            f"{self.controller} {self.scenario}: e_RMS = {self.e_rms * factor:.4g} {name}, "
            f"e_M = {self.e_max * factor:.4g} {name}"
        )
        if self.e_max_all is not None:
            line += f", largest after 0.5 s = {self.e_max_all * factor:.4g} {name}"
        return line

    def to_pandas(self):
        """The time series as a `pandas.DataFrame`: one row per sample, columns "time" [s] and
        reference, position, measured [m or rad], u_applied [N or N·m], error [m or rad] (for the
        circle x and y columns: "reference_x", "reference_y", …). Empty for a diverged run."""
        pd = _pandas()
        columns = {"time": self.time}
        for name in ("reference", "position", "measured", "u_applied", "error"):
            values = np.asarray(getattr(self, name))
            if values.ndim == 2:
                columns.update({f"{name}_{axis}": row for axis, row in zip("xy", values, strict=True)})
            else:
                columns[name] = values
        return pd.DataFrame(columns)

    def _repr_html_(self) -> str:
        """The key numbers with units, as a small table (Jupyter's rich display)."""
        name, factor = DISPLAY_UNITS[self.unit]
        rows = [["controller", self.controller], ["experiment", self.scenario], ["plant model", self.model]]
        if self.diverged:
            rows.append(["diverged at", f"{self.diverged_at:.3f} s"])
        else:
            rows += [
                [f"e_RMS, last trial [{name}]", f"{self.e_rms * factor:.4g}"],
                [f"e_M, last trial [{name}]", f"{self.e_max * factor:.4g}"],
                [
                    f"largest |e| after 0.5 s [{name}]",
                    "—" if self.e_max_all is None else f"{self.e_max_all * factor:.4g}",
                ],
                ["current limit active [% of samples]", f"{100 * self.limit_fraction:.3g}"],
            ]
        trials = ", ".join(f"{x * factor:.4g}" for x in self.trial_e_rms)
        rows.append([f"per-trial e_RMS [{name}]", trials or "—"])
        return _html_table(["", "value"], rows, caption=f"{self.controller} on {self.scenario}")

    def plot(self, fig=None):
        """Error against time and the per-trial e_RMS (matplotlib Figure)."""
        from mlrt_design.plotting.simulation import plot_run

        return plot_run(self, fig=fig)


def _settle_time(error: np.ndarray, time: np.ndarray, start: float, end: float, threshold: float, h: float):
    """Time [s] after `start` from which |error| < threshold up to `end` (0 if never reached), or None
    if |error| ≥ threshold on the last sample before `end` (not recovered inside the window)."""
    mask = (time >= start - 0.5 * h) & (time < end - 0.5 * h)
    t, above = time[mask], np.abs(error[mask]) >= threshold
    if not above.any():
        return 0.0
    last = int(np.flatnonzero(above)[-1])
    return None if last == len(t) - 1 else float(t[last] + h - start)


def _baseline(scenario: str) -> str | None:
    """The undisturbed experiment on the same track as `scenario` (the recovery threshold's), or None."""
    base = undisturbed_experiment(track=get_experiment(scenario).track)
    return None if base is None else base.name


@dataclass(frozen=True)
class PaperResult:
    """All 32 runs (M1–M4 × the eight experiments) and the publication-style tables.

    Attributes
    ----------
    runs : tuple[SimulationResult, ...]
        The runs.
    wall_time : float
        Wall time of the whole suite [s].
    config_digest : str
        sha256 of the configuration the runs were made with.
    step_interval : tuple[float, float] or None
        (start, end) of the step disturbance (config.simulation.step) [s]; None: the
        step-rejection table has no recovery-time columns.
    index_signal : str
        The signal the indices are taken from: "position" (the true position) or "sensor"
        (the median-filtered measurement); `basis` in words.
    dataset : str
        The [dataset] assumptions applied to the runs (``as_measured``); empty: none.
    windows : tuple[tuple[str, tuple[float, float]], ...]
        The last-trial windows the indices are taken over [s], each with the trajectories
        sharing it (`config.experiments.window_groups`); empty: not stated.
    """

    runs: tuple[SimulationResult, ...]
    wall_time: float = 0.0
    config_digest: str = ""
    step_interval: tuple[float, float] | None = None
    index_signal: str = "position"
    dataset: str = ""
    windows: tuple[tuple[str, tuple[float, float]], ...] = ()

    @property
    def basis(self) -> str:
        """What the runs' indices are (see `SimulationResult.basis`)."""
        return index_basis(self.index_signal, self.dataset)

    @property
    def diverged(self) -> tuple[SimulationResult, ...]:
        return tuple(r for r in self.runs if r.diverged)

    def get(self, controller: str, scenario: str) -> SimulationResult:
        for r in self.runs:
            if r.controller == controller and r.scenario == scenario:
                return r
        raise KeyError(f"{controller} {scenario}")

    def to_dict(self) -> dict[str, Any]:
        return {
            "runs": [r.to_dict() for r in self.runs],
            "wall_time": float(self.wall_time),
            "config_digest": self.config_digest,
            "basis": self.basis,
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, allow_nan=False)

    def to_pandas(self):
        """One row per run as a `pandas.DataFrame` (SI units: the "unit" column, m or rad):
        controller, scenario, unit, e_rms, e_max, e_max_all, trials, diverged, diverged_at [s],
        model, limit_fraction."""
        pd = _pandas()
        keys = ("controller", "scenario", "unit", "e_rms", "e_max", "e_max_all")
        rows = [
            {
                **{k: getattr(r, k) for k in keys},
                "trials": len(r.trial_e_rms),
                "diverged": r.diverged,
                "diverged_at": r.diverged_at,
                "model": r.model,
                "limit_fraction": r.limit_fraction,
            }
            for r in self.runs
        ]
        return pd.DataFrame(
            rows, columns=[*keys, "trials", "diverged", "diverged_at", "model", "limit_fraction"]
        )

    def _repr_html_(self) -> str:
        """The publication's tables (µm, mrad) and the step-rejection table (Jupyter's rich display)."""
        parts = [
            _html_table(*self.table(key), caption=next(t for k, t, _ in result_tables() if k == key))
            for key in self.table_keys()
        ]
        step = self.step_table()
        if step is not None:
            parts.append(_html_table(*step, caption=STEP_TABLE_TITLE))
        parts.append(
            f"<p>{len(self.runs)} runs, {len(self.diverged)} diverged; wall time {self.wall_time:.1f} s.</p>"
        )
        return "".join(parts)

    def _controllers(self) -> list[str]:
        return list(dict.fromkeys(r.controller for r in self.runs))

    def table_scenarios(self, key: str) -> list[str]:
        """The experiments of table `key` ("track1", "track2", "circle") that ran, in the table's order."""
        tables = result_tables()
        one_of("key", key, tuple(k for k, _, _ in tables))
        scenarios = next(s for k, _, s in tables if k == key)
        return [s for s in scenarios if any(r.scenario == s for r in self.runs)]

    def table(self, key: str) -> tuple[list[str], list[list[str]]]:
        """(header, rows) of table `key` ("track1", "track2", "circle"); cells in µm or mrad."""
        present = self.table_scenarios(key)
        unit = next(r.unit for r in self.runs if r.scenario in present) if present else "m"
        name, factor = DISPLAY_UNITS[unit]
        header = ["controller"]
        for s in present:
            label = s.split("-", 1)[1] if "-" in s else s
            header += [f"{label} e_RMS [{name}]", f"{label} e_M [{name}]"]
        rows = []
        for c in self._controllers():
            row = [c]
            for s in present:
                r = self.get(c, s)
                if r.diverged:
                    row += [f"diverged at t = {r.diverged_at:.3f} s", "—"]
                else:
                    row += [f"{r.e_rms * factor:.3f}", f"{r.e_max * factor:.3f}"]
            rows.append(row)
        return header, rows

    def table_keys(self) -> list[str]:
        """Keys of the publication's tables present (one convergence figure each); not the step table."""
        return [k for k, _, s in result_tables() if any(r.scenario in s for r in self.runs)]

    def step_table(
        self, step_interval: tuple[float, float] | None = None
    ) -> tuple[list[str], list[list[str]]] | None:
        """(header, rows) of the step-rejection table, or None when no step experiment ran.

        The last-trial indices miss the step (applied at t_on, removed at t_off, default 5 s and 6 s),
        so per step experiment: e_max_all [µm or mrad], the largest |e| after the first 0.5 s; and,
        when the step interval is known (argument, else `self.step_interval`) and the same
        controller's undisturbed experiment on the same track ran, two recovery times [s] with the threshold
        e_thr = 2·e_M(none) (e_M over the last trial, noise included):

          on  = t₁ − t_on,  t₁ the earliest time with |e(t)| < e_thr for all t in [t₁, t_off);
          off = t₂ − t_off, t₂ the earliest time with |e(t)| < e_thr for all t in [t₂, end of run).

        A cell reads "not recovered" if |e| ≥ e_thr on the last sample of that window (for "off":
        the error stays above e_thr to the end of the run, e.g. ILC replaying the learned step).
        """
        present = [s for s in step_experiments() if any(r.scenario == s for r in self.runs)]
        if not present:
            return None
        interval = step_interval if step_interval is not None else self.step_interval
        header = ["controller"]
        for s in present:
            name = DISPLAY_UNITS[next(r.unit for r in self.runs if r.scenario == s)][0]
            header.append(f"{s} e_max_all [{name}]")
            if interval is not None:
                header += [f"{s} recovery after onset [s]", f"{s} recovery after removal [s]"]
        rows = []
        for c in self._controllers():
            row = [c]
            for s in present:
                r = self.get(c, s)
                factor = DISPLAY_UNITS[r.unit][1]
                if r.diverged:
                    row += [f"diverged at t = {r.diverged_at:.3f} s"] + ["—"] * (2 if interval else 0)
                    continue
                row.append(f"{r.e_max_all * factor:.3f}")
                if interval is not None:
                    row += self._recovery_cells(r, _baseline(s), interval)
            rows.append(row)
        return header, rows

    def _recovery_cells(
        self, run: SimulationResult, none: str | None, interval: tuple[float, float]
    ) -> list[str]:
        if none is None:
            return ["—", "—"]
        try:
            base = self.get(run.controller, none)
        except KeyError:
            return ["—", "—"]
        if base.diverged:
            return ["—", "—"]
        threshold = RECOVERY_FACTOR * base.e_max
        t_on, t_off = interval
        t_end = float(run.time[-1]) + run.sample_time
        cells = []
        for start, end in ((t_on, t_off), (t_off, t_end)):
            settle = _settle_time(run.error, run.time, start, end, threshold, run.sample_time)
            cells.append("not recovered" if settle is None else f"{settle:.3f}")
        return cells

    def to_markdown(self) -> str:
        """The tables as Markdown (rows M1–M4; e_RMS and e_M per experiment)."""
        windows = "; ".join(
            f"{labels.replace(', ', '/')}: {start:g}–{end:g} s" for labels, (start, end) in self.windows
        )
        lines = [
            "# Time-domain validation: the publication's experiments",
            "",
            f"Indices over the last trial{f' ({windows})' if windows else ''}. "
            "M1 PID, M2 PIDDC, M3 LPID, M4 LPIDDC.",
            "",
            f"Indices: {self.basis}.",
            "",
        ]
        for key in self.table_keys():
            title = next(t for k, t, _ in result_tables() if k == key)
            header, rows = self.table(key)
            lines += [f"## {title}", "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
            lines += ["| " + " | ".join(row) + " |" for row in rows]
            lines.append("")
        step = self.step_table()
        if step is not None:
            header, rows = step
            lines += [
                f"## {STEP_TABLE_TITLE}",
                "",
                "The step acts before the last trial, so the last-trial indices above do not see it; "
                "e_max_all is the largest error after the first 0.5 s."
                + (
                    f" Step from {self.step_interval[0]:g} s to {self.step_interval[1]:g} s; recovery: time "
                    f"until |e| stays below {RECOVERY_FACTOR:g} × the controller's e_M without disturbance "
                    "(after removal: to the end of the run)."
                    if self.step_interval is not None
                    else ""
                ),
                "",
                "| " + " | ".join(header) + " |",
                "|" + "---|" * len(header),
            ]
            lines += ["| " + " | ".join(row) + " |" for row in rows]
            lines.append("")
        lines.append(
            f"Suite wall time {self.wall_time:.1f} s; configuration sha256 {self.config_digest[:12]}."
        )
        return "\n".join(lines) + "\n"

    def to_csv(self, key: str) -> str:
        """Table `key` (or "step", the step-rejection table) as CSV (same layout as the Markdown table)."""
        if key == "step":
            step = self.step_table()
            if step is None:
                raise KeyError("step: no step experiment in this suite")
            header, rows = step
        else:
            header, rows = self.table(key)
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(header)
        writer.writerows(rows)
        return buf.getvalue()

    @property
    def tables(self) -> dict[str, tuple[list[str], list[list[str]]]]:
        """Every table present: key ("track1", "track2", "circle") → (header, rows), cells in µm or mrad."""
        return {key: self.table(key) for key in self.table_keys()}

    def figures(self) -> dict[str, Any]:
        """The suite's figures (matplotlib Figures): "convergence_<table>" and "error_<scenario>"."""
        out = {f"convergence_{key}": self.plot_convergence(key) for key in self.table_keys()}
        for scenario in dict.fromkeys(r.scenario for r in self.runs):
            out[f"error_{scenario}"] = self.plot_errors(scenario)
        return out

    def files(self, *, dpi: int = 100) -> dict[str, bytes]:
        """Everything `mlrt-design paper` writes: relative path → content (tables, JSON, CSV, PNGs)."""
        import io as _io

        files = {"tables.md": self.to_markdown().encode(), "runs.json": self.to_json().encode()}
        for key in self.table_keys():
            files[f"{key}.csv"] = self.to_csv(key).encode()
        if self.step_table() is not None:
            files["step.csv"] = self.to_csv("step").encode()
        for name, fig in self.figures().items():
            buf = _io.BytesIO()
            fig.savefig(buf, format="png", dpi=dpi)
            files[f"figures/{name}.png"] = buf.getvalue()
        return files

    def plot_convergence(self, key: str, fig=None):
        from mlrt_design.plotting.simulation import plot_convergence

        return plot_convergence(self, key, fig=fig)

    def plot_errors(self, scenario: str, fig=None):
        from mlrt_design.plotting.simulation import plot_errors

        return plot_errors(self, scenario, fig=fig)
