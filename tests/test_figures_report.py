"""Figures and the claims report: each claim's evaluator on rows made to pass and made to fail, the series
helpers on closed-form inputs, and the whole chain (study -> figures -> report) on a tiny real study."""

from __future__ import annotations

import csv
import math
import shutil

import matplotlib
import numpy as np
import pytest

from tslip_mj.analysis.damping import duty_factor_band
from tslip_mj.analysis.metrics import cumulative_work, estimate_vp
from tslip_mj.cli import main
from tslip_mj.outputs.figures import RC, make_figures, stance_phase_pct, stride_from_touchdown, vp_color
from tslip_mj.outputs.report import REPORT_HTML, make_report
from tslip_mj.outputs.report.claim import Claim, verdict
from tslip_mj.outputs.report.claims import CLAIMS, evaluate_claims
from tslip_mj.outputs.report.readings import (
    duty_factor_readings,
    excursion_decomposition,
    td_matches,
    touchdown_readings,
    vp_estimate_readings,
)
from tslip_mj.outputs.report.render import markdown_to_html
from tslip_mj.outputs.report.rows import augment_rows, in_trunk_frame, signed_radius
from tslip_mj.study.storage import StudyData
from tslip_mj.study.tables import TABLE_COLUMNS

SPEEDS = (4.0, 6.0, 8.0, 10.0)
RADII = (-0.6, -0.4, -0.2, 0.0, 0.2, 0.4, 0.6)
BAND = duty_factor_band()


def paper_row(v: float, r: float) -> dict:
    """A condition that behaves exactly as the paper reports (every claim should PASS on these)."""
    a = abs(r)
    s = (v - 4.0) / 6.0  # 0 at 4 m/s, 1 at 10 m/s
    above, below, deep = r > 0, r < 0, r < -0.3
    return {
        "condition_id": f"v{v:05.2f}_r{r:+.3f}",
        "status": "ok",
        "reason": None,
        "speed": v,
        "r_vp": r,
        "c": 3000.0 / (1.0 + 2.0 * s),  # c(4)/c(10) = 3
        "stance_omega_mean_deg_s": (38.0 if above else -85.0) * a / 0.6 * v / 10.0,
        "excursion_deg": (5.0 if above else 14.0) * a / 0.6 * v / 10.0,
        "contact_time": 0.2 - 0.01 * (v - 4.0),
        "duty_factor": BAND.target(v),
        "theta_td_deg": 78.0 - 7.0 * s,
        "trunk_theta_td_deg": -10.0,
        "max_compression": 0.1 * (1.0 + s),
        "max_ldot": 1.0 * (1.0 + 5.0 * s),
        "spring_force_peak": 1500.0 * (1.0 + s),
        "damper_force_peak": 100.0 * (1.0 + 3.0 * s),
        "peak_leg_force": 1400.0 * (1.0 + 12.0 / 14.0 * s),
        "hip_work_net": 20.0 + 10.0 * r + v,
        "hip_work_pos": 20.0 + 50.0 * a,
        "hip_work_neg": -(1.0 + 40.0 * a),
        "hip_cum_min_J": -10.0 * a if deep else 0.0,
        "hip_cum_min_phase_pct": 30.0 + 20.0 * a if deep else 0.0,
        "hip_cum_max_phase_pct": 60.0 - 10.0 * r if r >= 0 else 80.0 - 20.0 * a,
        "ms_phase_pct": 50.0,
        "omega_peak_stance_deg_s": 2.0 * ((38.0 if above else -85.0) * a / 0.6 * v / 10.0),
        "leg_work_pos": 100.0 + 50.0 * r,
        "peak_hip_torque": 100.0 + 300.0 * a + (100.0 if below else 0.0),
        "max_flexion_phase_pct": 30.0 - 2.0 * (v - 4.0) if below else 3.0,
        "floquet_abs_max": 0.9,
    }


def paper_rows() -> list[dict]:
    rows = [paper_row(v, r) for v in SPEEDS for r in RADII]
    for row in rows:  # leg force: lower below than above at equal |r|, still x 26/14 from 4 to 10 m/s at r = 0
        row["peak_leg_force"] += 200.0 * row["r_vp"]
    return rows


def changed(rows: list[dict], f) -> list[dict]:
    """A copy of the rows with f(row) applied to each (f edits the dict in place)."""
    out = [dict(r) for r in rows]
    for r in out:
        f(r)
    return out


