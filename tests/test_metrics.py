"""The per-step metrics on a hand-made step whose answers are known in closed form (docs/conventions.md)."""

import math

import numpy as np
import pytest
from tslip_mj.controllers import ApexState, VirtualPoint

from tslip_mj.analysis.metrics import step_metrics
from tslip_mj.core.params import TSLIPParams
from tslip_mj.core.series import SERIES_FIELDS
from tslip_mj.core.sim import StepResult
from tslip_mj.core.status import Status

T, T_TD, T_TO = 0.3, 0.1, 0.25  # s: step (apex to apex), touch-down, take-off


T_TURN = 0.175  # s: compression turns into extension (the damper force and the leg rate jump there)


def synthetic_step() -> StepResult:
    """Powers that are piecewise constant, with two samples at each jump (one per side), as the recorder
    gives at touch-down and take-off."""
    grid = np.linspace(0.0, T, 3001)
    jumps = (T_TD, T_TURN, T_TO)
    t = np.sort(np.concatenate([grid[~np.isin(grid, jumps)], np.repeat(jumps, 2)]))
    first = np.concatenate([[True], np.diff(t) > 0.0])  # the first sample of a doubled instant: the left side
    after = lambda x: (t > x) | ((t == x) & ~first)  # noqa: E731  (right of x, and x's right-side sample)
    st = after(T_TD) & ~after(T_TO)
    s = {k: np.zeros_like(t) for k in SERIES_FIELDS}
    s["t"] = t
    s["stance"] = st.astype(float)
    s["theta"] = -0.17 - 0.02 * np.cos(2 * np.pi * (t - 0.16) / T)  # min (max forward flexion) at t = 0.16 s
    s["l"] = np.where(st, 0.95, 1.0)
    s["ldot"] = np.where(after(T_TURN), 1.0, -1.0) * st  # compression then extension, symmetric about 0.175 s
    s["f_spring"] = 100.0 * st
    s["f_damper"] = np.where(after(T_TURN), 0.0, 20.0) * st  # the damper only brakes the compression
    s["tau_vp"] = 10.0 * st
    s["psi_dot"] = s["omega"] + 1.0  # hip joint rate 1 rad/s
    s["y"] = np.full_like(t, 1.0)
    s["foot_y"] = np.zeros_like(t)
    step = StepResult(Status.OK, "", ApexState(1.0, 5.0, -0.17, 0.0), ApexState(1.0, 5.0, -0.17, 0.0),
                      math.radians(68.0), VirtualPoint(-0.2))  # fmt: skip
    step.t_td, step.t_to, step.t_end, step.mean_theta = T_TD, T_TO, T, -0.17
    step.series = s
    return step


@pytest.fixture(scope="module")
def m():
    return step_metrics(synthetic_step(), TSLIPParams())


def test_timing_metrics(m):
    assert m["contact_time"] == pytest.approx(0.15)
    assert m["step_time"] == pytest.approx(0.3)
    assert m["duty_factor"] == pytest.approx(0.15 / 0.6)  # per stride of two steps


def test_trunk_metrics(m):
    th = synthetic_step().series["theta"]
    assert m["excursion_deg"] == pytest.approx(math.degrees(th.max() - th.min()))
    assert m["excursion_deg"] == pytest.approx(math.degrees(0.04), rel=1e-6)
    assert m["trunk_mean_deg"] == pytest.approx(math.degrees(-0.17))
    i0, i1 = np.flatnonzero(synthetic_step().series["stance"] > 0)[[0, -1]]
    assert m["stance_omega_mean_deg_s"] == pytest.approx(math.degrees((th[i1] - th[i0]) / 0.15))
    assert m["max_flexion_phase_pct"] == pytest.approx((0.16 - 0.1) / 0.6 * 100.0, abs=0.01)


def test_work_metrics(m):
    # hip: tau 10 N m at 1 rad/s over 0.15 s; leg: (100 + 20) N compressing 0.075 s, 100 N extending 0.075 s
    assert m["hip_work_net"] == pytest.approx(1.5, rel=1e-3) and m["hip_work_neg"] == 0.0
    assert m["leg_work_neg"] == pytest.approx(-120.0 * 0.075, rel=1e-2)
    assert m["leg_work_pos"] == pytest.approx(100.0 * 0.075, rel=1e-2)
    assert m["damper_work"] == pytest.approx(-20.0 * 0.075, rel=1e-2)
    assert m["peak_hip_torque"] == 10.0 and m["peak_leg_force"] == 120.0
    assert m["max_compression"] == pytest.approx(0.05) and m["max_ldot"] == 1.0
