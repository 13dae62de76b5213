"""What a stability report holds and where its studies run: one object from the caller to `collect`.

`mlrt-design report` builds a `ReportOptions` from its arguments, a script builds one by hand,
and `write_report` and `collect` take it whole (or its fields as keywords, which make one), so the
choice of sections travels as one value instead of a dozen keywords handed along:

>>> from mlrt_design.report import ReportOptions, write_report
>>> options = ReportOptions(tuned=True, scenarios=("track1-none", "circle"))
>>> write_report(Config(), "reports", options)

The stages it switches on are those of `collect`: the tuned design beside the configured one
(`tuned`), a Monte-Carlo study of built tables (`montecarlo`), the model against a measured data
set and its calibration (`measured`, `logs`, `calibrate`), the checks on a measured plant FRF
(`frf`) and the exported C controller (`deployment`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from mlrt_design import _validate as v
from mlrt_design.config.experiments import experiment_names
from mlrt_design.sim.controllers import CONTROLLER_NAMES

__all__ = ["ReportOptions", "report_options"]


@dataclass(frozen=True)
class ReportOptions:
    """The sections of a report beyond its core (design checks, magnetic model, experiments,
    convergence, coupling) and where its studies run.

    Attributes
    ----------
    controllers : tuple[str, ...]
        The controllers of the experiment suite (`sim.CONTROLLER_NAMES`; default all four).
    scenarios : tuple[str, ...] or None
        The experiments (registered names, `config.experiments`); None: every one, the
        publication's 32 runs with the four controllers.
    parallel : bool or None
        Run the coupling analysis in a second, spawned process meanwhile (None: when the machine
        has more than one CPU; see `collect`).
    tuned : bool
        Also tune the design and run the suite on it for the comparison section.
    montecarlo : int or None
        Built tables of a Monte-Carlo study for the robustness section; None runs none.
    executor : study.Executor or None
        Where the Monte-Carlo study and the calibration run (`study.make_executor`); None: this
        process.
    measured : measured.MeasuredIndices or None
        A measured data set for the "model against measurement" section.
    logs : tuple[measured.TrialLog, ...]
        Trial logs drawn over the simulated runs of the same controller and experiment.
    calibrate : bool
        Calibrate the simulated table against `measured` (needs `measured`).
    frf : design.frf.MeasuredFrf or None
        A measured plant FRF: the design's checks on it and its figure.
    deployment : bool
        Export the controller to C and measure it (the Deployment section).
    """

    controllers: tuple[str, ...] = CONTROLLER_NAMES
    scenarios: tuple[str, ...] | None = None
    parallel: bool | None = False
    tuned: bool = False
    montecarlo: int | None = None
    executor: Any = None
    measured: Any = None
    logs: tuple = ()
    calibrate: bool = False
    frf: Any = None
    deployment: bool = False

    def __post_init__(self):
        controllers = tuple(self.controllers)
        for name in controllers:
            v.one_of("controllers", name, CONTROLLER_NAMES)
        object.__setattr__(self, "controllers", controllers)
        if self.scenarios is not None:
            scenarios = tuple(self.scenarios)
            for name in scenarios:
                v.one_of("scenarios", name, experiment_names())
            object.__setattr__(self, "scenarios", scenarios)
        object.__setattr__(self, "logs", tuple(self.logs))
        if self.montecarlo is not None:
            v.positive_int("montecarlo", self.montecarlo)
        if self.calibrate and self.measured is None:
            v.fail("calibrate", "False unless a measured data set is given (measured)", self.calibrate)

    def replace(self, **changes) -> ReportOptions:
        """A copy with `changes` (field names as above), validated again."""
        return dataclasses.replace(self, **changes)

    @property
    def sections(self) -> tuple[str, ...]:
        """The optional sections these options add, in the report's order."""
        wanted = (
            ("tuned design", self.tuned),
            ("model against measurement", self.measured is not None),
            ("measured FRF", self.frf is not None),
            ("deployment", self.deployment),
            ("robustness", self.montecarlo is not None),
        )
        return tuple(name for name, on in wanted if on)


def report_options(options: ReportOptions | None, fields: dict[str, Any]) -> ReportOptions:
    """`options` (default `ReportOptions()`) with `fields` given as keywords in place; an unknown
    keyword is an error naming it."""
    known = {f.name for f in dataclasses.fields(ReportOptions)}
    unknown = sorted(set(fields) - known)
    if unknown:
        v.fail(
            unknown[0],
            "a field of report.ReportOptions (" + ", ".join(sorted(known)) + ")",
            fields[unknown[0]],
        )
    base = options if options is not None else ReportOptions()
    if not isinstance(base, ReportOptions):
        v.fail("options", "a report.ReportOptions", type(base).__name__)
    return base.replace(**fields) if fields else base