def by_key(claims: list[Claim]) -> dict[str, Claim]:
    return {c.key: c for c in claims}


# --- every evaluator: data made to pass -----------------------------------------------------------------------
def test_every_claim_passes_on_paper_like_rows():
    claims = evaluate_claims(paper_rows())
    assert len(claims) == len(CLAIMS)
    bad = [(c.key, c.verdict, c.ours, c.note) for c in claims if c.verdict != "PASS"]
    assert not bad
    c = by_key(claims)
    assert c["a"].count == "24/24"  # 4 speeds x 6 radii off the CoM
    assert c["b"].count == "12/12"  # 4 speeds x 3 |r_VP|
    assert c["c1"].count == "6/6"


def test_failed_conditions_and_missing_values_are_skipped():
    rows = paper_rows()
    rows.append({"condition_id": "v12.00_r+0.000", "status": "fell", "reason": "fell", "speed": 12.0, "r_vp": 0.0})
    rows[0] = dict(rows[0], excursion_deg=None)
    claims = by_key(evaluate_claims(rows))
    assert all(c.verdict == "PASS" for c in claims.values())
    assert claims["b"].count == "11/11"  # the pair that lost its excursion is not counted


def test_no_rows_gives_not_applicable_not_a_crash():
    assert {c.verdict for c in evaluate_claims([])} == {"N/A"}


def test_verdict_rule():
    assert [verdict(p, t) for p, t in ((3, 3), (1, 3), (0, 3), (0, 0))] == ["PASS", "PARTLY", "FAIL", "N/A"]


# --- every evaluator: data made to fail -------------------------------------------------------------------------
def _flip_rate(r):
    r["stance_omega_mean_deg_s"] *= -1


def _excursion_below_small(r):
    if r["r_vp"] < 0:
        r["excursion_deg"] = 0.5 * 5.0 * abs(r["r_vp"]) / 0.6 * r["speed"] / 10.0


def _excursion_falls(r):
    r["excursion_deg"] = 10.0 * abs(r["r_vp"]) / r["speed"]


def _rate_falls(r):
    r["stance_omega_mean_deg_s"] = math.copysign(100.0 * abs(r["r_vp"]) / r["speed"], r["r_vp"])


def _small(r):
    r["excursion_deg"] *= 0.5
    r["stance_omega_mean_deg_s"] *= 0.5


def _df_rises(r):
    r["duty_factor"] = 0.4 + 0.01 * r["speed"]  # rises, and leaves the band


def _td_flat(r):
    r["theta_td_deg"] = 65.0


def _table2_flat(r):
    for k in ("max_compression", "max_ldot", "spring_force_peak", "damper_force_peak", "peak_leg_force", "c"):
        r[k] = 1.0


def _hip_net_negative(r):
    r["hip_work_net"] = -5.0 - r["r_vp"]


def _dip_wrong_way(r):
    deep = r["r_vp"] < -0.3
    r["hip_cum_min_J"] = 0.0 if deep else -5.0
    r["hip_cum_min_phase_pct"] = 30.0


def _peak_before_ms(r):
    r["hip_cum_max_phase_pct"] = 40.0


def _extremum_recedes(r):
    a = abs(r["r_vp"])
    r["hip_cum_max_phase_pct"] = 60.0 + 20.0 * a if r["r_vp"] >= 0 else 80.0 + 10.0 * a
    r["hip_cum_min_phase_pct"] = 40.0 - 60.0 * a if r["hip_cum_min_J"] < 0 else 0.0


def _hip_work_shrinks(r):
    r["hip_work_pos"] = 50.0 - 40.0 * abs(r["r_vp"])
    r["hip_work_neg"] = -(30.0 - 40.0 * abs(r["r_vp"]))


def _loading_reversed(r):
    r["leg_work_pos"] = 100.0 - 50.0 * r["r_vp"]
    r["peak_leg_force"] = 2000.0 - 500.0 * r["r_vp"]
    r["peak_hip_torque"] = 100.0 + 300.0 * abs(r["r_vp"]) + (100.0 if r["r_vp"] > 0 else 0.0)


def _torque_shrinks(r):
    r["peak_hip_torque"] = 500.0 - 300.0 * abs(r["r_vp"])


