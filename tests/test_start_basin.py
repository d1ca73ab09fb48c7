"""The designed controller from starts off the documented one: the start-up limits on the touch-down angle, the
start box, the procedure's own account of what ran, and orbits at morphologies away from Table I."""

import math

import pytest
from tslip_mj.controllers import ApexState, PIDGains, RaibertGains
from tslip_mj.controllers.protocol import StepReport
from tslip_mj.controllers.two_phase import TD_CLEARANCE, Phase1Stage, TwoPhaseController, TwoPhaseParams

from tslip_mj.analysis import control_design as cd
from tslip_mj.analysis.damping import default_damping
from tslip_mj.analysis.orbit import ORBIT_TOL, solve_orbit
from tslip_mj.analysis.procedure import run_paper_procedure
from tslip_mj.analysis.start_basin import StartBox, start_basin, start_points
from tslip_mj.core.params import TSLIPParams

TD = math.radians(-10.0)


def _controller(**kw) -> TwoPhaseController:
    p = TwoPhaseParams(
        speed=5.0,
        r_vp=0.4,
        theta_des=TD,
        stages=(Phase1Stage(PIDGains(2400, 240), RaibertGains(0.0, -1.0, 0.0), None, 1e-5),),
        theta_vp1=-TD,
        k_vp=0.2,
        raibert2=RaibertGains(0.0, 0.0, 0.0),
        **kw,
    )
    return TwoPhaseController(p, math.radians(60.0))


def test_touchdown_angle_changes_at_most_the_rate_limit_per_step():
    pc = _controller()
    pc.on_apex(ApexState(1.05, 5.0, TD, 0.0), None)
    cmd = pc.on_apex(ApexState(1.05, 4.5, TD, 0.0), StepReport(TD))  # the law asks for +0.5 rad
    assert cmd.theta_td == pytest.approx(math.radians(63.0)) and pc.limited_steps == 1
    free = _controller(td_rate_max=None)
    free.on_apex(ApexState(1.05, 5.0, TD, 0.0), None)
    assert free.on_apex(ApexState(1.05, 4.5, TD, 0.0), StepReport(TD)).theta_td == pytest.approx(
        math.radians(60.0) + 0.5
    )
    assert free.limited_steps == 0


def test_touchdown_angle_keeps_the_foot_above_the_ground():
    pc = _controller(leg_l0=1.0, leg_r_hc=0.1, td_rate_max=None)
    low = ApexState(0.95, 5.0, TD, 0.0)
    td = pc.on_apex(low, None).theta_td
    hip_y = low.y - 0.1 * math.cos(TD)
    assert hip_y - math.sin(td) == pytest.approx(pc.params.clearance)
    assert pc.limited_steps == 1


def test_clearance_limit_leaves_an_orbit_with_a_low_foot_alone():
    """At 4 m/s, r_VP = -0.6 the orbit's foot is 8.3 mm above the ground at the apex, below the 1 cm limit: the
    design's limit (half the orbit's clearance there) must not flatten the orbit's own touch-down angle."""
    from tslip_mj.analysis.design import startup_clearance
    from tslip_mj.analysis.orbit import apex_clearance

    g = solve_orbit(TSLIPParams(c=default_damping(4.0)), 4.0, -0.6)
    assert g.ok, g.reason
    assert apex_clearance(g) < TD_CLEARANCE  # the case the 1 cm limit got wrong
    assert startup_clearance(g) == pytest.approx(0.5 * apex_clearance(g))
    for clearance, acts in ((startup_clearance(g), False), (TD_CLEARANCE, True)):
        pc = _controller(leg_l0=1.0, leg_r_hc=0.1, td_rate_max=None, clearance=clearance)
        pc.raibert.theta_td = g.theta_td
        pc._limit_touchdown(g.apex, g.theta_td)  # the Raibert law's angle at the orbit is the orbit's
        assert (pc.theta_td < g.theta_td) == acts and pc.limited_steps == int(acts)
    far = solve_orbit(TSLIPParams(c=default_damping(4.0)), 4.0, 0.4)  # a foot 28 mm up: the 1 cm limit stays
    assert startup_clearance(far) == TD_CLEARANCE


