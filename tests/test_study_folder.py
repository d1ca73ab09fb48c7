"""The study folder read back: damaged files named and computed again, the code that made a result, the table."""

from __future__ import annotations

import concurrent.futures as cf
import csv
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from tslip_mj import StudySpec, fileio, read_table, run_study
from tslip_mj.cli import main
from tslip_mj.core.params import SimConfig
from tslip_mj.study import robust_table, runner, storage, tables, tasks
from tslip_mj.study import spec as spec_module

FAST = SimConfig(timestep=1e-3)
SPEC = StudySpec(speeds=(5.0,), r_vp=(-0.2, 0.0), config=FAST)
COND = Path("conditions") / "v05.00_r-0.200" / "result.json"


def cli(capsys, *args) -> tuple[int, str, str]:
    try:
        code = main(list(args))
    except SystemExit as e:
        code = e.code
    out = capsys.readouterr()
    return code, out.out, out.err


def study_in_threads(out: Path, spec: StudySpec = SPEC, **kw) -> Path:
    """The study with its tasks in one thread of this process (no worker processes to start)."""
    with cf.ThreadPoolExecutor(1) as ex:
        return run_study(spec, out, executor=ex, extras=False, **kw)


@pytest.fixture(scope="module")
def study(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("folder") / "study"
    study_in_threads(out, progress=False)
    return out


def _copy(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst, ignore=shutil.ignore_patterns(".lock"))
    return dst


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("metrics", None, "metrics: null, expected an object"),
        ("status", 5, "status: 5, expected a status"),
        ("apex", "x", 'apex: "x", expected an object'),
    ],
)
def test_a_result_with_wrong_field_types_is_named_and_computed_again(study, tmp_path, capsys, field, value, message):
    out = _copy(study, tmp_path / "s")
    rec = json.loads((out / COND).read_text())
    rec[field] = value
    (out / COND).write_text(json.dumps(rec))
    study_in_threads(out, progress=True)
    err = capsys.readouterr().err
    assert f"{out / COND}: wrong field types: {message}: the condition is computed again" in err, err
    assert (out / "results.csv").read_text() == (study / "results.csv").read_text()


def test_outputs_refuse_a_result_with_wrong_field_types_naming_it(study, tmp_path, capsys):
    out = _copy(study, tmp_path / "s")
    rec = json.loads((out / COND).read_text())
    rec["params"]["speed"] = "fast"
    (out / COND).write_text(json.dumps(rec))
    code, _, err = cli(capsys, "view", str(out), "--condition", "v05.00_r-0.200", "--rrd", str(tmp_path / "v.rrd"))
    assert code == 2 and f'{out / COND}: wrong field types: params.speed: "fast", expected a number' in err, err
    assert "Traceback" not in err


def test_a_damping_file_with_wrong_field_types_is_named_and_tuned_again(study, tmp_path, capsys):
    out = _copy(study, tmp_path / "s")
    path = out / "damping" / "v05.00.json"
    rec = json.loads(path.read_text())
    rec["c"] = "849"
    path.write_text(json.dumps(rec))
    (out / "conditions" / "v05.00_r+0.000" / "result.json").unlink()  # the speed has work to do
    study_in_threads(out, progress=True)
    err = capsys.readouterr().err
    assert f'{path}: wrong field types: c: "849", expected a number or null: the damping at 5 m/s is tuned again' in err
    assert isinstance(json.loads(path.read_text())["c"], float)
    assert (out / "results.csv").read_text() == (study / "results.csv").read_text()


def test_a_results_table_that_is_not_utf8_names_the_file_and_the_fix(study, tmp_path, capsys):
    out = _copy(study, tmp_path / "s")
    table = out / "results.csv"
    table.write_bytes(b"\xff\xfe" + table.read_bytes())
    for command in ("figures", "report"):
        code, _, err = cli(capsys, command, str(out))
        assert code == 2, err
        assert f"{table}: not a text file (not UTF-8: byte 0xff at offset 0)" in err, err
        assert "rerun `tslip study` on its folder to rebuild it" in err, err
    study_in_threads(out, progress=False)  # the fix the message names
    assert read_table(table)


