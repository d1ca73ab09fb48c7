"""The designed controller at sampled conditions off the study grid: the sample, one condition's record and the
rates with their denominators."""

import math

import numpy as np
import pytest

from tslip_mj.analysis import control_design as cd
from tslip_mj.analysis.parameter_sample import ParameterBox, rates, run_condition, sample_conditions
from tslip_mj.core.params import TSLIPParams


def test_sample_fills_the_box_and_repeats_for_a_seed():
    conds = sample_conditions(32, seed=0)
    assert [c.describe() for c in conds] == [c.describe() for c in sample_conditions(32, seed=0)]
    assert conds[0].describe() != sample_conditions(32, seed=1)[0].describe()
    base, box = TSLIPParams(), ParameterBox()
    for c in conds:
        for name in ("m", "J", "k", "l0", "r_hc"):
            assert abs(getattr(c.params, name) / getattr(base, name) - 1.0) <= box.morphology_frac + 1e-3
        assert box.speed[0] <= c.speed <= box.speed[1] and box.lean_deg[0] <= c.lean_deg <= box.lean_deg[1]
    assert {c.params.damping for c in conds} == set(box.dampings)


def test_a_sampled_condition_records_its_orbit_start_and_attempts():
    """A short stiff leg at 4.4 m/s with the VP at the CoM (sample seed 0, condition 20): the procedure reaches its
    orbit from the documented start, and the record says from which start, through which attempts, and how far the
    orbit's foot clears the ground at the apex."""
    cond = sample_conditions(32, seed=0)[20]
    rec = run_condition(cond)
    assert rec["has_orbit"] and rec["reached"] and rec["status"] == "ok", rec["reason"]
    assert rec["orbit"]["apex_clearance_mm"] > 0.0 and 40.0 < rec["orbit"]["theta_td_deg"] < 90.0
    td = cd.start_touchdown_angle(cond.speed, cond.theta_des, cond.params)
    assert rec["start"]["theta_td_deg"] == pytest.approx(math.degrees(td))
    assert rec["attempts"] and rec["attempts"][-1]["status"] == "ok" and rec["attempts"][-1]["pass"] == "limits"
    assert sum(rec["attempts"][-1]["steps"]) == rec["steps"] > 0
    assert all(a["status"] != "ok" for a in rec["attempts"][:-1])
    assert rec["orbit_error"]["y_m"] < 1e-5


def test_rates_count_over_the_conditions_that_have_an_orbit():
    outcomes = [
        {"has_orbit": True, "reached": True, "first_attempt": True},
        {"has_orbit": True, "reached": False, "first_attempt": False},
        {"has_orbit": False, "reached": False, "first_attempt": False},
    ]
    r = rates(outcomes)
    assert (r["conditions"], r["with_orbit"], r["reached"], r["first_attempt"]) == (3, 2, 1, 1)
    assert r["reached_fraction_of_orbits"] == 0.5
    assert math.isnan(rates([outcomes[2]])["reached_fraction_of_orbits"])


def test_rates_count_the_stabilisable_orbits_and_the_misses_reached_from_the_orbit():
    outcomes = [
        {"has_orbit": True, "stabilisable": True, "reached": True, "first_attempt": True},
        {"has_orbit": True, "stabilisable": False, "reached": False, "first_attempt": False},
        {
            "has_orbit": True,
            "stabilisable": True,
            "reached": False,
            "first_attempt": False,
            "from_orbit": {"reached": True},
        },
        {"has_orbit": False, "stabilisable": False, "reached": False, "first_attempt": False},
    ]
    r = rates(outcomes)
    assert (r["with_orbit"], r["stabilisable"], r["reached"]) == (3, 2, 1)
    assert r["reached_fraction_of_stabilisable"] == 0.5
    assert (r["missed_stabilisable"], r["missed_reached_from_orbit"]) == (1, 1)


def _phase2(rho: float, rho_paper_min: float):
    from tslip_mj.analysis.design import Phase2Design

    g = cd.Phase2Gains(0.0, cd._Gains(0.0, 0.0, 0.0))
    return Phase2Design("paper+dw", g, rho, 2.3, rho_paper_min, rho, np.ones(6))


