"""The outputs of a biped walking study: its figures, its claims and its report, made from the saved data of a tiny
real study; the claims' counts against the table's rows, their verdicts on rows made to fail, one stride's GRF
against the momentum balance, and a monopod folder keeping the monopod's figures and claims."""

from __future__ import annotations

import csv
import html
import math
import re
import shutil

import matplotlib
import numpy as np
import pytest

from tslip_mj.cli import main
from tslip_mj.outputs import figures
from tslip_mj.outputs.figures import RC, WALK_FIGURES, figure_functions
from tslip_mj.outputs.figures.walk_data import human_excursion_band_deg, no_gait, walking_stride
from tslip_mj.outputs.report import REPORT_HTML, write_report
from tslip_mj.outputs.report.claims import CLAIMS
from tslip_mj.outputs.report.walk_claims import ENERGY_REL_TOL, WALK_CLAIMS, evaluate_walking_claims
from tslip_mj.study.storage import MANIFEST_FILE, TABLE_FILE, StudyData
from tslip_mj.study.tables import BIPED_COLUMNS, TABLE_COLUMNS, read_table

SPEED = 1.0
RADII = (-0.2, 0.0, 0.2)
WALK_FIGURE_FILES = {
    "walk01_excursion_vs_radius",
    "walk02_pitch_rate_vs_radius",
    "walk03_work_vs_radius",
    "walk04_grf_over_stride",
    "walk05_pitch_over_stride",
    "walk06_duty_factor_vs_speed",
}


@pytest.fixture(scope="module")
def walk_study(tmp_path_factory):
    from tslip_mj import StudySpec, run_study

    root = tmp_path_factory.mktemp("walk")
    spec = StudySpec(model="biped", gait="walk", speeds=(SPEED,), r_vp=RADII)
    run_study(spec, root, workers=2, progress=False)
    return root


def by_key(claims) -> dict:
    return {c.key: c for c in claims}


def rewrite_table(src, dst, edit) -> None:
    """A copy of the study folder whose results.csv has edit(row) applied to each row (dicts of the CSV's text)."""
    shutil.copytree(src, dst, ignore=shutil.ignore_patterns("figures", "report.*"))
    with open(dst / TABLE_FILE, newline="") as f:
        reader = csv.DictReader(f)
        header, rows = reader.fieldnames, list(reader)
    with open(dst / TABLE_FILE, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=header)
        w.writeheader()
        for row in rows:
            edit(row)
            w.writerow(row)


# --- the study's end: figures, report, summary ------------------------------------------------------------------
def test_a_walking_study_ends_with_its_figures_claims_and_report(walk_study, capsys):
    study = StudyData(walk_study)
    assert (study.model, study.gait, study.walking) == ("biped", "walk", True)
    assert figure_functions(study) == WALK_FIGURES
    before = {k: matplotlib.rcParams[k] for k in RC}
    grid = ["--model", "biped", "--gait", "walk", "--speeds", "1.0", "--r-vp=-0.2,0,0.2", "--workers", "1"]
    assert main(["study", *grid, "--out", str(walk_study)]) == 0  # every condition reused: the outputs are made
    out = capsys.readouterr().out.strip().splitlines()
    assert {k: matplotlib.rcParams[k] for k in RC} == before
    files = sorted((walk_study / "figures").iterdir())
    assert {p.name for p in files} == {f"{n}.{ext}" for n in WALK_FIGURE_FILES for ext in ("png", "pdf")}
    for p in files:
        assert p.stat().st_size > 5000, p
    # the claims, one line each, then the count line, the report's path and the wall time
    claim_lines = out[-3 - len(WALK_CLAIMS) : -3]
    assert [line.split()[0] for line in claim_lines] == [c.verdict for c in write_report(walk_study).claims]
    assert out[-3].startswith(f"{len(WALK_CLAIMS)} claims: ") and "3 of 3 conditions with a periodic gait" in out[-3]
    assert out[-2] == f"report: {walk_study / REPORT_HTML}"
    assert "figures " in out[-1] and "report " in out[-1]


def test_the_report_names_each_walking_claim(walk_study):
    report = write_report(walk_study)
    assert report.walking and [c.key for c in report.claims] == ["wa", "wb", "wc", "wd", "we", "wf"]
    page = report.html.read_text()
    assert page.startswith("<!DOCTYPE html>")
    for c in report.claims:
        assert html.escape(c.title, quote=False) in page, c.title
    md = report.md.read_text()
    assert "## Every condition" in md and "## Local stability" in md and "## Conditions with no gait" in md
    assert "69.0° from the ground" in md  # the angle of attack of the sweep, from study.json


