"""Train PPO on the batched step env (a residual on the designed controller's touch-down angle) for a time budget;
evaluate it and the designed controller side by side on the same seeds and terrains.

Writes into --out: ppo_policy.zip, evaluation.json and evaluation.png (tslip_mj.learning.train). --smoke runs the
whole pipeline in seconds (used by the tests).

    python scripts/train_ppo.py --seconds 600 --out results/ppo
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def parse_args(argv: list[str] | None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=600.0, help="wall-clock training budget, s (default 600)")
    p.add_argument(
        "--steps", type=int, default=None, help="env steps to train (exact, deterministic); default: until --seconds"
    )
    p.add_argument("--out", default="results/ppo", help="output folder")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--n-envs", type=int, default=16, help="sub-environments of the batched env")
    p.add_argument("--target-speed", type=float, default=5.0, help="m/s")
    p.add_argument("--eval-level", type=int, default=16, help="level-ground evaluation episodes")
    p.add_argument("--eval-rough", type=int, default=100, help="rough-ground evaluation episodes")
    p.add_argument("--smoke", action="store_true", help="a few seconds end to end (CI)")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        from tslip_mj.learning.train import TrainConfig, train
    except ImportError as e:
        print(f"train_ppo: {e}: pip install 'tslip-mj[rl]'", file=sys.stderr)
        return 2
    smoke = dict(steps=32, n_envs=2, n_steps=8, batch_size=16, n_epochs=1, episode_steps=4, eval_level_episodes=2,
                 eval_rough_episodes=2) if args.smoke else {}  # fmt: skip
    try:
        config = TrainConfig(
            **{
                "seconds": args.seconds,
                "steps": args.steps,
                "seed": args.seed,
                "n_envs": args.n_envs,
                "target_speed": args.target_speed,
                "eval_level_episodes": args.eval_level,
                "eval_rough_episodes": args.eval_rough,
                **smoke,
            }
        )
    except ValueError as e:
        print(f"train_ppo: {e}", file=sys.stderr)
        return 2
    result = train(config, Path(args.out))
    s = result["summary"]
    print(
        f"{result['train_env_steps']} env steps in {result['train_seconds']:.0f} s; level: return ratio "
        f"{s['return_ratio_level']:.3f}, speed error RMS learned {s['speed_error_rms_level_m_s']['learned']:.4f} / "
        f"designed {s['speed_error_rms_level_m_s']['designed']:.4f} m/s; rough: survived learned "
        f"{s['survived_rough']['learned']}, designed {s['survived_rough']['designed']} -> {args.out}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
