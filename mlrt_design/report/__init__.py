"""The stability report: design, checks and experiments of one configuration in one document.

>>> from mlrt_design.report import write_report
>>> outcome = write_report(Config(), "reports")   # stability_report.html/.md, figures/, results.json
>>> outcome.passed, outcome.paths

What the report holds beyond its core is one `ReportOptions` (the tuned design, a Monte-Carlo
study, a measured data set and its calibration, a measured FRF, the exported controller), built by
`mlrt-design report` from its arguments or by a script, and handed whole to `write_report`.

Three layers: `collect` runs every design, analysis and simulation once (`ReportData`); the
sections (`content.build_document`) select values from those results and convert them into
typed view-models (`document.Quantity`, `Limit`, `CheckView`, typed table cells, `Prose`); the
Jinja2 templates under templates/ word the prose and lay out the page, rendered to
self-contained HTML (autoescaped) and Markdown from the same document. `write_files_atomically`
puts the files in place all or nothing.
"""

from mlrt_design.report.collect import ReportData, collect
from mlrt_design.report.options import ReportOptions
from mlrt_design.report.writer import REPORT_FILES, ReportOutcome, build_report_files, write_report

__all__ = [
    "ReportData",
    "ReportOptions",
    "collect",
    "ReportOutcome",
    "REPORT_FILES",
    "build_report_files",
    "write_report",
]
