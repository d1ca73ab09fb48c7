"""PPO (stable-baselines3) on the batched step env: a residual on the designed controller's touch-down angle, for a
wall-clock budget; then both policies evaluated side by side on the same seeds and terrains.

`train(TrainConfig(...), out)` writes into `out`: ``ppo_policy.zip`` (the model), ``evaluation.json`` (the
configuration, the training curve, the evaluation of the learned policy and of the designed controller, the
summary against the targets) and ``evaluation.png`` (drawn from the json by `tslip_mj.learning.figure`).

What is learned (`tslip_mj.learning.residual`): the policy adds up to +-`max_residual_deg` to the touch-down angle
the designed controller chooses at every apex (`DesignedResidual`); it sees the apex state, the designed action and
the next ground edges ahead. The return it maximises and the return compared is the env's own reward.

Determinism: the env, the policy's initialisation and its sampling follow `seed` (torch on one thread); a run with
``steps`` set (and a budget it does not hit) gives the same model bit for bit. With a wall-clock budget only, the
number of steps depends on the machine, and the run equals a ``steps`` run of the steps it reached.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from gymnasium.vector import AutoresetMode

from ..controllers.validation import check_int, check_range
from ..core.terrain import Terrain
from ..envs import STEP_MAX_EPISODE_STEPS
from ..envs.policies import designed_controller
from ..envs.vector import TSLIPStepVectorEnv
from .evaluate import compare, zero_policy
from .residual import DesignedResidual

TARGETS = {"return_ratio_min": 0.95, "speed_error_rms_max_m_s": 0.05, "survival_min": 0.95}
"""What the learned policy must reach: its level-ground return against the designed controller's, its apex-speed
error RMS on level ground, the fraction of rough-ground episodes it survives."""


@dataclass(frozen=True)
class TrainingGround:
    """The ground of a training episode, drawn from the env's rng: level with probability `level_fraction`, else
    `Terrain.random_steps` with steps of up to +-`max_step` m at spacings in `spacing` m."""

    level_fraction: float = 0.2
    max_step: float = 0.02
    spacing: tuple[float, float] = (2.0, 6.0)

    def __call__(self, rng: np.random.Generator) -> Terrain:
        if rng.uniform() < self.level_fraction:
            return Terrain()
        return Terrain.random_steps(rng, max_step=self.max_step, spacing=self.spacing)


@dataclass(frozen=True)
class TrainConfig:
    """A training run: budget, env, PPO's settings, the evaluation."""

    seconds: float = 600.0  # s of training (wall clock), evaluation not included
    steps: int | None = None  # env steps (apex to apex) to train; None: until `seconds`
    seed: int = 0
    target_speed: float = 5.0  # m/s
    n_envs: int = 16  # sub-environments of the batched env
    episode_steps: int = STEP_MAX_EPISODE_STEPS
    max_residual_deg: float = 8.0  # deg, touch-down angle change at residual action 1
    edges_seen: int = 2
    ground: TrainingGround = field(default_factory=TrainingGround)
    n_steps: int = 64  # PPO rollout per env
    batch_size: int = 256
    n_epochs: int = 10
    learning_rate: float = 3e-4
    gamma: float = 0.99
    gae_lambda: float = 0.95
    log_std_init: float = -1.0
    net_arch: tuple[int, ...] = (64, 64)
    eval_level_episodes: int = 16
    eval_rough_episodes: int = 100
    eval_max_step: float = 0.02  # m, the evaluation's rough ground (Terrain.random_steps' default spacing)
    eval_seed: int = 10_000

    def __post_init__(self) -> None:
        check_range("seconds", self.seconds, 0.0, 1e6, "s", low_open=True)
        if self.steps is not None:
            check_int("steps", self.steps, 1, 10**9)
        check_int("n_envs", self.n_envs, 1, 1024)
        check_int("episode_steps", self.episode_steps, 1, 10**6)
        check_range("max_residual_deg", self.max_residual_deg, 0.0, 30.0, "deg")
        check_int("eval_level_episodes", self.eval_level_episodes, 1, 10_000)
        check_int("eval_rough_episodes", self.eval_rough_episodes, 1, 10_000)

    @property
    def max_residual(self) -> float:
        return math.radians(self.max_residual_deg)


def make_training_env(config: TrainConfig, design=None) -> DesignedResidual:
    """The batched step env on the training ground, with the residual around the design (which resets ended
    episodes in the step that ends them)."""
    venv = TSLIPStepVectorEnv(
        num_envs=config.n_envs,
        max_episode_steps=config.episode_steps,
        autoreset_mode=AutoresetMode.DISABLED,
        target_speed=config.target_speed,
        terrain=config.ground,
    )
    return DesignedResidual(venv, design=design, max_residual=config.max_residual, edges_seen=config.edges_seen)


