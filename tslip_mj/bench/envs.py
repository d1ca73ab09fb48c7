"""Environment throughput: steps per second with random actions, against Gymnasium's Hopper-v5 in the same run.

Hopper-v5 (a planar slider robot, MuJoCo, frame_skip 4) needs Gymnasium's mujoco extra (`pip install
'tslip-mj[bench]'`); without it the ratios are skipped. The vector env (`TSLIPHip-v0` through its vector entry
point) is compared with a `SyncVectorEnv` of the same env, in steps of one sub-environment per second.
"""

from __future__ import annotations

import numpy as np

from .timing import Line, rate


def _steps_per_second(make, seconds: float, rounds: int) -> float:
    env = make()
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    space = env.action_space
    low, high = space.low, space.high

    def one() -> None:
        _, _, terminated, truncated, _ = env.step(rng.uniform(low, high).astype(space.dtype))
        if terminated or truncated:
            env.reset()

    for _ in range(50):
        one()  # compile and warm up outside the timing
    best = max(rate(one, seconds) for _ in range(rounds))
    env.close()
    return best


def env_lines(seconds: float = 1.0, rounds: int = 3, vector_sizes: tuple[int, ...] = (1, 8, 64)) -> list[Line]:
    import gymnasium as gym

    import tslip_mj.envs  # noqa: F401  (registers the ids)
    from tslip_mj.envs import HIP_ENV_ID, STEP_ENV_ID

    rates: dict[str, float] = {}
    try:
        gym.make("Hopper-v5").close()
        rates["hopper"] = 0.0
    except Exception as e:  # Hopper-v5 needs gymnasium[mujoco] (imageio)
        print(f"Hopper-v5 unavailable ({type(e).__name__}: {e}); install 'tslip-mj[bench]' for the ratios")
    makers = {"hip": lambda: gym.make(HIP_ENV_ID), "step": lambda: gym.make(STEP_ENV_ID)}
    if "hopper" in rates:
        makers["hopper"] = lambda: gym.make("Hopper-v5")
    for _ in range(rounds):  # interleaved: each env's best of its rounds
        for name, make in makers.items():
            rates[name] = max(rates.get(name, 0.0), _steps_per_second(make, seconds, 1))
    ref = rates.get("hopper") or None
    lines = [
        Line("TSLIPHip-v0, random actions", rates["hip"], "steps/s", ref, "Hopper-v5"),
        Line("TSLIPStep-v0, random actions", rates["step"], "steps/s", ref, "Hopper-v5"),
    ]
    for n in vector_sizes:
        vec = _vector_rate(gym, HIP_ENV_ID, n, "vector_entry_point", seconds, rounds)
        sync = _vector_rate(gym, HIP_ENV_ID, n, "sync", seconds, rounds)
        lines.append(Line(f"TSLIPHip-v0 vector env, N = {n}", vec, "steps/s", sync, "SyncVectorEnv"))
    return lines


def _vector_rate(gym, env_id: str, n: int, mode: str, seconds: float, rounds: int) -> float:
    venv = gym.make_vec(env_id, num_envs=n, vectorization_mode=mode)
    venv.reset(seed=0)
    rng = np.random.default_rng(0)
    space = venv.action_space

    def one() -> None:
        venv.step(rng.uniform(space.low, space.high).astype(space.dtype))

    for _ in range(20):
        one()
    best = max(rate(one, seconds) for _ in range(rounds)) * n  # sub-environment steps per second
    venv.close()
    return best
