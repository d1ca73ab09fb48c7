"""The claims report: each claim of the paper checked against a study's saved data, numbers side by side.

`make_report(root)` reads `root/results.csv` (and, for the claims that need a time series, the conditions'
`steady_step.npz`), evaluates every claim and writes `root/report.md` and `root/report.html`.

Every claim has one evaluator (`claims.CLAIMS`), a pure function of the table rows (dicts as
`tslip_mj.study.storage.read_table` returns them, plus the series-derived columns of `rows.SERIES_COLUMNS` that
`rows.augment_rows` adds). Each returns a `Claim`: the paper's number, ours, how many conditions (or curves)
agree, and the verdict PASS (all), PARTLY (some), FAIL (none) or N/A (no data).

Modules: `claim` (the Claim record), `rows` (rows and their selections), `gait_claims` and `hip_claims` (the
evaluators), `claims` (all of them in report order), `readings` (the tables of readings the paper leaves open),
`render` (Markdown sections and the HTML page).
"""

from __future__ import annotations

from pathlib import Path

from ... import fileio
from ...study.storage import StudyData
from .claims import evaluate_claims
from .render import markdown_to_html, render_markdown
from .rows import augment_rows

REPORT_MD = "report.md"
REPORT_HTML = "report.html"


def make_report(root: Path) -> Path:
    """Evaluate every claim on the study in `root`; write root/report.md and root/report.html (atomically)."""
    study = StudyData(root)
    rows = augment_rows(study)
    md = render_markdown(study, rows, evaluate_claims(rows))
    path = fileio.write_text(study.root / REPORT_MD, md)
    fileio.write_text(study.root / REPORT_HTML, markdown_to_html(md, f"Claims report: {study.root.name}"))
    return path


__all__ = ["REPORT_HTML", "REPORT_MD", "make_report"]
