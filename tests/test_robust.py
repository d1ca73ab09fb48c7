"""Robustness tests (`tslip_mj.analysis.robust`, `tslip robust`, `tslip study --robust`): the terrain event, the
basin and step searches, the command's JSON, files and exit codes."""

import json
import math
import re

import numpy as np
import pytest
from tslip_mj.controllers import VirtualPoint
from tslip_mj.controllers.hip_laws import VPLaw

from tslip_mj.analysis import robust
from tslip_mj.analysis.damping import default_damping
from tslip_mj.analysis.procedure import run_paper_procedure
from tslip_mj.cli import main
from tslip_mj.core.params import TSLIPParams
from tslip_mj.core.sim import Simulation

SPEED, R_VP = 5.0, -0.4


@pytest.fixture(scope="module")
def loop() -> robust.SteadyLoop:
    pr = run_paper_procedure(TSLIPParams(c=default_damping(SPEED)), SPEED, R_VP)
    assert pr.gait.ok, pr.gait.reason
    lp = robust.steady_loop(pr)
    assert lp is not None
    return lp


def tslip(capsys, *args) -> tuple[int, str, str]:
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.parametrize("dh", [-0.05, 0.005])
def test_touchdown_is_located_on_the_height_of_the_step(loop, dh) -> None:
    """The ground step lies under the whole descent: the foot lands on the new level, to the event tolerance."""
    terrain = robust.step_terrain(loop, dh)
    sim = Simulation(loop.params, loop.config)
    sim.reset(loop.apex, loop.theta_td)
    sim.set_terrain(terrain)
    foot_x0, _ = sim.tmodel.foot_position(sim.data)
    assert foot_x0 == pytest.approx(terrain.edges[0])  # the edge is at the foot at the apex
    res = sim.run_step(loop.theta_td, VPLaw(VirtualPoint(R_VP, loop.theta_vp)), record=True)
    assert res.ok, res.reason
    i = res.event_rows["touchdown"]
    s = res.series
    assert s["foot_x"][i] > terrain.edges[0]
    assert abs(s["foot_y"][i] - dh) < 1e-7  # on the step's height (foot speed x event_tol 1e-10 s, and the pin)
    flat = Simulation(loop.params, loop.config)
    flat.reset(loop.apex, loop.theta_td)
    flat_res = flat.run_step(loop.theta_td, VPLaw(VirtualPoint(R_VP, loop.theta_vp)))
    # a lower ground means a later touch-down, a higher one an earlier touch-down
    assert (res.t_td > flat_res.t_td) == (dh < 0)


def test_the_controller_returns_to_the_orbit_on_the_new_level(loop) -> None:
    """After a 2 cm step down the gait is the same orbit, 2 cm lower: apex height above the ground as before."""
    trial, steps = robust.record_run(loop, loop.apex, robust.step_terrain(loop, -0.02))
    assert trial.outcome == "returned", trial.reason
    end = steps[-1].end
    assert end.y - (-0.02) == pytest.approx(loop.apex.y, abs=2e-4)
    assert trial.distance[-1] < robust.RETURN_TOL


def test_step_limits_are_bracketed_to_the_resolution(loop) -> None:
    lim = robust.step_limit(loop, "down")
    tried = {h: o for h, o, _ in lim.tried}
    assert lim.bound_m is not None and 0 < lim.bound_m - lim.largest_m <= robust.STEP_RESOLUTION + 1e-12
    assert tried[lim.bound_m] != "returned" and tried.get(lim.largest_m, "returned") == "returned"
    assert lim.failure  # why the step just beyond the limit did not return


def test_basin_is_reproducible_and_counts_outcomes(loop) -> None:
    a = robust.basin(loop, 8, seed=3)
    b = robust.basin(loop, 8, seed=3)
    assert [t.as_dict() for t in a.trials] == [t.as_dict() for t in b.trials]  # same seed, same bits
    assert [t.distance for t in a.trials] == [t.distance for t in b.trials]
    pool: list[Simulation] = []
    robust.basin(loop, 4, seed=5, sims=pool)
    ground = robust.step_limit(loop, "up", maximum=0.02, sims=pool)  # the pool's simulations on other grounds
    assert ground.largest_m > 0.0
    d = robust.basin(loop, 8, seed=3, sims=pool)  # simulations reused run after run: the same bits as new ones
    assert [t.as_dict() for t in d.trials] == [t.as_dict() for t in a.trials]
    assert [t.distance for t in d.trials] == [t.distance for t in a.trials]
    c = robust.basin(loop, 8, seed=4)
    assert [t.start for t in c.trials] != [t.start for t in a.trials]
    s = a.summary()
    assert sum(s["outcomes"].values()) == s["n"] == 8
    assert s["fraction"] == s["outcomes"]["returned"] / 8
    half = robust.BasinRanges().half_widths(SPEED)
    centre = np.array(loop.apex[:4])
    for t in a.trials:
        assert np.all(np.abs(np.array(t.start[:4]) - centre) <= half + 1e-12)
        if t.outcome == "returned":
            assert t.distance[-1] < robust.RETURN_TOL


def test_a_kick_at_zero_returns_at_once(loop) -> None:
    """The orbit itself: the loop stays on it (the distance is at rounding level from the first step)."""
    trial = robust.run_trials(loop, [loop.apex])[0]
    assert trial.outcome == "returned" and trial.steps == robust.RETURN_STEPS
    assert max(trial.distance) < 1e-4