def test_the_results_table_names_each_column_once(study):
    with open(study / "results.csv", newline="") as f:
        header = next(csv.reader(f))
    assert len(header) == len(set(header)) == len(tables.TABLE_COLUMNS)
    rows = read_table(study / "results.csv")
    rec = json.loads((study / COND).read_text())
    row = next(r for r in rows if r["condition_id"] == "v05.00_r-0.200")
    assert row["theta_td_deg"] == rec["theta_td_deg"] == rec["metrics"]["theta_td_deg"]


def test_results_of_other_sources_under_the_same_version_are_computed_again(study, tmp_path, monkeypatch, capsys):
    out = _copy(study, tmp_path / "s")
    before = {p: p.stat().st_mtime_ns for p in (out / "conditions").glob("*/result.json")}
    mine = spec_module.source_digest()
    monkeypatch.setattr(spec_module, "source_digest", lambda: "0123456789abcdef")  # another commit, same version
    study_in_threads(out, progress=True, reuse_stale=True)
    err = capsys.readouterr().err
    assert f"reusing the results of tslip-mj 0.2.0 (sources {mine}) (--reuse-stale)" in err, err
    assert before == {p: p.stat().st_mtime_ns for p in (out / "conditions").glob("*/result.json")}
    study_in_threads(out, progress=True)
    err = capsys.readouterr().err
    assert f"computed by tslip-mj 0.2.0 (sources {mine}), this is tslip-mj 0.2.0 (sources 0123456789abcdef)" in err
    after = {p: p.stat().st_mtime_ns for p in (out / "conditions").glob("*/result.json")}
    assert all(after[p] != before[p] for p in before)
    assert (out / "results.csv").read_text() == (study / "results.csv").read_text()  # same code, same numbers


def test_the_source_digest_changes_with_any_source_file(tmp_path):
    files = {}
    for name in ("core/sim.py", "analysis/orbit.py", "models/tslip.xml"):
        p = tmp_path / name
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(f"# {name}\n")
        files[name] = p
    digest = spec_module.digest_files(files)
    assert digest == spec_module.digest_files(dict(reversed(files.items())))  # order of discovery does not matter
    files["analysis/orbit.py"].write_text("# analysis/orbit.py \n")
    assert spec_module.digest_files(files) != digest
    assert StudySpec().inputs()["code_digest"] == spec_module.source_digest()


class NoTasks(cf.Executor):
    """An executor that refuses every task."""

    def submit(self, *args, **kwargs):
        raise AssertionError("a finished study must not submit a task")


def test_a_finished_study_is_checked_without_tasks_or_reading_series(study, tmp_path, monkeypatch):
    out = _copy(study, tmp_path / "s")

    def no_arrays(*a, **k):
        raise AssertionError("checking a finished condition must not read its arrays")

    monkeypatch.setattr(np, "load", no_arrays)
    run_study(SPEC, out, executor=NoTasks(), progress=False, extras=False)
    assert (out / "results.csv").read_text() == (study / "results.csv").read_text()


def test_a_cut_off_series_is_found_by_the_cheap_check(study, tmp_path):
    out = _copy(study, tmp_path / "s")
    npz = out / "conditions" / "v05.00_r-0.200" / "steady_step.npz"
    assert storage.series_readable(npz)
    npz.write_bytes(npz.read_bytes()[:-200])
    assert not storage.series_readable(npz)


# --- the robustness results (tslip study --robust) ---------------------------------------------------------------
def robust_record(cid: str, key: str, seconds: float = 1.0) -> dict:
    """A robust/<id>.json as `robust_task` writes it (its summary's plain values)."""
    basin = {"fraction": 0.75, "n": 4, "steps_median": 30.0, "outcomes": {"returned": 3, "fell": 1, "timeout": 0}}
    summary = {
        "status": "ok",
        "reason": "",
        "speed": 5.0,
        "r_vp": -0.2,
        "controller_variant": "paper",
        "controller_steps": 400,
        "floquet_abs_max": 0.9,
        "basin": basin,
        "basin_slice": basin,
        "step_down_max_m": 0.05,
        "step_up_max_m": 0.02,
        "step_down_capped": False,
        "step_up_capped": False,
        "step_down_failure": "fell",
        "step_up_failure": "fell",
        "seed": 0,
        "seconds": {"total": seconds},
    }
    return {"summary": summary, "orbit_apex": None, "details": {}, "condition_id": cid, "robust_key": key, "c": 849.0}


