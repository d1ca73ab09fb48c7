"""The hybrid machine of `Simulation` compiled with numba: physics steps, event functions and event location.

No Python runs per physics step: the kernels call MuJoCo's C functions (`tslip_mj.core.capi`), place the leg
after every flight step, evaluate the event functions and locate the events with the Illinois false position of
`Simulation._locate`. They are a transcription of `Simulation._advance_python` / `run_step` (the readable
reference): the same operations in the same order, and the same shared functions for the stance law, the
kinematics and the ground, so both give the same bits (tests/test_machine.py).

Arrays (float64 unless said): `OFF` the struct offsets (`capi.O_*`, int64); `P` one simulation's constants
(P_*); `S` the machine's state (S_*); `saved` the mjSTATE_INTEGRATION buffer of the step being located; `rows`
the recorded SERIES_FIELDS samples; `ev` the events of a step (time, code, row); `edges`/`heights` the terrain.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from . import capi, kinematics, law, terrain
from .capi import (
    O_DISABLEFLAGS,
    O_EFC_FORCE,
    O_EFC_ID,
    O_EFC_TYPE,
    O_EQACT,
    O_MOCAP,
    O_NEFC,
    O_QPOS,
    O_QVEL,
    O_TIME,
    O_TIMESTEP,
    O_UD,
    O_WARN_BADQACC,
)
from .jit import jit
from .layout import S_PID_INTEGRAL, S_STANCE, S_THETA_DES
from .native import forces_from_userdata

# --- constants of one simulation ------------------------------------------------------------------------------
(
    P_K,
    P_C,
    P_L0,
    P_R_HC,
    P_Z0,
    P_BILINEAR,
    P_DT,
    P_EVENT_TOL,
    P_MAX_STEP_TIME,
    P_FOOT_WEIGHT,
    P_FALL_PITCH,
    P_FALL_HIP,
    P_DIVERGED_SPEED,
    P_QX,
    P_QZ,
    P_QPITCH,
    P_QHIP,
    P_QLEG,
    P_VX,
    P_VZ,
    P_VPITCH,
    P_VHIP,
    P_VLEG,
    P_EQ,
    P_MOCAP_ID,
    P_NQ,
    P_NV,
    P_NMOCAP,
    P_NEQ,
    P_NUD,
    P_SPRING_BIT,
    P_RISER_TOL,
    P_STEP_EPS,
    P_HEALTH_EVERY,
    P_LOCATE_MAX_ITER,
    P_DT_FLIGHT,
    N_P,
) = range(37)

# --- the machine's state ----------------------------------------------------------------------------------------
(
    S_PHASE,
    S_PSI,
    S_TIME,
    S_THINT,
    S_GVALID,
    S_G0,
    S_PIDACC,
    S_PIDINT,
    S_RECORD,
    S_NROWS,
    S_T0,
    S_STATUS,
    S_T_TD,
    S_T_TO,
    S_T_END,
    S_TD_FOOTX,
    S_NEV,
    S_FAIL_CODE,
    S_FAIL_VALUE,
    N_S,
) = range(20)

DESCENT, STANCE, ASCENT = 0.0, 1.0, 2.0
EV_NONE, EV_TD, EV_TO, EV_APEX, EV_NO_APEX, EV_FAIL = 0, 1, 2, 3, 4, 5
FAIL_FOOT_BELOW, FAIL_RISER, FAIL_LENGTHENING = 1, 2, 3
ST_RUNNING, ST_OK, ST_UNHEALTHY, ST_NO_APEX, ST_TIMEOUT, ST_FAIL, ST_ROWS_FULL = 0, 1, 2, 3, 4, 5, 6
N_FIELDS = 20  # SERIES_FIELDS
N_EVENTS = 8  # events kept per step (a step has at most three)
KIND_FOOT, KIND_TAKEOFF, KIND_VY = 0, 1, 2


# --- state of the template (transcriptions of TSLIPModel / Simulation) -------------------------------------------
@jit(inline="always")
def _trunk(q, P):
    return q[int(P[P_QX])], q[int(P[P_QZ])] + P[P_Z0], q[int(P[P_QPITCH])]


@jit(inline="always")
def _foot(q, P):
    x, y, th = _trunk(q, P)
    l = P[P_L0] + q[int(P[P_QLEG])]
    psi = q[int(P[P_QPITCH])] + q[int(P[P_QHIP])]
    return kinematics.foot_position(x, y, th, P[P_R_HC], l, psi)


@jit
def _g(kind, q, v, P, edges, heights):
    """The event function of a phase: foot height above the ground, take-off margin, vertical velocity."""
    if kind == KIND_FOOT:
        fx, fy = _foot(q, P)
        return fy - terrain.ground_height(fx, edges, heights, edges.size)
    if kind == KIND_TAKEOFF:
        l = P[P_L0] + q[int(P[P_QLEG])]
        ldot = v[int(P[P_VLEG])]
        f_axial = P[P_K] * (P[P_L0] - l) + law.damper_force(l, ldot, P[P_C], P[P_L0], P[P_BILINEAR] != 0.0)
        spring = P[P_K] * -q[int(P[P_QLEG])]
        return f_axial if f_axial < spring else spring  # Python's min(spring, f_axial), ties to the first
    return v[int(P[P_VZ])]


@jit(inline="always")
def _place_leg(q, v, P, psi):
    q[int(P[P_QLEG])] = 0.0
    v[int(P[P_VLEG])] = 0.0
    q[int(P[P_QHIP])] = psi - q[int(P[P_QPITCH])]
    v[int(P[P_VHIP])] = -v[int(P[P_VPITCH])]


@jit
def _pin_foot(q, v, mocap, eqact, P):
    fx, fy = _foot(q, P)
    a = int(P[P_MOCAP_ID])
    mocap[3 * a] = fx
    mocap[3 * a + 1] = 0.0
    mocap[3 * a + 2] = fy
    eqact[int(P[P_EQ])] = 1
    x, y, th = _trunk(q, P)
    om = v[int(P[P_VPITCH])]
    l = P[P_L0] + q[int(P[P_QLEG])]
    ldot, psi_dot = kinematics.pinned_leg_rates(x, y, th, v[int(P[P_VX])], v[int(P[P_VZ])], om, P[P_R_HC], l, fx, fy)
    v[int(P[P_VLEG])] = ldot
    v[int(P[P_VHIP])] = psi_dot - om


@jit(inline="always")
def _set_spring(m, OFF, P, on):
    flags = capi.i32_at(m, OFF[O_DISABLEFLAGS])
    bit = np.int32(P[P_SPRING_BIT])
    if on:
        flags[0] = flags[0] & ~bit
    else:
        flags[0] = flags[0] | bit


@jit
def sample(m, d, OFF, P, S, rows):
    """Simulation.sample into rows[S_NROWS]: a forward pass for the constraint force, then one SERIES row."""
    i = int(S[S_NROWS])
    if i >= rows.shape[0]:
        S[S_STATUS] = ST_ROWS_FULL
        return
    capi.mj_forward(m, d)
    q = capi.f64_array(d, OFF[O_QPOS], int(P[P_NQ]))
    v = capi.f64_array(d, OFF[O_QVEL], int(P[P_NV]))
    ud = capi.f64_array(d, OFF[O_UD], int(P[P_NUD]))
    x, y, th = _trunk(q, P)
    fx, fy = _foot(q, P)
    f_sp, f_dp, tau_vp, tau_pid = 0.0, 0.0, 0.0, 0.0
    if ud[S_STANCE] != 0.0:
        f_sp, f_dp, tau_vp, tau_pid = forces_from_userdata(ud, q, v)
    gx, gy = 0.0, 0.0
    stance = S[S_PHASE] == STANCE
    if stance:
        nefc = capi.i32_at(d, OFF[O_NEFC])[0]
        if nefc > 0:
            etype = capi.i32_array(d, OFF[O_EFC_TYPE], nefc)
            eid = capi.i32_array(d, OFF[O_EFC_ID], nefc)
            force = capi.f64_array(d, OFF[O_EFC_FORCE], nefc)
            found = 0
            eq = int(P[P_EQ])
            for j in range(nefc):
                if etype[j] == capi.MJCNSTR_EQUALITY and eid[j] == eq:  # world x, y, z rows of the connect
                    if found == 0:
                        gx = force[j]
                    elif found == 2:
                        gy = force[j] - P[P_FOOT_WEIGHT]
                    found += 1
    r = rows[i]
    r[0], r[1], r[2], r[3] = S[S_TIME], x, y, th
    r[4], r[5], r[6] = v[int(P[P_VX])], v[int(P[P_VZ])], v[int(P[P_VPITCH])]
    r[7], r[8] = P[P_L0] + q[int(P[P_QLEG])], v[int(P[P_VLEG])]
    r[9] = q[int(P[P_QPITCH])] + q[int(P[P_QHIP])]
    r[10] = v[int(P[P_VPITCH])] + v[int(P[P_VHIP])]
    r[11], r[12] = fx, fy
    r[13], r[14], r[15], r[16], r[17], r[18] = f_sp, f_dp, tau_vp, tau_pid, gx, gy
    r[19] = 1.0 if stance else 0.0
    S[S_NROWS] = i + 1


@jit
def _physics_step(m, d, q, v, P, S, ts, dt):
    """Simulation._physics_step(dt): the model's timestep set to dt, one mj_step, the leg placed unless in stance."""
    ts[0] = dt
    capi.mj_step(m, d)
    if S[S_PHASE] != STANCE:
        _place_leg(q, v, P, S[S_PSI])


