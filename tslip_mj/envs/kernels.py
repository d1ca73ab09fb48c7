"""The vector envs' compiled decisions: the same plain functions as the single envs (`tslip_mj.envs.decisions`,
the Raibert law, the machine's kinematics and event functions), compiled by numba and run over a whole batch in
one call.

`hip_steps` is `TSLIPHipEnv.step` for every sub-environment of a batch: the hip torque of the action,
the physics of the control period to each event (`tslip_mj.core.machine.loops.advance_for`), the touch-down
decision at an apex (the Raibert law, or the commanded angle) with the check that the foot clears the ground, the
health checks, the observation and the reward terms. What it keeps between calls is in the arrays it is given:
the constants `C` (`H_*` slots, from `hip_constants`) and the per-env controller state `R` (`R_*` slots). The
failure messages are made afterwards in Python from the failure code and the same state.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..controllers.hip_laws import LAW_EXTERNAL, P_TAU
from ..controllers.raibert import raibert_angle
from ..core import capi, kinematics
from ..core import layout as U
from ..core.capi import O_QPOS, O_QVEL, O_UD, O_WARN_BADQACC
from ..core.jit import jit
from ..core.machine.events import g, pl, place_leg, sl
from ..core.machine.layout import (
    ARMED,
    EV_FAIL,
    EV_NO_APEX,
    EV_NONE,
    EV_SECTION,
    KIND_FOOT,
    P_DIVERGED_SPEED,
    P_L0,
    P_NQ,
    P_NUD,
    P_NV,
    P_QPITCH,
    P_QX,
    P_QZ,
    P_R_HC,
    P_VPITCH,
    P_VX,
    P_VZ,
    P_Z0,
    PL_QHIP,
    PL_QLEG,
    PL_UD,
    PL_VHIP,
    PL_VLEG,
    S_NEXT,
    S_RECORD,
    S_TIME,
    SL_GVALID,
    SL_MODE,
    SL_PSI,
    STANCE,
)
from ..core.machine.loops import advance_for
from .decisions import hip_reward_terms, step_reward_terms

# --- the hip env's constants (C) ---------------------------------------------------------------------------------
(
    H_MAX_TORQUE,  # N m at action[0] = 1
    H_TD_ACTION,  # 1.0: action[1] is the touch-down angle
    H_TD_LO,  # rad, its range
    H_TD_HI,
    H_K_XDOT0,  # the Raibert law's gains
    H_K_XDOT,
    H_K_Y,
    H_TERMINATE,  # 1.0: terminate when unhealthy
    H_HIP_MIN,  # m, healthy_hip_height
    H_ANGLE_LO,  # rad, healthy_angle_range
    H_ANGLE_HI,
    H_PERIOD,  # s, the control period dt
    H_EPS,  # s, a time left below this is no time
    H_EXCLUDE_X,  # 1.0: the CoM x is not observed
    H_REWARD,  # first of the 8 constants of `hip_reward_terms` (target speed first)
) = range(15)
N_H = H_REWARD + 8
# --- a sub-environment's controller state (R) --------------------------------------------------------------------
R_RAIBERT_TD, R_PREV_Y, R_PREV_XDOT, R_HAS_PREV, R_TD_COMMAND, R_THETA_TD, N_R = range(7)
# --- why a control step ended the episode ------------------------------------------------------------------------
F_NONE, F_FOOT_BELOW, F_NO_APEX, F_MACHINE, F_DIVERGED, F_HIP_LOW, F_PITCH = range(7)
MAX_EVENTS = 16  # events kept per control step (a 2 ms step has at most two)


def hip_constants(env) -> np.ndarray:
    """The constants C of a `TSLIPHipEnv` (its keyword arguments as the kernel reads them)."""
    C = np.zeros(N_H)
    g = env._raibert_gains
    C[H_MAX_TORQUE], C[H_TD_ACTION] = env.max_hip_torque, float(env._touchdown_action)
    C[H_TD_LO], C[H_TD_HI] = env._td_range
    C[H_K_XDOT0], C[H_K_XDOT], C[H_K_Y] = g.k_xdot0, g.k_xdot, g.k_y
    C[H_TERMINATE], C[H_HIP_MIN] = float(env._terminate_when_unhealthy), env._healthy_hip_height
    C[H_ANGLE_LO], C[H_ANGLE_HI] = env._healthy_angle_range
    C[H_PERIOD], C[H_EPS] = env.dt, env.step_eps
    C[H_EXCLUDE_X] = float(env._exclude_x)
    C[H_REWARD:] = env._reward_constants
    return C


def hip_state(env, out: np.ndarray) -> None:
    """A `TSLIPHipEnv`'s controller state (after its reset) into its row of R."""
    r = env._raibert
    out[R_RAIBERT_TD], out[R_HAS_PREV] = r.theta_td, 0.0 if r.prev is None else 1.0
    out[R_PREV_Y], out[R_PREV_XDOT] = (0.0, 0.0) if r.prev is None else (r.prev.y, r.prev.x_dot)
    out[R_TD_COMMAND], out[R_THETA_TD] = env._td_command, env.theta_td


