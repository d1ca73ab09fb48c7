"""The batched vector envs: the same results as a SyncVectorEnv of the same envs, bit for bit (the hip env and the
step env, every autoreset mode), and Gymnasium 1.x's vector API (batched spaces, autoreset, make_vec with the
vector entry point)."""

from __future__ import annotations

import functools

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import tslip_mj.envs  # noqa: F401  (registers the ids)
from tslip_mj.core.terrain import Terrain
from tslip_mj.envs import HIP_ENV_ID, STEP_ENV_ID
from tslip_mj.envs.vector import INFO_LEFT_OUT, TSLIPHipVectorEnv, TSLIPStepVectorEnv

KW = dict(target_speed=4.0, damping_c=1000.0, healthy_angle_range=(-0.6, 0.3))
STEP_KW = dict(target_speed=5.0, terrain=functools.partial(Terrain.random_steps, max_step=0.03, start=1.0))


def rollout(venv, steps: int, seed: int = 3, masks: bool = False):
    """Random actions from a seeded rng; with `masks` (autoreset disabled) the ended sub-envs are reset by mask."""
    rng = np.random.default_rng(seed)
    out = [venv.reset(seed=seed)]
    for _ in range(steps):
        step = venv.step(rng.uniform(-1, 1, venv.action_space.shape).astype(np.float32))
        out.append(step)
        ended = step[2] | step[3]
        if masks and ended.any():
            out.append(venv.reset(options={"reset_mask": ended}))
    return out


def without(info, keys: tuple[str, ...]):
    """An info dict (batched, or a final_info's per-env dicts) without `keys` and their masks."""
    if isinstance(info, dict):
        return {k: without(v, keys) for k, v in info.items() if k not in keys and k.lstrip("_") not in keys}
    if isinstance(info, np.ndarray) and info.dtype == object:
        out = np.empty_like(info)
        for i, v in enumerate(info):
            out[i] = without(v, keys)
        return out
    return info


def assert_same(a: list, b: list, left_out: tuple[str, ...] = ()) -> None:
    for k, (x, y) in enumerate(zip(a, b, strict=True)):
        y = (*y[:-1], without(y[-1], left_out))
        assert data_equivalence(x, y, exact=True), f"call {k} differs"


