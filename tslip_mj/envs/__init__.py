"""Gymnasium environments on the study's TSLIP model (same MJCF, damping and event handling as `tslip run`).

Two levels of control on the monopod and one on the biped, all registered under the namespace ``tslip_mj``:

| id | one action per | action | class |
|---|---|---|---|
| ``tslip_mj/TSLIPHip-v0`` | control step (2 ms) | hip torque (optionally the TD angle) | `hip.TSLIPHipEnv` |
| ``tslip_mj/TSLIPStep-v0`` | apex-to-apex step | TD angle, VP radius and angle, PID weight | `step.TSLIPStepEnv` |
| ``tslip_mj/TSLIPBiped-v0`` | control step (2 ms) | both hip torques (walking or running) | `biped.TSLIPBipedEnv` |

Registration happens when this package is imported (it imports Gymnasium only, not MuJoCo), so either
``import tslip_mj.envs`` or ``gymnasium.make("tslip_mj.envs:tslip_mj/TSLIPStep-v0")`` makes the ids known
(``import tslip_mj`` alone does not import Gymnasium). Rendering headless needs ``MUJOCO_GL=egl`` (or
``osmesa``) set before MuJoCo is first imported; the package never sets it for the process.
Gymnasium 1.x does not read the ``gymnasium.envs`` entry-point group any more; `register_envs` is kept as that
entry point for tools that still do.
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

NAMESPACE = "tslip_mj"
HIP_ENV_ID = f"{NAMESPACE}/TSLIPHip-v0"
STEP_ENV_ID = f"{NAMESPACE}/TSLIPStep-v0"
BIPED_ENV_ID = f"{NAMESPACE}/TSLIPBiped-v0"

HIP_MAX_EPISODE_STEPS = 2500  # control steps of 2 ms: 5 s of running, about 12 apex-to-apex steps
STEP_MAX_EPISODE_STEPS = 100  # apex-to-apex steps
BIPED_MAX_EPISODE_STEPS = 2500  # control steps of 2 ms: 5 s, about 10 walking or 16 running steps at the defaults

__all__ = [
    "BIPED_ENV_ID",
    "BIPED_MAX_EPISODE_STEPS",
    "HIP_ENV_ID",
    "HIP_MAX_EPISODE_STEPS",
    "NAMESPACE",
    "STEP_ENV_ID",
    "STEP_MAX_EPISODE_STEPS",
    "register_envs",
]


def register_envs() -> None:
    """Register the environment ids with Gymnasium (idempotent)."""
    if HIP_ENV_ID not in registry:
        register(
            id=HIP_ENV_ID,
            entry_point="tslip_mj.envs.hip:TSLIPHipEnv",
            vector_entry_point="tslip_mj.envs.vector:TSLIPHipVectorEnv",
            max_episode_steps=HIP_MAX_EPISODE_STEPS,
        )
    if STEP_ENV_ID not in registry:
        register(
            id=STEP_ENV_ID,
            entry_point="tslip_mj.envs.step:TSLIPStepEnv",
            vector_entry_point="tslip_mj.envs.vector:TSLIPStepVectorEnv",
            max_episode_steps=STEP_MAX_EPISODE_STEPS,
        )
    if BIPED_ENV_ID not in registry:
        register(
            id=BIPED_ENV_ID,
            entry_point="tslip_mj.envs.biped:TSLIPBipedEnv",
            max_episode_steps=BIPED_MAX_EPISODE_STEPS,
        )


register_envs()
