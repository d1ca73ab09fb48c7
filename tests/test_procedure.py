"""The designed two-phase controller: pure control logic, the linear design, and the nonlinear loop.

The physics tests use the default SimConfig (also the design model; orbit errors there are far below
the controller's tolerances), so they take seconds, not minutes.
"""

import math

import numpy as np
import pytest
from tslip_mj.controllers import ApexState, PIDGains, RaibertGains
from tslip_mj.controllers.protocol import StepReport
from tslip_mj.controllers.supervisor import ControlPhase
from tslip_mj.controllers.two_phase import Phase1Stage, TwoPhaseController, TwoPhaseParams

from tslip_mj.analysis import control_design as cd
from tslip_mj.analysis.damping import default_damping
from tslip_mj.analysis.decay import decay_check
from tslip_mj.analysis.design import design_phase2
from tslip_mj.analysis.floquet import closed_loop_matrix
from tslip_mj.analysis.orbit import solve_orbit
from tslip_mj.analysis.procedure import run_paper_procedure
from tslip_mj.core.params import SimConfig, TSLIPParams

TD = math.radians(-10.0)
FAST = SimConfig()  # the default timestep is the design timestep


def _params(**kw) -> TwoPhaseParams:
    base = dict(
        speed=5.0,
        r_vp=0.4,
        theta_des=TD,
        stages=(
            Phase1Stage(PIDGains(2400, 240), RaibertGains(-0.1, -0.2, 0.5), (1.0, 5.0, TD, 0.0, 1.1)),
            Phase1Stage(PIDGains(1200, 120), RaibertGains(-0.1, -0.3, 0.4), (1.01, 5.0, TD, 0.1, 1.12)),
        ),
        theta_vp1=-TD,
        k_vp=0.2,
        raibert2=RaibertGains(-0.05, -0.1, 0.0),
        k_w=0.05,
        theta_vp2=0.2,
        switch_tol=1e-3,
        switch_steps=2,
        settle_tol=1e-9,
        settle_steps=2,
    )
    base.update(kw)
    return TwoPhaseParams(**base)


def test_stages_switch_on_the_distance_to_their_orbit_then_hand_over():
    zero = RaibertGains(0.0, 0.0, 0.0)  # the touch-down angle stays where it is set
    p = _params(
        stages=(
            Phase1Stage(PIDGains(2400, 240), zero, (1.0, 5.0, TD, 0.0, 1.1)),
            Phase1Stage(PIDGains(1200, 120), zero, (1.01, 5.0, TD, 0.1, 1.12)),
        )
    )
    pc = TwoPhaseController(p, 1.1)
    pc.on_apex(ApexState(1.0, 5.0, TD, 0.0), None)
    assert pc.phase is ControlPhase.VP_PID and pc.stage == 0 and pc.pid == p.stages[0].pid
    far = ApexState(1.05, 5.0, TD, 0.0)
    pc.on_apex(far, StepReport(TD))
    assert pc.count == 0 and pc.switch_distance > 1e-3
    for _ in range(2):
        pc.on_apex(ApexState(1.0, 5.0, TD, 0.0), StepReport(TD))
    assert pc.stage == 1 and pc.phase is ControlPhase.VP_PID and pc.pid == p.stages[1].pid
    for _ in range(2):
        pc.raibert.theta_td = 1.12
        pc.on_apex(ApexState(1.01, 5.0, TD, 0.1), StepReport(TD))
    # hand-over: PID off, the VP angle set to theta_vp2
    assert pc.phase is ControlPhase.VP_ADAPT and pc.pid is None and pc.theta_vp == pytest.approx(0.2)


def test_adaptation_is_eq7_plus_the_pitch_rate_term():
    p = _params()
    pc = TwoPhaseController(p, 1.1)
    pc.on_apex(ApexState(1.0, 5.0, TD, 0.0), None)
    pc.start_adaptation()
    vp0 = pc.theta_vp
    pc.on_apex(ApexState(1.0, 5.0, TD, 0.3), StepReport(TD + 0.01))
    # sign(r_vp) = +1: theta_vp += k_vp*(mean - des) + k_w*(theta_dot_i - theta_dot_i-1)
    assert pc.theta_vp == pytest.approx(vp0 + 0.2 * 0.01 + 0.05 * 0.3)
    assert p.variant == "paper+dw+ladder" and _params(k_w=0.0).variant == "paper+ladder"
    one = (p.stages[0],)
    assert _params(stages=one).variant == "paper+dw" and _params(stages=one, k_w=0.0).variant == "paper"


