"""The per-step metrics on a hand-made step whose answers are known in closed form (docs/conventions.md)."""

import math

import numpy as np
import pytest
from tslip_mj.controllers import ApexState, VirtualPoint
from tslip_mj.controllers.hip_laws import VPLaw
from tslip_mj.controllers.pid import PIDGains

from tslip_mj.analysis.gait import initial_guess
from tslip_mj.analysis.metrics import MANY_KEYS, step_metrics, step_metrics_many
from tslip_mj.analysis.quadrature import SampleQuadrature, parts_of_grids
from tslip_mj.core.params import TSLIPParams
from tslip_mj.core.series import SERIES_FIELDS
from tslip_mj.core.sim import Simulation, StepResult
from tslip_mj.core.status import Status

T, T_TD, T_TO = 0.3, 0.1, 0.25  # s: step (apex to apex), touch-down, take-off


T_TURN = 0.175  # s: compression turns into extension (the damper force and the leg rate jump there)
K, L0 = TSLIPParams().k, TSLIPParams().l0


def synthetic_step() -> StepResult:
    """A leg that compresses at 1 m/s and extends at 1 m/s (spring k(l0 - l), a 20 N damper only while
    compressing), a constant hip torque and a sinusoidal pitch whose extrema fall between the samples of the
    2.2 ms grid, with two samples at each jump (one per side), as the recorder gives at touch-down and take-off."""
    grid = np.linspace(0.0, T, 138)
    jumps = (T_TD, T_TURN, T_TO)
    t = np.sort(np.concatenate([grid[~np.isin(grid, jumps)], np.repeat(jumps, 2)]))
    first = np.concatenate([[True], np.diff(t) > 0.0])  # the first sample of a doubled instant: the left side
    after = lambda x: (t > x) | ((t == x) & ~first)  # noqa: E731  (right of x, and x's right-side sample)
    st = after(T_TD) & ~after(T_TO)
    s = {k: np.zeros_like(t) for k in SERIES_FIELDS}
    s["t"] = t
    s["stance"] = st.astype(float)
    w = 2 * np.pi / T
    s["theta"] = -0.17 - 0.02 * np.cos(w * (t - 0.16))  # min (max forward flexion) at t = 0.16 s, max at 0.01 s
    s["omega"] = 0.02 * w * np.sin(w * (t - 0.16))
    extending = after(T_TURN)
    s["ldot"] = np.where(extending, 1.0, -1.0) * st  # compression then extension, symmetric about 0.175 s
    s["l"] = np.where(st, L0 - np.where(extending, T_TO - t, t - T_TD), L0)  # 7.5 cm at the turn
    s["f_spring"] = K * (L0 - s["l"])
    s["f_damper"] = np.where(extending, 0.0, 20.0) * st  # the damper only brakes the compression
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
    assert m["excursion_deg"] == pytest.approx(math.degrees(0.04), rel=1e-7)  # located between the samples
    assert math.degrees(th.max() - th.min()) < math.degrees(0.04) * (1 - 1e-6)  # the samples miss it
    assert m["trunk_mean_deg"] == pytest.approx(math.degrees(-0.17))
    i0, i1 = np.flatnonzero(synthetic_step().series["stance"] > 0)[[0, -1]]
    assert m["stance_omega_mean_deg_s"] == pytest.approx(math.degrees((th[i1] - th[i0]) / 0.15))
    assert m["max_flexion_phase_pct"] == pytest.approx((0.16 - 0.1) / 0.6 * 100.0, abs=1e-5)


def test_work_metrics(m):
    # hip: tau 10 N m at 1 rad/s over 0.15 s; leg: the spring stores k/2 (7.5 cm)^2 compressing and returns it
    # extending, the 20 N damper brakes the 7.5 cm compression
    spring = 0.5 * K * 0.075**2
    assert m["hip_work_net"] == pytest.approx(1.5, rel=1e-12) and m["hip_work_neg"] == 0.0
    assert m["leg_work_neg"] == pytest.approx(-spring - 20.0 * 0.075, rel=1e-12)
    assert m["leg_work_pos"] == pytest.approx(spring, rel=1e-12)
    assert m["leg_work_net"] == pytest.approx(-20.0 * 0.075, rel=1e-9)
    assert m["damper_work"] == pytest.approx(-20.0 * 0.075, rel=1e-12)


def test_peak_metrics(m):
    assert m["peak_hip_torque"] == pytest.approx(10.0, rel=1e-12)
    assert m["peak_leg_force"] == pytest.approx(K * 0.075 + 20.0, rel=1e-12)  # the compressing side of the turn
    assert m["spring_force_peak"] == pytest.approx(K * 0.075, rel=1e-12)
    assert m["damper_force_peak"] == pytest.approx(20.0, rel=1e-12)
    assert m["max_compression"] == pytest.approx(0.075, rel=1e-12)
    assert m["max_ldot"] == pytest.approx(1.0, rel=1e-12)


def recorded_steps() -> list[StepResult]:
    """Recorded MuJoCo steps: the VP below, above and at the CoM, with and without the PID."""
    out = []
    for speed, r_vp, pid in ((5.0, -0.2, None), (7.0, 0.4, PIDGains(600.0, 60.0)), (4.0, 0.0, PIDGains(2400.0, 240.0))):
        sim = Simulation(TSLIPParams(c=900.0))
        apex, theta_td = initial_guess(speed, -0.17)
        sim.reset(apex, theta_td)
        for _ in range(2):
            res = sim.run_step(theta_td, VPLaw(VirtualPoint(r_vp, 0.02), pid, -0.17), record=True)
            if not res.ok:
                break
            out.append(res)
    assert len(out) >= 4
    return out


def test_metrics_of_many_steps_have_the_bits_of_each_step() -> None:
    """step_metrics_many (one quadrature pass over all steps) equals step_metrics of each, bit for bit."""
    steps = [synthetic_step(), *recorded_steps()]
    flipped = synthetic_step()
    flipped.series["tau_vp"] = flipped.series["tau_vp"] * np.cos(40.0 * flipped.series["t"])  # roots in stance
    steps.append(flipped)
    many = step_metrics_many(steps)
    for step, m in zip(steps, many, strict=True):
        assert m == step_metrics(step, TSLIPParams(), keys=MANY_KEYS)
    assert many[-1]["hip_work_pos"] > 0.0 and many[-1]["hip_work_neg"] < 0.0  # both signs: roots were found
    hip = ("hip_work_pos", "hip_work_net")
    assert step_metrics_many(steps[:2], hip) == [step_metrics(s, TSLIPParams(), keys=hip) for s in steps[:2]]
    with pytest.raises(ValueError, match="step_metrics_many gives duty_factor, .*; not excursion_deg"):
        step_metrics_many(steps, ("excursion_deg",))


def test_parts_of_many_grids_have_the_bits_of_each_grid() -> None:
    rng = np.random.default_rng(0)
    ts, ps = [], []
    for n in (2, 3, 5, 40, 200):
        t = np.sort(rng.uniform(0.0, 1.0, n))
        t = np.sort(np.concatenate([t, t[n // 2 : n // 2 + 1]]))  # a repeated instant splits the grid
        ts.append(t)
        ps.append(np.sin(25.0 * t + rng.uniform()) + 0.1 * rng.standard_normal(t.size))
    ts.append(np.array([0.5]))  # one sample: no interval
    ps.append(np.array([1.0]))
    got = parts_of_grids(ts, ps)
    for t, p, row in zip(ts, ps, got, strict=True):
        assert tuple(row) == SampleQuadrature(t).parts(p)
