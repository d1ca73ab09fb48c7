"""Sharp edges of the CLI, the study folder, the hybrid machine and the envs: each test names the behaviour it holds."""

from __future__ import annotations

import concurrent.futures as cf
import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from tslip_mj.controllers import ApexState, VirtualPoint
from tslip_mj.controllers.hip_laws import VPLaw

import tslip_mj
import tslip_mj.envs  # noqa: F401  (registers the ids)
from tslip_mj import StudySpec, read_table, run_study
from tslip_mj.cli import build_parser, main
from tslip_mj.core.params import SimConfig, TSLIPParams
from tslip_mj.core.sim import Simulation
from tslip_mj.core.status import Status
from tslip_mj.fileio import FolderLock, replace_dir, write_atomic
from tslip_mj.study import storage, tables
from tslip_mj.study.spec import spec_from_toml
from tslip_mj.study.tasks import chain_task, ladder, tune_task

FAST = SimConfig(timestep=1e-3)
SPEC = StudySpec(speeds=(5.0,), r_vp=(-0.2, 0.0), config=FAST)
TSLIP = str(Path(sys.executable).parent / "tslip")


def cli(capsys, *args) -> tuple[int, str, str]:
    try:
        code = main(list(args))
    except SystemExit as e:  # argparse's own errors
        code = e.code
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture(scope="module")
def study(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("hardening") / "study"
    run_study(SPEC, out, workers=2, progress=False, extras=False)
    return out


def _copy(src: Path, dst: Path) -> Path:
    import shutil

    shutil.copytree(src, dst, ignore=shutil.ignore_patterns(".lock"))
    return dst


# --- data lost or mislabelled ----------------------------------------------------------------------------------
def test_condition_ids_are_unique_for_distinct_inputs() -> None:
    assert storage.condition_id(5.0, -0.2) == "v05.00_r-0.200"  # the default grid's names are unchanged
    assert storage.condition_id(10.0, 0.6) == "v10.00_r+0.600"
    assert storage.condition_id(4.0, 0.0) != storage.condition_id(4.001, 0.0) == "v04.001_r+0.000"
    assert storage.condition_id(5.0, 0.0) != storage.condition_id(5.0, 0.0001) == "v05.00_r+0.0001"
    rng = np.random.default_rng(0)
    pairs = zip(rng.uniform(0.1, 20, 500), rng.uniform(-2, 2, 500), strict=True)
    ids = {storage.condition_id(float(v), float(r)) for v, r in pairs}
    assert len(ids) == 500


def test_minus_zero_is_the_vp_at_the_com(capsys) -> None:
    assert storage.condition_id(5.0, -0.0) == storage.condition_id(5.0, 0.0)
    assert StudySpec(r_vp=(-0.0, 0.2)).r_vp == (0.0, 0.2)
    assert str(StudySpec(r_vp=(-0.0,)).r_vp[0]) == "0.0"
    code, _, err = cli(capsys, "study", "--out", "x", "--r-vp=0,-0")
    assert code == 2 and "r_vp: the value 0 m is given twice; give each value once" in err


def test_a_truncated_result_is_named_and_computed_again(study, tmp_path, capsys) -> None:
    out = _copy(study, tmp_path / "s")
    good = (out / "conditions" / "v05.00_r-0.200" / "result.json").read_text()
    (out / "conditions" / "v05.00_r-0.200" / "result.json").write_text(good[: len(good) // 2])
    (out / "damping" / "v05.00.json").write_text("")
    run_study(SPEC, out, workers=1, progress=True, extras=False)
    err = capsys.readouterr().err
    assert f"{out / 'conditions' / 'v05.00_r-0.200' / 'result.json'}: not valid JSON" in err
    assert "the condition is computed again" in err
    assert (out / "results.csv").read_text() == (study / "results.csv").read_text()


def test_a_truncated_manifest_is_refused_with_its_name(study, tmp_path) -> None:
    out = _copy(study, tmp_path / "s")
    (out / "study.json").write_text('{"inputs": ')
    with pytest.raises(ValueError, match=r"study.json: not valid JSON .*delete it to reuse the folder"):
        run_study(SPEC, out, workers=1, progress=False, extras=False)


def test_a_missing_or_truncated_series_is_rebuilt(study, tmp_path, capsys) -> None:
    out = _copy(study, tmp_path / "s")
    npz = out / "conditions" / "v05.00_r-0.200" / "steady_step.npz"
    npz.write_bytes(npz.read_bytes()[:100])
    code, _, err = cli(capsys, "view", str(out), "--condition", "5,-0.2", "--rrd", str(tmp_path / "v.rrd"))
    assert code == 2 and "steady_step.npz: cannot read the saved steady step (BadZipFile" in err
    assert "Traceback" not in err
    (out / "conditions" / "v05.00_r+0.000" / "steady_step.npz").unlink()
    run_study(SPEC, out, workers=1, progress=False, extras=False)
    assert storage.series_readable(npz) and storage.series_readable(npz.parent.parent / "v05.00_r+0.000" / npz.name)
    assert (out / "results.csv").read_text() == (study / "results.csv").read_text()


def test_one_study_writes_to_a_folder_at_a_time(study, tmp_path) -> None:
    out = _copy(study, tmp_path / "s")
    with FolderLock(out), pytest.raises(ValueError, match=r"another `tslip study` is writing to this folder \(pid "):
        run_study(SPEC, out, workers=1, progress=False, extras=False)
    run_study(SPEC, out, workers=1, progress=False, extras=False)  # the lock went with its holder


def test_a_replaced_condition_folder_is_never_missing(tmp_path) -> None:
    final = tmp_path / "cond"
    replace_dir(final, lambda d: (d / "result.json").write_text("0"))
    seen: list[str] = []
    stop = threading.Event()

    def read() -> None:
        while not stop.is_set():
            try:
                seen.append((final / "result.json").read_text())
            except FileNotFoundError:
                seen.append("missing")

    t = threading.Thread(target=read)
    t.start()
    for i in range(1, 300):
        replace_dir(final, lambda d, i=i: (d / "result.json").write_text(str(i)))
    stop.set()
    t.join()
    assert "missing" not in seen and len(seen) > 100
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cond"]  # no temporary folder is left


def test_out_is_checked_before_solving(tmp_path, capsys, monkeypatch) -> None:
    import tslip_mj.analysis.orbit

    def no_solve(*a, **k):
        raise AssertionError("the --out folder must be checked before solving")

    monkeypatch.setattr(tslip_mj.analysis.orbit, "solve_orbit", no_solve)
    a_file = tmp_path / "f"
    a_file.write_text("")
    for out, message in (
        (str(a_file), f"--out {a_file}: is a file, not a folder"),
        (str(a_file / "sub"), f"--out {a_file / 'sub'}: cannot write there"),
        ("", "--out = '' is empty: give a folder"),
    ):
        code, _, err = cli(capsys, "run", "--speed", "5", "--r-vp", "0", "--out", out)
        assert code == 2 and message in err, err
    code, _, err = cli(capsys, "study", "--out", "")
    assert code == 2 and "--out = '' is empty: give a folder" in err
    for out, message in ((str(tmp_path), "is a folder, give a file name"), (str(a_file / "x.csv"), "cannot write")):
        code, _, err = cli(capsys, "tune", "--speeds", "5", "--out", out)
        assert code == 2 and message in err, err


def test_a_failed_write_leaves_no_temporary_file(tmp_path) -> None:
    def fail(tmp: Path) -> None:
        tmp.write_text("half")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        write_atomic(tmp_path / "result.json", fail)
    assert list(tmp_path.iterdir()) == []


def test_a_truncated_table_gives_a_clear_error(study, tmp_path, capsys) -> None:
    out = _copy(study, tmp_path / "s")
    text = (out / "results.csv").read_text()
    (out / "results.csv").write_text(text[: int(len(text) * 0.7)])
    for command in ("figures", "report"):
        code, _, err = cli(capsys, command, str(out))
        assert code == 2 and "results.csv: line 3 is cut off or has extra cells; rerun `tslip study`" in err, err
    (out / "results.csv").write_text(",".join(tables.TABLE_COLUMNS) + "\n")
    code, _, err = cli(capsys, "report", str(out))
    assert code == 2 and "results.csv: the table has no rows" in err, err
    code, _, err = cli(capsys, "figures", str(out / "results.csv"))
    assert code == 2 and "is a file, not a study folder" in err
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / "result.json").write_text("{}")
    code, _, err = cli(capsys, "report", str(run_dir))
    assert code == 2 and "a `tslip run --out` folder (one condition), not a study folder" in err


def test_results_of_another_version_are_computed_again_unless_reused(study, tmp_path, monkeypatch, capsys) -> None:
    out = _copy(study, tmp_path / "s")
    before = {p: p.stat().st_mtime_ns for p in (out / "conditions").glob("*/result.json")}
    monkeypatch.setattr(tslip_mj, "__version__", "9.9.9")
    with cf.ThreadPoolExecutor(1) as ex:  # in-process workers see the patched version
        run_study(SPEC, out, executor=ex, progress=True, extras=False, reuse_stale=True)
    assert "reusing the results of tslip-mj" in capsys.readouterr().err
    assert before == {p: p.stat().st_mtime_ns for p in (out / "conditions").glob("*/result.json")}
    with cf.ThreadPoolExecutor(1) as ex:
        run_study(SPEC, out, executor=ex, progress=True, extras=False)
    assert "they are computed again (--reuse-stale keeps them)" in capsys.readouterr().err
    after = {p: p.stat().st_mtime_ns for p in (out / "conditions").glob("*/result.json")}
    assert all(after[p] != before[p] for p in before)
    assert all(r["package_version"] == "9.9.9" for r in read_table(out / "results.csv"))


def test_a_condition_does_not_depend_on_the_grid(tmp_path) -> None:
    assert ladder(0.6) == [0.2, 0.4, 0.6] and ladder(-0.25) == [-0.2, -0.25] and ladder(0.2) == [0.2]
    assert ladder(0.25, 0.1) == [0.1, 0.2, 0.25]  # walking continues in steps of 0.1 m
    for root in ("a", "b"):
        (tmp_path / root / "damping").mkdir(parents=True)
    tuned = tune_task(SPEC, 5.0, str(tmp_path / "a"))
    for grid, root in (([-0.2, -0.4], tmp_path / "a"), ([-0.4], tmp_path / "b")):
        chain_task(SPEC, 5.0, tuned["c"], tuned["orbit0"], grid, str(root))
    a, b = (
        json.loads((r / "conditions" / "v05.00_r-0.400" / "result.json").read_text())
        for r in (tmp_path / "a", tmp_path / "b")
    )
    assert a["orbit"] == b["orbit"] and a["metrics"] == b["metrics"]


def test_a_second_grid_in_the_same_folder_is_merged(study, tmp_path) -> None:
    out = _copy(study, tmp_path / "s")
    run_study(StudySpec(speeds=(5.0,), r_vp=(0.2,), config=FAST), out, workers=1, progress=False, extras=False)
    rows = read_table(out / "results.csv")
    assert [(r["speed"], r["r_vp"]) for r in rows] == [(5.0, -0.2), (5.0, 0.0), (5.0, 0.2)]
    assert all(r["status"] == "ok" for r in rows)


# --- inputs --------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("toml", "message"),
    [
        ("grid = 5\n", "grid = 5 must be a table [grid], not a value"),
        ("params = 5\n", "params = 5 must be a table [params], not a value"),
        ('[params]\nm = "80"\n', "[params] m = '80' must be a number in kg, not str"),
        ("[params]\nm = true\n", "[params] m = True must be a number in kg, not bool"),
        ('[sim]\nnative = "no"\n', "[sim] native = 'no' must be True or False"),
        ("[grid]\nspeeds = [true]\n", "[grid] speed = True must be a number in m/s, not bool"),
        ("[grid]\nspeeds = 5\n", "[grid] speeds = 5 must be a list of numbers in m/s"),
        ("[grid]\nspeeds = [4, 4.0]\n", "[grid] speeds: the value 4 m/s is given twice"),
    ],
)
def test_grid_files_are_type_checked(tmp_path, toml, message) -> None:
    f = tmp_path / "g.toml"
    f.write_text(toml)
    with pytest.raises(ValueError) as e:
        spec_from_toml(f)
    assert str(e.value) == f"--grid {f}: {message}" or message in str(e.value), str(e.value)
    assert str(e.value).startswith(f"--grid {f}: ")


def test_a_grid_path_that_is_a_folder_or_binary_is_refused(tmp_path, capsys) -> None:
    binary = tmp_path / "b.toml"
    binary.write_bytes(bytes(range(256)))
    for grid, message in ((tmp_path, "is a folder, not a TOML file"), (binary, "not a text file (not UTF-8)")):
        code, _, err = cli(capsys, "study", "--out", str(tmp_path / "o"), "--grid", str(grid))
        assert code == 2 and f"--grid {grid}: {message}" in err, err


def test_rerun_steps_is_bounded(capsys) -> None:
    code, _, err = cli(capsys, "run", "--speed", "5", "--r-vp", "0", "--rrd", "x.rrd", "--rerun-steps", "201")
    assert code == 2 and "--rerun-steps = 201 is out of range: allowed [1, 200]" in err


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["study", "--speeds", "4,,6"], "--speeds = '4,,6' has an empty entry"),
        (["study", "--speeds", "4,inf"], "--speeds = '4,inf': 'inf' is not a finite number"),
        (["study", "--speeds", "5,5"], "speeds: the value 5 m/s is given twice"),
        (["run", "--speed", "-inf", "--r-vp", "0"], "--speed must be finite, got '-inf'"),
        (["run", "--speed", "5", "--r-vp", "-1e-1", "--c", "-3"], "--c = -3.0 N*s/m^2 is out of range"),
    ],
)
def test_messages_name_the_option_and_the_value(capsys, args, message) -> None:
    code, _, err = cli(capsys, *args)
    assert code == 2 and message in err, err
    assert "Traceback" not in err