def test_converged_keeps_adapting_and_reset_restores_the_start():
    p = _params(stages=(Phase1Stage(PIDGains(), RaibertGains(), None),), k_w=0.0)
    pc = TwoPhaseController(p, 1.1)
    pc.on_apex(ApexState(1.0, 5.0, TD, 0.0), None)
    pc.start_adaptation()
    for _ in range(3):
        pc.on_apex(ApexState(1.0, 5.0, TD, 0.0), StepReport(TD))
    assert pc.phase is ControlPhase.CONVERGED
    before = pc.theta_vp
    pc.on_apex(ApexState(1.0, 5.0, TD, 0.0), StepReport(TD + 0.02))  # the VP gait needs the adaptation to keep running
    assert pc.theta_vp == pytest.approx(before + 0.2 * 0.02)
    pc.reset()
    assert pc.phase is ControlPhase.VP_PID and pc.stage == 0 and pc.theta_vp == p.theta_vp1 and pc.theta_td == 1.1


def test_bad_settings_name_the_parameter():
    with pytest.raises(ValueError, match="stages"):
        _params(stages=())
    with pytest.raises(ValueError, match="switch_tol"):
        _params(switch_tol=0.0)


def test_start_is_a_stated_formula():
    p = TSLIPParams(c=default_damping(7.0))
    apex, td = cd.start_state(p, 7.0, TD)
    assert math.degrees(td) == pytest.approx(78.0 - 7.0 * 3.0 / 6.0 - 10.0)
    assert apex.x_dot == 7.0 and apex.theta == TD and apex.theta_dot == 0.0
    assert apex.y == pytest.approx(math.sin(td) + 0.1 * math.cos(TD) + cd.START_CLEARANCE)
    assert cd.phase1_vp_angle(0.4, TD) == -TD and cd.phase1_vp_angle(-0.4, TD) == 0.0


@pytest.fixture(scope="module")
def orbit_5_04():
    g = solve_orbit(TSLIPParams(c=default_damping(5.0)), 5.0, 0.4, TD, FAST, tol=1e-12)
    assert g.ok
    return g


def test_phase2_closed_loop_is_the_shipped_one_without_the_variant_term(orbit_5_04):
    g = orbit_5_04
    gains = cd.Phase2Gains(0.3, RaibertGains(-0.1, -0.2, 0.5))
    ctrl = g.controller.__class__(speed=5.0, r_vp=0.4, theta_des=TD, k_vp=0.3, raibert_adapt=gains.raibert)
    assert np.allclose(cd.phase2_closed_loop(g.jacobian, 0.4, gains), closed_loop_matrix(g.jacobian, ctrl))


def test_handover_angle_minimises_the_predicted_cost(orbit_5_04):
    g = orbit_5_04
    p = TSLIPParams(c=default_damping(5.0))
    p2 = design_phase2(g, p)
    z2 = np.array([g.apex.y, g.apex.x_dot, g.apex.theta, g.apex.theta_dot, g.theta_td, g.theta_vp])
    z1 = z2[:5] + np.array([2e-3, 0.0, math.radians(1.0), math.radians(5.0), math.radians(0.3)])
    c_opt, vp = cd.handover_cost(p2.P, z1, -TD, z2)
    for d in (-1e-3, 1e-3):
        assert cd.handover_cost(p2.P, z1, vp + d, z2, optimise_vp=False)[0] > c_opt


def test_floquet_decay_matches_the_nonlinear_loop(orbit_5_04):
    """Perturb the orbit, run the adaptation phase, fit the per-step decay: within 10 % of max |multiplier|."""
    p = TSLIPParams(c=default_damping(5.0))
    p2 = design_phase2(orbit_5_04, p)
    o = decay_check(p, orbit_5_04, p2.gains, FAST, eps=1e-2, n_steps=800)
    assert o["status"] == "ok"
    assert o["rho"] < 1.0 and o["rel_error"] < 0.10, (o["rho"], o["rate"])


@pytest.mark.slow
@pytest.mark.parametrize("speed,r_vp", [(4.0, 0.6), (5.0, -0.4), (6.0, 0.0), (10.0, 0.2)])
def test_controller_reaches_the_orbit(speed, r_vp):
    """VP above, below and at the CoM, low and high speed: the run from the documented start ends on the
    orbit of solve_orbit (apex height 1e-5 m, touch-down and VP angles 1e-3 deg)."""
    p = TSLIPParams(c=default_damping(speed))
    res = run_paper_procedure(p, speed, r_vp, TD, FAST)
    assert res.gait.ok, res.gait.reason
    e = res.orbit_error
    assert e["y_m"] < 1e-5 and e["theta_td_deg"] < 1e-3 and e["theta_vp_deg"] < 1e-3, e
    assert res.gait.controller_variant in cd.VARIANTS
    phases = [h["phase"] for h in res.gait.history]
    assert phases[0] == "vp_pid" and phases[-1] == "converged"
    if r_vp != 0.0:
        assert "vp_adapt" in phases


