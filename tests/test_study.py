"""The study end to end on a small grid: table, resume after kill -9, Dask, bad input."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tslip_mj import StudySpec, read_table, run_study
from tslip_mj.cli import main
from tslip_mj.core.params import TSLIPParams

SPEC = StudySpec(speeds=(5.0,), r_vp=(-0.2, 0.0, 0.2))
TSLIP = str(Path(sys.executable).parent / "tslip")  # the installed console script
CLI = [TSLIP, "study", "--speeds", "5", "--r-vp=-0.2,0,0.2", "--no-figures"]


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("study")
    run_study(SPEC, out, workers=2, progress=False, extras=False)
    return out


def test_table_has_every_condition(reference):
    rows = read_table(reference / "results.csv")
    assert [(r["speed"], r["r_vp"]) for r in rows] == [(5.0, -0.2), (5.0, 0.0), (5.0, 0.2)]
    assert all(r["status"] == "ok" for r in rows)
    assert all(r["git_commit"] and r["mujoco_version"].startswith("4.0") for r in rows)
    # the same damping for every VP at one speed, tuned to the human duty factor at r_vp = 0
    assert len({r["c"] for r in rows}) == 1
    assert abs(rows[1]["duty_factor"] - 0.279) < 1e-3


def test_rerun_recomputes_nothing(reference):
    before = {p: p.stat().st_mtime_ns for p in (reference / "conditions").glob("*/result.json")}
    text = (reference / "results.csv").read_text()
    run_study(SPEC, reference, workers=2, progress=False, extras=False)
    after = {p: p.stat().st_mtime_ns for p in (reference / "conditions").glob("*/result.json")}
    assert before == after
    assert (reference / "results.csv").read_text() == text


def test_resume_after_kill_gives_the_same_table(reference, tmp_path):
    out = tmp_path / "killed"
    proc = subprocess.Popen([*CLI, "--out", str(out)], start_new_session=True, stderr=subprocess.DEVNULL, cwd=tmp_path)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not list((out / "conditions").glob("v*/result.json")):
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    survivors = {p.parent.name: p.stat().st_mtime_ns for p in (out / "conditions").glob("v*/result.json")}
    assert 1 <= len(survivors) < 3, "the kill should land mid-study"
    p = subprocess.run([*CLI, "--out", str(out)], capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    for name, mtime in survivors.items():
        assert (out / "conditions" / name / "result.json").stat().st_mtime_ns == mtime  # reused, not redone
    assert (out / "results.csv").read_text() == (reference / "results.csv").read_text()


def test_dask_cluster_gives_the_same_rows(reference, tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c:
        run_study(SPEC, tmp_path, scheduler=c.scheduler_address, progress=False, extras=False)
    assert (tmp_path / "results.csv").read_text() == (reference / "results.csv").read_text()


def test_other_inputs_in_the_same_folder_are_refused(reference):
    other = StudySpec(speeds=(5.0,), r_vp=(0.0,), params=TSLIPParams(m=70.0))
    with pytest.raises(ValueError, match=r"holds a study with other inputs \(params.m: 80.0 -> 70.0\)"):
        run_study(other, reference, workers=1, progress=False)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--speeds", ""], "--speeds = '' is empty"),
        (["--speeds", "0,5"], "speed = 0.0 m/s is out of range: allowed (0, 20] m/s"),
        (["--r-vp=3"], "r_vp = 3.0 m is out of range: allowed [-2, 2] m"),
        (["--damping", "coulomb"], "invalid choice: 'coulomb'"),
        (["--grid", "/nonexistent.toml"], "--grid /nonexistent.toml: no such file"),
    ],
)
def test_bad_grid_input(args, message, tmp_path, capsys):
    try:
        code = main(["study", "--out", str(tmp_path), *args])
    except SystemExit as e:  # argparse's own errors
        code = e.code
    assert code == 2
    assert message in capsys.readouterr().err


def test_toml_grid(tmp_path):
    from tslip_mj.study.spec import spec_from_toml

    f = tmp_path / "g.toml"
    f.write_text('[grid]\nspeeds = [4.0, 6.0]\nr_vp = [0.0]\ndamping = "linear"\n[params]\nm = 70.0\n')
    spec = spec_from_toml(f)
    assert spec.speeds == (4.0, 6.0) and spec.damping == "linear" and spec.params.m == 70.0
    f.write_text("[params]\nmass = 70.0\n")
    with pytest.raises(ValueError, match=r"unknown \[params\] keys \['mass'\]"):
        spec_from_toml(f)