def test_an_adaptation_loop_no_gains_make_stable_is_named_with_each_laws_radius():
    from tslip_mj.analysis.design import UNSTABLE, unstable_adaptation

    unstable = {"paper+dw": (None, 0.99999, 0.99999)}
    why = unstable_adaptation(_phase2(0.99999, 2.2963), unstable, 0.2)
    assert why.startswith(UNSTABLE) and "2.2963 with Eq. 7" in why and "1.0000 with Eq. 7 + k_w" in why
    assert unstable_adaptation(_phase2(0.99999, 2.2963), unstable, 0.0) == ""  # at the CoM no adaptation runs
    assert unstable_adaptation(_phase2(0.95, 2.2963), {}, 0.2) == ""  # the a-priori law's gains are stable
    assert unstable_adaptation(_phase2(0.9995, 0.98), {"paper+dw": (None, 0.9995, 0.9995)}, 0.2) == ""  # Eq. 7's


@pytest.mark.slow
def test_a_sampled_orbit_whose_pitch_the_adaptation_cannot_hold_ends_the_design():
    """The linear damper at 6.6 m/s, r_VP +0.2, a 13.3 deg lean (sample seed 0, condition 1): the orbit exists (an
    apex 1.73 m high) but its pitch return map has a multiplier near 9.5, and no gains of the box make the adaptation
    loop stable. The design says so and no attempt runs (before, eight attempts fell after the hand-over)."""
    from tslip_mj.analysis.design import UNSTABLE, design_controller

    c = sample_conditions(32, seed=0)[1]
    d = design_controller(c.params, c.speed, c.r_vp, c.theta_des)
    assert d.orbit.ok and d.failure.startswith(UNSTABLE) and "in the adaptation phase" in d.failure
    assert max(abs(np.linalg.eigvals(d.design_orbit.jacobian[:4, :4]))) > 5.0
    assert not d.plan


def test_a_sampled_orbit_no_pid_rung_holds_is_recorded_as_not_stabilisable():
    """The linear damper at 5.3 m/s, VP at the CoM, a 14.8 deg lean (sample seed 0, condition 13): an orbit with a
    1.29 m apex exists, but at the PID rung the design searches the smallest spectral radius of phase 1's loop is
    about 1.6. The record counts it apart from the controller's misses and runs nothing more."""
    from tslip_mj.analysis.design import UNSTABLE

    rec = run_condition(sample_conditions(32, seed=0)[13])
    assert rec["has_orbit"] and not rec["reached"] and not rec["stabilisable"]
    assert rec["unstable_reason"].startswith(UNSTABLE) and "in phase 1" in rec["unstable_reason"]
    radius = float(rec["unstable_reason"].split("smallest radius ")[1].split(" ")[0])
    assert radius > 1.0
    assert rec["from_orbit"] is None and rates([rec])["stabilisable"] == 0


@pytest.mark.slow
def test_a_miss_next_to_the_clearance_edge_is_rerun_from_its_orbit_and_reached_there():
    """4.0 m/s, r_VP -0.2 (sample seed 0, condition 9): the orbit's foot clears the ground by 0.48 mm at the apex.
    From the documented start (1 cm of clearance) every attempt loses its apex in phase 1; the record then runs the
    same design from the orbit's own apex and touch-down angle, and there it reaches the orbit."""
    rec = run_condition(sample_conditions(32, seed=0)[9])
    assert rec["has_orbit"] and rec["stabilisable"] and not rec["reached"]
    assert 0.0 < rec["orbit"]["apex_clearance_mm"] < 1.0
    assert rec["from_orbit"]["reached"] and rec["from_orbit"]["status"] == "ok" and rec["from_orbit"]["steps"] > 0
    r = rates([rec])
    assert (r["stabilisable"], r["reached"], r["missed_stabilisable"], r["missed_reached_from_orbit"]) == (1, 0, 1, 1)