# --- the claims against the table -------------------------------------------------------------------------------
def test_the_claims_counts_are_the_counts_of_the_saved_rows(walk_study):
    rows = read_table(walk_study / TABLE_FILE)
    ok = [r for r in rows if r["status"] == "ok"]
    assert len(ok) == 3  # the three radii walk at 1 m/s
    off = [r for r in ok if r["r_vp"] != 0.0]
    lo, hi = human_excursion_band_deg()
    assert (lo, hi) == (4.0, 12.0)  # the paper's +-2-6 deg, an amplitude: 4-12 deg peak to peak
    expected = {
        "wa": (sum(math.copysign(1, r["r_vp"]) * r["single_stance_omega_mean_deg_s"] > 0 for r in off), len(off)),
        "wb": (sum(r["grf_y_peaks"] == 2 for r in ok), len(ok)),
        "wc": (sum(r["duty_factor"] > 0.5 for r in ok), len(ok)),
        "wd": (sum(lo <= r["excursion_deg"] <= hi for r in ok), len(ok)),
        "we": (
            sum(
                abs(r["hip_work_net"]) <= ENERGY_REL_TOL * r["hip_work_pos"]
                and abs(r["leg_work_net"]) <= ENERGY_REL_TOL * r["leg_work_pos"]
                for r in ok
            ),
            len(ok),
        ),
        "wf": (sum(r["floquet_abs_max"] < 1.0 for r in ok), len(ok)),
    }
    claims = by_key(write_report(walk_study).claims)
    assert {k: (c.passed, c.total) for k, c in claims.items()} == expected
    # the physics of the undamped walking orbit: the sign rule, the double support and closed energy books
    assert [claims[k].verdict for k in ("wa", "wc", "we")] == ["PASS"] * 3
    for r in ok:
        assert abs(r["hip_work_net"]) < 1e-4 * r["hip_work_pos"] and abs(r["leg_work_net"]) < 1e-4 * r["leg_work_pos"]


def flip(key):
    def edit(r):
        if r["status"] == "ok" and r[key]:
            r[key] = repr(-float(r[key]))

    return edit


def test_a_claim_verdict_follows_the_saved_rows(walk_study, tmp_path):
    """The sign of the single support's pitch rate flipped in results.csv: claim (a) fails, the others stand."""
    good = by_key(write_report(walk_study).claims)
    rewrite_table(walk_study, tmp_path / "flipped", flip("single_stance_omega_mean_deg_s"))
    bad = by_key(write_report(tmp_path / "flipped").claims)
    assert good["wa"].verdict == "PASS" and (bad["wa"].verdict, bad["wa"].count) == ("FAIL", "0/2")
    assert "against the rule: v01.00_r-0.200, v01.00_r+0.200" in bad["wa"].note
    assert {k: c.count for k, c in bad.items() if k != "wa"} == {k: c.count for k, c in good.items() if k != "wa"}


def _set(key, value):
    def edit(r):
        r[key] = value(r)

    return edit


MADE_TO_FAIL = {
    "wb": _set("grf_y_peaks", lambda r: 1.0),  # one hump: running's
    "wc": _set("duty_factor", lambda r: 0.45),  # no double support
    "wd": _set("excursion_deg", lambda r: 2.0 * human_excursion_band_deg()[1]),
    "we": _set("hip_work_net", lambda r: 2.0 * ENERGY_REL_TOL * r["hip_work_pos"]),  # a leak through the hip
    "wf": _set("floquet_abs_max", lambda r: 1.2),
}


@pytest.mark.parametrize("key", list(MADE_TO_FAIL))
def test_each_walking_claim_fails_on_rows_made_to_fail(walk_study, key):
    rows = [dict(r) for r in read_table(walk_study / TABLE_FILE)]
    for r in rows:
        MADE_TO_FAIL[key](r)
    c = by_key(evaluate_walking_claims(rows))[key]
    assert (c.verdict, c.passed, c.total) == ("FAIL", 0, 3)


def test_stability_passes_on_rows_made_stable(walk_study):
    rows = [dict(r, floquet_abs_max=0.9) for r in read_table(walk_study / TABLE_FILE)]
    assert by_key(evaluate_walking_claims(rows))["wf"].count == "3/3"


def test_no_rows_gives_not_applicable():
    assert {c.verdict for c in evaluate_walking_claims([])} == {"N/A"}