def test_the_robustness_table_holds_no_timing(tmp_path):
    a = robust_table.write_robust_table(tmp_path / "a.csv", [robust_record("v05.00_r-0.200", "k", 12.5)])
    b = robust_table.write_robust_table(tmp_path / "b.csv", [robust_record("v05.00_r-0.200", "k", 31.0)])
    assert a.read_bytes() == b.read_bytes()  # two runs of the same results give the same table
    assert not any("second" in c for c in robust_table.ROBUST_COLUMNS)


def test_a_robustness_result_with_wrong_field_types_is_named_and_run_again(study, tmp_path, monkeypatch, capsys):
    out = _copy(study, tmp_path / "s")
    key = tasks.robust_key(SPEC, 4, 0)
    ran: list[str] = []

    def fake_robust_task(spec, v, r, c, root, trials, seed):  # stands for the test itself: a valid result
        cid = storage.condition_id(v, r)
        ran.append(cid)
        fileio.write_json(robust_table.robust_path(Path(root), cid), robust_record(cid, key))
        return cid

    monkeypatch.setattr(runner, "robust_task", fake_robust_task)
    options = runner.RobustOptions(trials=4)
    study_in_threads(out, progress=False, robust=options)
    assert sorted(ran) == ["v05.00_r+0.000", "v05.00_r-0.200"]
    bad = robust_table.robust_path(out, "v05.00_r-0.200")
    for field, value, message in (
        ("step_down_max_m", "abc", 'summary.step_down_max_m: "abc", expected a number or null'),
        ("basin", 7, "summary.basin: 7, expected an object"),
    ):
        rec = robust_record("v05.00_r-0.200", key)
        rec["summary"][field] = value
        bad.write_text(json.dumps(rec))
        ran.clear()
        study_in_threads(out, progress=False, robust=options)
        err = capsys.readouterr().err
        assert f"{bad}: wrong field types: {message}: the robustness test is run again" in err, err
        assert ran == ["v05.00_r-0.200"]
    rows = robust_table.read_robust_table(out / "robustness.csv")
    assert [r["step_down_max_m"] for r in rows] == [0.05, 0.05]


def test_outputs_refuse_a_robustness_table_with_wrong_types(study, tmp_path, capsys):
    out = _copy(study, tmp_path / "s")
    table = robust_table.write_robust_table(out / "robustness.csv", [robust_record("v05.00_r-0.200", "k")])
    table.write_text(table.read_text().replace(",0.05,", ",abc,"))
    for command in ("figures", "report"):
        code, _, err = cli(capsys, command, str(out))
        assert code == 2, err
        assert f"{table}: line 2, column step_down_max_m = 'abc': expected a finite number" in err, err
        assert "rerun `tslip study --robust` to rebuild it" in err


def test_reuse_stale_keeps_the_other_codes_robustness_and_runs_the_missing_one(study, tmp_path, monkeypatch):
    """A folder made by other sources, one condition's robustness test missing: with --reuse-stale the sweep is
    kept, the saved test is kept (its key is the other code's), and only the missing one runs."""
    out = _copy(study, tmp_path / "s")
    old_key = tasks.robust_key(SPEC, 4, 0)
    for cid in ("v05.00_r+0.000", "v05.00_r-0.200"):
        fileio.write_json(robust_table.robust_path(out, cid), robust_record(cid, old_key))
    robust_table.robust_path(out, "v05.00_r-0.200").unlink()
    monkeypatch.setattr(spec_module, "source_digest", lambda: "0123456789abcdef")  # this is other code now
    assert tasks.robust_key(SPEC, 4, 0) != old_key
    ran: list[str] = []

    def fake_robust_task(spec, v, r, c, root, trials, seed):
        cid = storage.condition_id(v, r)
        ran.append(cid)
        fileio.write_json(robust_table.robust_path(Path(root), cid), robust_record(cid, tasks.robust_key(spec, 4, 0)))
        return cid

    monkeypatch.setattr(runner, "robust_task", fake_robust_task)
    study_in_threads(out, progress=False, reuse_stale=True, robust=runner.RobustOptions(trials=4))
    assert ran == ["v05.00_r-0.200"]
    rows = robust_table.read_robust_table(out / "robustness.csv")
    assert sorted(r["condition_id"] for r in rows) == ["v05.00_r+0.000", "v05.00_r-0.200"]