@jit
def _diverged(d, OFF, P, q, v):
    """`Simulation.diverged()`: a non-finite state, MuJoCo's bad-acceleration warning, absurd velocities."""
    for j in range(int(P[P_NQ])):
        if not math.isfinite(q[j]):
            return True
    for j in range(int(P[P_NV])):
        if not math.isfinite(v[j]):
            return True
    if capi.i32_at(d, OFF[O_WARN_BADQACC])[0] > 0:
        return True
    vx, vy, om = v[int(P[P_VX])], v[int(P[P_VZ])], v[int(P[P_VPITCH])]
    return max(abs(vx), abs(vy), abs(om)) > P[P_DIVERGED_SPEED]


@jit
def _unhealthy(d, OFF, P, q, v, C):
    """`TSLIPHipEnv._unhealthy_reason` as a failure code."""
    if _diverged(d, OFF, P, q, v):
        return F_DIVERGED
    if C[H_TERMINATE] == 0.0:
        return F_NONE
    x, y, th = q[int(P[P_QX])], q[int(P[P_QZ])] + P[P_Z0], q[int(P[P_QPITCH])]
    _, hip_y = kinematics.hip_position(x, y, th, P[P_R_HC])
    if hip_y < C[H_HIP_MIN]:
        return F_HIP_LOW
    if not (C[H_ANGLE_LO] <= th and th <= C[H_ANGLE_HI]):
        return F_PITCH
    return F_NONE


@jit
def _set_touchdown_angle(q, v, P, S, edges, heights, theta_td):
    """`Simulation.set_touchdown_angle(theta_td)` of the next leg: F_FOOT_BELOW (nothing changed) when an armed
    leg's foot would be at or below the ground."""
    leg = int(S[S_NEXT])
    s = sl(leg)
    psi = math.pi / 2 - theta_td
    if S[s + SL_MODE] == ARMED:
        qh = int(P[pl(leg) + PL_QHIP])
        q_hip = q[qh]
        place_leg(q, v, P, leg, psi)
        if g(KIND_FOOT, leg, q, v, P, edges, heights) <= 0.0:
            q[qh] = q_hip  # put the leg back
            return F_FOOT_BELOW
    if S[s + SL_MODE] != STANCE:
        S[s + SL_PSI] = psi
        S[s + SL_GVALID] = 0.0
    return F_NONE


@jit
def _next_touchdown(q, v, P, S, edges, heights, C, R):
    """`TSLIPHipEnv._next_touchdown` at an apex: the Raibert law (or the commanded angle), then the leg placed."""
    if C[H_TD_ACTION] != 0.0:
        theta_td = R[R_TD_COMMAND]
    else:
        y, x_dot = q[int(P[P_QZ])] + P[P_Z0], v[int(P[P_VX])]
        prev_y, prev_x_dot = (R[R_PREV_Y], R[R_PREV_XDOT]) if R[R_HAS_PREV] != 0.0 else (y, x_dot)
        theta_td = raibert_angle(
            R[R_RAIBERT_TD], x_dot, y, prev_x_dot, prev_y, C[H_REWARD], C[H_K_XDOT0], C[H_K_XDOT], C[H_K_Y]
        )
        R[R_RAIBERT_TD], R[R_PREV_Y], R[R_PREV_XDOT], R[R_HAS_PREV] = theta_td, y, x_dot, 1.0
    R[R_THETA_TD] = theta_td
    return _set_touchdown_angle(q, v, P, S, edges, heights, theta_td)


@jit
def _observe(q, v, P, S, C, out):
    """The observation (`TSLIPHipEnv._get_obs`): non-finite entries as 0 (NaN) or +-1e6."""
    qp, b = int(P[P_QPITCH]), pl(0)
    qh = int(P[b + PL_QHIP])
    k = 0
    if C[H_EXCLUDE_X] == 0.0:
        out[0] = q[int(P[P_QX])]
        k = 1
    out[k] = q[int(P[P_QZ])] + P[P_Z0]
    out[k + 1] = q[qp]
    out[k + 2] = v[int(P[P_VX])]
    out[k + 3] = v[int(P[P_VZ])]
    out[k + 4] = v[int(P[P_VPITCH])]
    out[k + 5] = P[P_L0] + q[int(P[b + PL_QLEG])]
    out[k + 6] = v[int(P[b + PL_VLEG])]
    out[k + 7] = q[qp] + q[qh]
    out[k + 8] = v[int(P[P_VPITCH])] + v[int(P[b + PL_VHIP])]
    out[k + 9] = 1.0 if S[sl(0) + SL_MODE] == STANCE else 0.0
    out[k + 10] = C[H_REWARD]
    for j in range(out.shape[0]):
        x = out[j]
        if math.isnan(x):
            out[j] = 0.0
        elif x == math.inf:
            out[j] = 1e6
        elif x == -math.inf:
            out[j] = -1e6