def test_vp_ramp_moves_the_vp_out_from_the_com_over_the_first_steps():
    pc = _controller(vp_ramp_steps=4)
    radii = [pc.on_apex(ApexState(1.05, 5.0, TD, 0.0), None).law.vp.r_vp]
    for _ in range(5):
        radii.append(pc.on_apex(ApexState(1.05, 5.0, TD, 0.0), StepReport(TD)).law.vp.r_vp)
    assert radii == pytest.approx([0.1, 0.2, 0.3, 0.4, 0.4, 0.4])
    assert pc.params.variant.endswith("+vpramp") and not _controller().params.variant.endswith("+vpramp")
    assert _controller().on_apex(ApexState(1.05, 5.0, TD, 0.0), None).law.vp.r_vp == 0.4  # off by default
    with pytest.raises(ValueError, match="vp_ramp_steps"):
        _controller(vp_ramp_steps=-1)


def test_attempts_run_in_passes_limits_then_stage_then_slow_then_free():
    from types import SimpleNamespace

    from tslip_mj.analysis.procedure import attempt_order, pass_params

    design = SimpleNamespace(plan=[("best", "paper"), ("stiff", "paper")])
    order = [(k, mode) for mode in ("limits", "stage", "slow", "free") for k in (0, 1)]
    assert attempt_order(design) == order
    assert attempt_order(design, ("free", "limits")) == [(0, "limits"), (1, "limits"), (0, "free"), (1, "free")]
    with pytest.raises(ValueError, match="passes = 'ramp'"):
        attempt_order(design, ("ramp",))
    tp = _controller(leg_l0=1.0).params
    stage = pass_params(tp, "stage")
    assert stage.vp_ramp_steps == 10 and stage.td_rate_max == pytest.approx(math.radians(6.0))
    assert stage.leg_l0 == tp.leg_l0 and stage.clearance == tp.clearance  # the clearance limit stays
    assert pass_params(tp, "free").td_rate_max is None and pass_params(tp, "free").leg_l0 is None
    assert pass_params(pass_params(tp, "free"), "free") is None  # nothing left to take off
    assert pass_params(tp, "limits") is tp and pass_params(None, "stage") is None
    slow = pass_params(tp, "slow")
    assert slow.td_rate_max == pytest.approx(math.radians(1.5)) and slow.leg_l0 == tp.leg_l0
    assert slow.vp_ramp_steps == 0 and slow.variant == tp.variant + "+slowtd" and slow.variant in cd.VARIANTS
    assert "+slowtd" not in tp.variant and "+slowtd" not in stage.variant


@pytest.mark.slow
def test_slow_pass_reaches_a_start_the_rate_limit_holds_in_a_period_two_cycle():
    """10 m/s, VP 0.6 m above the CoM, a start 9 % fast (seed 1 of the start box): with a 3 deg limit every
    attempt's phase 1 locks into a period-2 cycle on the limit. With 1.5 deg per step (the slow pass) an attempt
    reaches the orbit; the record names the pass and the variant."""
    p = TSLIPParams(c=default_damping(10.0))
    th, thd = math.radians(-10.833480264991522), math.radians(16.060534939169884)
    start = ApexState(y=1.0169970684601624, x_dot=10.895746435970068, theta=th, theta_dot=thd)
    res = run_paper_procedure(p, 10.0, 0.6, start=start, passes=("slow",))
    assert res.gait.ok, res.gait.reason
    ran = res.gait.procedure["attempts"]
    assert all(a["pass"] == "slow" for a in ran) and "+slowtd" in res.gait.controller_variant
    assert res.gait.controller_variant in cd.VARIANTS
    assert abs(res.gait.apex.y - res.orbit.apex.y) < 1e-5