def train(config: TrainConfig, out: Path, echo=print) -> dict:
    """Train, save, evaluate, write evaluation.json and evaluation.png into `out`; the json's content."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import VecMonitor

    from .figure import plot_evaluation
    from .sb3 import SB3VecEnv

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(1)  # deterministic, and the other core is the physics threads'
    t0 = time.monotonic()
    probe = TSLIPStepVectorEnv(num_envs=1, target_speed=config.target_speed)
    s = probe.envs[0].sim
    design = designed_controller(s.params, config.target_speed, 0.0, probe.envs[0].theta_des, s.config)
    probe.close()
    design_seconds = time.monotonic() - t0
    env = make_training_env(config, design)
    vec = VecMonitor(SB3VecEnv(env))
    model = PPO(
        "MlpPolicy",
        vec,
        n_steps=config.n_steps,
        batch_size=config.batch_size,
        n_epochs=config.n_epochs,
        learning_rate=config.learning_rate,
        gamma=config.gamma,
        gae_lambda=config.gae_lambda,
        policy_kwargs={"net_arch": list(config.net_arch), "log_std_init": config.log_std_init},
        seed=config.seed,
        device="cpu",
        verbose=0,
    )

    class Budget(BaseCallback):
        """Stops at the wall-clock budget; keeps (env steps, return, length) of every finished episode."""

        def __init__(self) -> None:
            super().__init__()
            self.curve: list[tuple[int, float, int]] = []
            self.last_report = 0.0

        def _on_training_start(self) -> None:
            self.t0 = time.monotonic()

        def _on_step(self) -> bool:
            for info in self.locals.get("infos", []):
                if "episode" in info:
                    self.curve.append((self.num_timesteps, float(info["episode"]["r"]), int(info["episode"]["l"])))
            elapsed = time.monotonic() - self.t0
            if elapsed - self.last_report >= 60.0:
                self.last_report = elapsed
                recent = [r for _, r, _ in self.curve[-50:]]
                mean = f"{np.mean(recent):.1f}" if recent else "n/a"
                echo(f"  {elapsed:5.0f} s: {self.num_timesteps} env steps, recent episode return {mean}")
            return elapsed < config.seconds

    budget = Budget()
    t1 = time.monotonic()
    model.learn(total_timesteps=config.steps if config.steps is not None else 10**9, callback=budget)
    train_seconds = time.monotonic() - t1
    vec.close()
    model.save(out / "ppo_policy.zip")
    echo(f"trained {model.num_timesteps} env steps in {train_seconds:.0f} s; evaluating")

    def learned(obs: np.ndarray) -> np.ndarray:
        return model.predict(obs, deterministic=True)[0]

    t2 = time.monotonic()
    level_seeds = [config.eval_seed + i for i in range(config.eval_level_episodes)]
    rough_seeds = [config.eval_seed + 100_000 + i for i in range(config.eval_rough_episodes)]
    evaluation = compare(
        {"designed": zero_policy, "learned": learned},
        level_seeds,
        rough_seeds,
        {"target_speed": config.target_speed},
        config.episode_steps,
        config.eval_max_step,
        design=design,
        max_residual=config.max_residual,
        edges_seen=config.edges_seen,
    )
    eval_seconds = time.monotonic() - t2
    result = {
        "config": _jsonable(asdict(config)),
        "env": "tslip_mj/TSLIPStep-v0 (TSLIPStepVectorEnv) + DesignedResidual",
        "design_seconds": design_seconds,
        "train_seconds": train_seconds,
        "train_env_steps": int(model.num_timesteps),
        "train_episodes": len(budget.curve),
        "training_curve": budget.curve,
        "eval_seconds": eval_seconds,
        "evaluation": evaluation,
        "summary": summary(evaluation),
    }
    (out / "evaluation.json").write_text(json.dumps(result, indent=1))
    plot_evaluation(out / "evaluation.json", out / "evaluation.png")
    return result


def summary(evaluation: dict) -> dict:
    """The numbers the targets are about, for both policies, and whether the learned one meets each target."""
    lv, ro = evaluation["level"], evaluation["rough"]
    ratio = lv["learned"]["mean_return"] / lv["designed"]["mean_return"] if lv["designed"]["mean_return"] else None
    out = {
        "return_ratio_level": ratio,
        "speed_error_rms_level_m_s": {k: v["speed_error_rms_m_s"] for k, v in lv.items()},
        "mean_return_level": {k: v["mean_return"] for k, v in lv.items()},
        "mean_return_rough": {k: v["mean_return"] for k, v in ro.items()},
        "survived_rough": {k: f"{v['survived']}/{v['episodes']}" for k, v in ro.items()},
        "survival_rough": {k: v["survived"] / v["episodes"] for k, v in ro.items()},
        "targets": TARGETS,
    }
    err = out["speed_error_rms_level_m_s"]["learned"]
    out["meets"] = {
        "return_ratio": ratio is not None and ratio >= TARGETS["return_ratio_min"],
        "speed_error_rms": err is not None and err <= TARGETS["speed_error_rms_max_m_s"],
        "survival": out["survival_rough"]["learned"] >= TARGETS["survival_min"],
    }
    return out


def _jsonable(value):
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    return value
