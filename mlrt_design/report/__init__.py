"""The stability report: design, checks and experiments of one configuration in one document.

>>> from mlrt_design.report import write_report
>>> outcome = write_report(Config(), "reports")   # stability_report.html/.md, figures/, results.json
>>> outcome.passed, outcome.paths

`collect` runs everything once (`ReportData`), `build_document` lays it out, `render` turns it
into self-contained HTML and Markdown, `write_files_atomically` puts the files in place all or
nothing.
"""

from mlrt_design.report.collect import ReportData, collect
from mlrt_design.report.writer import REPORT_FILES, ReportOutcome, build_report_files, write_report

__all__ = ["ReportData", "collect", "ReportOutcome", "REPORT_FILES", "build_report_files", "write_report"]
