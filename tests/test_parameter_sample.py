"""The designed controller at sampled conditions off the study grid: the sample, one condition's record and the
rates with their denominators."""

import math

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