def test_records_hold_exact_inputs_and_no_negative_zero(capsys) -> None:
    code, out, err = cli(capsys, "run", "--speed", "5", "--r-vp", "0", "--lean-deg", "59", "--c", "-0", "--json")
    rec = json.loads(out)
    assert rec["params"]["lean_deg"] == 59.0 and str(rec["params"]["c"]) == "0.0"
    code, out, err = cli(capsys, "run", "--speed", "5", "--r-vp", "0")
    assert "-0.000" not in out and "c = 849" in out


def test_workers_end_with_the_study(tmp_path) -> None:
    out = tmp_path / "s"
    proc = subprocess.Popen(
        [TSLIP, "study", "--speeds", "4,5", "--r-vp=-0.2,0,0.2", "--no-figures", "--out", str(out)],
        cwd=tmp_path,
        stderr=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
    )

    def children() -> list[int]:
        kids = []
        for p in Path("/proc").iterdir():
            if p.name.isdigit():
                try:
                    if int((p / "stat").read_text().rsplit(")", 1)[1].split()[1]) == proc.pid:
                        kids.append(int(p.name))
                except (OSError, IndexError, ValueError):
                    pass
        return kids

    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and len(children()) < 2:
        time.sleep(0.1)
    workers = children()
    assert workers, "the study should have started its workers"
    os.kill(proc.pid, signal.SIGKILL)  # the parent only
    proc.wait()
    deadline = time.monotonic() + 20
    alive = workers
    while time.monotonic() < deadline and alive:
        alive = [
            w
            for w in alive
            if Path(f"/proc/{w}").exists()
            and "Z" not in (Path(f"/proc/{w}") / "stat").read_text().rsplit(")", 1)[1].split()[0]
        ]
        time.sleep(0.2)
    assert not alive, f"workers {alive} outlived the killed study"