@pytest.mark.parametrize("n", [1, 5, 8])
def test_same_results_as_a_sync_vector_env(n: int) -> None:
    batched = gym.make_vec(HIP_ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", max_episode_steps=60, **KW)
    sync = gym.make_vec(HIP_ENV_ID, num_envs=n, vectorization_mode="sync", max_episode_steps=60, **KW)
    assert isinstance(batched.unwrapped, TSLIPHipVectorEnv)
    assert batched.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    assert batched.observation_space == sync.observation_space and batched.action_space == sync.action_space
    a, b = rollout(batched, 150), rollout(sync, 150)
    assert_same(a, b)
    ends = sum(int(np.sum(step[2] | step[3])) for step in a[1:])
    assert ends >= n  # episodes ended (falls and time limits) and were reset: the autoreset was exercised
    batched.close()
    sync.close()


def test_hip_env_threads_give_the_same_bits() -> None:
    """64 sub-envs (the threaded kernel) with rough ground per episode: the SyncVectorEnv's bits."""
    kw = {**KW, "terrain": functools.partial(Terrain.random_steps, max_step=0.02, start=0.5)}
    batched = gym.make_vec(HIP_ENV_ID, num_envs=64, vectorization_mode="vector_entry_point", max_episode_steps=40, **kw)
    sync = gym.make_vec(HIP_ENV_ID, num_envs=64, vectorization_mode="sync", max_episode_steps=40, **kw)
    assert_same(rollout(batched, 90, seed=5), rollout(sync, 90, seed=5))
    batched.close()
    sync.close()


@pytest.mark.parametrize(
    "kw",
    [
        dict(touchdown_action=True, exclude_current_positions_from_observation=False),
        dict(terminate_when_unhealthy=False, frame_skip=3, ctrl_cost_weight=0.5, healthy_reward=2.0),
    ],
    ids=["touchdown action, x observed", "no termination, 6 ms steps"],
)
def test_hip_env_options_give_the_same_bits(kw: dict) -> None:
    """The commanded touch-down angle, the observed x, no termination when unhealthy, another control period."""
    kw = {**KW, **kw}
    batched = gym.make_vec(HIP_ENV_ID, num_envs=4, vectorization_mode="vector_entry_point", max_episode_steps=50, **kw)
    sync = gym.make_vec(HIP_ENV_ID, num_envs=4, vectorization_mode="sync", max_episode_steps=50, **kw)
    assert_same(rollout(batched, 120, seed=7), rollout(sync, 120, seed=7))
    batched.close()
    sync.close()


@pytest.mark.parametrize("mode", [AutoresetMode.SAME_STEP, AutoresetMode.DISABLED])
def test_hip_env_autoreset_modes(mode: AutoresetMode) -> None:
    batched = TSLIPHipVectorEnv(num_envs=4, max_episode_steps=30, autoreset_mode=mode, **KW)
    sync = SyncVectorEnv([lambda: gym.make(HIP_ENV_ID, max_episode_steps=30, **KW)] * 4, autoreset_mode=mode)
    masks = mode is AutoresetMode.DISABLED
    a, b = rollout(batched, 80, masks=masks), rollout(sync, 80, masks=masks)
    assert_same(a, b)
    assert sum(int(np.sum(s[2] | s[3])) for s in a[1:] if len(s) == 5) >= 4


@pytest.mark.parametrize("mode", list(AutoresetMode))
def test_step_env_same_results_as_a_sync_vector_env(mode: AutoresetMode) -> None:
    """The step env on rough ground, random actions (falls and time limits): the SyncVectorEnv's bits, but for the
    info keys it leaves out."""
    n = 5
    batched = gym.make_vec(
        STEP_ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", max_episode_steps=6, autoreset_mode=mode,
        **STEP_KW,
    )  # fmt: skip
    sync = SyncVectorEnv([lambda: gym.make(STEP_ENV_ID, max_episode_steps=6, **STEP_KW)] * n, autoreset_mode=mode)
    assert isinstance(batched.unwrapped, TSLIPStepVectorEnv)
    assert batched.observation_space == sync.observation_space and batched.action_space == sync.action_space
    masks = mode is AutoresetMode.DISABLED
    a, b = rollout(batched, 16, seed=2, masks=masks), rollout(sync, 16, seed=2, masks=masks)
    assert_same(a, b, INFO_LEFT_OUT["TSLIPStepVectorEnv"])
    steps = [s for s in a[1:] if len(s) == 5]
    assert sum(int(np.sum(s[2])) for s in steps) >= 1 and sum(int(np.sum(s[3])) for s in steps) >= 1
    assert "hip_work_pos" in steps[0][4] and "excursion_deg" not in steps[0][4]
    batched.close()
    sync.close()


def test_vector_env_checks_its_input() -> None:
    venv = TSLIPHipVectorEnv(num_envs=3, **KW)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="actions has 2 rows, expected num_envs = 3"):
        venv.step(np.zeros((2, 1)))
    with pytest.raises(ValueError, match="must be finite"):
        venv.step(np.full((3, 1), np.nan))
    with pytest.raises(ValueError, match=r"num_envs = 0 must be an integer in \[1, 4096\]"):
        TSLIPHipVectorEnv(num_envs=0)
    with pytest.raises(ValueError, match="autoreset_mode = 'later' is not allowed: choose one of"):
        TSLIPHipVectorEnv(num_envs=1, autoreset_mode="later")
    obs, _ = venv.reset(seed=[1, 2, 3])
    assert venv.observation_space.contains(obs)
    disabled = TSLIPStepVectorEnv(num_envs=2, autoreset_mode=AutoresetMode.DISABLED, target_speed=5.0)
    disabled.reset(seed=0)
    with pytest.raises(ValueError, match=r"options\['reset_mask'\] must be a bool array of shape \(2,\)"):
        disabled.reset(options={"reset_mask": np.zeros(2, dtype=bool)})
