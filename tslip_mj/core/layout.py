"""Names and memory layout shared by the model builder, the stance law and the native callbacks.

- Element names: the interface between the MJCF files (`models/`) and the code; ids are looked up by them once.
- The userdata layout: the float64 slots of `mjData.userdata` in which each simulation keeps the settings of its
  stance law, so that MuJoCo's process-global native callbacks can run every simulation's own law.
"""

from __future__ import annotations

import numpy as np


class NativeUnavailable(RuntimeError):
    """The native law cannot be used (numba missing, compilation failed, model without userdata...)."""


# --- element names -------------------------------------------------------------------------------------------
TRUNK_BODY = "trunk"
THIGH_BODY = "thigh"
SHANK_BODY = "shank"
ANCHOR_BODY = "anchor"
GROUND_NEAR_BODY, GROUND_FAR_BODY = "ground_near", "ground_far"  # mocap boxes that draw the ground
JOINT_X, JOINT_Z, JOINT_PITCH = "trunk_x", "trunk_z", "trunk_pitch"
JOINT_HIP, JOINT_LEG = "hip", "leg_length"
SITE_COM, SITE_HIP, SITE_FOOT, SITE_ANCHOR = "com", "hip", "foot", "anchor"
ACTUATOR_HIP = "hip"
EQUALITY_STANCE = "stance_foot"
CAMERA_SIDE = "side"

# --- userdata layout (float64 slots) -------------------------------------------------------------------------
MAGIC = 8_675_309_000_002.0  # slot 0 of a data whose law is native (layout version 2); exact in float64
(
    S_MAGIC,
    S_STANCE,  # 1.0 in stance, 0.0 in flight (the law is zero in flight)
    S_R_VP,  # m
    S_THETA_VP,  # rad
    S_VP_BODY,  # 1.0: VP angle in the trunk frame (r_vp > 0), 0.0: in the world frame
    S_PID_ON,
    S_KP,  # N m / rad
    S_KD,  # N m s / rad
    S_KI,  # N m / (rad s)
    S_PID_INTEGRAL,  # rad s, constant over a physics step
    S_THETA_DES,  # rad
    S_K,  # N/m
    S_C,  # N s/m^2 (bilinear) or N s/m (linear)
    S_L0,  # m
    S_R_HC,  # m
    S_Z0,  # m, height of the trunk body frame at qpos = 0 (l0 + r_hc, as TSLIPModel computes it)
    S_BILINEAR,  # 1.0 bilinear damper (Eq. 5), 0.0 linear
    S_TAU_MAX,  # N m
    S_QX,  # qpos / qvel / ctrl indices (stored as floats)
    S_QZ,
    S_QPITCH,
    S_QHIP,
    S_QLEG,
    S_VPITCH,
    S_VLEG,
    S_ACT,
    S_NQ,
    S_NV,
    S_NU,
    S_EXT_ON,  # 1.0: the hip torque is S_TAU_EXT (saturated) instead of VP + PID
    S_TAU_EXT,  # N m, trunk on leg, CCW; 0.0 while S_EXT_ON is 0.0
    N_SETTINGS,  # slots below this are written by StanceLaw; the counters after it by the callbacks
) = range(32)
S_CALLS_CONTROL = N_SETTINGS  # incremented by the native control callback at every call (proof of use)
S_CALLS_PASSIVE = N_SETTINGS + 1
USERDATA_SIZE = 34  # slots a model must reserve (spec.nuserdata)


def settings_block(
    tmodel,
    stance: bool,
    vp,
    pid,
    pid_integral: float,
    theta_des: float,
    tau_external: float | None = None,
) -> np.ndarray:
    """The N_SETTINGS slots describing one law (what `StanceLaw` writes into userdata).

    Args:
        tmodel: the `TSLIPModel` (parameters, numerical settings and ids).
        stance: the law acts (stance) or not (flight).
        vp: the `VirtualPoint` target.
        pid: the `PIDGains` added to the VP torque, or None.
        pid_integral: integral of the pitch error (rad s).
        theta_des: desired pitch of the PID (rad).
        tau_external: a hip torque that replaces VP + PID (N m), or None.
    """
    p, cfg, i, m = tmodel.params, tmodel.config, tmodel.ids, tmodel.model
    b = np.zeros(N_SETTINGS)
    b[S_MAGIC] = MAGIC
    b[S_STANCE] = 1.0 if stance else 0.0
    b[S_R_VP], b[S_THETA_VP] = vp.r_vp, vp.theta_vp
    b[S_VP_BODY] = 1.0 if vp.r_vp > 0 else 0.0
    if pid is not None:
        b[S_PID_ON], b[S_KP], b[S_KD], b[S_KI] = 1.0, pid.kp, pid.kd, pid.ki
    b[S_PID_INTEGRAL], b[S_THETA_DES] = pid_integral, theta_des
    b[S_K], b[S_C], b[S_L0], b[S_R_HC] = p.k, p.c, p.l0, p.r_hc
    b[S_Z0] = p.l0 + p.r_hc
    b[S_BILINEAR] = 1.0 if p.damping == "bilinear" else 0.0
    b[S_TAU_MAX] = cfg.tau_max
    b[S_QX], b[S_QZ], b[S_QPITCH], b[S_QHIP], b[S_QLEG] = i.qx, i.qz, i.qpitch, i.qhip, i.qleg
    b[S_VPITCH], b[S_VLEG], b[S_ACT] = i.vpitch, i.vleg, i.act_hip
    b[S_NQ], b[S_NV], b[S_NU] = m.nq, m.nv, m.nu
    if tau_external is not None:
        b[S_EXT_ON], b[S_TAU_EXT] = 1.0, tau_external
    return b
