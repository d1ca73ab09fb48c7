"""What reaches each gait: the controller table of a study (`tslip study --controller`) and its report section."""

import json

from tslip_mj.cli import main
from tslip_mj.outputs.report.controller import controller_rows, controller_section
from tslip_mj.study.controller_table import RUNS, read_controller_table, summary, write_controller_table


def _record(speed, r_vp, reached):
    runs = {}
    for run in RUNS:
        ok = reached[run]
        runs[run] = {"status": "ok" if ok else "not_converged", "reached": ok, "steps": 300 if ok else 1500,
                     "variant": "paper", "attempt": 0 if ok else None, "first_attempt": ok,
                     "reason": "" if ok else "adaptation did not settle in 1500 steps"}  # fmt: skip
    return {"condition_id": f"v{speed}_r{r_vp}", "speed": speed, "r_vp": r_vp, **runs}


def test_counts_have_their_denominators_and_pure_eq7_leaves_out_the_vp_at_the_com(tmp_path):
    yes = dict.fromkeys(RUNS, True)
    recs = [
        _record(5.0, 0.0, yes),
        _record(5.0, 0.2, yes | {"pure_eq7": False}),
        _record(6.0, 0.0, yes),
        _record(6.0, 0.2, yes | {"designed_orbit_rule": False, "pure_eq7": False}),
    ]
    path = write_controller_table(tmp_path / "controller.csv", recs)
    rows = read_controller_table(path)
    s = summary(rows)
    assert (s["designed"]["reached"], s["designed"]["n"]) == (4, 4)
    assert (s["designed_orbit_rule"]["reached"], s["designed_orbit_rule"]["n"]) == (3, 4)
    assert (s["pure_eq7"]["reached"], s["pure_eq7"]["n"]) == (0, 2)
    text = "\n".join(controller_section(rows))
    assert "Converged at 4/4 conditions" in text and "Converged at 3/4 conditions" in text
    assert "Converged at 0/2 conditions with a VP off the CoM" in text
    assert text.count("**no**: not_converged") == 3 and "2 × adaptation did not settle" in text
    assert "300 (phase 1 only)" in text  # pure Eq. 7 at r_VP = 0 is phase 1 alone


def test_study_controller_writes_the_table_and_reuses_it(tmp_path, capsys):
    out = tmp_path / "study"
    args = ["study", "--speeds", "5", "--r-vp", "0", "--controller", "--no-figures", "--out", str(out)]
    assert main(args) == 0
    rows = controller_rows(out)
    assert len(rows) == 1 and all(rows[0][f"{run}_reached"] for run in RUNS)
    rec = json.loads(next((out / "controller").glob("*.json")).read_text())
    assert rec["designed"]["attempts"][0]["index"] == 0 and rec["designed"]["variant"].startswith("paper")
    mtime = next((out / "controller").glob("*.json")).stat().st_mtime_ns
    assert main(args) == 0  # resumed: the finished condition is reused
    assert next((out / "controller").glob("*.json")).stat().st_mtime_ns == mtime