@jit
def _locate(m, d, q, v, P, S, ts, saved, kind, g0, g1, dt, edges, heights):
    """Simulation._locate: Illinois false position on the sub-step length; ends at the bracket's end."""
    lo, hi, glo, ghi = 0.0, dt, g0, g1
    side = 0
    for _ in range(int(P[P_LOCATE_MAX_ITER])):
        if hi - lo <= P[P_EVENT_TOL]:
            break
        tau = hi - ghi * (hi - lo) / (ghi - glo) if ghi != glo else 0.5 * (lo + hi)
        if not (lo < tau and tau < hi):
            tau = 0.5 * (lo + hi)
        capi.set_state(m, d, saved)
        _physics_step(m, d, q, v, P, S, ts, tau)
        gt = _g(kind, q, v, P, edges, heights)
        if gt == 0.0:
            hi = tau
            break
        if (gt > 0.0) == (g0 > 0.0):
            lo, glo = tau, gt
            if side == -1:
                ghi *= 0.5
            side = -1
        else:
            hi, ghi = tau, gt
            if side == 1:
                glo *= 0.5
            side = 1
    capi.set_state(m, d, saved)
    _physics_step(m, d, q, v, P, S, ts, hi)
    ts[0] = P[P_DT]
    return hi


@jit
def _fail_at(d, OFF, S, h, code, value):
    S[S_TIME] += h
    capi.f64_at(d, OFF[O_TIME])[0] = S[S_TIME]
    S[S_FAIL_CODE] = code
    S[S_FAIL_VALUE] = value


