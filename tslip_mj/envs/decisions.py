"""The environments' reward terms as plain functions of floats: one env calls them in Python, the vector envs call
the same functions compiled (numba), for a whole batch at once, so both give the same bits.

They use `math.exp` (the C library's exp, in Python and in compiled code alike), never `numpy.exp`, whose SIMD
kernels differ from it in the last bit for about one argument in twenty.
"""

from __future__ import annotations

import math

from numba.extending import register_jitable


@register_jitable
def step_reward_terms(
    ok: bool,
    healthy: bool,
    recorded: bool,
    x_dot: float,
    mean_theta: float,
    hip_work_pos: float,
    target_speed: float,
    theta_des: float,
    speed_scale: float,
    lean_scale: float,
    w_speed: float,
    w_lean: float,
    w_energy: float,
    healthy_reward: float,
    energy_scale: float,
) -> tuple[float, float, float, float]:
    """(reward_speed, reward_lean, reward_energy, reward_survive) of an apex-to-apex step (`TSLIPStepEnv`).

    `ok`: the step reached its apex; `healthy`: that apex is healthy; `recorded`: the step was recorded (its
    positive hip work `hip_work_pos`, J, is known). All four are 0 unless the step is ok and healthy.
    """
    speed, lean, energy, survive = 0.0, 0.0, 0.0, 0.0
    if ok and healthy:
        if recorded:
            energy = -w_energy * hip_work_pos / energy_scale
        dv = (x_dot - target_speed) / speed_scale
        dth = (mean_theta - theta_des) / lean_scale
        speed = w_speed * math.exp(-dv * dv)
        lean = w_lean * math.exp(-dth * dth)
        survive = healthy_reward
    return speed, lean, energy, survive


@register_jitable
def hip_reward_terms(
    failed: bool,
    vx: float,
    theta: float,
    action0: float,
    target_speed: float,
    theta_des: float,
    speed_scale: float,
    lean_scale: float,
    w_speed: float,
    w_lean: float,
    w_ctrl: float,
    healthy_reward: float,
) -> tuple[float, float, float, float]:
    """(reward_speed, reward_lean, reward_ctrl, reward_survive) of a control step (`TSLIPHipEnv`), with the state
    at its end; `failed`: the step ends the episode (no survive reward). A non-finite state gives 0 for the
    tracking terms."""
    dv = (vx - target_speed) / speed_scale if math.isfinite(vx) else math.inf
    dth = (theta - theta_des) / lean_scale if math.isfinite(theta) else math.inf
    speed = w_speed * math.exp(-dv * dv)
    lean = w_lean * math.exp(-dth * dth)
    ctrl = -w_ctrl * action0**2
    survive = 0.0 if failed else healthy_reward
    return speed, lean, ctrl, survive
