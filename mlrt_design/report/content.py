"""The stability report's content: a `Document` of view-models built from the collected results.

Order (the order an engineer reads it): the design checks; the design on a measured FRF (when
given); the configuration and its
assumptions; the magnetic model (geometry, force constants, Γ conditioning, coupling); the PID
loops; the disturbance observer; the ILC convergence; the experiments; the configured design beside the
tuned one (unless `tuned` is off); the robustness of built tables (with a Monte-Carlo study);
the exported C controller (with ``deployment``); provenance. The
sections select values from the result objects and convert them to display units; they
compute no physics and run nothing (`collect` did).
"""

from __future__ import annotations

from mlrt_design.report.document import Document, Figure
from mlrt_design.report.frf import frf_section
from mlrt_design.report.groups import axis_groups
from mlrt_design.report.sections_checks import check_section
from mlrt_design.report.sections_deployment import deployment_section
from mlrt_design.report.sections_design import dob_section, ilc_section, pid_section
from mlrt_design.report.sections_machine import config_section, magnetics_section
from mlrt_design.report.sections_measured import measurement_section
from mlrt_design.report.sections_results import convergence_subsection, experiment_section, provenance_section
from mlrt_design.report.sections_robustness import robustness_section
from mlrt_design.report.sections_tuning import tuning_section

__all__ = ["build_document"]

TITLE = "MLRT stability report"


def build_document(data, figures: dict[str, Figure], *, generated: str, config_source: str) -> Document:
    """The report `Document` from collected results and their drawn figures (key → Figure).

    Parameters
    ----------
    data : ReportData
        Everything `collect` ran.
    figures : dict of str to Figure
        The drawn figures (`figures.render_figures`); a missing key leaves its figure out.
    generated : str
        When the report was made (UTC), for the provenance section.
    config_source : str
        Where the configuration came from, e.g. "the embedded defaults".

    Returns
    -------
    Document
    """
    groups = axis_groups(data.checks.axes)
    ilc = ilc_section(data, figures, groups)
    convergence = convergence_subsection(data, figures)
    if convergence is not None:
        ilc.subsections.append(convergence)
    sections = [
        check_section(data),
        frf_section(data, figures),
        config_section(data, config_source),
        magnetics_section(data, figures),
        pid_section(data, figures, groups),
        dob_section(data, figures, groups),
        ilc,
        experiment_section(data, figures),
        tuning_section(data, figures),
        measurement_section(data, figures),
        robustness_section(data, figures),
        deployment_section(data, figures),
        provenance_section(data, generated),
    ]
    sections = [s for s in sections if s is not None]
    ok = data.passed and not data.paper.diverged
    return Document(TITLE, ok, sections, meta={"generated": generated})
