"""The native hybrid machine against the Python machine (the readable reference): bit for bit.

Each pair of simulations runs the same law natively (the native callbacks); one steps with the Python machine
(`SimConfig(native_machine=False)`), the other with the compiled one. Compared: the step results, every recorded
series, the events, and the whole mjSTATE_INTEGRATION vector afterwards (qpos, qvel, time, mocap, eq_active,
userdata with the callbacks' call counters), plus the Simulation's own machine state.
"""

from __future__ import annotations

import gc
import math

import mujoco
import numpy as np
import pytest
from tslip_mj.controllers.pid import PIDGains, PIDState
from tslip_mj.controllers.virtual_point import VirtualPoint

from tslip_mj import initial_guess
from tslip_mj.bench.fidelity import CONDITIONS, THETA_DES
from tslip_mj.core import capi, native
from tslip_mj.core.params import SimConfig, TSLIPParams
from tslip_mj.core.sim import Simulation, run_steps
from tslip_mj.core.status import Status
from tslip_mj.core.terrain import Terrain

APEX, THETA_TD = initial_guess(5.0, THETA_DES)

pytestmark = pytest.mark.skipif(native.unavailable_reason() is not None, reason="numba cfunc unavailable here")


@pytest.fixture(autouse=True)
def _collect():
    gc.collect()
    yield
    gc.collect()


def pair(params: TSLIPParams, config: SimConfig | None = None) -> tuple[Simulation, Simulation]:
    cfg = config or SimConfig()
    py, nat = Simulation(params, cfg.replace(native_machine=False)), Simulation(params, cfg)
    assert py._machine is None and nat._machine is not None
    return py, nat


def same(ra, rb, sa: Simulation, sb: Simulation) -> None:
    assert (ra.status, ra.reason) == (rb.status, rb.reason)
    assert ra.end == rb.end
    a = np.array([ra.t_td, ra.t_to, ra.t_end, ra.td_foot_x, ra.mean_theta])
    b = np.array([rb.t_td, rb.t_to, rb.t_end, rb.td_foot_x, rb.mean_theta])
    np.testing.assert_array_equal(b, a)  # NaN equals NaN here
    assert ra.events == rb.events and ra.event_rows == rb.event_rows
    assert (ra.series is None) == (rb.series is None)
    if ra.series is not None:
        assert ra.series.keys() == rb.series.keys()
        for k in ra.series:
            np.testing.assert_array_equal(rb.series[k], ra.series[k], err_msg=k)
    same_state(sa, sb)


def same_state(sa: Simulation, sb: Simulation) -> None:
    sig = mujoco.mjtState.mjSTATE_INTEGRATION
    a = np.empty(mujoco.mj_stateSize(sa.model, sig))
    b = np.empty_like(a)
    mujoco.mj_getState(sa.model, sa.data, a, sig)
    mujoco.mj_getState(sb.model, sb.data, b, sig)
    np.testing.assert_array_equal(b, a)
    assert (sa.time, sa._theta_integral, sa._psi_flight, sa.phase, sa._g_start) == (
        sb.time,
        sb._theta_integral,
        sb._psi_flight,
        sb.phase,
        sb._g_start,
    )
    assert sa.model.opt.disableflags == sb.model.opt.disableflags and sa.model.opt.timestep == sb.model.opt.timestep


def test_struct_offsets_match_the_bindings_in_stance() -> None:
    sim = Simulation(TSLIPParams(c=849.0))
    sim.reset(APEX, THETA_TD)
    sim.tmodel.pin_foot(sim.data)
    mujoco.mj_forward(sim.model, sim.data)  # constraint rows exist: the efc pointers are checked too
    assert sim.data.nefc == 3
    capi.check_offsets(capi.offsets(), sim.model, sim.data)


@pytest.mark.parametrize("record", [False, True])
@pytest.mark.parametrize("name", list(CONDITIONS))
def test_fidelity_conditions(name: str, record: bool) -> None:
    p, apex, theta_td, vp, pid = CONDITIONS[name]
    sa, sb = pair(p)
    for s in (sa, sb):
        s.reset(apex, theta_td)
    ra = sa.run_step(theta_td, vp, pid, THETA_DES, record=record)
    rb = sb.run_step(theta_td, vp, pid, THETA_DES, record=record)
    assert ra.ok
    same(ra, rb, sa, sb)


CASES = {
    "bilinear, VP below": (TSLIPParams(c=849.0), VirtualPoint(-0.2, 0.0), None, None),
    "linear, VP above, PID with integral": (
        TSLIPParams(c=45.0, damping="linear"),
        VirtualPoint(0.3, 0.05),
        PIDGains(kp=600.0, kd=60.0, ki=50.0),
        None,
    ),
    "torque saturated": (TSLIPParams(c=849.0), VirtualPoint(-0.5, 0.2), PIDGains(), SimConfig(tau_max=40.0)),
    "fine timestep": (TSLIPParams(c=849.0), VirtualPoint(-0.2, 0.0), None, SimConfig.fine()),
}