@jit
def advance(m, d, OFF, P, S, saved, rows, edges, heights, max_h):
    """Simulation._advance_python: one physics step (at most max_h long); an event ends it. Returns (h, event)."""
    q = capi.f64_array(d, OFF[O_QPOS], int(P[P_NQ]))
    v = capi.f64_array(d, OFF[O_QVEL], int(P[P_NV]))
    ud = capi.f64_array(d, OFF[O_UD], int(P[P_NUD]))
    mocap = capi.f64_array(d, OFF[O_MOCAP], 3 * int(P[P_NMOCAP]))
    eqact = capi.u8_array(d, OFF[O_EQACT], int(P[P_NEQ]))
    ts = capi.f64_at(m, OFF[O_TIMESTEP])
    phase = S[S_PHASE]
    base = P[P_DT] if phase == STANCE else P[P_DT_FLIGHT]
    dt = base if max_h >= base else max_h
    qpitch = int(P[P_QPITCH])
    th_a = q[qpitch]
    capi.get_state(m, d, saved)
    event = EV_NONE
    h = dt
    gvalid = S[S_GVALID] != 0.0
    S[S_GVALID] = 0.0
    record = S[S_RECORD] != 0.0
    if phase == DESCENT:
        g0 = S[S_G0] if gvalid else _g(KIND_FOOT, q, v, P, edges, heights)
        if g0 <= 0.0:
            S[S_FAIL_CODE], S[S_FAIL_VALUE] = FAIL_FOOT_BELOW, g0
            return 0.0, EV_FAIL
        _physics_step(m, d, q, v, P, S, ts, dt)
        g1 = _g(KIND_FOOT, q, v, P, edges, heights)
        if g1 <= 0.0:
            h = _locate(m, d, q, v, P, S, ts, saved, KIND_FOOT, g0, g1, dt, edges, heights)
            gap = _g(KIND_FOOT, q, v, P, edges, heights)
            if gap < -P[P_RISER_TOL]:
                _fail_at(d, OFF, S, h, FAIL_RISER, gap)
                return h, EV_FAIL
            if record:
                S[S_TIME] += h
                sample(m, d, OFF, P, S, rows)
                S[S_TIME] -= h
            _pin_foot(q, v, mocap, eqact, P)
            ldot = v[int(P[P_VLEG])]
            if ldot > 0.0:
                eqact[int(P[P_EQ])] = 0
                _fail_at(d, OFF, S, h, FAIL_LENGTHENING, ldot)
                return h, EV_FAIL
            _set_spring(m, OFF, P, True)
            ud[S_STANCE] = 1.0
            S[S_PHASE] = STANCE
            event = EV_TD
        else:
            S[S_G0] = g1
            S[S_GVALID] = 1.0
    elif phase == STANCE:
        g0 = S[S_G0] if gvalid else _g(KIND_TAKEOFF, q, v, P, edges, heights)
        _physics_step(m, d, q, v, P, S, ts, dt)
        g1 = _g(KIND_TAKEOFF, q, v, P, edges, heights)
        if g0 > 0.0 and 0.0 >= g1:
            h = _locate(m, d, q, v, P, S, ts, saved, KIND_TAKEOFF, g0, g1, dt, edges, heights)
            event = EV_TO
        else:
            S[S_G0] = g1
            S[S_GVALID] = 1.0
        if S[S_PIDACC] != 0.0:  # PIDState.accumulate, then StanceLaw.pid_integral
            th_des = ud[S_THETA_DES]
            S[S_PIDINT] += 0.5 * ((th_des - th_a) + (th_des - q[qpitch])) * h
            ud[S_PID_INTEGRAL] = S[S_PIDINT]
    else:
        g0 = S[S_G0] if gvalid else _g(KIND_VY, q, v, P, edges, heights)
        _physics_step(m, d, q, v, P, S, ts, dt)
        g1 = _g(KIND_VY, q, v, P, edges, heights)
        if g1 <= 0.0:
            h = _locate(m, d, q, v, P, S, ts, saved, KIND_VY, g0, g1, dt, edges, heights)
            v[int(P[P_VZ])] = 0.0
            event = EV_APEX
        else:
            S[S_G0] = g1
            S[S_GVALID] = 1.0
    ts[0] = P[P_DT]
    S[S_TIME] += h
    capi.f64_at(d, OFF[O_TIME])[0] = S[S_TIME]
    S[S_THINT] += 0.5 * (th_a + q[qpitch]) * h
    if event == EV_TO:
        if record:
            sample(m, d, OFF, P, S, rows)
        eqact[int(P[P_EQ])] = 0  # Simulation._takeoff
        _set_spring(m, OFF, P, False)
        ud[S_STANCE] = 0.0
        S[S_PHASE] = ASCENT
        S[S_PSI] = q[qpitch] + q[int(P[P_QHIP])]
        _place_leg(q, v, P, S[S_PSI])
        if v[int(P[P_VZ])] <= 0.0:
            event = EV_NO_APEX
    elif event == EV_APEX:
        S[S_PHASE] = DESCENT
        _place_leg(q, v, P, S[S_PSI])
    return h, event


