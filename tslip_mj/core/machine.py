"""The native hybrid machine of one `Simulation` (kernels in `tslip_mj.core.machine_kernels`), and batches.

`NativeMachine` holds the compiled machine's arrays for one simulation and keeps the Simulation's Python
attributes (phase, leg angle, time, pitch integral, cached event values, the law's flags, the PID integral) in
step with them: loaded before a kernel call, stored after. Python runs at the calls only: once per apex-to-apex
step (`run_step`), once per environment control period (`advance_for`), or once per batch of simulations
(`run_steps`, `advance_many`, threads).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np

from . import capi
from . import machine_kernels as K
from .hybrid import (
    DIVERGED_SPEED,
    FALL_HIP_HEIGHT,
    FALL_PITCH,
    HEALTH_CHECK_EVERY,
    LOCATE_MAX_ITER,
    RISER_TOL,
    STEP_EPS,
    Phase,
    StepResult,
    fail_reason,
)
from .layout import NativeUnavailable
from .model import SPRING_BIT
from .series import SERIES_FIELDS
from .status import Status

THREADS_MIN = 16  # advance_many: smaller batches run in one thread (measured: waking the pool costs more there)
_EVENT_NAMES = {K.EV_NONE: None, K.EV_TD: "touchdown", K.EV_TO: "takeoff", K.EV_APEX: "apex"}
_EVENT_NAMES |= {K.EV_NO_APEX: "no_apex", K.EV_FAIL: "fail"}
_FAIL_KINDS = {K.FAIL_FOOT_BELOW: "foot_below", K.FAIL_RISER: "riser", K.FAIL_LENGTHENING: "lengthening"}
_OFFSETS: np.ndarray | None = None


def _offsets() -> np.ndarray:
    global _OFFSETS
    if _OFFSETS is None:
        _OFFSETS = capi.offsets()
    return _OFFSETS


class NativeMachine:
    """The compiled hybrid machine of one simulation (which must run the native stance law)."""

    def __init__(self, sim) -> None:
        """`sim`: the `tslip_mj.core.sim.Simulation` whose machine this is."""
        if not sim.native:
            raise NativeUnavailable("the native machine needs the native stance law (SimConfig(native=True))")
        self.sim = sim
        self.OFF = _offsets()
        capi.check_offsets(self.OFF, sim.model, sim.data)
        tm, p, cfg, i, m = sim.tmodel, sim.params, sim.config, sim.tmodel.ids, sim.model
        P = np.zeros(K.N_P)
        P[K.P_K], P[K.P_C], P[K.P_L0], P[K.P_R_HC] = p.k, p.c, p.l0, p.r_hc
        P[K.P_Z0] = tm.z0
        P[K.P_BILINEAR] = 1.0 if p.damping == "bilinear" else 0.0
        P[K.P_DT], P[K.P_EVENT_TOL], P[K.P_MAX_STEP_TIME] = cfg.timestep, cfg.event_tol, cfg.max_step_time
        P[K.P_DT_FLIGHT] = cfg.flight_dt
        P[K.P_FOOT_WEIGHT] = cfg.foot_mass * p.g
        P[K.P_FALL_PITCH], P[K.P_FALL_HIP] = FALL_PITCH, FALL_HIP_HEIGHT * p.l0
        P[K.P_DIVERGED_SPEED] = DIVERGED_SPEED
        P[K.P_QX], P[K.P_QZ], P[K.P_QPITCH], P[K.P_QHIP], P[K.P_QLEG] = i.qx, i.qz, i.qpitch, i.qhip, i.qleg
        P[K.P_VX], P[K.P_VZ], P[K.P_VPITCH], P[K.P_VHIP], P[K.P_VLEG] = i.vx, i.vz, i.vpitch, i.vhip, i.vleg
        P[K.P_EQ], P[K.P_MOCAP_ID] = i.eq_stance, i.mocap_anchor
        P[K.P_NQ], P[K.P_NV], P[K.P_NMOCAP], P[K.P_NEQ], P[K.P_NUD] = m.nq, m.nv, m.nmocap, m.neq, m.nuserdata
        P[K.P_SPRING_BIT], P[K.P_RISER_TOL], P[K.P_STEP_EPS] = SPRING_BIT, RISER_TOL, STEP_EPS
        P[K.P_HEALTH_EVERY], P[K.P_LOCATE_MAX_ITER] = HEALTH_CHECK_EVERY, LOCATE_MAX_ITER
        self.P = P
        self.S = np.zeros(K.N_S)
        self.saved = np.empty(mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_INTEGRATION))
        self.ev = np.zeros((K.N_EVENTS, 3))
        self._rows: np.ndarray | None = None  # allocated at the first recorded step
        self._no_rows = np.empty((0, K.N_FIELDS))
        self.m, self.d = m._address, sim.data._address
        self.edges, self.heights = sim.terrain.arrays()

    def set_terrain(self, edges: np.ndarray, heights: np.ndarray) -> None:
        self.edges, self.heights = edges, heights

    @property
    def rows(self) -> np.ndarray:
        if self._rows is None:
            cfg = self.sim.config
            self._rows = np.empty((int(math.ceil(cfg.max_step_time / cfg.timestep)) + 64, K.N_FIELDS))
        return self._rows

    # --- the Simulation's machine state <-> S ------------------------------------------------------------------
    def load(self) -> None:
        sim, S = self.sim, self.S
        S[K.S_PHASE] = {"descent": K.DESCENT, "stance": K.STANCE, "ascent": K.ASCENT}[sim.phase.value]
        S[K.S_PSI] = sim._psi_flight
        S[K.S_TIME] = sim.time
        S[K.S_THINT] = sim._theta_integral
        S[K.S_GVALID] = 1.0 if sim._g_start is not None else 0.0
        S[K.S_G0] = sim._g_start[0] if sim._g_start is not None else 0.0
        S[K.S_PIDACC] = 1.0 if sim._pid_state is not None else 0.0
        S[K.S_PIDINT] = sim._pid_state.integral if sim._pid_state is not None else 0.0

    def store(self) -> None:
        sim, S = self.sim, self.S
        sim.phase = (Phase.DESCENT, Phase.STANCE, Phase.ASCENT)[int(S[K.S_PHASE])]
        sim._psi_flight = float(S[K.S_PSI])
        sim.time = float(S[K.S_TIME])
        sim._theta_integral = float(S[K.S_THINT])
        sim._g_start = (float(S[K.S_G0]),) if S[K.S_GVALID] != 0.0 else None
        sim.law._stance = sim.phase is Phase.STANCE  # the userdata slot was written natively
        if sim._pid_state is not None:
            sim._pid_state.integral = float(S[K.S_PIDINT])
            sim.law._pid_integral = sim._pid_state.integral

    def _event(self, code: int) -> str | None:
        if code == K.EV_FAIL:
            kind = _FAIL_KINDS[int(self.S[K.S_FAIL_CODE])]
            self.sim.failure = (Status.FELL, fail_reason(kind, float(self.S[K.S_FAIL_VALUE])))
        return _EVENT_NAMES[code]

    # --- what Simulation calls ----------------------------------------------------------------------------------
    def advance(self, max_h: float | None = None) -> tuple[float, str | None]:
        self.load()
        self.S[K.S_RECORD] = 0.0
        limit = np.inf if max_h is None else float(max_h)
        h, code = K.advance(
            self.m, self.d, self.OFF, self.P, self.S, self.saved, self._no_rows, self.edges, self.heights, limit
        )
        self.store()
        return float(h), self._event(code)

    def advance_for(self, duration: float) -> tuple[float, str | None]:
        self.load()
        self.S[K.S_RECORD] = 0.0
        t, code = K.advance_for(
            self.m, self.d, self.OFF, self.P, self.S, self.saved, self._no_rows, self.edges, self.heights, duration
        )
        self.store()
        return float(t), self._event(code)

    def begin_step(self, t0: float, record: bool) -> None:
        """The state of a run_step after its first sample is due (the Simulation has set the step up)."""
        S = self.S
        self.load()
        S[K.S_T0] = t0
        S[K.S_STATUS] = K.ST_RUNNING
        S[K.S_T_TD] = S[K.S_T_TO] = S[K.S_T_END] = S[K.S_TD_FOOTX] = math.nan
        S[K.S_NEV] = 0.0
        S[K.S_NROWS] = 0.0
        S[K.S_RECORD] = 1.0 if record else 0.0
        if record:
            K.sample(self.m, self.d, self.OFF, self.P, S, self.rows)

    def run_loop(self) -> int:
        rows = self.rows if self.S[K.S_RECORD] != 0.0 else self._no_rows
        return K.run_loop(self.m, self.d, self.OFF, self.P, self.S, self.saved, rows, self.ev, self.edges, self.heights)

    def end_step(self, res: StepResult, t0: float, status: int) -> StepResult:
        """Fill the StepResult from the machine's arrays and bring the Simulation's state up to date."""
        sim, S = self.sim, self.S
        self.store()
        if status == K.ST_ROWS_FULL:  # pragma: no cover - the buffer holds max_step_time of steps and events
            raise RuntimeError("the recording buffer of the native machine is full")
        n_ev = min(int(S[K.S_NEV]), K.N_EVENTS)
        record = S[K.S_RECORD] != 0.0
        for k in range(n_ev):
            name = _EVENT_NAMES[int(self.ev[k, 1])]
            res.events.append((float(self.ev[k, 0]), name))
            if record:
                res.event_rows[name] = int(self.ev[k, 2])
        res.t_td, res.t_to, res.t_end = float(S[K.S_T_TD]), float(S[K.S_T_TO]), float(S[K.S_T_END])
        res.td_foot_x = float(S[K.S_TD_FOOTX])
        if status == K.ST_OK:
            res.end = sim.apex_state()
        elif status == K.ST_NO_APEX:
            res.status, res.reason = Status.NO_APEX, "no apex after take-off (vertical speed <= 0)"
        elif status == K.ST_TIMEOUT:
            res.status, res.reason = Status.TIMEOUT, f"no apex within {sim.config.max_step_time} s"
        elif status == K.ST_FAIL:
            self._event(K.EV_FAIL)
            res.status, res.reason = sim.failure
        elif status == K.ST_UNHEALTHY:
            res.status, res.reason = sim._check_alive()
        elapsed = sim.time - t0
        if elapsed > 0:
            res.mean_theta = sim._theta_integral / elapsed
        n = int(S[K.S_NROWS])
        if record and n:
            arr = self.rows[:n].copy()
            arr[:, 0] -= t0
            res.series = {name: arr[:, i].copy() for i, name in enumerate(SERIES_FIELDS)}
        return res


def _terrain_table(machines: Sequence[NativeMachine]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n_edges = np.array([mc.edges.size for mc in machines], dtype=np.int64)
    width = max(1, int(n_edges.max()) if len(machines) else 1)
    edges = np.zeros((len(machines), width))
    heights = np.zeros((len(machines), width))
    for i, mc in enumerate(machines):
        edges[i, : mc.edges.size] = mc.edges
        heights[i, : mc.heights.size] = mc.heights
    return edges, heights, n_edges


def _check_distinct(machines: Sequence[NativeMachine]) -> None:
    if len({mc.m for mc in machines}) != len(machines):
        raise ValueError("simulations stepped together must not share an MjModel (event location sets its timestep)")


def run_loops(machines: Sequence[NativeMachine]) -> np.ndarray:
    """`run_loop` of every machine (each begun with `begin_step`, not recording) in numba's threads; statuses."""
    _check_distinct(machines)
    edges, heights, n_edges = _terrain_table(machines)
    Ss = np.array([mc.S for mc in machines])
    evs = np.zeros((len(machines), K.N_EVENTS, 3))
    status = K.run_loops(
        np.array([mc.m for mc in machines], dtype=np.int64),
        np.array([mc.d for mc in machines], dtype=np.int64),
        machines[0].OFF,
        np.array([mc.P for mc in machines]),
        Ss,
        np.array([mc.saved for mc in machines]),
        evs,
        edges,
        heights,
        n_edges,
    )
    for i, mc in enumerate(machines):
        mc.S[:] = Ss[i]
        mc.ev[:] = evs[i]
    return status