def _flexion_late(r):
    r["max_flexion_phase_pct"] = 35.0 + r["speed"]


@pytest.mark.parametrize(
    ("key", "edit"),
    [
        ("a", _flip_rate),
        ("b", _excursion_below_small),
        ("c1", _excursion_falls),
        ("c2", _rate_falls),
        ("mag", _small),
        ("df1", _df_rises),
        ("df2", _df_rises),
        ("td", _td_flat),
        ("t2", _table2_flat),
        ("hw", _hip_net_negative),
        ("hs", _dip_wrong_way),
        ("ha", _peak_before_ms),
        ("hx", _extremum_recedes),
        ("hm", _hip_work_shrinks),
        ("ll", _loading_reversed),
        ("ht", _torque_shrinks),
        ("fl", _flexion_late),
    ],
)
def test_each_claim_fails_on_data_made_to_fail(key, edit):
    claim = by_key(evaluate_claims(changed(paper_rows(), edit)))[key]
    assert claim.verdict == "FAIL", (claim.ours, claim.note)
    assert claim.passed == 0 and claim.total > 0


def test_partly_when_only_some_agree():
    def one_radius_falls(r):
        if r["r_vp"] == 0.6:
            _excursion_falls(r)

    c = by_key(evaluate_claims(changed(paper_rows(), one_radius_falls)))["c1"]
    assert (c.verdict, c.count) == ("PARTLY", "5/6")
    assert "DEcreases" in c.note

    def excursion_only_small(r):
        r["excursion_deg"] *= 0.5

    m = by_key(evaluate_claims(changed(paper_rows(), excursion_only_small)))["mag"]
    assert (m.verdict, m.count) == ("PARTLY", "2/4")

    def shallow_dip_at_small_radius(r):  # what the default study shows at r_VP = -0.2 m
        if r["r_vp"] == -0.2:
            r["hip_cum_min_J"], r["hip_cum_min_phase_pct"] = -3.0, 32.0

    h = by_key(evaluate_claims(changed(paper_rows(), shallow_dip_at_small_radius)))["hs"]
    assert (h.verdict, h.count) == ("PARTLY", "24/28")
    assert "-0.2" in h.note


def test_touchdown_readings_tell_ground_from_trunk():
    def ten_degrees_flatter(r):
        r["theta_td_deg"] -= 10.0

    rows = changed(paper_rows(), ten_degrees_flatter)
    tr = touchdown_readings(rows)
    assert sum(td_matches(*x) for x in tr["ground"].values()) == 0
    assert sum(td_matches(*x) for x in tr["theta_L - theta_trunk"].values()) == len(RADII)
    assert tr["theta_L - theta_trunk"][0.0][1] == pytest.approx(78.0)


def test_duty_factor_readings_per_stride_and_per_step():
    (stride, n1, t1, _), (step, n2, t2, _) = duty_factor_readings(paper_rows())
    assert "stride" in stride and "step" in step
    assert (n1, t1) == (t2, t2) and n2 == 0


def test_excursion_decomposition_is_rate_times_contact_time():
    dec = {r[0]: r for r in excursion_decomposition(paper_rows())}
    r, e, w, t, p, *_ = dec[0.6]
    assert e == pytest.approx(2.5) and w == pytest.approx(2.5)
    assert t == pytest.approx(0.14 / 0.2) and p == pytest.approx(w * t)


def test_markdown_to_html_renders_tables_and_escapes():
    md = "# T\n\n| a | b \\| c |\n|---|---|\n| <x> | **PASS** |\n\n- item `code`\n\n![fig](figures/f.png)\n"
    out = markdown_to_html(md, "Claims <report>")
    assert out.startswith("<!DOCTYPE html>") and "<title>Claims &lt;report&gt;</title>" in out
    assert "<h1>T</h1>" in out and "<th>b | c</th>" in out
    assert "<td>&lt;x&gt;</td>" in out and "<strong>PASS</strong>" in out and "<li>item <code>code</code></li>" in out
    assert '<img src="figures/f.png" alt="fig" />' in out and "img{max-width:100%}" in out