# a phase-1 orbit of the linear damper off the grid (6.6 m/s, r_VP +0.2, lean 13.3 deg, m 70 kg, J 3.59 kg m^2,
# k 19.3 kN/m, l0 1.236 m, r_HC 0.102 m, c 37.7 N s/m; PID 2400/240), as the design solved it: its apex state and
# touch-down angle, and the Jacobian of its return map
SLOW_PHASE1_Z = [1.4661041641537746, 6.6016, -0.2612237337420335, -0.06440064164748256, 1.1509331624839012, 0.0]
SLOW_PHASE1_J = [
    [0.6073207041712436, -0.1350129967825353, 0.05098415467585937, 0.01763146395550308, -3.461274829974492, 0.0],
    [0.45054864372673364, 1.185943925285926, -0.45721856967162466, -0.14805538963713616, 4.9548341114480365, 0.0],
    [
        -0.061880014751158896,
        -0.0011656148268812672,
        -0.2716692191762071,
        -0.06474728679595199,
        0.20354899166186158,
        0.0,
    ],
    [-0.06843091812647195, 0.0029387053207541314, -1.9237400659746773, -0.45771509549000217, 0.9343643721446138, 0.0],
    [-0.029220677683072793, -0.002518265984630119, 0.4821077855543532, 0.06662624219000435, -0.00600648322746089, 0.0],
    [
        0.0018868395021322953,
        0.0003108503508850863,
        -0.07690715912917791,
        -0.01802550461198725,
        0.011370653770761616,
        1.0000000000001328,
    ],
]


def test_phase1_gains_keep_the_loop_faster_than_the_cap_where_the_box_allows(monkeypatch) -> None:
    """The transient cost alone picks a barely excited 0.995 mode here (phase 1 then never settles); the design
    minimises it again within the cap, and only there."""
    from tslip_mj.controllers.pid import PIDGains

    from tslip_mj.analysis import control_design as cd
    from tslip_mj.core.params import TSLIPParams

    p = TSLIPParams(m=69.9941, J=3.5864, k=19263.7233, l0=1.2361, r_hc=0.1016, c=37.745712, damping="linear")
    orb = cd.Phase1Orbit(
        True,
        "",
        PIDGains(2400.0, 240.0, 0.0),
        0.2327588543752158,
        np.array(SLOW_PHASE1_Z),
        None,
        np.array(SLOW_PHASE1_J),
    )
    g, rho, rho_min = cd.choose_phase1_gains(orb, p)
    assert rho_min < 0.9 and rho <= cd.PHASE1_RHO_CAP + 1e-12
    monkeypatch.setattr(cd, "PHASE1_RHO_CAP", 1.0)  # the cost alone
    g_free, rho_free, _ = cd.choose_phase1_gains(orb, p)
    assert rho_free > 0.99 and abs(g_free.k_xdot0) < abs(g.k_xdot0)


def test_auto_keeps_eq7_when_the_pitch_rate_terms_search_ends_no_faster():
    """(5 m/s, r_VP -0.2): Eq. 7's gains contract by 0.988 per step, above RHO_ACCEPT, and the "paper+dw" search
    ended on k_vp = 0, a unit multiplier (the VP angle not adapted), although its box holds Eq. 7 at k_w = 0. The
    a-priori law is then Eq. 7; "paper+dw" stays the choice where its gains are faster."""
    c = default_damping(5.0)
    orbit = solve_orbit(TSLIPParams(c=c), 5.0, -0.2, TD)
    g_p = cd.Phase2Gains(0.05, RaibertGains(-0.1, -0.2, 0.0))
    g_d = cd.Phase2Gains(0.0, RaibertGains(-0.1, -0.2, 0.0), -0.5)
    slow_dw = {"paper": (g_p, 0.988, 0.92), "paper+dw": (g_d, 1.0, 1.0)}
    assert design_phase2(orbit, TSLIPParams(c=c), "auto", dict(slow_dw)).variant == "paper"
    fast_dw = {"paper": (g_p, 0.988, 0.92), "paper+dw": (g_d, 0.95, 0.9)}
    assert design_phase2(orbit, TSLIPParams(c=c), "auto", dict(fast_dw)).variant == "paper+dw"
    assert design_phase2(orbit, TSLIPParams(c=c), "paper+dw", dict(slow_dw)).variant == "paper+dw"  # asked for