def test_robust_json_keys_files_and_exit_code(capsys, tmp_path) -> None:
    out = tmp_path / "r"
    code, stdout, err = tslip(
        capsys, "robust", "--speed", "5", "--r-vp", "0.4", "--trials", "4", "--slice-trials", "2", "--json",
        "--out", str(out), "--rrd", str(tmp_path / "r.rrd"),
    )  # fmt: skip
    assert code == 0, err
    s = json.loads(stdout)
    assert {"status", "reason", "speed", "r_vp", "basin", "step_down_max_m", "step_up_max_m"} <= set(s)
    assert s["status"] == "ok" and s["speed"] == 5.0 and s["r_vp"] == 0.4
    assert set(s["basin"]) >= {"fraction", "n", "steps_median", "ranges"} and s["basin"]["n"] == 4
    assert 0.0 < s["step_down_max_m"] and 0.0 < s["step_up_max_m"]
    saved = json.loads((out / "robust.json").read_text())
    assert len(saved["details"]["trials"]) == 4 and len(saved["details"]["slice_trials"]) == 2
    assert saved["summary"]["step_down_max_m"] == s["step_down_max_m"]
    assert (out / "robust.png").stat().st_size > 10_000
    import rerun.chunk as rc

    chunks = list(rc.RrdReader(tmp_path / "r.rrd").stream())
    paths = {ch.entity_path for ch in chunks}
    assert {"/basin/starts", "/basin/outcome", "/basin/trials/000/distance"} <= paths
    ground = [ch for ch in chunks if ch.entity_path == "/step_down/world/ground" and ch.is_static]
    assert ground and any(p.startswith("/step_down/world/trunk") for p in paths)
    (strip,) = ground[-1].to_record_batch().to_pylist()[-1]["LineStrips3D:strips"]  # the last static write wins
    assert min(p[1] for p in strip) == pytest.approx(-s["step_down_max_m"])  # the terrain drawn: the step's level


def test_robust_without_a_gait_exits_1_with_the_reason(capsys) -> None:
    code, stdout, _ = tslip(capsys, "robust", "--speed", "5", "--r-vp", "0", "--c", "200000", "--trials", "2", "--json")
    assert code == 1
    s = json.loads(stdout)
    assert s["status"] != "ok" and s["reason"] and s["basin"] is None and s["step_down_max_m"] is None


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--trials", "-3"], r"--trials = -3 is out of range: allowed \[1, 100000\]"),
        (["--trials", "x"], "--trials must be an integer"),
        (["--seed", "-1"], r"--seed = -1 is out of range"),
        (["--speed", "0"], r"--speed = 0.0 m/s is out of range: allowed \(0, 20\] m/s"),
        (["--r-vp", "3"], r"--r-vp = 3.0 m is out of range: allowed \[-2, 2\] m"),
    ],
)
def test_robust_bad_input_names_the_option(capsys, args, message) -> None:
    base = {"--speed": "5", "--r-vp": "0.2"}
    for k, v in zip(args[::2], args[1::2], strict=True):
        base[k] = v
    argv = ["robust"] + [x for kv in base.items() for x in kv]
    try:
        code = main(argv)
    except SystemExit as e:  # argparse's own errors (types, ranges of the integer options)
        code = e.code
    assert code == 2
    assert re.search(message, capsys.readouterr().err)


def test_study_robust_is_resumable(capsys, tmp_path) -> None:
    out = tmp_path / "s"
    argv = ["study", "--out", str(out), "--speeds", "5", "--r-vp", "0.4", "--robust", "--robust-trials", "2"]
    code, _, err = tslip(capsys, *argv, "--no-figures")
    assert code == 0, err
    files = sorted((out / "robust").glob("*.json"))
    assert len(files) == 1  # the one condition of the grid
    stamp = {p: p.stat().st_mtime_ns for p in files}
    table = (out / "robustness.csv").read_text()
    code, _, err = tslip(capsys, *argv)
    assert code == 0, err
    assert {p: p.stat().st_mtime_ns for p in files} == stamp  # nothing recomputed
    assert (out / "robustness.csv").read_text() == table
    assert (out / "figures" / "fig11_robustness_vs_radius.png").exists()
    assert "## Robustness under the designed controller" in (out / "report.md").read_text()
    assert math.isfinite(json.loads(files[0].read_text())["summary"]["basin"]["fraction"])


def test_early_verdicts_equal_trials_run_to_their_end(loop) -> None:
    """The return set's early verdicts against every trial run to its end, on 24 kicks of the basin and 8 of its
    pitch x pitch-rate slice at one condition: the same outcome for each, steps to return within a few (the
    linear loop's prediction after the verdict), and most trials ending early, well before their return."""
    sims: list[Simulation] = []
    early = robust.with_return_set(loop, sims)
    rs = early.return_set
    assert rs.level > 0.0 and rs.rho < 1.0, rs.summary()
    assert all(c["passed"] for c in rs.checks[:-1])  # the level: the last one that passed, all smaller passing
    for n, seed, dims in ((24, 0, (0, 1, 2, 3)), (8, 1, robust.SLICE_DIMS)):
        fast = robust.basin(early, n, seed, dims=dims, sims=sims)
        full = robust.basin(loop, n, seed, dims=dims, sims=sims)
        assert [t.outcome for t in fast.trials] == [t.outcome for t in full.trials]
        assert all(t.verdict_step is None for t in full.trials)
        ended = [(a, b) for a, b in zip(fast.trials, full.trials, strict=True) if a.verdict_step is not None]
        assert len(ended) >= n // 2 and fast.summary()["early_verdicts"] == len(ended)
        for a, b in ended:
            assert a.outcome == "returned" and a.verdict_step < b.steps
            assert abs(a.steps - b.steps) <= max(3, 0.03 * b.steps), (a.steps, b.steps)
            assert a.distance == b.distance[: a.verdict_step]  # the same run up to the verdict