# --- the report's wording ---------------------------------------------------------------------------------------
def write_study(root, rows: list[dict]):
    """A study folder holding only a results.csv of these rows (no condition folders: no series)."""
    root.mkdir()
    with open(root / "results.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=TABLE_COLUMNS, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: "" if r.get(k) is None else r[k] for k in TABLE_COLUMNS})
    return root


def test_hip_torque_note_says_at_which_speeds():
    def below_lower_at_some_speeds(r):  # |r| = 0.2: lower below at every speed; 0.4: at 4 and 6 m/s only
        if r["r_vp"] == -0.2 or (r["r_vp"] == -0.4 and r["speed"] <= 6.0):
            r["peak_hip_torque"] = 50.0

    c = by_key(evaluate_claims(changed(paper_rows(), below_lower_at_some_speeds)))["ll"]
    assert c.note == (
        "peak hip torque not higher below than above: |r_VP| = 0.2 m at all 4 speeds; "
        "|r_VP| = 0.4 m at 4, 6 m/s (higher at 8, 10 m/s)"
    )
    assert by_key(evaluate_claims(paper_rows()))["ll"].note == ""


def test_report_counts_periodic_and_locally_stable_gaits(tmp_path):
    def two_unstable(r):
        if r["speed"] == 10.0 and r["r_vp"] in (0.2, 0.4):
            r["floquet_abs_max"] = 1.002

    rows = changed(paper_rows(), two_unstable)
    rows.append({"condition_id": "v12.00_r+0.000", "status": "fell", "reason": "fell", "speed": 12.0, "r_vp": 0.0})
    md = make_report(write_study(tmp_path / "study", rows)).read_text()
    assert "29 conditions (28 with a periodic gait, 26 of them locally stable: largest |Floquet multiplier| < 1)" in md
    assert "steady gait" not in md
    assert "26 of 28 periodic gaits are locally stable" in md
    assert "Not below 1 (locally unstable with these gains): v10.00_r+0.200, v10.00_r+0.400." in md
    assert "- v12.00_r+0.000: fell — fell" in md


def test_report_says_the_pitch_modes_are_left_out_at_the_com(tmp_path):
    md = make_report(write_study(tmp_path / "study", paper_rows())).read_text()
    assert "a multiplier of 1 is expected" not in md
    assert "At r_VP = 0 the two pitch modes are neutral and left out of the reported multipliers" in md
    assert "The multipliers shown at r_VP = 0 are those of (y, ẋ, θ_td)." in md
    assert "No periodic gait is at or above 1." in md
    assert "None: every condition of the grid has a periodic gait." in md
    assert "Estimated VP" not in md  # needs the conditions' series
    html = (tmp_path / "study" / REPORT_HTML).read_text()
    assert (
        html.count("<table>") == 6
        and "<h2>Local stability: largest |Floquet multiplier| of the closed loop</h2>" in html
    )


# --- series helpers on closed-form inputs ------------------------------------------------------------------------
def _fake_series(T: float = 0.3, t_td: float = 0.05, t_to: float = 0.2, n: int = 301) -> dict:
    t = np.linspace(0.0, T, n)
    return {
        "t": t,
        "theta": 0.1 * np.sin(2 * np.pi * t / T),
        "stance": ((t >= t_td) & (t <= t_to)).astype(float),
        "t_td": np.float64(t_td),
        "t_to": np.float64(t_to),
        "t_end": np.float64(T),
    }


def test_stride_from_touchdown_is_two_periodic_steps():
    s = _fake_series()
    ph, th = stride_from_touchdown(s)
    assert ph[0] == pytest.approx(0.0) and ph[-1] == pytest.approx(100.0)
    assert np.all(np.diff(ph) >= 0)
    # the stride starts at touch-down and repeats after one step (50 % of the stride)
    assert th[0] == pytest.approx(0.1 * np.sin(2 * np.pi * 0.05 / 0.3))
    half = np.interp(50.0 + ph[: ph.size // 2], ph, th)
    np.testing.assert_allclose(half, th[: ph.size // 2], atol=1e-3)


def test_stance_phase_and_cumulative_work():
    s = _fake_series()
    ph = stance_phase_pct(s)
    assert ph[0] >= 0.0 and ph[-1] <= 100.0 and ph[-1] > 99.0
    t = np.linspace(0.0, 2.0, 201)
    np.testing.assert_allclose(cumulative_work(3.0 * np.ones_like(t), t), 3.0 * t, atol=1e-12)
    np.testing.assert_allclose(cumulative_work(t, t), 0.5 * t**2, atol=1e-4)


def test_colour_logic():
    assert vp_color(0.0) == "#252525"
    blue, red = vp_color(0.4), vp_color(-0.4)
    assert blue[2] > blue[0] and red[0] > red[2]  # above blue, below red
    assert sum(vp_color(0.6)[:3]) < sum(vp_color(0.2)[:3])  # larger |r_VP| darker


# --- end to end on a tiny real study -----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def tiny_study(tmp_path_factory):
    from tslip_mj import StudySpec, run_study

    root = tmp_path_factory.mktemp("study")
    run_study(StudySpec(speeds=(5.0, 8.0), r_vp=(-0.2, 0.2)), root, workers=2, progress=False)
    return root


def test_figures_and_report_from_a_tiny_study(tiny_study, capsys):
    assert main(["figures", str(tiny_study)]) == 0
    paths = [p for p in capsys.readouterr().out.split() if p]
    assert len(paths) == 16 and {p.rsplit(".", 1)[1] for p in paths} == {"png", "pdf"}
    for p in paths:
        assert (tiny_study / "figures").samefile(p.rsplit("/", 1)[0])
        with open(p, "rb") as f:
            assert len(f.read()) > 5000
    assert main(["report", str(tiny_study)]) == 0
    md = (tiny_study / "report.md").read_text()
    assert "## Claims" in md and "(a) direction of pitching" in md
    assert any(v in md for v in ("**PASS**", "**PARTLY**", "**FAIL**"))
    assert "Floquet" in md and "Conditions with no gait" in md
    assert (tiny_study / "report.html").read_text().startswith("<!DOCTYPE html>")


def test_estimated_vp_above_lands_on_target_in_the_trunk_frame(tiny_study):
    """The least-squares VP of the GRF lines misses a VP above in the non-rotating CoM frame because that VP
    turns with the trunk: in the trunk frame the same estimate is the target (and a VP below is the reverse)."""
    study = StudyData(tiny_study)
    for r_vp in (0.2, -0.2):
        cond = study.grid_condition(5.0, r_vp)
        world = signed_radius(*estimate_vp(cond.series, cond.params, "com"))
        trunk = signed_radius(*estimate_vp(in_trunk_frame(cond.series), cond.params, "com"))
        fixed, other = (trunk, world) if r_vp > 0 else (world, trunk)
        assert fixed == pytest.approx(r_vp, abs=1e-9)
        assert abs(other - r_vp) > 2e-3
        assert world == pytest.approx(cond.record["metrics"]["vp_est_r"], abs=1e-12)


def test_report_explains_the_estimated_vp(tiny_study):
    make_report(tiny_study)
    md = (tiny_study / "report.md").read_text()
    assert "## Estimated VP: why it misses the target above the CoM" in md
    assert "lands on the target within 1 mm for 2/2 VP-above conditions" in md
    assert "the non-rotating estimate does so for 2/2 VP-below conditions" in md
    assert "accounts for the whole difference" in md
    (above,) = [x for x in vp_estimate_readings(augment_rows(StudyData(tiny_study))) if x[0] > 0]
    assert above[1] == "trunk" and all(v > 0.2 + 2e-3 for v in above[2])


def test_missing_extras_and_series_do_not_crash(tiny_study, tmp_path):
    root = tmp_path / "copy"
    shutil.copytree(tiny_study, root, ignore=shutil.ignore_patterns("figures", "report.*"))
    shutil.rmtree(root / "extras", ignore_errors=True)
    for npz in (root / "conditions").glob("*r-0.200/steady_step.npz"):
        npz.unlink()
    before = {k: matplotlib.rcParams[k] for k in RC}
    paths = make_figures(root)
    assert len(paths) == 16 and all(p.stat().st_size > 0 for p in paths)
    assert {k: matplotlib.rcParams[k] for k in RC} == before  # the figures' style does not leak
    assert make_report(root).read_text().count("|") > 20


def test_bad_folder_is_a_clear_error(tmp_path, capsys):
    assert main(["figures", str(tmp_path / "nope")]) == 2
    assert "no such study folder" in capsys.readouterr().err
    assert main(["report", str(tmp_path)]) == 2
    assert f"{tmp_path}: not a study folder (no results.csv)" in capsys.readouterr().err
