"""The claims report: each claim of the paper checked against a study's saved data (report.md / report.html)."""

from .report import REPORT_HTML, REPORT_MD, make_report

__all__ = ["REPORT_HTML", "REPORT_MD", "make_report"]
