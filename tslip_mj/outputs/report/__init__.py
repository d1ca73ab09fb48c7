"""The claims report: each claim of the paper checked against a study's saved data, numbers side by side.

`make_report(root)` reads `root/results.csv` (and, for the claims that need a time series, the conditions'
`steady_step.npz`), evaluates every claim and writes `root/report.md` and `root/report.html`.

Every claim has one evaluator (`claims.CLAIMS`), a pure function of the table rows (dicts as
`tslip_mj.study.tables.read_table` returns them, plus the series-derived columns of `rows.SERIES_COLUMNS` that
`rows.augment_rows` adds). Each returns a `Claim`: the paper's number, ours, how many conditions (or curves)
agree, and the verdict PASS (all), PARTLY (some), FAIL (none) or N/A (no data).

Modules: `claim` (the Claim record), `rows` (rows and their selections), `gait_claims` and `hip_claims` (the
evaluators), `claims` (all of them in report order), `readings` (the tables of readings the paper leaves open),
`render` (Markdown sections and the HTML page), `page` (the results page of the documentation, docs/results.md).
A biped walking study has its own claims and sections: `walk_claims` (`WALK_CLAIMS`) and `walk_render`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ... import fileio
from ...study.storage import StudyData
from ..figures import why_no_outputs
from .claim import Claim, verdict_counts
from .claims import evaluate_claims
from .page import page_command, results_page
from .render import locally_stable, markdown_to_html, render_markdown
from .rows import augment_rows, with_gait
from .walk_claims import evaluate_walking_claims
from .walk_render import render_walking_markdown

REPORT_MD = "report.md"
REPORT_HTML = "report.html"


@dataclass(frozen=True)
class Report:
    """A written report: its files, the claims' verdicts and the counts of the gaits it was made from."""

    md: Path
    html: Path
    claims: list[Claim]
    conditions: int
    periodic: int  # conditions with a periodic gait
    stable: int  # of those, locally stable: largest |Floquet multiplier| < 1 with the gains the table reports
    walking: bool = False  # a biped walking study's report (its own claims)

    def summary(self) -> str:
        """'17 claims: 7 PASS, 6 PARTLY, 3 FAIL, 1 N/A; 49 of 49 conditions periodic, 41 of them stable'; a walking
        report's (six claims) lists each claim's verdict and count on a line of its own before that line."""
        n = verdict_counts(self.claims)
        each = [f"{c.verdict:<6} {c.count:>7}  {c.title}" for c in self.claims] if self.walking else []
        return "\n".join(
            each
            + [
                f"{len(self.claims)} claims: {n['PASS']} PASS, {n['PARTLY']} PARTLY, {n['FAIL']} FAIL, "
                f"{n['N/A']} N/A; {self.periodic} of {self.conditions} conditions with a periodic gait, "
                f"{self.stable} of them locally stable (largest |Floquet multiplier| < 1)"
            ]
        )


def write_report(root: Path, page: Path | None = None) -> Report:
    """Evaluate every claim on the study in `root`; write root/report.md and root/report.html (atomically), and
    with `page` the results page of the documentation there (`page.results_page`). A biped walking study gets
    the walking claims (`walk_claims`) and the walking report (`walk_render`), made from its table alone."""
    study = StudyData(root)
    if why_no_outputs(study):
        raise ValueError(why_no_outputs(study))
    if study.walking:
        if page is not None:
            raise ValueError(f"{study.root}: --page writes the running study's results page; a walking study has none")
        rows = [dict(r) for r in study.rows]
        claims = evaluate_walking_claims(rows)
        md = render_walking_markdown(study, rows, claims)
        title = f"Claims report (biped walking): {study.root.name}"
    else:
        rows = augment_rows(study)
        claims = evaluate_claims(rows)
        md = render_markdown(study, rows, claims)
        title = f"Claims report: {study.root.name}"
    path = fileio.write_text(study.root / REPORT_MD, md)
    html = fileio.write_text(study.root / REPORT_HTML, markdown_to_html(md, title))
    if page is not None:
        fileio.write_text(Path(page), results_page(study, rows, claims, page_command(Path(root), Path(page))))
    stable, _ = locally_stable(rows)
    return Report(path, html, claims, len(rows), len(with_gait(rows)), len(stable), study.walking)


def make_report(root: Path) -> Path:
    """`write_report`, returning the path of report.md."""
    return write_report(root).md


__all__ = ["REPORT_HTML", "REPORT_MD", "Report", "make_report", "write_report"]
