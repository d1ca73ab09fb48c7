"""The arrays of the hybrid machine: one simulation's constants `P` and the machine's state `S`, both float64.

Each has a global part and one block per leg (legs are data: `p_leg(i)` and `s_leg(i)` give a block's start).
The codes of phases, events, failures and statuses are here too, so that the kernels and the Python glue agree.
"""

from __future__ import annotations

# --- constants of one simulation: global slots ---------------------------------------------------------------
(
    P_K,
    P_C,
    P_L0,
    P_R_HC,
    P_Z0,
    P_BILINEAR,
    P_DT,
    P_DT_FLIGHT,
    P_EVENT_TOL,
    P_MAX_STEP_TIME,
    P_FOOT_WEIGHT,
    P_FALL_PITCH,
    P_FALL_HIP,
    P_DIVERGED_SPEED,
    P_QX,
    P_QZ,
    P_QPITCH,
    P_VX,
    P_VZ,
    P_VPITCH,
    P_NQ,
    P_NV,
    P_NMOCAP,
    P_NEQ,
    P_NUD,
    P_NJNT,
    P_RISER_TOL,
    P_STEP_EPS,
    P_HEALTH_EVERY,
    P_LOCATE_MAX_ITER,
    P_N_LEGS,
    P_SECTION_CONTACTS,  # legs in contact at the section (0: apex in flight, running; 1: single support, walking)
    P_SECTION_KIND,  # the section's event function: KIND_VY (the apex) or KIND_VLO (the stance leg vertical)
    N_P_GLOBAL,
) = range(34)
# per leg
PL_QHIP, PL_QLEG, PL_VHIP, PL_VLEG, PL_EQ, PL_MOCAP, PL_JNT, PL_UD, N_PL = range(9)


def p_leg(i: int) -> int:
    return N_P_GLOBAL + i * N_PL


def p_size(n_legs: int) -> int:
    return N_P_GLOBAL + n_legs * N_PL


# --- the machine's state: global slots -----------------------------------------------------------------------
(
    S_TIME,
    S_THINT,  # integral of the pitch over the step (rad s)
    S_PIDACC,  # 1.0: accumulate the PID integral
    S_PIDINT,  # rad s
    S_SECTION_ON,  # 1.0: the section event (vy crossing zero downward) is armed
    S_SEC_GVALID,
    S_SEC_G0,
    S_NEXT,  # the leg armed at the last section (the next to touch down)
    S_RECORD,
    S_NROWS,
    S_T0,
    S_STATUS,
    S_T_END,
    S_NEV,
    S_FAIL_CODE,
    S_FAIL_VALUE,
    S_FAIL_LEG,
    S_SEC_LEG,  # the stance leg whose vertical orientation is the section (walking)
    N_S_GLOBAL,
) = range(19)
# per leg
(
    SL_MODE,  # SWING, ARMED or STANCE
    SL_PSI,  # rad: the leg's absolute angle while it is not in stance (the touch-down angle once armed)
    SL_GVALID,
    SL_G0,
    SL_T_TD,  # s from the step's start apex, NaN if the leg did not touch down in this step
    SL_T_TO,
    SL_TD_FOOTX,  # m
    SL_LAST_TO,  # s (machine time) of the leg's last take-off, -inf before the first
    N_SL,
) = range(9)


def s_leg(i: int) -> int:
    return N_S_GLOBAL + i * N_SL


def s_size(n_legs: int) -> int:
    return N_S_GLOBAL + n_legs * N_SL


# values of S_RECORD: no samples; every sample with a forward pass (the constraint forces, the GRF columns); the
# samples without it (their GRF columns NaN: every other column has the same bits, the forward pass changes no state)
RECORD_OFF, RECORD_FULL, RECORD_NO_FORCES = 0.0, 1.0, 2.0
SWING, ARMED, STANCE = 0.0, 1.0, 2.0  # leg modes: in the air (held at its angle), waiting to land, on the ground
EV_NONE, EV_TD, EV_TO, EV_SECTION, EV_NO_APEX, EV_FAIL = 0, 1, 2, 3, 4, 5
FAIL_FOOT_BELOW, FAIL_RISER, FAIL_LENGTHENING, FAIL_NO_LEG, FAIL_PAST_SECTION = 1, 2, 3, 4, 5
ST_RUNNING, ST_OK, ST_UNHEALTHY, ST_NO_APEX, ST_TIMEOUT, ST_FAIL, ST_ROWS_FULL = 0, 1, 2, 3, 4, 5, 6
N_EVENTS = 16  # events kept per step (a running step has three, a walking step three, a fall fewer)
KIND_FOOT, KIND_TAKEOFF, KIND_VY, KIND_VLO = 0, 1, 2, 3  # event functions
SECTION = -1  # the "leg" of the section event
