"""Learning on the batched step env: the designed controller is the zero residual of `DesignedResidual` (the env
receives exactly its actions), and the training script runs end to end, the same result for the same seed."""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from tslip_mj.envs import STEP_ENV_ID
from tslip_mj.envs.policies import PaperPolicy
from tslip_mj.envs.vector import TSLIPStepVectorEnv
from tslip_mj.learning.residual import FEATURES, DesignedResidual

ROOT = Path(__file__).resolve().parents[1]


def test_the_zero_residual_is_the_designed_controller() -> None:
    """Residual 0: each sub-env gets the paper's controller's action, and its rewards and ends are a single env's
    under that controller (same seeds)."""
    n, steps = 3, 6
    venv = TSLIPStepVectorEnv(
        num_envs=n, max_episode_steps=steps, autoreset_mode=AutoresetMode.DISABLED, target_speed=5.0
    )
    env = DesignedResidual(venv)
    singles = [gym.make(STEP_ENV_ID, max_episode_steps=steps, target_speed=5.0) for _ in range(n)]
    policies = [PaperPolicy(e, design=env.design) for e in singles]
    features, _ = env.reset(seed=[0, 1, 2])
    obs = [e.reset(seed=s)[0] for e, s in zip(singles, (0, 1, 2), strict=True)]
    assert features.shape == (n, len(FEATURES) + 2 * env.edges_seen) and env.observation_space.contains(features)
    for _ in range(steps):
        sent = env.env_actions(np.zeros((n, 1)))
        features, rewards, terminated, truncated, _ = env.step(np.zeros((n, 1), dtype=np.float32))
        for i in range(n):
            action = policies[i](obs[i])
            assert np.array_equal(sent[i], action)
            obs[i], r, te, tr, _ = singles[i].step(action)
            assert (r, te, tr) == (rewards[i], terminated[i], truncated[i])
        assert np.all(np.isfinite(features))
    assert truncated.all() and not terminated.any()  # the designed controller runs the whole episode


def test_residual_needs_an_env_without_autoreset() -> None:
    venv = TSLIPStepVectorEnv(num_envs=1, target_speed=5.0)
    with pytest.raises(ValueError, match="DesignedResidual needs a vector env with autoreset_mode=AutoresetMode"):
        DesignedResidual(venv)


def _script():
    spec = importlib.util.spec_from_file_location("train_ppo", ROOT / "scripts" / "train_ppo.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    return script


def test_train_ppo_smoke(tmp_path: Path) -> None:
    """The whole pipeline in seconds: a trained model, evaluation.json with both policies on the same seeds and
    the figure; a second run of the same steps and seed gives the same evaluation."""
    pytest.importorskip("stable_baselines3")
    script = _script()
    runs = []
    for name in ("a", "b"):
        out = tmp_path / name
        assert script.main(["--smoke", "--seconds", "600", "--out", str(out)]) == 0
        runs.append(json.loads((out / "evaluation.json").read_text()))
        assert (out / "ppo_policy.zip").stat().st_size > 0
        png = (out / "evaluation.png").read_bytes()
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 5000
    result = runs[0]
    assert result["train_env_steps"] >= 32
    for ground in ("level", "rough"):
        designed, learned = (result["evaluation"][ground][k] for k in ("designed", "learned"))
        assert designed["seeds"] == learned["seeds"] and designed["episodes"] == 2
        assert math.isfinite(designed["mean_return"]) and math.isfinite(learned["mean_return"])
    assert set(result["summary"]["meets"]) == {"return_ratio", "speed_error_rms", "survival"}
    assert runs[0]["evaluation"] == runs[1]["evaluation"]
    assert runs[0]["train_env_steps"] == runs[1]["train_env_steps"]