@pytest.mark.parametrize("case", list(CASES))
def test_chained_steps_carry_the_pid_integral(case: str) -> None:
    params, vp, pid, config = CASES[case]
    sa, sb = pair(params, config)
    for s in (sa, sb):
        s.reset(APEX, THETA_TD)
    pa, pb = (PIDState(), PIDState()) if pid is not None else (None, None)
    for i in range(5):
        ra = sa.run_step(THETA_TD, vp, pid, THETA_DES, record=(i % 2 == 0), pid_state=pa)
        rb = sb.run_step(THETA_TD, vp, pid, THETA_DES, record=(i % 2 == 0), pid_state=pb)
        same(ra, rb, sa, sb)
        if pid is not None:
            assert pa.integral == pb.integral
        if not ra.ok:
            break


@pytest.mark.parametrize(
    ("apex", "vp", "terrain", "status", "reason"),
    [
        (APEX._replace(y=0.8), VirtualPoint(-0.2), None, Status.FELL, "foot below ground at apex"),
        (APEX._replace(theta_dot=6.0), VirtualPoint(1.5, 1.0), None, Status.FELL, "trunk pitched"),
        (APEX, VirtualPoint(-0.2), Terrain.step(0.55, 0.05), Status.FELL, "met the face of a step"),
        (APEX, VirtualPoint(-0.2), Terrain.step(0.3, -0.03), Status.OK, ""),
        (APEX, VirtualPoint(-0.2), Terrain.step(0.3, 0.02), Status.OK, ""),
    ],
)
def test_failures_and_terrain(apex, vp, terrain, status, reason) -> None:
    sa, sb = pair(TSLIPParams(c=849.0))
    for s in (sa, sb):
        s.reset(apex, THETA_TD)
        if terrain is not None:
            s.set_terrain(terrain)
    ra = sa.run_step(THETA_TD, vp, record=True)
    rb = sb.run_step(THETA_TD, vp, record=True)
    same(ra, rb, sa, sb)
    assert ra.status is status and reason in ra.reason


def test_a_touchdown_with_the_leg_lengthening() -> None:
    sa, sb = pair(TSLIPParams(c=849.0))
    for s in (sa, sb):
        s.reset(APEX._replace(y=0.97, x_dot=-3.0, theta=0.0), math.radians(60.0))
    ra, rb = (s.run_step(math.radians(60.0), VirtualPoint(0.0), record=True) for s in (sa, sb))
    same(ra, rb, sa, sb)
    assert "leg lengthening" in ra.reason


def test_advance_and_advance_for_in_pieces() -> None:
    """Env-style stepping: single physics steps, shortened steps and control periods, events between."""
    sa, sb = pair(TSLIPParams(c=849.0))
    for s in (sa, sb):
        s.reset(APEX, THETA_TD)
        s.set_hip_law(VirtualPoint(-0.2))
    events = {id(sa): [], id(sb): []}
    pieces = [1, 0.3, 2.5, 7, 0.0007, 3]
    for k in range(20000):
        if len(events[id(sa)]) >= 8:
            break
        piece = pieces[k % len(pieces)]
        for s in (sa, sb):
            if k % 3 == 0:
                h, ev = s.advance()
            elif k % 3 == 1:
                h, ev = s.advance(piece * s.config.timestep)
            else:
                h, ev = s.advance_for(piece * s.config.timestep)
            if ev is not None:
                events[id(s)].append((s.time, ev))
            if ev == "apex":
                s.set_touchdown_angle(THETA_TD)
        same_state(sa, sb)
    assert events[id(sa)] == events[id(sb)] and len(events[id(sa)]) >= 6


def test_a_control_period_with_events_lasts_exactly_its_duration() -> None:
    sim = Simulation(TSLIPParams(c=849.0))
    sim.reset(APEX, THETA_TD)
    sim.set_hip_law(VirtualPoint(-0.2))
    period = 2e-3
    for _ in range(400):
        t0, left = sim.time, period
        while left > 1e-12:
            h, ev = sim.advance_for(left)
            left -= h
            if ev == "apex":
                sim.set_touchdown_angle(THETA_TD)
            assert ev not in ("fail", "no_apex")
        assert sim.time - t0 == pytest.approx(period, abs=1e-15)


def test_batches_equal_one_simulation_after_the_other() -> None:
    p = TSLIPParams(c=849.0)
    rng = np.random.default_rng(1)
    n = 6
    vps = [VirtualPoint(-0.2, float(rng.uniform(-0.05, 0.05))) for _ in range(n)]
    tds = [THETA_TD + float(rng.uniform(-0.02, 0.02)) for _ in range(n)]
    alone = [Simulation(p) for _ in range(n)]
    together = [Simulation(p) for _ in range(n)]
    together[2].set_terrain(Terrain.step(0.3, -0.02))
    alone[2].set_terrain(Terrain.step(0.3, -0.02))
    for s, td in zip(alone + together, tds + tds, strict=True):
        s.reset(APEX, td)
    for _ in range(3):
        ra = [s.run_step(td, vp) for s, td, vp in zip(alone, tds, vps, strict=True)]
        rb = run_steps(together, tds, vps)
        for a, b, sa, sb in zip(ra, rb, alone, together, strict=True):
            same(a, b, sa, sb)
