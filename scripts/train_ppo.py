"""Train PPO (stable-baselines3) on the per-step TSLIP environment for a bounded time; write curve and evaluation.

Writes into --out: learning_curve.png (training episode returns against environment steps, with the
evaluated returns before/after training and of the paper's controller), evaluation.json (returns and gait
summaries of the untrained policy, the trained policy, the paper's controller and random actions) and
ppo_policy.zip. `--smoke` runs the whole pipeline in seconds (used by the tests).

    python scripts/train_ppo.py --seconds 300 --out results/ppo
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import tslip_mj.envs  # noqa: F401  (registers the ids)
from tslip_mj.core.params import SimConfig
from tslip_mj.envs import STEP_ENV_ID
from tslip_mj.envs.policies import PaperPolicy


def make_env(args: argparse.Namespace) -> gym.Env:
    config = SimConfig() if args.timestep is None else SimConfig(timestep=args.timestep)
    return gym.make(
        STEP_ENV_ID, max_episode_steps=args.episode_steps, target_speed=args.target_speed, sim_config=config
    )


def run_episode(env: gym.Env, act, seed: int) -> dict:
    """One episode with `act(obs) -> action`; the return and a summary of the gait it produced."""
    obs, _ = env.reset(seed=seed)
    total, rows = 0.0, []
    while True:
        obs, reward, terminated, truncated, info = env.step(act(obs))
        total += reward
        rows.append(info)
        if terminated or truncated:
            break
    ok = [r for r in rows if not r["failure"]]
    tail = ok[len(ok) // 2 :] or ok  # the second half: the gait after its transient

    def mean(key: str) -> float | None:
        vals = [float(r[key]) for r in tail if key in r]
        return float(np.mean(vals)) if vals else None

    speeds = [float(r["x_velocity"]) for r in ok]
    target = env.unwrapped.target_speed
    return {
        "return": total,
        "steps": len(rows),
        # RMS of the apex speed against the target over the steps that did not fail (the speed-tracking error)
        "speed_error_rms_m_s": float(np.sqrt(np.mean((np.array(speeds) - target) ** 2))) if speeds else None,
        "fell": bool(rows[-1]["failure"]),
        "failure": rows[-1]["failure"],
        "apex_speed_m_s": mean("x_velocity"),
        "mean_pitch_deg": None if mean("mean_theta") is None else math.degrees(mean("mean_theta")),
        "theta_td_deg": None if mean("theta_td") is None else math.degrees(mean("theta_td")),
        "r_vp_m": mean("r_vp"),
        "theta_vp_deg": None if mean("theta_vp") is None else math.degrees(mean("theta_vp")),
        "pid_weight": mean("pid_weight"),
        "duty_factor": mean("duty_factor"),
        "excursion_deg": mean("excursion_deg"),
        "hip_work_pos_J": mean("hip_work_pos"),
        "hip_work_net_J": mean("hip_work_net"),
    }


def evaluate(env: gym.Env, act_factory, episodes: int, seed: int) -> dict:
    runs = []
    for i in range(episodes):
        act = act_factory()
        runs.append(run_episode(env, act, seed + i))
    returns = [r["return"] for r in runs]
    errors = [r["speed_error_rms_m_s"] for r in runs if r["speed_error_rms_m_s"] is not None]
    return {
        "mean_return": float(np.mean(returns)),
        "std_return": float(np.std(returns)),
        "mean_speed_error_rms_m_s": float(np.mean(errors)) if errors else None,
        "episodes_fell": sum(r["fell"] for r in runs),
        "episodes": runs,
    }


def _fmt(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.3f}"


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=300.0, help="wall-clock training budget, s")
    p.add_argument("--out", default="results/ppo", help="output folder")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--n-envs", type=int, default=2, help="parallel training environments (subprocesses)")
    p.add_argument("--target-speed", type=float, default=5.0, help="m/s")
    p.add_argument("--episode-steps", type=int, default=100, help="apex-to-apex steps per episode")
    p.add_argument("--timestep", type=float, default=None, help="physics timestep, s (default: SimConfig's)")
    p.add_argument("--eval-episodes", type=int, default=3)
    p.add_argument("--paper-r-vp", type=float, default=0.0, help="VP radius of the paper's controller baseline, m")
    p.add_argument("--log-std-init", type=float, default=-1.5, help="initial log std of the Gaussian policy")
    p.add_argument("--smoke", action="store_true", help="a few seconds end to end (CI)")
    args = p.parse_args(argv)
    if args.smoke:
        args.seconds, args.n_envs, args.episode_steps, args.eval_episodes = min(args.seconds, 3.0), 1, 4, 1
    if not args.seconds > 0:
        p.error(f"--seconds = {args.seconds}: must be > 0")
    if args.n_envs < 1:
        p.error(f"--n-envs = {args.n_envs}: must be >= 1")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        from stable_baselines3 import PPO
        from stable_baselines3.common.callbacks import BaseCallback
        from stable_baselines3.common.env_util import make_vec_env
        from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv
    except ImportError:
        print("train_ppo: stable-baselines3 is missing: pip install 'tslip-mj[rl]'", file=sys.stderr)
        return 2
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    vec_cls = SubprocVecEnv if args.n_envs > 1 else DummyVecEnv
    venv = make_vec_env(lambda: make_env(args), n_envs=args.n_envs, seed=args.seed, vec_env_cls=vec_cls)
    n_steps = 16 if args.smoke else 128
    model = PPO(
        "MlpPolicy",
        venv,
        n_steps=n_steps,
        batch_size=16 if args.smoke else 64,
        n_epochs=10,
        gamma=0.98,
        learning_rate=3e-4,
        policy_kwargs={"net_arch": [64, 64], "log_std_init": args.log_std_init},
        seed=args.seed,
        device="cpu",
        verbose=0,
    )
    eval_env = make_env(args)

    def learned():
        return lambda obs: model.predict(obs, deterministic=True)[0]

    before = evaluate(eval_env, learned, args.eval_episodes, 10_000)
    rng = np.random.default_rng(args.seed)
    random_eval = evaluate(
        eval_env, lambda: lambda obs: rng.uniform(-1, 1, 4).astype(np.float32), args.eval_episodes, 10_000
    )

    class Budget(BaseCallback):
        """Stops after `seconds` of training; keeps (env steps, return) of every finished training episode and,
        every `eval_every` seconds of training, of one deterministic evaluation episode (not counted as training)."""

        def __init__(self, seconds: float, eval_every: float) -> None:
            super().__init__()
            self.seconds, self.eval_every = seconds, eval_every
            self.curve: list[tuple[int, float]] = []
            self.evals: list[tuple[int, float]] = [(0, before["episodes"][0]["return"])]

        def _on_training_start(self) -> None:
            self.t0 = self.t_eval = time.monotonic()
            self.paused = 0.0

        def _trained(self) -> float:
            return time.monotonic() - self.t0 - self.paused

        def _on_step(self) -> bool:
            for info in self.locals.get("infos", []):
                if "episode" in info:
                    self.curve.append((self.num_timesteps, float(info["episode"]["r"])))
            return self._trained() < self.seconds

        def _on_rollout_end(self) -> None:
            if time.monotonic() - self.t_eval - self.paused >= self.eval_every:
                t = time.monotonic()
                ret = run_episode(eval_env, learned(), 10_000)["return"]
                self.evals.append((self.num_timesteps, ret))
                self.paused += time.monotonic() - t
                self.t_eval = time.monotonic() - self.paused

    budget = Budget(args.seconds, max(args.seconds / 10.0, 1.0))
    t0 = time.monotonic()
    model.learn(total_timesteps=10**9, callback=budget)
    train_time = time.monotonic() - t0 - budget.paused
    venv.close()
    model.save(out / "ppo_policy.zip")

    after = evaluate(eval_env, learned, args.eval_episodes, 10_000)

    paper_eval = evaluate(eval_env, lambda: PaperPolicy(eval_env, r_vp=args.paper_r_vp), args.eval_episodes, 10_000)
    eval_env.close()

    result = {
        "env_id": STEP_ENV_ID,
        "target_speed_m_s": args.target_speed,
        "timestep_s": eval_env.unwrapped.sim.config.timestep,
        "episode_steps": args.episode_steps,
        "train_seconds": train_time,
        "train_env_steps": int(model.num_timesteps),
        "train_episodes": len(budget.curve),
        "training_curve": budget.curve,
        "evaluation_curve": budget.evals,
        "smoke": args.smoke,
        "before_training": before,
        "after_training": after,
        "paper_controller": {"r_vp_m": args.paper_r_vp, **paper_eval},
        "random_actions": random_eval,
        "return_ratio_vs_paper": after["mean_return"] / paper_eval["mean_return"]
        if paper_eval["mean_return"]
        else None,
    }
    (out / "evaluation.json").write_text(json.dumps(result, indent=2))

    fig, ax = plt.subplots(figsize=(7, 4))
    if budget.curve:
        steps, rets = np.array(budget.curve).T
        ax.plot(steps, rets, ".", alpha=0.4, label="training episodes")
        k = max(1, len(rets) // 20)
        if len(rets) >= k:
            smooth = np.convolve(rets, np.ones(k) / k, mode="valid")
            ax.plot(steps[k - 1 :], smooth, "-", label=f"running mean ({k})")
    if budget.evals:
        steps, rets = np.array(budget.evals).T
        ax.plot(steps, rets, "o-", color="tab:green", label="deterministic evaluation")
    for name, res, style in (
        ("before training", before, "k:"),
        ("after training", after, "g--"),
        ("paper's controller", paper_eval, "r-."),
    ):
        ax.axhline(res["mean_return"], ls=style[1:], color=style[0], label=f"{name}: {res['mean_return']:.1f}")
    ax.set_xlabel("environment steps (apex to apex)")
    ax.set_ylabel("episode return")
    ax.set_title(f"PPO on {STEP_ENV_ID}, {args.target_speed:g} m/s, {train_time:.0f} s")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "learning_curve.png", dpi=120)
    plt.close(fig)
    ratio = result["return_ratio_vs_paper"]
    print(
        f"return before {before['mean_return']:.2f}, after {after['mean_return']:.2f}, "
        f"paper's controller {paper_eval['mean_return']:.2f}, random {random_eval['mean_return']:.2f}; "
        f"after / paper = {'n/a' if ratio is None else f'{ratio:.3f}'}; speed error RMS after "
        f"{_fmt(after['mean_speed_error_rms_m_s'])} m/s, paper {_fmt(paper_eval['mean_speed_error_rms_m_s'])} m/s "
        f"({model.num_timesteps} steps in {train_time:.0f} s) -> {out}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
