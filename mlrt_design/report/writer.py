"""Write the stability report of a configuration: HTML, Markdown with PNG figures, results.json."""

from __future__ import annotations

import datetime as _dt
import json
import time
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

from mlrt_design._atomic import check_output_dir, write_files_atomically
from mlrt_design.config import Config
from mlrt_design.report.collect import Progress, ReportData, collect
from mlrt_design.report.options import ReportOptions, report_options

__all__ = ["MONTECARLO_DIR", "REPORT_FILES", "ReportOutcome", "build_report_files", "write_report"]

#: the report's fixed files (besides figures/<name>.png)
REPORT_FILES = ("stability_report.html", "stability_report.md", "results.json")
#: the folder of the report's Monte-Carlo study (``--montecarlo N``), beside the report's files
MONTECARLO_DIR = "montecarlo"


@dataclass(frozen=True)
class ReportOutcome:
    """What `write_report` did: verdict, files written, the collected data, wall time [s]."""

    passed: bool
    diverged: tuple[str, ...]
    paths: tuple[Path, ...]
    data: ReportData
    wall_time: float


def build_report_files(
    data: ReportData, *, config_source: str = "embedded defaults", generated: str | None = None
) -> dict[str, bytes]:
    """The report's files (relative path → bytes) from collected data.

    Draws the figures, builds the document's view-models and renders them; runs no design,
    analysis or simulation (everything shown is in `data`, see `collect`).
    """
    from mlrt_design.report.content import build_document
    from mlrt_design.report.figures import render_figures
    from mlrt_design.report.render import FIGURE_DIR, to_html, to_markdown
    from mlrt_design.report.results import results_dict

    if generated is None:
        generated = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    t = time.perf_counter()
    figures = render_figures(data)
    data.timing["figures"] = time.perf_counter() - t
    doc = build_document(data, figures, generated=generated, config_source=config_source)
    files: dict[str, bytes] = {f"{FIGURE_DIR}/{fig.name}.png": fig.png for fig in doc.figures()}
    names = [*REPORT_FILES, *files]
    files["stability_report.html"] = to_html(doc).encode()
    files["stability_report.md"] = to_markdown(doc).encode()
    results = results_dict(data, generated=generated, files=names)
    files["results.json"] = (
        json.dumps(results, indent=1, allow_nan=False, ensure_ascii=False) + "\n"
    ).encode()
    return files


def _previous_files(out: Path) -> list[str]:
    """The files a previous report in `out` listed as its own (relative, inside `out`)."""
    try:
        listed = json.loads((out / "results.json").read_text(encoding="utf-8")).get("files", [])
    except (OSError, ValueError, AttributeError):
        return []
    own = []
    for name in listed if isinstance(listed, list) else []:
        p = PurePosixPath(str(name))
        if (
            not p.is_absolute()
            and ".." not in p.parts
            and (p.name in REPORT_FILES or p.parts[0] == "figures")
        ):
            own.append(str(p))
    return own


def write_report(
    config: Config,
    out_dir: str | Path = "reports",
    options: ReportOptions | None = None,
    *,
    config_source: str = "embedded defaults",
    progress: Progress | None = None,
    **fields,
) -> ReportOutcome:
    """Design, check and simulate `config` and write its report into `out_dir`, all or nothing.

    Only the report's own files are replaced; figures a previous report in `out_dir` listed
    (in its results.json) and this one no longer has are removed. The report is written
    whether or not the checks pass (`ReportOutcome.passed` says).

    `options` (`report.ReportOptions`), or its fields as keywords, choose the optional sections
    (see `collect`): `montecarlo` adds the robustness section from a Monte-Carlo study of that
    many built tables, kept in ``out_dir/montecarlo/`` (its rows reproduce every sample), run on
    `executor`; `measured`, `logs`, `calibrate` the "model against measurement" section; `frf` a
    section with the `check --frf` rows and a figure of the model's and the measured response in
    the family's envelope; `deployment` the "Deployment" section, the controller exported to C
    and measured.
    """
    start = time.perf_counter()
    out = Path(out_dir)
    check_output_dir(out)
    data = collect(
        config, report_options(options, fields), progress=progress, montecarlo_out=out / MONTECARLO_DIR
    )
    files = build_report_files(data, config_source=config_source)
    stale = [name for name in _previous_files(out) if name not in files]
    paths = write_files_atomically(out, files)
    for name in stale:
        (out / name).unlink(missing_ok=True)
    return ReportOutcome(
        passed=data.passed,
        diverged=tuple(f"{r.controller} {r.scenario}" for r in data.paper.diverged),
        paths=tuple(paths),
        data=data,
        wall_time=time.perf_counter() - start,
    )