@jit
def healthy(d, OFF, P, edges, heights):
    """Simulation._check_alive is None: a finite state, no bad acceleration, sane velocities, an upright trunk,
    the hip high enough above the ground (the message is made in Python from the same state)."""
    q = capi.f64_array(d, OFF[O_QPOS], int(P[P_NQ]))
    v = capi.f64_array(d, OFF[O_QVEL], int(P[P_NV]))
    for i in range(int(P[P_NQ])):
        if not math.isfinite(q[i]):
            return False
    for i in range(int(P[P_NV])):
        if not math.isfinite(v[i]):
            return False
    if capi.i32_at(d, OFF[O_WARN_BADQACC])[0] > 0:
        return False
    vx, vy, om = v[int(P[P_VX])], v[int(P[P_VZ])], v[int(P[P_VPITCH])]
    if max(abs(vx), abs(vy), abs(om)) > P[P_DIVERGED_SPEED]:
        return False
    x, y, th = _trunk(q, P)
    if abs(th) > P[P_FALL_PITCH]:
        return False
    hx, hy = kinematics.hip_position(x, y, th, P[P_R_HC])
    return hy - terrain.ground_height(hx, edges, heights, edges.size) >= P[P_FALL_HIP]


@jit
def run_loop(m, d, OFF, P, S, saved, rows, ev, edges, heights):
    """The loop of Simulation.run_step, from after the first sample to the end apex or a failure; the status."""
    t0 = S[S_T0]
    n_steps = 0
    mocap = capi.f64_array(d, OFF[O_MOCAP], 3 * int(P[P_NMOCAP]))
    record = S[S_RECORD] != 0.0
    while True:
        if S[S_TIME] - t0 > P[P_MAX_STEP_TIME]:
            S[S_STATUS] = ST_TIMEOUT
            break
        _, event = advance(m, d, OFF, P, S, saved, rows, edges, heights, np.inf)
        t = S[S_TIME] - t0
        if event == EV_FAIL:
            S[S_STATUS] = ST_FAIL
            break
        if event != EV_NONE:
            k = int(S[S_NEV])
            if k < ev.shape[0]:
                ev[k, 0] = t
                ev[k, 1] = EV_TO if event == EV_NO_APEX else event
                ev[k, 2] = S[S_NROWS]
            S[S_NEV] = k + 1
        if event == EV_TD:
            S[S_T_TD] = t
            S[S_TD_FOOTX] = mocap[3 * int(P[P_MOCAP_ID])]
        elif event == EV_TO or event == EV_NO_APEX:
            S[S_T_TO] = t
            if event == EV_NO_APEX:
                S[S_STATUS] = ST_NO_APEX
                if record:
                    sample(m, d, OFF, P, S, rows)
                break
        elif event == EV_APEX:
            S[S_T_END] = t
            S[S_STATUS] = ST_OK
            if record:
                sample(m, d, OFF, P, S, rows)
            break
        if record:
            sample(m, d, OFF, P, S, rows)
            if S[S_STATUS] == ST_ROWS_FULL:
                break
        n_steps += 1
        if event != EV_NONE or n_steps % int(P[P_HEALTH_EVERY]) == 0:
            if not healthy(d, OFF, P, edges, heights):
                S[S_STATUS] = ST_UNHEALTHY
                break
    return int(S[S_STATUS])