@pytest.mark.slow
def test_start_up_stage_reaches_a_start_whose_first_stances_spin_the_trunk():
    """At 10 m/s, r_VP = -0.6, a start 7 deg past the desired lean and pitching forward at 33 deg/s: with the VP at
    r_VP from the first stance every attempt falls in its first steps (the trunk spun past 80 deg); behind the
    start-up stage (the VP moved out from the CoM over 10 steps) the first attempt reaches the orbit."""
    p = TSLIPParams(c=default_damping(10.0))
    start = start_points(p, 10.0, TD, 8, seed=0)[2]
    assert math.degrees(start.theta - TD) < -6.0 and math.degrees(start.theta_dot) < -30.0
    res = run_paper_procedure(p, 10.0, -0.6, TD, start=start)
    assert res.gait.ok, res.gait.reason
    ran = res.attempts
    first = [a for a in ran if a["startup_limits"] and not a["startup_stage"]]
    assert first and all(a["status"] != "ok" for a in first)
    assert all(sum(a["steps"]) <= 5 for a in first)  # each fell in its first steps
    assert ran[-1]["startup_stage"] and ran[-1]["status"] == "ok" and "+vpramp" in ran[-1]["variant"]
    assert res.gait.controller_variant in cd.VARIANTS and "+vpramp" in res.gait.controller_variant
    assert "start-up stage" in res.gait.procedure["structure"]
    assert abs(res.gait.apex.y - res.orbit.apex.y) < 1e-5


def test_start_touchdown_clears_the_ground_from_any_start():
    p = TSLIPParams(c=default_damping(5.0))
    a0, td0 = cd.start_state(p, 5.0, TD)
    assert cd.start_touchdown(p, 5.0, TD, a0) == td0  # the documented start keeps its angle
    low = a0._replace(y=a0.y - 0.05)
    td = cd.start_touchdown(p, 5.0, TD, low)
    assert low.y - p.r_hc * math.cos(TD) - p.l0 * math.sin(td) == pytest.approx(cd.START_CLEARANCE)
    with pytest.raises(ValueError, match="no leg clears the ground"):
        cd.start_touchdown(p, 5.0, TD, a0._replace(y=0.1))


def test_start_angle_is_table_i_s_line_at_table_i_morphology():
    p = TSLIPParams()
    for v in (4.0, 5.5, 7.0, 10.0):
        assert cd.equivalent_speed(v, p) == v
        assert cd.start_touchdown_angle(v, TD, p) == cd.start_touchdown_angle(v, TD)
    assert math.degrees(cd.start_touchdown_angle(4.0, 0.0)) == pytest.approx(78.0)
    assert math.degrees(cd.start_touchdown_angle(10.0, 0.0)) == pytest.approx(71.0)
    short = p.replace(l0=0.5, r_hc=0.05)  # half the leg sweeps twice the angle: read at twice the speed
    assert cd.equivalent_speed(4.0, short) == pytest.approx(8.0)
    assert cd.start_touchdown_angle(4.0, TD, short) == pytest.approx(cd.start_touchdown_angle(8.0, TD))
    long = p.replace(l0=1.3)  # a smaller sweep keeps the line's angle (the line is at the steep edge)
    assert cd.start_touchdown_angle(7.0, TD, long) == cd.start_touchdown_angle(7.0, TD)


