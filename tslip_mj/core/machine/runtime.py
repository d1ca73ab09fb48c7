"""The machine of one simulation as arrays (`Machine`: its constants P, its state S, the buffers the kernels use),
and batches of simulations stepped together in numba's threads.

The state S is the machine's only store: the `Simulation` reads its phase, time and leg modes from it. Python
runs at the kernel calls only: once per step (`run_loop`), once per control period (`advance_for`), or once per
batch (`run_loops`, `advance_many`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np

from .. import capi
from .. import layout as U
from ..hybrid import (
    DIVERGED_SPEED,
    FALL_HIP_HEIGHT,
    FALL_PITCH,
    HEALTH_CHECK_EVERY,
    LOCATE_MAX_ITER,
    RISER_TOL,
    STEP_EPS,
)
from ..series import n_fields
from . import kernels, loops
from . import layout as L

THREADS_MIN = 16  # advance_many: smaller batches run in one thread (measured: waking the pool costs more there)
# the section of a gait: (legs on the ground, event function): the apex of the flight, or the single stance leg
# vertical (VLO: the walking section of Maus et al. 2010 and Rummel et al. 2010; it occurs once per step, where the
# single-support apex may occur none, once or three times)
SECTIONS = {"run": (0, L.KIND_VY), "walk": (1, L.KIND_VLO)}
_OFFSETS: np.ndarray | None = None


def offsets() -> np.ndarray:
    global _OFFSETS
    if _OFFSETS is None:
        _OFFSETS = capi.offsets()
    return _OFFSETS


def constants(tmodel, gait: str) -> np.ndarray:
    """The P array of a model (`TSLIPModel`) for a gait ("run": the section is the flight's apex; "walk": the
    single support's apex)."""
    p, cfg, i, m = tmodel.params, tmodel.config, tmodel.ids, tmodel.model
    n = len(i.legs)
    P = np.zeros(L.p_size(n))
    P[L.P_K], P[L.P_C], P[L.P_L0], P[L.P_R_HC] = p.k, p.c, p.l0, p.r_hc
    P[L.P_Z0] = tmodel.z0
    P[L.P_BILINEAR] = 1.0 if p.damping == "bilinear" else 0.0
    P[L.P_DT], P[L.P_EVENT_TOL], P[L.P_MAX_STEP_TIME] = cfg.timestep, cfg.event_tol, cfg.max_step_time
    P[L.P_DT_FLIGHT] = cfg.flight_dt
    P[L.P_FOOT_WEIGHT] = cfg.foot_mass * p.g
    P[L.P_FALL_PITCH], P[L.P_FALL_HIP] = FALL_PITCH, FALL_HIP_HEIGHT * p.l0
    P[L.P_DIVERGED_SPEED] = DIVERGED_SPEED
    P[L.P_QX], P[L.P_QZ], P[L.P_QPITCH] = i.qx, i.qz, i.qpitch
    P[L.P_VX], P[L.P_VZ], P[L.P_VPITCH] = i.vx, i.vz, i.vpitch
    P[L.P_NQ], P[L.P_NV], P[L.P_NMOCAP], P[L.P_NEQ], P[L.P_NUD] = m.nq, m.nv, m.nmocap, m.neq, m.nuserdata
    P[L.P_NJNT] = m.njnt
    P[L.P_RISER_TOL], P[L.P_STEP_EPS] = RISER_TOL, STEP_EPS
    P[L.P_HEALTH_EVERY], P[L.P_LOCATE_MAX_ITER] = HEALTH_CHECK_EVERY, LOCATE_MAX_ITER
    P[L.P_N_LEGS] = n
    if gait not in SECTIONS:
        raise ValueError(f"gait = {gait!r} is not allowed: choose one of {', '.join(SECTIONS)}")
    P[L.P_SECTION_CONTACTS], P[L.P_SECTION_KIND] = SECTIONS[gait]
    for j, leg in enumerate(i.legs):
        b = L.p_leg(j)
        P[b + L.PL_QHIP], P[b + L.PL_QLEG], P[b + L.PL_VHIP], P[b + L.PL_VLEG] = leg.qhip, leg.qleg, leg.vhip, leg.vleg
        P[b + L.PL_EQ], P[b + L.PL_MOCAP], P[b + L.PL_JNT] = leg.eq, leg.mocap_anchor, leg.jnt_leg
        P[b + L.PL_UD] = U.leg_block(j)
    return P


class Machine:
    """The compiled hybrid machine of one simulation: its arrays and the calls of the kernels."""

    def __init__(self, sim, gait: str = "run") -> None:
        """`sim`: the `tslip_mj.core.sim.Simulation` whose machine this is."""
        self.OFF = offsets()
        capi.check_offsets(self.OFF, sim.model, sim.data)
        self.n_legs = len(sim.tmodel.ids.legs)
        self.P = constants(sim.tmodel, gait)
        self.S = np.zeros(L.s_size(self.n_legs))
        self.saved = np.empty(mujoco.mj_stateSize(sim.model, mujoco.mjtState.mjSTATE_INTEGRATION))
        self.ev = np.zeros((L.N_EVENTS, 4))
        cfg = sim.config
        self.n_rows = int(math.ceil(cfg.max_step_time / cfg.timestep)) + 64
        self._rows: np.ndarray | None = None  # allocated at the first recorded step
        self._no_rows = np.empty((0, 1))
        self.m, self.d = sim.model._address, sim.data._address
        self.edges, self.heights = sim.terrain.arrays()

    @property
    def rows(self) -> np.ndarray:
        if self._rows is None:
            self._rows = np.empty((self.n_rows, n_fields(self.n_legs)))
        return self._rows

    def leg(self, i: int, slot: int) -> float:
        return float(self.S[L.s_leg(i) + slot])

    def set_leg(self, i: int, slot: int, value: float) -> None:
        self.S[L.s_leg(i) + slot] = value

    def advance(self, max_h: float) -> tuple[float, int, int]:
        self.S[L.S_RECORD] = 0.0
        h, code, leg = kernels.advance(
            self.m, self.d, self.OFF, self.P, self.S, self.saved, self._no_rows, self.edges, self.heights, max_h
        )
        return float(h), int(code), int(leg)

    def advance_for(self, duration: float) -> tuple[float, int, int]:
        self.S[L.S_RECORD] = 0.0
        t, code, leg = loops.advance_for(
            self.m, self.d, self.OFF, self.P, self.S, self.saved, self._no_rows, self.edges, self.heights, duration
        )
        return float(t), int(code), int(leg)

    def begin_step(self, t0: float, record: bool, contact_forces: bool = True) -> None:
        """The state of a step after its first sample is due (the Simulation has set the step up); recorded
        samples without `contact_forces` skip the forward pass and leave the GRF columns NaN."""
        S = self.S
        S[L.S_T0] = t0
        S[L.S_STATUS] = L.ST_RUNNING
        S[L.S_T_END] = math.nan
        for i in range(self.n_legs):
            b = L.s_leg(i)
            S[b + L.SL_T_TD] = S[b + L.SL_T_TO] = S[b + L.SL_TD_FOOTX] = math.nan
        S[L.S_NEV] = 0.0
        S[L.S_NROWS] = 0.0
        S[L.S_RECORD] = (L.RECORD_FULL if contact_forces else L.RECORD_NO_FORCES) if record else L.RECORD_OFF
        if record:
            kernels.sample(self.m, self.d, self.OFF, self.P, S, self.rows)

    def run_loop(self) -> int:
        rows = self.rows if self.S[L.S_RECORD] != 0.0 else self._no_rows
        return loops.run_loop(
            self.m, self.d, self.OFF, self.P, self.S, self.saved, rows, self.ev, self.edges, self.heights
        )

    def sample_row(self) -> np.ndarray:
        """One series row at the current state (a forward pass), without touching the step's recording."""
        rows = np.empty((1, n_fields(self.n_legs)))
        n = self.S[L.S_NROWS]
        self.S[L.S_NROWS] = 0.0
        kernels.sample(self.m, self.d, self.OFF, self.P, self.S, rows)
        self.S[L.S_NROWS] = n
        return rows[0]

    def events(self) -> list[tuple[float, int, int, int]]:
        """The step's events: (time from the start apex, code, row of the sample after it, leg)."""
        n = min(int(self.S[L.S_NEV]), L.N_EVENTS)
        return [(float(e[0]), int(e[1]), int(e[2]), int(e[3])) for e in self.ev[:n]]


def _terrain_table(machines: Sequence[Machine]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n_edges = np.array([mc.edges.size for mc in machines], dtype=np.int64)
    width = max(1, int(n_edges.max()) if len(machines) else 1)
    edges = np.zeros((len(machines), width))
    heights = np.zeros((len(machines), width))
    for i, mc in enumerate(machines):
        edges[i, : mc.edges.size] = mc.edges
        heights[i, : mc.heights.size] = mc.heights
    return edges, heights, n_edges


def _stack(arrays: Sequence[np.ndarray]) -> np.ndarray:
    """Rows of equal length (machines of different models: padded with zeros; each reads its own size)."""
    width = max(a.size for a in arrays)
    out = np.zeros((len(arrays), width))
    for i, a in enumerate(arrays):
        out[i, : a.size] = a
    return out


def _check_distinct(machines: Sequence[Machine]) -> None:
    if len({mc.m for mc in machines}) != len(machines):
        raise ValueError("simulations stepped together must not share an MjModel (event location sets its timestep)")


def run_loops(machines: Sequence[Machine], record: bool = False) -> np.ndarray:
    """`run_loop` of every machine (each begun with `begin_step`, recording as it was begun: `record` says that
    every one records, none otherwise) in numba's threads; statuses. A recording lands in each machine's rows."""
    _check_distinct(machines)
    edges, heights, n_edges = _terrain_table(machines)
    Ss = _stack([mc.S for mc in machines])
    saveds = _stack([mc.saved for mc in machines])
    evs = np.zeros((len(machines), L.N_EVENTS, 4))
    args = (
        np.array([mc.m for mc in machines], dtype=np.int64),
        np.array([mc.d for mc in machines], dtype=np.int64),
        machines[0].OFF,
        _stack([mc.P for mc in machines]),
        Ss,
        saveds,
    )
    if record:
        if any(mc.S[L.S_RECORD] == L.RECORD_OFF for mc in machines):
            raise ValueError("run_loops(record=True): every machine must be begun recording")
        width = max(mc.rows.shape[1] for mc in machines)
        rows = np.empty((len(machines), max(mc.n_rows for mc in machines), width))
        for i, mc in enumerate(machines):
            n = int(mc.S[L.S_NROWS])
            rows[i, :n, : mc.rows.shape[1]] = mc.rows[:n]  # the first sample, taken by begin_step
        status = loops.run_loops_recorded(*args, rows, evs, edges, heights, n_edges)
        for i, mc in enumerate(machines):
            n = min(int(Ss[i, L.S_NROWS]), mc.n_rows)
            mc.rows[:n] = rows[i, :n, : mc.rows.shape[1]]
    else:
        status = loops.run_loops(*args, evs, edges, heights, n_edges)
    for i, mc in enumerate(machines):
        mc.S[:] = Ss[i, : mc.S.size]
        mc.ev[:] = evs[i]
    return status


def advance_many(machines: Sequence[Machine], left: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`advance_for(left[i])` of every machine, together in numba's threads: (piece lengths, event codes, legs).

    Each stops after its first event, as `Machine.advance_for` does; the caller takes the decisions due there and
    calls again with the time each has left. Batches smaller than THREADS_MIN run in one thread (same bits).
    """
    _check_distinct(machines)
    for mc in machines:
        mc.S[L.S_RECORD] = 0.0
    edges, heights, n_edges = _terrain_table(machines)
    Ss = _stack([mc.S for mc in machines])
    pieces = np.zeros(len(machines))
    codes = np.zeros(len(machines), dtype=np.int64)
    legs = np.zeros(len(machines), dtype=np.int64)
    kernel = loops.advance_for_many if len(machines) >= THREADS_MIN else loops.advance_for_many_serial
    kernel(
        np.array([mc.m for mc in machines], dtype=np.int64),
        np.array([mc.d for mc in machines], dtype=np.int64),
        machines[0].OFF,
        _stack([mc.P for mc in machines]),
        Ss,
        _stack([mc.saved for mc in machines]),
        edges,
        heights,
        n_edges,
        np.asarray(left, dtype=np.float64),
        pieces,
        codes,
        legs,
    )
    for i, mc in enumerate(machines):
        mc.S[:] = Ss[i, : mc.S.size]
    return pieces, codes, legs


class MachineBatch:
    """Machines of one model layout whose states live in the rows of shared arrays, so that compiled code steps
    them all in one call without copying anything in or out.

    Each machine's `P`, `S` and `saved` become views of a row of `P`, `S` and `saved` here (the machine and its
    Simulation go on reading and writing them as before). The terrain table follows the machines' terrains
    (`terrain()`).
    """

    def __init__(self, machines: Sequence[Machine]) -> None:
        _check_distinct(machines)
        if len({(mc.S.size, mc.P.size, mc.saved.size) for mc in machines}) != 1:
            raise ValueError("a MachineBatch needs machines of one model layout (the same array sizes)")
        self.machines = list(machines)
        self.m = np.array([mc.m for mc in machines], dtype=np.int64)
        self.d = np.array([mc.d for mc in machines], dtype=np.int64)
        self.OFF = machines[0].OFF
        self.P = np.stack([mc.P for mc in machines])
        self.S = np.stack([mc.S for mc in machines])
        self.saved = np.stack([mc.saved for mc in machines])
        for i, mc in enumerate(machines):
            mc.P = self.P[i]
            mc.S = self.S[i]
            mc.saved = self.saved[i]
        self._sources: list[np.ndarray | None] = [None] * len(machines)
        self._table = _terrain_table(machines)

    def terrain(self, changed: Sequence[int] | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(edges, heights, n_edges) of every machine's current terrain: the rows of the machines whose terrain
        has changed are written again (those in `changed`, or every one that has a new terrain: None)."""
        edges, heights, n_edges = self._table
        for i in range(len(self.machines)) if changed is None else changed:
            mc = self.machines[i]
            if self._sources[i] is mc.edges:
                continue
            k = mc.edges.size
            if k > edges.shape[1]:  # wider than the table: a new one
                self._table = _terrain_table(self.machines)
                self._sources = [mc.edges for mc in self.machines]
                return self._table
            edges[i, :k], heights[i, :k], n_edges[i] = mc.edges, mc.heights, k
            self._sources[i] = mc.edges
        return self._table
