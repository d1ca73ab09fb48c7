"""The hybrid machine: one physics step with its events (`advance`), a recorded sample, the health check (the
loops over them are in `tslip_mj.core.machine.loops`).

Legs are data: each leg is in one of three modes (SWING: off the ground, held at its angle; ARMED: waiting to
land at its touch-down angle; STANCE: foot pinned) and the phase of the machine is the set of legs in contact.
Events are located inside the physics step where they happen: a touch-down of an armed leg, a take-off of a
stance leg, and the section (the vertical velocity crossing zero downward with `P_SECTION_CONTACTS` legs on the
ground: the apex in flight for running, the apex in single support for walking). At the section the leg that took
off longest ago is armed: it lands next. No Python runs per physics step: these functions call MuJoCo's C API
(`tslip_mj.core.capi`) and the laws (`tslip_mj.core.laws`). They are the machine; with NUMBA_DISABLE_JIT=1 the
same functions run uncompiled (tests/test_machine.py holds both to the same bits).
"""

from __future__ import annotations

import math

import numpy as np

from ...controllers.hip_laws import P_THETA_DES
from .. import capi, kinematics, laws, terrain
from .. import layout as U
from ..capi import (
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
from ..jit import jit
from .events import foot, g, locate, physics_step, pin_foot, pl, place_leg, set_spring, sl, trunk
from .layout import (
    ARMED,
    EV_FAIL,
    EV_NO_APEX,
    EV_NONE,
    EV_SECTION,
    EV_TD,
    EV_TO,
    FAIL_FOOT_BELOW,
    FAIL_LENGTHENING,
    FAIL_NO_LEG,
    FAIL_PAST_SECTION,
    FAIL_RISER,
    KIND_FOOT,
    KIND_TAKEOFF,
    KIND_VLO,
    KIND_VY,
    P_DIVERGED_SPEED,
    P_DT,
    P_DT_FLIGHT,
    P_FALL_HIP,
    P_FALL_PITCH,
    P_FOOT_WEIGHT,
    P_L0,
    P_N_LEGS,
    P_NEQ,
    P_NMOCAP,
    P_NQ,
    P_NUD,
    P_NV,
    P_QPITCH,
    P_R_HC,
    P_RISER_TOL,
    P_SECTION_CONTACTS,
    P_SECTION_KIND,
    P_VPITCH,
    P_VX,
    P_VZ,
    PL_EQ,
    PL_QHIP,
    PL_QLEG,
    PL_UD,
    PL_VHIP,
    PL_VLEG,
    RECORD_NO_FORCES,
    S_FAIL_CODE,
    S_FAIL_LEG,
    S_FAIL_VALUE,
    S_NEXT,
    S_NROWS,
    S_PIDACC,
    S_PIDINT,
    S_RECORD,
    S_SEC_G0,
    S_SEC_GVALID,
    S_SEC_LEG,
    S_SECTION_ON,
    S_STATUS,
    S_THINT,
    S_TIME,
    SECTION,
    SL_G0,
    SL_GVALID,
    SL_LAST_TO,
    SL_MODE,
    SL_PSI,
    ST_ROWS_FULL,
    STANCE,
    SWING,
)


@jit(inline="always")
def _views(m, d, OFF, P):
    q = capi.f64_array(d, OFF[O_QPOS], int(P[P_NQ]))
    v = capi.f64_array(d, OFF[O_QVEL], int(P[P_NV]))
    ud = capi.f64_array(d, OFF[O_UD], int(P[P_NUD]))
    return q, v, ud


@jit
def _fail_at(d, OFF, S, h, code, value, leg):
    S[S_TIME] += h
    capi.f64_at(d, OFF[O_TIME])[0] = S[S_TIME]
    S[S_FAIL_CODE] = code
    S[S_FAIL_VALUE] = value
    S[S_FAIL_LEG] = leg


@jit
def contacts(P, S):
    """Legs in stance."""
    n = 0
    for i in range(int(P[P_N_LEGS])):
        if S[sl(i) + SL_MODE] == STANCE:
            n += 1
    return n


@jit
def advance(m, d, OFF, P, S, saved, rows, edges, heights, max_h):
    """One physics step (at most max_h long); the first event inside it ends it there. Returns (h, event, leg)."""
    q, v, ud = _views(m, d, OFF, P)
    mocap = capi.f64_array(d, OFF[O_MOCAP], 3 * int(P[P_NMOCAP]))
    eqact = capi.u8_array(d, OFF[O_EQACT], int(P[P_NEQ]))
    ts = capi.f64_at(m, OFF[O_TIMESTEP])
    n = int(P[P_N_LEGS])
    n_contact = contacts(P, S)
    base = P[P_DT] if n_contact > 0 else P[P_DT_FLIGHT]
    dt = base if max_h >= base else max_h
    qpitch = int(P[P_QPITCH])
    th_a = q[qpitch]
    capi.get_state(m, d, saved)
    record = S[S_RECORD] != 0.0
    # the event functions at the start of the step (kept from the end of the last step where valid)
    for i in range(n):
        s = sl(i)
        mode = S[s + SL_MODE]
        if mode == SWING:
            continue
        if S[s + SL_GVALID] == 0.0:
            S[s + SL_G0] = g(KIND_FOOT if mode == ARMED else KIND_TAKEOFF, i, q, v, P, edges, heights)
        if mode == ARMED and S[s + SL_G0] <= 0.0:  # only a caller that moved the leg or the trunk by hand
            S[S_FAIL_CODE], S[S_FAIL_VALUE], S[S_FAIL_LEG] = FAIL_FOOT_BELOW, S[s + SL_G0], i
            return 0.0, EV_FAIL, i
    section = S[S_SECTION_ON] != 0.0
    sec_kind, sec_leg = int(P[P_SECTION_KIND]), int(S[S_SEC_LEG])
    if section and S[S_SEC_GVALID] == 0.0:
        S[S_SEC_G0] = g(sec_kind, sec_leg, q, v, P, edges, heights)
    physics_step(m, d, q, v, P, S, ts, dt)
    # the functions at the end of the step, then the location of those that crossed zero: the earliest wins
    g1 = np.empty(n + 1)
    for i in range(-1, n):
        if i == SECTION:
            if section:
                g1[0] = g(sec_kind, sec_leg, q, v, P, edges, heights)
        elif S[sl(i) + SL_MODE] != SWING:
            kind = KIND_FOOT if S[sl(i) + SL_MODE] == ARMED else KIND_TAKEOFF
            g1[i + 1] = g(kind, i, q, v, P, edges, heights)
    n_cross, last = 0, -2
    h, win = dt, -2
    for i in range(-1, n):
        if i == SECTION:
            if not section:
                continue
            g0, kind = S[S_SEC_G0], sec_kind
        else:
            mode = S[sl(i) + SL_MODE]
            if mode == SWING:
                continue
            g0, kind = S[sl(i) + SL_G0], KIND_FOOT if mode == ARMED else KIND_TAKEOFF
        if g0 > 0.0 and g1[i + 1] <= 0.0:
            hk = locate(
                m, d, q, v, P, S, ts, saved, kind, sec_leg if i == SECTION else i, g0, g1[i + 1], dt, edges, heights
            )
            n_cross += 1
            last = i
            if win == -2 or hk < h:
                h, win = hk, i
    if n_cross > 1 and last != win:  # the state must end at the earliest event: locate it again
        if win == SECTION:
            g0, kind, leg = S[S_SEC_G0], sec_kind, sec_leg
        else:
            g0, leg = S[sl(win) + SL_G0], win
            kind = KIND_FOOT if S[sl(win) + SL_MODE] == ARMED else KIND_TAKEOFF
        h = locate(m, d, q, v, P, S, ts, saved, kind, leg, g0, g1[win + 1], dt, edges, heights)
    event = EV_NONE
    if n_cross == 0:  # no event: the end values are the next step's start values
        for i in range(n):
            s = sl(i)
            if S[s + SL_MODE] != SWING:
                S[s + SL_G0], S[s + SL_GVALID] = g1[i + 1], 1.0
        if section:
            S[S_SEC_G0], S[S_SEC_GVALID] = g1[0], 1.0
    else:
        for i in range(n):
            S[sl(i) + SL_GVALID] = 0.0  # the state moved to the event: the end values are stale
        S[S_SEC_GVALID] = 0.0
        if win == SECTION:
            if sec_kind == KIND_VY:
                v[int(P[P_VZ])] = 0.0  # the section is vy = 0; the located state is within event_tol of it
            event = EV_SECTION
        elif S[sl(win) + SL_MODE] == ARMED:
            gap = g(KIND_FOOT, win, q, v, P, edges, heights)
            if gap < -P[P_RISER_TOL]:  # the ground jumped under the foot: it met the riser of a step
                _fail_at(d, OFF, S, h, FAIL_RISER, gap, win)
                return h, EV_FAIL, win
            if record:
                S[S_TIME] += h  # the last sample before the switch, at the touch-down instant
                sample(m, d, OFF, P, S, rows)
                S[S_TIME] -= h
            fx, fy = foot(q, P, win)
            pin_foot(q, v, mocap, eqact, P, win, fx, fy)
            ldot = v[int(P[pl(win) + PL_VLEG])]
            if ldot > 0.0:  # the hip moves away from the foot: the leg would pull on the ground
                eqact[int(P[pl(win) + PL_EQ])] = 0
                _fail_at(d, OFF, S, h, FAIL_LENGTHENING, ldot, win)
                return h, EV_FAIL, win
            set_spring(m, OFF, P, win, True)
            ud[int(P[pl(win) + PL_UD]) + U.L_STANCE] = 1.0
            S[sl(win) + SL_MODE] = STANCE
            event = EV_TD
        else:
            event = EV_TO
    if n_contact > 0 and S[S_PIDACC] != 0.0:  # the PID's pitch-error integral over stance
        th_des = ud[_first_stance_block(P, S) + U.L_LAW_PARAMS + P_THETA_DES]
        S[S_PIDINT] += 0.5 * ((th_des - th_a) + (th_des - q[qpitch])) * h
        ud[U.U_PID_INTEGRAL] = S[S_PIDINT]
    ts[0] = P[P_DT]
    S[S_TIME] += h
    capi.f64_at(d, OFF[O_TIME])[0] = S[S_TIME]
    S[S_THINT] += 0.5 * (th_a + q[qpitch]) * h
    if event == EV_TO:
        if record:
            sample(m, d, OFF, P, S, rows)  # the last stance sample
        b, s = pl(win), sl(win)
        eqact[int(P[b + PL_EQ])] = 0
        set_spring(m, OFF, P, win, False)
        ud[int(P[b + PL_UD]) + U.L_STANCE] = 0.0
        S[s + SL_MODE] = SWING
        S[s + SL_PSI] = q[qpitch] + q[int(P[b + PL_QHIP])]  # the leg keeps its take-off angle until armed
        S[s + SL_LAST_TO] = S[S_TIME]
        place_leg(q, v, P, win, S[s + SL_PSI])
        left = contacts(P, S)
        if left == int(P[P_SECTION_CONTACTS]):
            S[S_SECTION_ON] = 1.0
            if sec_kind == KIND_VLO:  # the stance leg whose vertical orientation ends the step
                S[S_SEC_LEG] = _first_stance_leg(P, S)
                if g(KIND_VLO, int(S[S_SEC_LEG]), q, v, P, edges, heights) <= 0.0:
                    S[S_FAIL_CODE], S[S_FAIL_VALUE], S[S_FAIL_LEG] = FAIL_PAST_SECTION, 0.0, win
                    return h, EV_FAIL, win
            elif left == 0 and v[int(P[P_VZ])] <= 0.0:  # ballistic and falling: no apex follows
                event = EV_NO_APEX
        elif left == 0 and not _any_armed(P, S):  # in the air with no leg to land on (walking took off)
            S[S_FAIL_CODE], S[S_FAIL_VALUE], S[S_FAIL_LEG] = FAIL_NO_LEG, 0.0, win
            return h, EV_FAIL, win
    elif event == EV_SECTION:
        S[S_SECTION_ON] = 0.0
        nxt = _next_leg(P, S)
        S[S_NEXT] = nxt
        if nxt >= 0:
            S[sl(nxt) + SL_MODE] = ARMED
            place_leg(q, v, P, nxt, S[sl(nxt) + SL_PSI])
    return h, event, win


@jit
def _first_stance_block(P, S):
    """The userdata block of the first leg in stance (its law's desired pitch drives the PID integral)."""
    for i in range(int(P[P_N_LEGS])):
        if S[sl(i) + SL_MODE] == STANCE:
            return int(P[pl(i) + PL_UD])
    return int(P[pl(0) + PL_UD])


@jit
def _first_stance_leg(P, S):
    for i in range(int(P[P_N_LEGS])):
        if S[sl(i) + SL_MODE] == STANCE:
            return i
    return -1


@jit
def _any_armed(P, S):
    for i in range(int(P[P_N_LEGS])):
        if S[sl(i) + SL_MODE] == ARMED:
            return True
    return False


@jit
def _next_leg(P, S):
    """The leg to arm at the section: of the legs off the ground, the one that took off first (-1: none)."""
    best, t_best = -1, math.inf
    for i in range(int(P[P_N_LEGS])):
        s = sl(i)
        if S[s + SL_MODE] == SWING and (best < 0 or S[s + SL_LAST_TO] < t_best):
            best, t_best = i, S[s + SL_LAST_TO]
    return best


@jit
def healthy(d, OFF, P, edges, heights):
    """A finite state, no bad acceleration, sane velocities, an upright trunk, the hip high enough above the
    ground (the message is made in Python from the same state: `Simulation.check_alive`)."""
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
    x, y, th = trunk(q, P)
    if abs(th) > P[P_FALL_PITCH]:
        return False
    hx, hy = kinematics.hip_position(x, y, th, P[P_R_HC])
    return hy - terrain.ground_height(hx, edges, heights, edges.size) >= P[P_FALL_HIP]


@jit
def sample(m, d, OFF, P, S, rows):
    """One series row into rows[S_NROWS] (a forward pass for the constraint forces): the trunk, then each leg.

    With S_RECORD = RECORD_NO_FORCES there is no forward pass and the GRF columns are NaN (the other columns are
    functions of qpos, qvel and the laws' settings only: the same bits either way)."""
    i = int(S[S_NROWS])
    if i >= rows.shape[0]:
        S[S_STATUS] = ST_ROWS_FULL
        return
    forces = S[S_RECORD] != RECORD_NO_FORCES
    if forces:
        capi.mj_forward(m, d)
    q, v, ud = _views(m, d, OFF, P)
    x, y, th = trunk(q, P)
    r = rows[i]
    r[0], r[1], r[2], r[3] = S[S_TIME], x, y, th
    r[4], r[5], r[6] = v[int(P[P_VX])], v[int(P[P_VZ])], v[int(P[P_VPITCH])]
    share = laws.stance_share(ud)
    nefc = capi.i32_at(d, OFF[O_NEFC])[0]
    for j in range(int(P[P_N_LEGS])):
        b, c = pl(j), 7 + 13 * j
        ub = int(P[b + PL_UD])
        fx, fy = foot(q, P, j)
        f_sp, f_dp, tau_a, tau_b = 0.0, 0.0, 0.0, 0.0
        if ud[ub + U.L_STANCE] != 0.0:
            f_sp, f_dp, tau_a, tau_b = laws.leg_forces(ud, ub, q, v, share)
        gx, gy = (0.0, 0.0) if forces else (math.nan, math.nan)
        stance = S[sl(j) + SL_MODE] == STANCE
        if forces and stance and nefc > 0:
            etype = capi.i32_array(d, OFF[O_EFC_TYPE], nefc)
            eid = capi.i32_array(d, OFF[O_EFC_ID], nefc)
            force = capi.f64_array(d, OFF[O_EFC_FORCE], nefc)
            found = 0
            eq = int(P[b + PL_EQ])
            for k in range(nefc):
                if etype[k] == capi.MJCNSTR_EQUALITY and eid[k] == eq:  # world x, y, z rows of the connect
                    if found == 0:
                        gx = force[k]
                    elif found == 2:
                        gy = force[k] - P[P_FOOT_WEIGHT]
                    found += 1
        qleg, qhip = int(P[b + PL_QLEG]), int(P[b + PL_QHIP])
        r[c], r[c + 1] = P[P_L0] + q[qleg], v[int(P[b + PL_VLEG])]
        r[c + 2] = q[int(P[P_QPITCH])] + q[qhip]
        r[c + 3] = v[int(P[P_VPITCH])] + v[int(P[b + PL_VHIP])]
        r[c + 4], r[c + 5] = fx, fy
        r[c + 6], r[c + 7], r[c + 8], r[c + 9], r[c + 10], r[c + 11] = f_sp, f_dp, tau_a, tau_b, gx, gy
        r[c + 12] = 1.0 if stance else 0.0
    S[S_NROWS] = i + 1