@pytest.mark.parametrize(
    "speed,lean_deg,morphology",
    [
        (9.935, 8.86, {"m": 69.151, "J": 6.172, "k": 13264.268, "l0": 0.713, "r_hc": 0.099}),
        (7.999, 9.15, {"m": 93.575, "J": 4.676, "k": 18657.284, "l0": 0.826, "r_hc": 0.112}),
    ],
)
def test_start_angle_scaled_to_a_short_leg_completes_the_first_step(speed, lean_deg, morphology):
    """A short, soft leg at speed: with Table I's angle the first stance ends falling (no apex after take-off);
    read at the leg's equivalent speed the start is flatter and its first step reaches an apex."""
    from tslip_mj.analysis.orbit import ReturnMap
    from tslip_mj.core.status import Status

    p = TSLIPParams(**morphology).replace(c=default_damping(speed))
    th = -math.radians(lean_deg)

    def first_step(td: float) -> Status:
        y = p.l0 * math.sin(td) + p.r_hc * math.cos(th) + cd.START_CLEARANCE
        start = ApexState(y=y, x_dot=speed, theta=th, theta_dot=0.0)
        return ReturnMap(p, 0.2).step(start, td, -th).status

    scaled = cd.start_touchdown_angle(speed, th, p)
    assert scaled < cd.start_touchdown_angle(speed, th) - math.radians(2.5)
    assert first_step(cd.start_touchdown_angle(speed, th)) is Status.NO_APEX
    assert first_step(scaled) is Status.OK
    assert cd.start_state(p, speed, th)[1] == scaled


def test_start_points_fill_the_box_and_repeat_for_a_seed():
    p = TSLIPParams(c=default_damping(7.0))
    a0, _ = cd.start_state(p, 7.0, TD)
    box = StartBox()
    pts = start_points(p, 7.0, TD, 64, seed=3)
    assert pts == start_points(p, 7.0, TD, 64, seed=3) and pts != start_points(p, 7.0, TD, 64, seed=4)
    dy = [a.y - a0.y for a in pts]
    dv = [a.x_dot / 7.0 - 1.0 for a in pts]
    assert max(map(abs, dy)) <= box.y and max(dy) > 0.8 * box.y and min(dy) < -0.8 * box.y
    assert max(map(abs, dv)) <= box.speed_frac and max(dv) > 0.8 * box.speed_frac
    assert max(abs(math.degrees(a.theta - TD)) for a in pts) <= box.theta_deg
    assert max(abs(math.degrees(a.theta_dot)) for a in pts) <= box.theta_dot_deg_s


@pytest.mark.slow
def test_starts_across_the_box_reach_the_orbit():
    """Eight starts of the box at 5 m/s, VP 0.4 m above the CoM: every one reaches the orbit (apex height 1e-5 m,
    angles 1e-3 deg); the outcomes are reported per start with the variant that ran."""
    p = TSLIPParams(c=default_damping(5.0))
    basin = start_basin(p, 5.0, 0.4, TD, n=8, seed=0)
    bad = [o for o in basin["trials"] if not o["reached"]]
    assert basin["fraction"] == 1.0, bad
    assert basin["n"] == 8 and basin["ranges"] == StartBox().ranges() and basin["outcomes"] == {"reached": 8}
    for o in basin["trials"]:
        assert o["status"] == "ok" and o["steps"] > 0 and o["variant"] in cd.VARIANTS
        assert o["orbit_error"]["y_m"] < 1e-5
        ran = o["attempts"]  # every attempt it ran, the one that reached last
        assert ran[-1]["status"] == "ok" and ran[-1]["attempt"] == o["attempt"] and ran[-1]["steps"] == o["steps"]
        assert ran[-1]["reached"] and not any(a["reached"] for a in ran[:-1])
        assert ran[-1]["startup_limits"] and not ran[-1]["startup_stage"]  # the first pass carries these starts


@pytest.mark.parametrize("speed,r_vp,morphology", [(8.0, 0.2, {"k": 14000.0}), (9.0, -0.6, {"m": 100.0, "J": 4.0})])
def test_orbit_away_from_table_i_is_found_by_continuation(speed, r_vp, morphology):
    """The start interpolated for Table I does not complete a step at these morphologies; the orbit is
    continued from Table I and is a periodic orbit of the model itself."""
    p = TSLIPParams(**morphology).replace(c=default_damping(speed))
    g = solve_orbit(p, speed, r_vp, TD)
    assert g.ok and "continued from Table I" in g.reason, g.reason
    assert g.params == p and g.residual < ORBIT_TOL