@jit
def advance_for(m, d, OFF, P, S, saved, rows, edges, heights, duration):
    """Simulation.advance_for: steps for `duration`, stopping after an event; returns (time advanced, event)."""
    elapsed = 0.0
    while duration - elapsed > P[P_STEP_EPS] * P[P_DT]:
        h, event = advance(m, d, OFF, P, S, saved, rows, edges, heights, duration - elapsed)
        elapsed += h
        if event != EV_NONE:
            return elapsed, event
    return elapsed, EV_NONE


# --- many simulations at once (threads; each simulation its own model: event location writes its timestep) --------
@jit(parallel=True)
def run_loops(ms, ds, OFF, Ps, Ss, saveds, evs, edges, heights, n_edges):
    """run_loop of every simulation (no recording), spread over numba's threads."""
    n = ms.shape[0]
    out = np.zeros(n, dtype=np.int64)
    rows = np.empty((0, N_FIELDS))
    for i in numba.prange(n):
        k = n_edges[i]
        out[i] = run_loop(ms[i], ds[i], OFF, Ps[i], Ss[i], saveds[i], rows, evs[i], edges[i, :k], heights[i, :k])
    return out


@jit
def advance_for_many_serial(ms, ds, OFF, Ps, Ss, saveds, edges, heights, n_edges, left, pieces, events):
    """advance_for_many one simulation after the other (a small batch: waking threads costs more than it gives)."""
    rows = np.empty((0, N_FIELDS))
    for i in range(ms.shape[0]):
        k = n_edges[i]
        h, ev = advance_for(ms[i], ds[i], OFF, Ps[i], Ss[i], saveds[i], rows, edges[i, :k], heights[i, :k], left[i])
        pieces[i] = h
        events[i] = ev


@jit(parallel=True)
def advance_for_many(ms, ds, OFF, Ps, Ss, saveds, edges, heights, n_edges, left, pieces, events):
    """advance_for(left[i]) of every simulation, spread over numba's threads: piece lengths and events out."""
    n = ms.shape[0]
    rows = np.empty((0, N_FIELDS))
    for i in numba.prange(n):
        k = n_edges[i]
        h, ev = advance_for(ms[i], ds[i], OFF, Ps[i], Ss[i], saveds[i], rows, edges[i, :k], heights[i, :k], left[i])
        pieces[i] = h
        events[i] = ev
