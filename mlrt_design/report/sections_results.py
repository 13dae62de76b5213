"""The result sections: predicted against simulated ILC convergence, the publication's
experiments (Sect. 4) with the step-rejection table, and the provenance."""

from __future__ import annotations

from mlrt_design._display import DISPLAY_UNITS
from mlrt_design.config.experiments import experiments, result_tables, step_experiments, window_groups
from mlrt_design.report.document import Prose, Quantity, Section, Table, Text
from mlrt_design.report.labels import AXIS_LABELS
from mlrt_design.report.publication import CITATION
from mlrt_design.sim import CONTROLLERS
from mlrt_design.sim.scenarios import RECOVERY_FACTOR, STEP_TABLE_TITLE

__all__ = ["convergence_subsection", "experiment_section", "provenance_section"]


def _percent(ratio: float) -> Quantity:
    return Quantity(100.0 * ratio, "%", 3)


def convergence_subsection(data, figures: dict) -> Section | None:
    """Per-trial e_RMS of M3 and M4, predicted beside simulated, clean and default (None: no runs)."""
    comparisons = data.comparisons
    if not comparisons:
        return None
    sub = Section("Predicted and simulated convergence", "ilc-convergence")
    pairs = list(dict.fromkeys((c.baseline, c.controller) for c in comparisons))
    sub.add(Prose("convergence", {"lag": Quantity(comparisons[0].lag * 1e3, "ms", 3), "pairs": pairs}))
    clean = [c for c in comparisons if c.clean is not None]
    if clean:
        worst = max(clean, key=lambda c: c.clean.max_deviation_after_first)
        first = max(clean, key=lambda c: abs(c.clean.relative_deviation[0]))
        sub.add(
            Prose(
                "convergence_clean",
                {
                    "within": Quantity(100 * worst.clean.max_deviation_after_first, "%", 2),
                    "last_trial": len(worst.clean.simulated),
                    "controllers": sorted({c.controller for c in clean}),
                    "scenarios": list(dict.fromkeys(c.scenario for c in clean)),
                    "worst": worst,
                    "first_off": Quantity(100 * abs(first.clean.relative_deviation[0]), "%", 2),
                },
            )
        )
        rows = []
        for c in clean:
            name, factor = DISPLAY_UNITS[c.unit]
            rows.append(
                (
                    Text(c.scenario),
                    Text(c.controller),
                    _percent(c.clean.max_deviation_after_first),
                    _percent(c.clean.relative_deviation[0]),
                    Quantity(c.clean.simulated[-1] * factor, name),
                    Quantity(c.simulated[-1] * factor, name),
                    Quantity((c.simulated[-1] - c.clean.simulated[-1]) * factor, name),
                    Quantity(c.lag_floor * factor, name),
                )
            )
        sub.add(
            Table(
                (
                    "track",
                    "controller",
                    "clean: max |sim/pred − 1|, trials ≥ 2",
                    "clean: trial 1 sim/pred − 1",
                    "last trial e_RMS, clean",
                    "last trial e_RMS, configured",
                    "configured − clean",
                    "lag floor τ·RMS(ẋ_d)",
                ),
                tuple(rows),
                caption="Prediction against simulation in the clean configuration, and what the configured "
                "table adds at the last trial.",
            )
        )
    for scenario in dict.fromkeys(c.scenario for c in comparisons):
        cs = [c for c in comparisons if c.scenario == scenario]
        name, factor = DISPLAY_UNITS[cs[0].unit]
        n = max(len(c.simulated) for c in cs)
        head = ["trial"]
        for c in cs:
            head += [f"{c.controller} predicted [{name}]", f"{c.controller} simulated [{name}]"]
        rows = []
        for k in range(n):
            row: list = [Text(str(k + 1))]
            for c in cs:
                row += [
                    Quantity(c.predicted[k] * factor if k < len(c.predicted) else None),
                    Quantity(c.simulated[k] * factor if k < len(c.simulated) else None),
                ]
            rows.append(tuple(row))
        sub.add(
            Table(
                tuple(head),
                tuple(rows),
                caption=Prose(
                    "caption_convergence_trials",
                    {
                        "scenario": scenario,
                        "axis": AXIS_LABELS[cs[0].axis],
                        "floor": Quantity(cs[0].lag_floor * factor, name),
                    },
                ),
            )
        )
    sub.add(figures.get("convergence_prediction"))
    return sub


