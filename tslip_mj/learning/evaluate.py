"""Evaluation of policies of `DesignedResidual` on fixed seeds and terrains: every policy sees the same starts and
grounds (the sub-env of episode k is reset with seed ``seeds[k]``, its terrain drawn from its seeded rng).

An episode's numbers: its return (the env's reward, summed), its steps, whether it fell (terminated before the
time limit) and why, and its apex-speed errors (apex speed minus the target, over the steps that did not fail).
A set of episodes: the mean return, the RMS of the pooled speed errors, the survivals (episodes that reached the
time limit) out of the episodes.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable

import numpy as np
from gymnasium.vector import AutoresetMode

from ..core.terrain import Terrain
from ..envs.vector import TSLIPStepVectorEnv
from .residual import DesignedResidual

Act = Callable[[np.ndarray], np.ndarray]
"""A policy: features (n, k) -> residual actions (n, 1)."""


def zero_policy(obs: np.ndarray) -> np.ndarray:
    """The residual 0: the designed controller alone."""
    return np.zeros((obs.shape[0], 1), dtype=np.float32)


def rough_ground(max_step: float, spacing: tuple[float, float] = (2.0, 6.0)):
    """The terrain callable of the evaluation's rough ground: `Terrain.random_steps` (20 steps of up to
    +-max_step m, spaced uniformly in `spacing` m, from x = 3 m), drawn from the env's rng at each reset."""
    return functools.partial(Terrain.random_steps, max_step=max_step, spacing=spacing)


def run_episodes(
    act: Act,
    seeds: list[int],
    env_kwargs: dict,
    episode_steps: int,
    design=None,
    max_residual: float = math.radians(8.0),
    edges_seen: int = 2,
) -> dict:
    """One episode per seed, all together in one batched env, with policy `act`; the numbers of each episode and
    of the set (module docstring)."""
    n = len(seeds)
    venv = TSLIPStepVectorEnv(
        num_envs=n, max_episode_steps=episode_steps, autoreset_mode=AutoresetMode.DISABLED, **env_kwargs
    )
    env = DesignedResidual(venv, design=design, max_residual=max_residual, edges_seen=edges_seen)
    target = env.sub_envs[0].target_speed
    obs, _ = env.reset(seed=list(seeds))
    live = np.ones(n, dtype=bool)
    returns, steps = np.zeros(n), np.zeros(n, dtype=np.int64)
    fell = np.zeros(n, dtype=bool)
    failures = [""] * n
    errors: list[list[float]] = [[] for _ in range(n)]
    while live.any():
        obs, rewards, terminated, truncated, info = env.step(act(obs))
        ended = terminated | truncated
        for i in np.flatnonzero(live):
            returns[i] += rewards[i]
            steps[i] += 1
            failure = info["failure"][i]
            if not failure:
                errors[i].append(float(info["x_velocity"][i]) - target)
            if ended[i]:
                live[i] = False
                fell[i] = bool(terminated[i])
                failures[i] = failure
    env.close()
    pooled = np.concatenate([np.asarray(e) for e in errors]) if any(errors) else np.zeros(0)
    return {
        "episodes": n,
        "seeds": list(seeds),
        "mean_return": float(returns.mean()),
        "returns": returns.tolist(),
        "steps": steps.tolist(),
        "survived": int(n - fell.sum()),
        "fell": fell.tolist(),
        "failures": failures,
        "speed_error_rms_m_s": float(np.sqrt(np.mean(pooled**2))) if pooled.size else None,
        "episode_speed_error_rms_m_s": [float(np.sqrt(np.mean(np.square(e)))) if e else None for e in errors],
    }


def compare(
    policies: dict[str, Act],
    level_seeds: list[int],
    rough_seeds: list[int],
    env_kwargs: dict,
    episode_steps: int,
    max_step: float,
    **residual_kwargs,
) -> dict:
    """Every policy on level ground (`level_seeds`) and on rough ground (`rough_seeds`, steps of up to +-max_step
    m), side by side: {"level": {name: numbers}, "rough": {name: numbers}}."""
    out: dict = {"level": {}, "rough": {}}
    rough = {**env_kwargs, "terrain": rough_ground(max_step)}
    for name, act in policies.items():
        out["level"][name] = run_episodes(act, level_seeds, env_kwargs, episode_steps, **residual_kwargs)
        out["rough"][name] = run_episodes(act, rough_seeds, rough, episode_steps, **residual_kwargs)
    return out
