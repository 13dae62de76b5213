"""The section that puts the configured (by default the publication's) design and the tuned one
side by side: what `tune` changed and what binds, the figures of merit before and after, the
learning factor against frequency, the observer trade-off, predicted against simulated
convergence, and the experiments' tables for both. Present only when `collect` ran with
`tuned=True` (`mlrt-design report` unless `--no-tuned`); it selects from `report.tuned.TuningData`."""

from __future__ import annotations

from mlrt_design._display import DISPLAY_UNITS
from mlrt_design.config.experiments import result_tables
from mlrt_design.report.document import Prose, Quantity, Section, Table, Text

__all__ = ["tuning_section"]

_UNITS = {"-": "", "trials": "", "rad/s": "rad/s", "Hz": "Hz"}


def _cell(x, unit: str = "") -> Quantity:
    if isinstance(x, bool) or x is None:
        return Quantity(None)
    return Quantity(float(x), unit, 4)


def _last_trial(run) -> Quantity | Text:
    if run.diverged:
        return Text(f"diverged at t = {run.diverged_at:.3f} s")
    return Quantity(run.e_rms * DISPLAY_UNITS[run.unit][1], digits=3, fixed=True)


def tuning_section(data, figures: dict) -> Section | None:
    """The comparison section, or None when the report was collected without the tuned design."""
    tuning = data.tuning
    if tuning is None:
        return None
    result = tuning.result
    from mlrt_design.config import Config

    whose = "publication's" if data.config == Config() else "configured"
    sec = Section(f"The {whose} design and the tuned design", "tuning")
    sec.add(
        Prose(
            "tuning",
            {
                "feasible": result.feasible,
                "observer_method": result.observer.method,
                "observer_binding": result.observer.binding,
                "learning_method": getattr(result.learning, "method", ""),
                "learning_binding": result.learning.binding,
                "ms_max": Quantity(data.config.observer.max_sensitivity),
                "noise_max": Quantity(data.config.observer.max_noise_gain_ratio),
                "plant_range": Quantity(100.0 * data.config.ilc.plant_range, "%", 3),
                "band": Quantity(tuning.band_hz, "Hz", 3),
                "seconds": Quantity(tuning.timing.get("tune"), "s", 3),
            },
        )
    )
    sec.add(
        Table(
            ("parameter", "configured", "tuned"),
            tuple((Text(k), _cell(a), _cell(b)) for k, a, b in result.changed()),
            caption="The parameters `mlrt-design tune` changed (SI units; σ in rad/s, frequencies in Hz).",
        )
    )
    rows = tuple(
        (Text(r["label"]), _cell(r["before"], _UNITS[r["unit"]]), _cell(r["after"], _UNITS[r["unit"]]))
        for r in result.table()
        if r["axis"] == "z"
    )
    sec.add(
        Table(
            ("figure of merit (axis z; every axis has the same normalised loops)", "configured", "tuned"),
            rows,
            caption="Before and after. Learning factor: max |Q(1 − L·N_r)| in the learning band; family: "
            "θ scaled by 1 ± ilc.plant_range and nominal, with one more sample of delay, with and without the "
            "observer, the median-filter lag in every loop. Noise gains: the learning law's amplification of "
            "non-repetitive error and the observer's noise → input peak over the PID alone's.",
        )
    )
    sec.add(figures.get("tuning_learning"), figures.get("tuning_tradeoff"), figures.get("tuning_convergence"))
    controllers = list(dict.fromkeys(r.controller for r in data.paper.runs))
    for key in data.paper.table_keys():
        title, scenarios = next((t, s) for k, t, s in result_tables() if k == key)
        present = [s for s in scenarios if any(r.scenario == s for r in data.paper.runs)]
        present = [s for s in present if any(r.scenario == s for r in tuning.paper.runs)]
        if not present:
            continue
        unit = DISPLAY_UNITS[data.paper.get(controllers[0], present[0]).unit][0]
        header = ["controller"]
        for s in present:
            header += [f"{s} configured [{unit}]", f"{s} tuned [{unit}]"]
        body = []
        for c in controllers:
            row: list = [Text(c)]
            for s in present:
                row += [_last_trial(data.paper.get(c, s)), _last_trial(tuning.paper.get(c, s))]
            body.append(tuple(row))
        sec.add(
            Table(
                tuple(header),
                tuple(body),
                caption=f"{title}: last-trial e_RMS of M1–M4 with the configured and the tuned design "
                "(the same simulated table, noise and disturbances).",
            )
        )
    worse = _worse_runs(data.paper, tuning.paper, controllers)
    if worse:
        sec.add(
            Prose(
                "tuning_worse",
                {
                    "runs": worse,
                    "learning_noise": Quantity(result.learning.after.get("noise_gain"), digits=3),
                    "learning_noise_before": Quantity(result.learning.before.get("noise_gain"), digits=3),
                    "ms_max": Quantity(data.config.observer.max_sensitivity),
                    "foam_hz": Quantity(data.config.simulation.polyfoam.random_bandwidth_hz, "Hz", 3),
                    "band": Quantity(tuning.band_hz, "Hz", 3),
                    "rejection_after": Quantity(result.observer.after["rejection_2hz"], digits=3),
                    "rejection_before": Quantity(result.observer.before["rejection_2hz"], digits=3),
                },
            )
        )
    return sec


#: a tuned run counts as worse when its last-trial e_RMS exceeds the configured one's by this factor
WORSE_FACTOR = 1.05


def _worse_runs(configured, tuned, controllers) -> list[dict]:
    """Runs (controller, scenario) where the tuned design's last-trial e_RMS is > WORSE_FACTOR × the
    configured one's, or only the tuned run diverged."""
    out = []
    for run in configured.runs:
        if run.controller not in controllers:
            continue
        try:
            other = tuned.get(run.controller, run.scenario)
        except KeyError:
            continue
        if run.diverged:
            continue
        if other.diverged or other.e_rms > WORSE_FACTOR * run.e_rms:
            name, factor = DISPLAY_UNITS[run.unit]
            out.append(
                {
                    "controller": run.controller,
                    "scenario": run.scenario,
                    "configured": Quantity(run.e_rms * factor, name, 3),
                    "tuned": Text("diverged") if other.diverged else Quantity(other.e_rms * factor, name, 3),
                }
            )
    return out