def _index_cells(run, factor: float) -> tuple:
    if run.diverged:
        return (Text(f"diverged at t = {run.diverged_at:.3f} s"), Quantity(None))
    return (
        Quantity(run.e_rms * factor, digits=3, fixed=True),
        Quantity(run.e_max * factor, digits=3, fixed=True),
    )


def _typed_cell(text: str):
    """A cell of the simulation's step table as a typed cell: a number (3 decimals, as
    `PaperResult.step_table` writes it), missing (—), or words ("not recovered", "diverged …")."""
    if text == "—":
        return Quantity(None)
    try:
        return Quantity(float(text), digits=3, fixed=True)
    except ValueError:
        return Text(text)


def experiment_section(data, figures: dict) -> Section:
    """One subsection per publication table (last-trial e_RMS, e_M), and the step table."""
    paper = data.paper
    windows = data.windows
    ran = tuple(dict.fromkeys(r.scenario for r in paper.runs))
    sec = Section("Experiments", "experiments")
    sec.add(
        Prose(
            "experiments",
            {
                "citation": CITATION,
                "controllers": [(c.name, c.label) for c in CONTROLLERS.values()],
                "windows": [
                    (labels, [Quantity(t, "s", 3) for t in window])
                    for labels, window in window_groups(data.config)  # of every registered experiment
                ],
                "contour": any(e.contour for e in experiments()),
            },
        )
    )
    controllers = list(dict.fromkeys(r.controller for r in paper.runs))
    for key in paper.table_keys():
        title, scenarios = next((t, s) for k, t, s in result_tables() if k == key)
        header, _ = paper.table(key)
        present = [s for s in scenarios if any(r.scenario == s for r in paper.runs)]
        rows = []
        for controller in controllers:
            row: list = [Text(controller)]
            for s in present:
                run = paper.get(controller, s)
                row += _index_cells(run, DISPLAY_UNITS[run.unit][1])
            rows.append(tuple(row))
        window = windows[present[0]]
        sub = Section(title, f"exp-{key}")
        sub.add(
            Table(
                tuple(header),
                tuple(rows),
                caption=Prose(
                    "caption_experiment",
                    {"title": title, "window": [Quantity(t, "s", 3) for t in window]},
                ),
            ),
            figures.get(f"conv_{key}"),
            *(figures.get(f"err_{s}") for s in scenarios),
        )
        sec.subsections.append(sub)
    if data.step_table is not None:
        step = data.config.simulation.step
        header, rows = data.step_table
        first = next(s for s in step_experiments() if s in ran)  # the first step experiment that ran
        sub = Section(STEP_TABLE_TITLE, "exp-step")
        sub.add(
            Prose(
                "step",
                {
                    "force": Quantity(step.force, "N"),
                    "torque": Quantity(step.torque, "N·m"),
                    "start": Quantity(step.start, "s"),
                    "end": Quantity(step.end, "s"),
                    "last_trial": [Quantity(t, "s", 3) for t in windows[first]],
                    "run_end": Quantity(windows[first][1], "s", 3),
                    "factor": Quantity(RECOVERY_FACTOR),
                },
            ),
            Table(
                tuple(header),
                tuple((Text(r[0]), *(_typed_cell(c) for c in r[1:])) for r in rows),
                caption=f"{STEP_TABLE_TITLE}: step experiments, {', '.join(controllers)}.",
            ),
        )
        sec.subsections.append(sub)
    return sec


_STAGE_LABELS = {
    "coupling": "coupling analysis (run beside the others when in a second process)",
    "coupling_wait": "waiting for the coupling analysis after the experiments",
    "montecarlo": "Monte-Carlo study of built tables",
}


def provenance_section(data, generated: str) -> Section:
    """When and with what the report was made: time, configuration hash, versions, stage times."""
    prov = data.provenance
    sec = Section("Provenance", "provenance")
    sec.add(
        Prose("provenance", {"generated": generated, "digest": prov["config_sha256"]}),
        Table(
            ("package", "version"),
            tuple((Text(k), Text(v)) for k, v in prov["versions"].items()),
            caption="Versions of the toolkit and its dependencies.",
        ),
    )
    if data.timing:
        stages = [
            (_STAGE_LABELS.get(k, k.replace("_", " ")), Quantity(v, "s", 1, fixed=True))
            for k, v in data.timing.items()
        ]
        sec.add(Prose("timing", {"stages": stages}))
    return sec
