"""Reports of studies: the paper's tables (Markdown, CSV) and figures, from stored results.

:func:`~truckcool.report.build.build_report` rebuilds everything from a study directory.
"""

from truckcool.report.build import ReportFiles, build_report

__all__ = ["ReportFiles", "build_report"]