def test_every_sub_command_is_there() -> None:
    """No sub-command may vanish silently (an ImportError used to remove it)."""
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    assert set(sub.choices) == {"run", "robust", "study", "figures", "report", "view", "bench", "tune", "export-model"}


# --- the hybrid machine and the callbacks --------------------------------------------------------------------------
APEX = ApexState(1.05, 5.0, math.radians(-10.0), 0.0)


def test_located_events_restore_the_timestep() -> None:
    sim = Simulation(TSLIPParams(c=849.0), FAST)
    sim.reset(APEX, math.radians(66.0))
    sim.set_law(VPLaw(VirtualPoint(-0.2)))
    events = []
    while len(events) < 3:
        h, event = sim.advance()
        if event is not None:
            events.append(event)
            assert 0.0 < h < FAST.flight_dt  # the step ended at the event, inside the physics step
        assert sim.model.opt.timestep == FAST.timestep
    assert events == ["touchdown", "takeoff", "apex"]


def test_a_touchdown_angle_that_buries_the_foot_is_refused() -> None:
    sim = Simulation(TSLIPParams(c=849.0), FAST)
    sim.reset(APEX, math.radians(66.0))
    for _ in range(60):  # late in descent
        sim.advance(FAST.timestep)
    assert sim.phase_name == "descent"
    qhip = sim.tmodel.ids.legs[0].qhip
    q_hip = float(sim.data.qpos[qhip])
    with pytest.raises(ValueError, match=r"theta_td = 89.000 deg puts the foot 0\.\d+ m below the ground in descent"):
        sim.set_touchdown_angle(math.radians(89.0))
    assert float(sim.data.qpos[qhip]) == q_hip
    sim.data.qpos[sim.tmodel.ids.qz] -= 0.2  # moved by hand: the foot is under the ground line
    sim.state_moved()
    _, event = sim.advance()
    assert event == "fail" and sim.failure[0] is Status.FELL and "below the ground in descent" in sim.failure[1]


