"""Environment throughput: steps per second with random actions, against Gymnasium's Hopper-v5 in the same run.

Hopper-v5 (a planar slider robot, MuJoCo, frame_skip 4) needs Gymnasium's mujoco extra (`pip install
'tslip-mj[bench]'`); without it the ratios are skipped. The hip env's vector env (`TSLIPHip-v0` through its vector entry
point) and the step env's (`TSLIPStep-v0`) are compared with a `SyncVectorEnv` of the same env, in steps of one
sub-environment per second, their rounds interleaved.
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


def env_lines(seconds: float = 1.0, rounds: int = 3) -> list[Line]:
    """The single envs against Hopper-v5, then the vector envs against SyncVectorEnv (`vector_lines`)."""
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
    return [
        Line("TSLIPHip-v0, random actions", rates["hip"], "steps/s", ref, "Hopper-v5"),
        Line("TSLIPStep-v0, random actions", rates["step"], "steps/s", ref, "Hopper-v5"),
        *vector_lines(seconds, rounds),
    ]


def vector_lines(
    seconds: float = 1.0,
    rounds: int = 3,
    hip_sizes: tuple[int, ...] = (1, 8, 64),
    step_sizes: tuple[int, ...] = (8, 64),
) -> list[Line]:
    """Both vector envs (their vector entry points) against a SyncVectorEnv of the single env, N sub-envs each."""
    import gymnasium as gym

    import tslip_mj.envs  # noqa: F401  (registers the ids)
    from tslip_mj.envs import HIP_ENV_ID, STEP_ENV_ID

    lines = []
    for env_id, name, sizes in ((HIP_ENV_ID, "TSLIPHip-v0", hip_sizes), (STEP_ENV_ID, "TSLIPStep-v0", step_sizes)):
        for n in sizes:
            vec, sync = _vector_rates(gym, env_id, n, seconds, rounds, warmup=20 if env_id == HIP_ENV_ID else 5)
            lines.append(Line(f"{name} vector env, N = {n}", vec, "steps/s", sync, "SyncVectorEnv"))
    return lines


def _vector_rates(gym, env_id: str, n: int, seconds: float, rounds: int, warmup: int) -> tuple[float, float]:
    """Sub-environment steps per second of the batched vector env and of a SyncVectorEnv of the same env, N
    sub-envs each, random actions (the same for both), rounds interleaved: the best round of each."""
    venvs = {mode: gym.make_vec(env_id, num_envs=n, vectorization_mode=mode) for mode in ("vector_entry_point", "sync")}
    steps = {}
    for mode, venv in venvs.items():
        venv.reset(seed=0)
        rng = np.random.default_rng(0)
        space = venv.action_space

        def one(venv=venv, rng=rng, space=space) -> None:
            venv.step(rng.uniform(space.low, space.high).astype(space.dtype))

        for _ in range(warmup):
            one()  # compile and warm up outside the timing
        steps[mode] = one
    best = dict.fromkeys(venvs, 0.0)
    for k in range(rounds):
        for mode in venvs if k % 2 == 0 else list(venvs)[::-1]:
            best[mode] = max(best[mode], rate(steps[mode], seconds) * n)  # sub-environment steps per second
    for venv in venvs.values():
        venv.close()
    return best["vector_entry_point"], best["sync"]