def test_a_continuation_that_meets_the_foot_clearance_edge_says_so():
    """Off the grid at a small lean the gait family ends where the foot, set at its touch-down angle at the apex,
    reaches the ground: the continuation stalls there and says so (the foot's height at the last orbit)."""
    from tslip_mj.analysis.orbit import CLEARANCE_LIMIT, apex_clearance

    p = TSLIPParams(m=90.78, J=4.87, k=13959.14, l0=0.88, r_hc=0.1, c=default_damping(5.01))
    g = solve_orbit(p, 5.01, 0.4, -math.radians(4.1))
    assert not g.ok
    assert "the lean to s = " in g.reason and "mm above the ground at the apex" in g.reason, g.reason
    edge = solve_orbit(p, 5.01, 0.4, -math.radians(8.5))  # a lean the continuation passed: a gait near the edge
    assert edge.ok and 0.0 < apex_clearance(edge) < 10 * CLEARANCE_LIMIT


def test_controller_json_says_what_reached_the_gait(capsys):
    """`tslip run --method controller --json`: the structure that ran, what its design knew, the switch rule, each
    attempt in order and whether the first one reached the gait."""
    import json

    from tslip_mj.cli import main

    assert main(["run", "--speed", "5", "--r-vp", "0", "--method", "controller", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    proc = rec["procedure"]
    assert rec["status"] == "ok" and proc["variant"] == rec["controller_variant"]
    assert proc["structure"].startswith("phase 1 only") and proc["switch_rule"] in ("settle", "orbit")
    assert any("periodic orbit" in s for s in proc["design_inputs"])
    assert proc["attempts"][0]["index"] == 0 and proc["attempts"][0]["status"] == "ok"
    assert proc["first_attempt"] is True and proc["attempts_run"] == len(proc["attempts"]) == 1
    assert proc["start"]["x_dot_m_s"] == 5.0


def test_robust_starts_reports_the_start_basin(capsys, tmp_path):
    """`tslip robust --starts N --json --out DIR --rrd FILE`: the start basin's fraction with its count, each
    start's outcome, the box, the same JSON saved, and every start logged to Rerun."""
    import json

    from tslip_mj.cli import main

    rrd = tmp_path / "starts.rrd"
    args = ["robust", "--speed", "5", "--r-vp", "0", "--starts", "2", "--json", "--out", str(tmp_path / "o")]
    assert main([*args, "--rrd", str(rrd)]) == 0
    rec = json.loads(capsys.readouterr().out)
    b = rec["start_basin"]
    assert b["n"] == 2 and len(b["trials"]) == 2 and b["ranges"] == StartBox().ranges()
    assert sum(b["outcomes"].values()) == 2
    assert b["fraction"] == sum(t["reached"] for t in b["trials"]) / 2
    assert json.loads((tmp_path / "o" / "start_basin.json").read_text()) == rec
    assert rrd.stat().st_size > 0


@pytest.mark.parametrize("value", ["0", "-3", "many"])
def test_robust_starts_rejects_a_bad_count(value, capsys):
    from tslip_mj.cli import main

    with pytest.raises(SystemExit) as e:
        main(["robust", "--speed", "5", "--r-vp", "0", "--starts", value])
    assert e.value.code == 2 and "--starts" in capsys.readouterr().err


def test_both_continuation_paths_locate_the_clearance_edge():
    """A sampled morphology with the linear damper and a lean of 3.4 deg: no running orbit is found, and each
    path from Table I (all at once, and in legs) follows its family to within 1 mm of the edge where the foot
    touches the ground at the apex, and says so (a guess from the last orbit alone stalls short of it)."""
    p = TSLIPParams(m=67.201, J=3.779, k=14723.785, l0=1.067, r_hc=0.108, damping="linear", c=28.511)
    g = solve_orbit(p, 9.61, -0.4, -math.radians(3.387))
    assert not g.ok
    paths = g.reason.split("continued from Table I ")[1].split("; in legs: ")
    assert len(paths) == 2 and paths[0].startswith("all at once"), g.reason
    assert all("mm above the ground at the apex" in path for path in paths), g.reason