def test_a_touchdown_with_the_leg_lengthening_is_a_fall() -> None:
    sim = Simulation(TSLIPParams(c=849.0), FAST)
    sim.reset(ApexState(0.97, -3.0, 0.0, 0.0), math.radians(60.0))  # running backwards onto a forward foot
    res = sim.run_step(math.radians(60.0), VPLaw(VirtualPoint(0.0)))
    assert res.status is Status.FELL and "touch-down with the leg lengthening" in res.reason


def test_compiling_while_another_thread_steps_keeps_its_law() -> None:
    from tslip_mj.core.model import build_model

    def run() -> tuple:
        sim = Simulation(TSLIPParams(c=849.0), FAST)
        sim.reset(APEX, math.radians(66.0))
        out = []
        for _ in range(3):
            res = sim.run_step(math.radians(66.0), VPLaw(VirtualPoint(-0.2, 0.05)))
            out.append(res.end)
            if not res.ok:
                break
        return tuple(out)

    alone = run()
    stop = threading.Event()

    def compile_loop() -> None:
        while not stop.is_set():
            build_model(TSLIPParams(), FAST)

    t = threading.Thread(target=compile_loop)
    t.start()
    try:
        disturbed = run()
    finally:
        stop.set()
        t.join()
    assert disturbed == alone


