"""The biped's walking controller: a per-step linear law on the touch-down angle and the VP angle, designed from
the walking orbit's return map, brings the biped from the neutral walking gait (VP at the CoM) onto the condition's
undamped walking orbit; Eq. 7 holds that orbit only neutrally."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from tslip_mj.controllers.protocol import StepController
from tslip_mj.controllers.state import ApexState
from tslip_mj.controllers.walking import WalkingController, WalkingLawParams, walking_command

from tslip_mj.analysis.walking_design import eq7_neutral_radius, run_walking_controller, walking_orbits
from tslip_mj.cli import main
from tslip_mj.core.params import TSLIPParams

ATTACK = math.radians(69.0)
UNDAMPED = TSLIPParams(c=0.0)


@pytest.fixture(scope="module")
def above(tmp_path_factory) -> dict:
    """`tslip run --model biped --gait walk --method controller --json` at 1.0 m/s, VP 0.4 m above the CoM."""
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main("run --model biped --gait walk --speed 1.0 --r-vp 0.4 --method controller --json".split())
    return {"code": code, "rec": json.loads(buf.getvalue())}


def test_the_walking_law_brings_the_neutral_gait_onto_the_walking_orbit(above) -> None:
    assert above["code"] == 0
    rec = above["rec"]
    assert rec["status"] == "ok" and rec["method"] == "controller" and rec["gait"] == "walk"
    proc = rec["procedure"]
    assert proc["variant"] == "walk-lqr" == rec["controller_variant"]
    assert proc["first_attempt"] and proc["attempts_run"] == 1
    d = proc["distance_to_orbit"]
    assert d["state_max"] < 1e-4  # the section state of the design's orbit (m, m/s, rad, rad/s)
    assert d["theta_td_deg"] < 1e-3 and d["theta_vp_deg"] < 1e-2
    assert abs(rec["theta_td_deg"] - 69.0) < 1e-3  # the angle of attack of the walking study
    assert rec["stable"] and rec["floquet_abs_max"] < 0.9
    start = proc["start"]  # the neutral walking gait: VP at the CoM, the trunk upright and at rest
    assert start["theta_deg"] == pytest.approx(0.0, abs=1e-5) and start["theta_dot_deg_s"] == 0.0
    assert rec["apex"]["theta_dot_deg_s"] > 10.0  # the reached gait pitches: it is not the start
    assert rec["controller_steps"] > 10
    m = rec["metrics"]
    assert m["duty_factor"] > 0.5 and m["double_support_time"] > 0.05 and m["grf_y_peaks"] == 2
    assert abs(m["hip_work_net"]) < 1e-3 * m["hip_work_pos"]  # undamped: no net work over a periodic step


def test_the_walking_law_reaches_the_orbit_with_the_vp_below_the_com() -> None:
    g = run_walking_controller(UNDAMPED, 1.1, -0.2, 0.0, ATTACK)
    assert g.ok, g.reason
    d = g.procedure["distance_to_orbit"]
    assert d["state_max"] < 1e-4 and d["theta_td_deg"] < 1e-3
    assert g.floquet_abs_max < 0.9
    end = g.step.end  # the recorded step repeats its start: a periodic gait
    assert abs(end.y - g.apex.y) < 1e-5 and abs(end.theta - g.apex.theta) < 1e-5
    assert abs(end.x_dot - g.apex.x_dot) < 1e-4
    assert g.metrics["single_stance_omega_mean_deg_s"] < 0.0  # claim (a): a VP below pitches forward


def test_eq7_holds_an_undamped_walking_orbit_only_neutrally() -> None:
    """With Eq. 7 on the VP angle the closed loop keeps a multiplier of 1 whatever the touch-down law: the reason
    the walking controller feeds the VP angle back instead; its own law contracts."""
    orbit = walking_orbits(UNDAMPED, 1.0, 0.2, 0.0, ATTACK, None)[-1]
    assert orbit.ok, orbit.reason
    assert eq7_neutral_radius(orbit.jacobian, 0.2) == pytest.approx(1.0, abs=1e-4)
    from tslip_mj.analysis.walking_design import walking_gain

    _, mult = walking_gain(orbit.jacobian, 0.2)
    assert np.max(np.abs(mult)) < 0.9


def law(**kw) -> WalkingLawParams:
    base = dict(
        speed=1.0,
        r_vp=0.2,
        state_ref=(1.07, 1.0, 0.0, 0.3, 0.0),
        theta_td_ref=ATTACK,
        theta_vp_ref=0.0,
        gain=((1.0, 0.1, 0.0, 0.0, 0.2), (0.0, 0.0, 0.5, 0.05, 0.0)),
    )
    return WalkingLawParams(**(base | kw))


def test_the_walking_controller_is_a_pure_step_controller_with_stages() -> None:
    a, b = law(r_vp=0.1), law(r_vp=0.2, settle_tol=1e-9)
    ctrl = WalkingController((a, b), stage_tol=1e-3)
    assert isinstance(ctrl, StepController)
    on = ApexState(1.07, 1.0, 0.0, 0.3, 0.0, 0.0)
    off = ApexState(1.08, 1.0, 0.0, 0.3, 0.0, 0.0)
    first = cmd = ctrl.on_apex(off, None)
    assert cmd.theta_td == pytest.approx(ATTACK - 0.01) and cmd.law.vp.r_vp == 0.1
    for _ in range(4):  # a change, then three settled steps at the first stage's orbit: the next law takes over
        cmd = ctrl.on_apex(on, None)
    assert ctrl.stage == 1 and cmd.law.vp.r_vp == 0.2 and not ctrl.done
    for _ in range(3):  # the new stage's first step has no step before it to compare with
        ctrl.on_apex(on, None)
    assert not ctrl.done
    ctrl.on_apex(on, None)
    assert ctrl.done
    ctrl.reset()
    assert (ctrl.stage, ctrl.done) == (0, False)
    assert ctrl.on_apex(off, None) == first  # reset restores the start: the same decision from the same state


def test_the_touch_down_angle_of_the_walking_law_is_clipped_to_its_range() -> None:
    td, _ = walking_command(law(), (2.07, 1.0, 0.0, 0.3, 0.0))  # a metre off: the law asks for -1 rad
    assert td == pytest.approx(math.radians(30.0))


@pytest.mark.parametrize(
    "kw, words",
    [
        ({"gain": ((1.0, 0.0),)}, "gain must be 2 rows of 5"),
        ({"state_ref": (1.0, 1.0)}, "state_ref has 2 entries"),
        ({"theta_td_ref": math.radians(95.0)}, "theta_td_ref"),
        ({"settle_tol": 0.0}, "settle_tol"),
        ({"r_vp": 5.0}, "r_vp"),
    ],
)
def test_a_bad_walking_law_is_refused_with_its_name(kw, words) -> None:
    with pytest.raises(ValueError, match=words):
        law(**kw)
    with pytest.raises(ValueError, match="stage_tol"):
        WalkingController(law(), stage_tol=2.0)