def advance_many(sims: Sequence, left: np.ndarray) -> tuple[np.ndarray, list[str | None]]:
    """`advance_for(left[i])` of every simulation, together in numba's threads: (piece lengths, events).

    Each simulation stops after its first event, as `Simulation.advance_for` does; the caller takes the decisions
    due there (an apex, a failure) and calls again with the time each has left. Batches smaller than
    THREADS_MIN run in one thread (same bits either way).
    """
    machines = [s._machine for s in sims]
    _check_distinct(machines)
    for mc in machines:
        mc.load()
        mc.S[K.S_RECORD] = 0.0
    edges, heights, n_edges = _terrain_table(machines)
    Ss = np.array([mc.S for mc in machines])
    pieces = np.zeros(len(machines))
    codes = np.zeros(len(machines), dtype=np.int64)
    kernel = K.advance_for_many if len(machines) >= THREADS_MIN else K.advance_for_many_serial
    kernel(
        np.array([mc.m for mc in machines], dtype=np.int64),
        np.array([mc.d for mc in machines], dtype=np.int64),
        machines[0].OFF,
        np.array([mc.P for mc in machines]),
        Ss,
        np.array([mc.saved for mc in machines]),
        edges,
        heights,
        n_edges,
        np.asarray(left, dtype=np.float64),
        pieces,
        codes,
    )
    events = []
    for i, mc in enumerate(machines):
        mc.S[:] = Ss[i]
        mc.store()
        events.append(mc._event(int(codes[i])))
    return pieces, events


def event_name(code: int) -> str | None:
    return _EVENT_NAMES[int(code)]