@jit
def _hip_step(m, d, OFF, P, S, saved, rows, edges, heights, a, C, R, obs, terms, out, events):
    """One control step of one sub-environment (`TSLIPHipEnv.step`). out: failure code, hip torque, hip work,
    time, x, vx, events."""
    q = capi.f64_array(d, OFF[O_QPOS], int(P[P_NQ]))
    v = capi.f64_array(d, OFF[O_QVEL], int(P[P_NV]))
    ud = capi.f64_array(d, OFF[O_UD], int(P[P_NUD]))
    tau = a[0] * C[H_MAX_TORQUE]
    b = int(P[pl(0) + PL_UD])
    ud[b + U.L_LAW] = LAW_EXTERNAL  # the policy's torque replaces the stance law's
    ud[b + U.L_LAW_PARAMS + P_TAU] = tau
    if C[H_TD_ACTION] != 0.0:
        lo, hi = C[H_TD_LO], C[H_TD_HI]
        R[R_TD_COMMAND] = min(max(0.5 * (lo + hi) + 0.5 * (hi - lo) * a[1], lo), hi)
    S[S_RECORD] = 0.0
    qh = int(P[pl(0) + PL_QHIP])
    period, eps = C[H_PERIOD], C[H_EPS]
    elapsed, work, failure, n_ev = 0.0, 0.0, F_NONE, 0
    in_stance, q_hip = S[sl(0) + SL_MODE] == STANCE, q[qh]
    while True:
        h, event, _ = advance_for(m, d, OFF, P, S, saved, rows, edges, heights, period - elapsed)
        elapsed += h
        if in_stance:  # constant torque over a stance piece: W = tau * change of the hip joint angle
            work += tau * (q[qh] - q_hip)
        if event != EV_NONE:
            if n_ev < events.shape[0]:
                events[n_ev] = event
            n_ev += 1
        if event == EV_SECTION:
            failure = _next_touchdown(q, v, P, S, edges, heights, C, R)
        elif event == EV_NO_APEX:
            failure = F_NO_APEX
        elif event == EV_FAIL:
            failure = F_MACHINE
        if failure == F_NONE:
            failure = _unhealthy(d, OFF, P, q, v, C)
        if failure != F_NONE or period - elapsed <= eps:
            break
        in_stance, q_hip = S[sl(0) + SL_MODE] == STANCE, q[qh]
    _observe(q, v, P, S, C, obs)
    vx, th = v[int(P[P_VX])], q[int(P[P_QPITCH])]
    c = C[H_REWARD:]
    terms[0], terms[1], terms[2], terms[3] = hip_reward_terms(
        failure != F_NONE, vx, th, a[0], c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]
    )
    out[0], out[1], out[2], out[3] = failure, tau, work, S[S_TIME]
    out[4], out[5], out[6] = q[int(P[P_QX])], vx, n_ev


@jit
def hip_steps_serial(active, ms, ds, OFF, Ps, Ss, saveds, edges, heights, n_edges, A, C, R, obs, terms, out, ev):
    """`hip_steps` one sub-environment after the other (a small batch)."""
    rows = np.empty((0, 1))
    for i in range(ms.shape[0]):
        if active[i]:
            k = n_edges[i]
            _hip_step(
                ms[i], ds[i], OFF, Ps[i], Ss[i], saveds[i], rows, edges[i, :k], heights[i, :k],
                A[i], C, R[i], obs[i], terms[i], out[i], ev[i],
            )  # fmt: skip


@jit(parallel=True)
def hip_steps(active, ms, ds, OFF, Ps, Ss, saveds, edges, heights, n_edges, A, C, R, obs, terms, out, ev):
    """A control step of every active sub-environment, spread over numba's threads: observations (obs), the four
    reward terms (terms), and out = (failure code, hip torque, hip work, time, x, vx, number of events) with the
    events' codes in ev."""
    rows = np.empty((0, 1))
    for i in numba.prange(ms.shape[0]):
        if active[i]:
            k = n_edges[i]
            _hip_step(
                ms[i], ds[i], OFF, Ps[i], Ss[i], saveds[i], rows, edges[i, :k], heights[i, :k],
                A[i], C, R[i], obs[i], terms[i], out[i], ev[i],
            )  # fmt: skip


@jit
def step_rewards(ok, healthy, recorded, x_dot, mean_theta, hip_work_pos, constants):
    """The four reward terms (arrays over the batch) of `step_reward_terms`; `constants`: the env's
    (`TSLIPStepEnv._reward_constants`)."""
    n = ok.shape[0]
    speed, lean, energy, survive = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
    c = constants
    for i in range(n):
        speed[i], lean[i], energy[i], survive[i] = step_reward_terms(
            ok[i], healthy[i], recorded[i], x_dot[i], mean_theta[i], hip_work_pos[i],
            c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8],
        )  # fmt: skip
    return speed, lean, energy, survive