# --- environments ---------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("env_id", ["tslip_mj/TSLIPHip-v0", "tslip_mj/TSLIPStep-v0"])
def test_actions_are_checked(env_id) -> None:
    env = gym.make(env_id, sim_config=FAST)
    env.reset(seed=0)
    shape = env.action_space.shape
    for bad, message in (
        (np.full(shape, np.nan), "must be finite"),
        (np.full(shape, np.inf), "must be finite"),
        (np.zeros((shape[0] + 1,)), f"action has shape ({shape[0] + 1},), expected {shape}"),
        (np.zeros((1, *shape)), f"action has shape (1, {shape[0]}), expected {shape}"),
        (np.zeros((0,)), f"action has shape (0,), expected {shape}"),
        ("go", f"action = 'go' must be an array of numbers of shape {shape}"),
    ):
        with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
            env.unwrapped.step(bad)
    env.close()


@pytest.mark.parametrize("env_id", ["tslip_mj/TSLIPHip-v0", "tslip_mj/TSLIPStep-v0"])
def test_stepping_after_termination_is_refused(env_id) -> None:
    env = gym.make(env_id, sim_config=FAST, healthy_angle_range=(-0.01, 0.01))
    env.reset(seed=0)
    terminated = False
    for _ in range(5000):
        _, _, terminated, _, _ = env.step(env.action_space.sample() * 0 + env.action_space.high)
        if terminated:
            break
    assert terminated
    with pytest.raises(RuntimeError, match=r"the episode has terminated: call reset\(\) before step\(\)"):
        env.unwrapped.step(np.zeros(env.action_space.shape))
    env.reset(seed=1)
    env.step(np.zeros(env.action_space.shape))  # a new episode runs
    env.close()


def test_a_diverged_state_terminates_the_hip_env() -> None:
    env = gym.make("tslip_mj/TSLIPHip-v0", sim_config=FAST)
    env.reset(seed=0)
    sim = env.unwrapped.sim
    sim.data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number += 1  # what MuJoCo reports before it resets the state
    _, reward, terminated, _, info = env.step(np.zeros(1))
    assert terminated and info["failure"] == "MuJoCo reported a bad acceleration (the integration diverged)"
    assert info["reward_survive"] == 0.0
    env.close()
