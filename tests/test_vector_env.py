"""The batched vector env: the same results as a SyncVectorEnv of the same envs, bit for bit, and Gymnasium 1.x's
vector API (batched spaces, next-step autoreset, make_vec with the vector entry point)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence
from gymnasium.vector import AutoresetMode

import tslip_mj.envs  # noqa: F401  (registers the ids)
from tslip_mj.envs import HIP_ENV_ID
from tslip_mj.envs.vector import TSLIPHipVectorEnv

KW = dict(target_speed=4.0, damping_c=1000.0, healthy_angle_range=(-0.6, 0.3))


def rollout(venv, steps: int, seed: int = 3):
    rng = np.random.default_rng(seed)
    out = [venv.reset(seed=seed)]
    for _ in range(steps):
        out.append(venv.step(rng.uniform(-1, 1, venv.action_space.shape).astype(np.float32)))
    return out


@pytest.mark.parametrize("n", [1, 5, 8])
def test_same_results_as_a_sync_vector_env(n: int) -> None:
    batched = gym.make_vec(HIP_ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", max_episode_steps=60, **KW)
    sync = gym.make_vec(HIP_ENV_ID, num_envs=n, vectorization_mode="sync", max_episode_steps=60, **KW)
    assert isinstance(batched.unwrapped, TSLIPHipVectorEnv)
    assert batched.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    assert batched.observation_space == sync.observation_space and batched.action_space == sync.action_space
    a, b = rollout(batched, 150), rollout(sync, 150)
    for k, (x, y) in enumerate(zip(a, b, strict=True)):
        assert data_equivalence(x, y, exact=True), f"call {k} differs"
    ends = sum(int(np.sum(step[2] | step[3])) for step in a[1:])
    assert ends >= n  # episodes ended (falls and time limits) and were reset: the autoreset was exercised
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
    obs, _ = venv.reset(seed=[1, 2, 3])
    assert venv.observation_space.contains(obs)