def test_a_condition_without_a_gait_is_named_not_counted(walk_study, tmp_path):
    root = tmp_path / "with_failure"
    rewrite_table(walk_study, root, lambda r: None)
    with open(root / TABLE_FILE, newline="") as f:
        header = next(csv.reader(f))
    failed = dict.fromkeys(header, "")
    failed.update(
        condition_id="v01.00_r-0.600", status="not_converged", reason="Newton stalled at residual 1.1", speed="1.0"
    )
    failed.update(r_vp="-0.6", model="biped", gait="walk")
    with open(root / TABLE_FILE, "a", newline="") as f:
        csv.DictWriter(f, fieldnames=header).writerow(failed)
    study = StudyData(root)
    assert [r["condition_id"] for r in no_gait(study)] == ["v01.00_r-0.600"]
    report = write_report(root)
    assert {c.key: c.count for c in report.claims} == {c.key: c.count for c in write_report(walk_study).claims}
    md = report.md.read_text()
    assert "- v01.00_r-0.600: not_converged — Newton stalled at residual 1.1" in md
    assert "| v01.00_r-0.600 | no gait: not_converged |" in md
    assert "nan" not in md.lower()
    paths = figures.make_figures(root)
    assert len(paths) == 2 * len(WALK_FIGURES) and all(p.stat().st_size > 5000 for p in paths)


# --- one stride of the saved step ---------------------------------------------------------------------------------
@pytest.mark.parametrize("r_vp", RADII)
def test_one_stride_of_grf_balances_the_weight(walk_study, r_vp):
    """Over a periodic stride the vertical GRF's impulse is the weight's and the horizontal one's is zero (the
    momentum returns); each leg is on the ground for the contact time, the stride's double supports are the table's."""
    study = StudyData(walk_study)
    cond = study.grid_condition(SPEED, r_vp)
    row = study.row(SPEED, r_vp)
    st = walking_stride(cond.series, cond.params)
    T = row["step_time"]
    assert st.t[0] == pytest.approx(0.0, abs=1e-12) and st.t[-1] == pytest.approx(2 * T, rel=1e-9)
    weight_impulse = cond.params.m * cond.params.g * 2 * T
    assert np.trapezoid(st.total("y"), st.t) == pytest.approx(weight_impulse, rel=2e-3)
    assert abs(np.trapezoid(st.total("x"), st.t)) < 2e-3 * weight_impulse
    for leg in st.grf_y:
        on = st.grf_y[leg] > 1e-6
        t_on = np.sum(np.diff(st.t)[on[:-1]])
        assert t_on == pytest.approx(row["contact_time"], abs=0.01)
    assert st.double_support[0][1] == pytest.approx(row["double_support_time"], rel=1e-9)
    both = (st.grf_y[st.lead] > 1e-6) & (st.grf_y[next(k for k in st.grf_y if k != st.lead)] > 1e-6)
    assert np.all((st.t[both] <= st.double_support[0][1] + 0.005) | (st.t[both] >= T - 0.005))


# --- a monopod folder is the monopod's ---------------------------------------------------------------------------
def _table(root, **columns) -> None:
    """A study folder with a results.csv of two conditions without a gait (the biped's columns given `model`)."""
    header = TABLE_COLUMNS + (BIPED_COLUMNS if "model" in columns else ())
    root.mkdir()
    with open(root / TABLE_FILE, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=header)
        w.writeheader()
        for r in (-0.2, 0.2):
            row = dict.fromkeys(header, "")
            row.update(condition_id=f"v05.00_r{r:+.3f}", status="fell", reason="fell", speed=5.0, r_vp=r, **columns)
            w.writerow(row)


def test_a_monopod_folder_keeps_the_monopod_figures_and_claims(tmp_path):
    root = tmp_path / "monopod"
    _table(root)
    study = StudyData(root)
    assert (study.model, study.gait, study.walking) == ("monopod", "run", False)
    assert figure_functions(study) == figures.FIGURES
    report = write_report(root)
    assert not report.walking and len(report.claims) == len(CLAIMS)
    assert "\n" not in report.summary() and report.summary().startswith(f"{len(CLAIMS)} claims: ")
    # a table without the biped's columns reads its model from study.json
    (root / MANIFEST_FILE).write_text('{"inputs": {"model": "biped", "gait": "walk"}}')
    assert StudyData(root).walking


def test_a_biped_running_study_says_it_has_no_figures_or_report(tmp_path, capsys):
    root = tmp_path / "run"
    _table(root, model="biped", gait="run")
    why = f"{root}: a biped run study: its figures and claims report are not made"
    with pytest.raises(ValueError, match="^" + re.escape(why)):
        figure_functions(StudyData(root))
    assert main(["report", str(root)]) == 2
    assert why in capsys.readouterr().err
