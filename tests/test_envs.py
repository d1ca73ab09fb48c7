"""The Gymnasium environments: API checkers, determinism, vector envs, independence, rewards, termination,
health and dt, rendering, argument errors, the documented arguments, pickling, the paper's controller as a policy
(same gait as `run_controller`), the PPO smoke run.

Most tests use a 1 ms physics step (the envs' results do not depend on it structurally; it keeps this file
under a minute); the default 0.2 ms step is checked once.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # effective only if MuJoCo is not imported yet: CI sets it

import functools
import gc
import inspect
import math
import pickle
import subprocess
import sys
import warnings
from importlib.metadata import entry_points
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from tslip_mj.controllers.hip_laws import VPLaw
from tslip_mj.controllers.pid import PIDGains
from tslip_mj.controllers.virtual_point import VirtualPoint

import tslip_mj.envs
from tslip_mj import initial_guess
from tslip_mj.analysis.damping import default_damping
from tslip_mj.analysis.procedure import run_paper_procedure
from tslip_mj.core import callbacks, native
from tslip_mj.core.laws import StanceLaws
from tslip_mj.core.params import SimConfig, TSLIPParams
from tslip_mj.core.sim import Simulation
from tslip_mj.core.terrain import Terrain
from tslip_mj.envs import HIP_ENV_ID, STEP_ENV_ID
from tslip_mj.envs.base import ground_reaction_force
from tslip_mj.envs.hip import TSLIPHipEnv
from tslip_mj.envs.policies import PaperPolicy, VirtualPointHipPolicy
from tslip_mj.envs.step import TSLIPStepEnv

FAST = SimConfig(timestep=1e-3)
ENV_IDS = (HIP_ENV_ID, STEP_ENV_ID)
ENV_CLASSES = {HIP_ENV_ID: TSLIPHipEnv, STEP_ENV_ID: TSLIPStepEnv}
ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(autouse=True)
def _collect_envs():
    """Envs left over from a test keep their laws registered (a Python-law one forces the Python route): collect."""
    yield
    gc.collect()
    callbacks.ensure_installed()


def make(env_id: str, **kwargs) -> gym.Env:
    kwargs.setdefault("sim_config", FAST)
    return gym.make(env_id, **kwargs)


def rollout(env: gym.Env, seed: int, n: int, action_seed: int = 0) -> tuple[np.ndarray, list[float]]:
    """Observations and rewards of n steps of seeded random actions (stops at the end of the episode)."""
    rng = np.random.default_rng(action_seed)
    obs, _ = env.reset(seed=seed)
    out, rewards = [obs], []
    for _ in range(n):
        action = rng.uniform(-0.3, 0.3, env.action_space.shape).astype(np.float32)
        obs, reward, terminated, truncated, _ = env.step(action)
        out.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            break
    return np.array(out), rewards


# --- registration -----------------------------------------------------------------------------------------------
def test_ids_are_registered_with_their_time_limits() -> None:
    assert gym.spec(HIP_ENV_ID).max_episode_steps == tslip_mj.envs.HIP_MAX_EPISODE_STEPS == 2500
    assert gym.spec(STEP_ENV_ID).max_episode_steps == tslip_mj.envs.STEP_MAX_EPISODE_STEPS == 100
    (ep,) = [e for e in entry_points(group="gymnasium.envs") if e.name == "tslip_mj"]
    assert ep.value == "tslip_mj.envs:register_envs"
    ep.load()()  # idempotent: no "Overriding environment" re-registration


def test_module_prefixed_id_works_in_a_fresh_interpreter(tmp_path: Path) -> None:
    """Gymnasium 1.x does not read entry points: `module:id` imports the package, which registers the ids."""
    code = (
        "import gymnasium as gym\n"
        "from tslip_mj.core.params import SimConfig\n"
        "env = gym.make('tslip_mj.envs:tslip_mj/TSLIPStep-v0', sim_config=SimConfig(timestep=1e-3))\n"
        "print(env.spec.max_episode_steps, env.reset(seed=0)[0].shape)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120, cwd=tmp_path
    )
    assert out.stdout.split() == ["100", "(9,)"]


# --- API checkers -----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_gymnasium_check_env(env_id: str) -> None:
    env = make(env_id)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_stable_baselines3_check_env(env_id: str) -> None:
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = make(env_id)
    sb3_checker.check_env(env.unwrapped, warn=True, skip_render_check=True)
    assert env.action_space.dtype == np.float32
    assert np.all(env.action_space.low == -1.0) and np.all(env.action_space.high == 1.0)
    env.close()


def test_default_physics_step_runs() -> None:
    env = gym.make(STEP_ENV_ID)
    assert env.unwrapped.sim.config.timestep == SimConfig().timestep
    obs, _ = env.reset(seed=0)
    obs2, *_ = env.step(env.unwrapped.encode_action(math.radians(67.0), 0.0, 0.0, 1.0))
    assert obs.shape == obs2.shape == (9,) and np.all(np.isfinite(obs2))


# --- determinism and independence -------------------------------------------------------------------------------
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_same_seed_same_actions_same_bits(env_id: str) -> None:
    n = 300 if env_id == HIP_ENV_ID else 6
    a, ra = rollout(make(env_id), seed=3, n=n)
    b, rb = rollout(make(env_id), seed=3, n=n)
    assert a.shape == b.shape and np.array_equal(a, b) and ra == rb
    c, _ = rollout(make(env_id), seed=4, n=1)
    assert not np.array_equal(a[0], c[0])  # the reset noise follows the seed


def test_envs_in_one_process_do_not_disturb_each_other() -> None:
    """MuJoCo's callbacks are process-global: a Hip env (external torque) and Step envs (VP law) interleaved."""
    alone_step, _ = rollout(make(STEP_ENV_ID), seed=1, n=4)
    alone_hip, _ = rollout(make(HIP_ENV_ID), seed=2, n=200)
    envs = [make(STEP_ENV_ID), make(HIP_ENV_ID), make(STEP_ENV_ID, target_speed=7.0)]
    got_step, got_hip = [envs[0].reset(seed=1)[0]], [envs[1].reset(seed=2)[0]]
    envs[2].reset(seed=5)
    rng_step, rng_hip, rng_other = (np.random.default_rng(0) for _ in range(3))
    step_done = other_done = False
    for i in range(200):
        obs, _, terminated, truncated, _ = envs[1].step(rng_hip.uniform(-0.3, 0.3, (1,)).astype(np.float32))
        got_hip.append(obs)
        if i % 50 == 0:
            if not step_done:
                obs, _, terminated_s, truncated_s, _ = envs[0].step(
                    rng_step.uniform(-0.3, 0.3, (4,)).astype(np.float32)
                )
                got_step.append(obs)
                step_done = terminated_s or truncated_s or len(got_step) == len(alone_step)
            if not other_done:
                other_done = any(envs[2].step(rng_other.uniform(-0.3, 0.3, (4,)).astype(np.float32))[2:4])
        if terminated or truncated:
            break
    assert np.array_equal(np.array(got_step), alone_step)
    assert np.array_equal(np.array(got_hip), alone_hip)


@pytest.mark.skipif(native.unavailable_reason() is not None, reason="numba cfunc unavailable here")
def test_a_live_hip_env_keeps_every_simulation_native() -> None:
    """The external hip torque is part of the native law: no fallback to Python while a Hip env is alive."""
    gc.collect()  # simulations of earlier tests that use the Python law
    with warnings.catch_warnings():
        warnings.simplefilter("error", callbacks.NativeFallbackWarning)
        env = make(HIP_ENV_ID, target_speed=4.0, damping_c=1000.0, reset_noise_scale=0.0)
        other = Simulation(TSLIPParams(c=849.0), FAST)  # the study's law, created while the Hip env is alive
        policy = VirtualPointHipPolicy(env, VirtualPoint(0.1, math.radians(10.0)), PIDGains())
        obs, _ = env.reset(seed=0)
        hip = env.unwrapped.sim
        assert hip.native and other.native
        n_stance = 0
        for _ in range(300):
            obs, _, terminated, _, info = env.step(policy(obs))
            assert not terminated, info["failure"]
            assert callbacks.active_path() == "native"
            if hip.in_stance(0) and not info["events"]:  # all in stance: the native law applied the torque
                assert hip.data.ctrl[hip.tmodel.ids.legs[0].act] == info["hip_torque"]
                n_stance += 1
        assert n_stance > 20
        n_control, n_passive = native.native_calls(hip.data)
        # RK4: four stages per physics step; a control period in stance has frame_skip of them (flight steps are longer)
        assert n_control >= 4 * (300 + n_stance * (env.unwrapped.frame_skip - 1)) and n_passive > 0
        apex, theta_td = initial_guess(5.0, math.radians(-10.0))
        other.reset(apex, theta_td)
        assert other.run_step(theta_td, VPLaw(VirtualPoint(-0.2))).ok
        assert native.native_calls(other.data)[0] > 0
    env.close()


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_make_vec(mode: str) -> None:
    venv = gym.make_vec(STEP_ENV_ID, num_envs=2, vectorization_mode=mode, sim_config=FAST)
    obs, _ = venv.reset(seed=[0, 1])
    assert obs.shape == (2, 9) and not np.array_equal(obs[0], obs[1])
    a = np.stack([venv.unwrapped.call("encode_action", math.radians(67.0), 0.0, 0.0, 1.0)[0]] * 2)
    for _ in range(2):
        obs, reward, terminated, truncated, info = venv.step(a.astype(np.float32))
    assert obs.shape == (2, 9) and reward.shape == (2,) and "reward_survive" in info
    venv.close()


# --- rewards and episode ends -----------------------------------------------------------------------------------
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_random_policy_reward_is_the_sum_of_its_terms(env_id: str) -> None:
    env = make(env_id)
    env.action_space.seed(0)
    names = {"reward_speed", "reward_lean", "reward_survive"} | (
        {"reward_ctrl"} if env_id == HIP_ENV_ID else {"reward_energy"}
    )
    for episode in range(2):
        env.reset(seed=episode)
        for _ in range(400 if env_id == HIP_ENV_ID else 5):
            _, reward, terminated, truncated, info = env.step(env.action_space.sample())
            terms = {k: v for k, v in info.items() if k.startswith("reward_")}
            assert set(terms) == names
            assert reward == pytest.approx(sum(terms.values()), abs=1e-12)
            if terminated or truncated:
                break


def test_hip_env_terminates_when_the_trunk_falls() -> None:
    env = make(HIP_ENV_ID)
    env.reset(seed=0)
    for n_steps in range(1, 1001):  # noqa: B007  (used after the loop)
        _, reward, terminated, truncated, info = env.step(np.ones(1, dtype=np.float32))  # full torque
        if terminated:
            break
    assert terminated and not truncated and n_steps < 1000
    assert "outside healthy_angle_range (-1, 1) rad" in info["failure"]
    assert info["reward_survive"] == 0.0


def test_hip_env_terminates_when_the_hip_drops() -> None:
    env = make(HIP_ENV_ID, healthy_hip_height=0.95)
    env.reset(seed=0)
    for _ in range(500):
        _, _, terminated, _, info = env.step(np.zeros(1, dtype=np.float32))
        if terminated:
            break
    assert terminated and info["failure"].startswith("hip dropped to 0.9")
    assert info["failure"].endswith("m (healthy_hip_height 0.95 m)")


def test_step_env_terminates_on_a_fall_and_on_a_low_hip() -> None:
    env = make(STEP_ENV_ID)
    env.reset(seed=0)
    _, reward, terminated, truncated, info = env.step(np.array([1.0, 0.0, 0.0, 0.0], dtype=np.float32))
    assert terminated and not truncated and reward == 0.0
    assert info["failure"] == "foot below ground at apex: apex too low for this touch-down angle"
    env = make(STEP_ENV_ID, healthy_hip_height=0.99)
    env.reset(seed=0)
    _, reward, terminated, _, info = env.step(env.unwrapped.encode_action(math.radians(67.0), 0.0, 0.0, 1.0))
    assert terminated and info["status"] == "ok" and reward == 0.0
    assert info["failure"].startswith("apex hip height 0.9") and info["failure"].endswith(
        "below healthy_hip_height 0.99 m"
    )


def test_is_healthy_and_terminated_follow_the_episode_end() -> None:
    """Hopper-v5's properties: `is_healthy` is the state's health, `terminated` the end of the episode."""
    env = make(HIP_ENV_ID, terminate_when_unhealthy=False)
    u = env.unwrapped
    env.reset(seed=0)
    assert u.is_healthy and not u.terminated
    for _ in range(1000):
        _, _, terminated, _, info = env.step(np.ones(1, dtype=np.float32))  # full torque: the trunk falls
        assert terminated == u.terminated
        if not u.is_healthy:
            break
    assert not u.is_healthy and not u.terminated and info["failure"] == ""  # not terminated: only unhealthy
    assert not (-1.0 <= u.sim.tmodel.trunk_state(u.sim.data)[2] <= 1.0)

    env = make(HIP_ENV_ID)
    u = env.unwrapped
    env.reset(seed=0)
    for _ in range(1000):
        _, _, terminated, _, info = env.step(np.ones(1, dtype=np.float32))
        assert terminated == u.terminated and u.is_healthy == (info["failure"] == "")
        if terminated:
            break
    assert u.terminated and not u.is_healthy
    env.reset(seed=0)
    assert u.is_healthy and not u.terminated

    env = make(STEP_ENV_ID, healthy_hip_height=0.99)
    u = env.unwrapped
    env.reset(seed=0)
    _, _, terminated, _, info = env.step(u.encode_action(math.radians(67.0), 0.0, 0.0, 1.0))
    assert terminated and u.terminated and not u.is_healthy and info["status"] == "ok"
    env = make(STEP_ENV_ID)
    u = env.unwrapped
    env.reset(seed=0)
    _, _, terminated, _, info = env.step(np.array([1.0, 0.0, 0.0, 0.0], dtype=np.float32))  # foot below ground
    assert terminated and u.terminated and not u.is_healthy and info["status"] == "fell"
    env.reset(seed=0)
    _, _, terminated, _, _ = env.step(u.encode_action(math.radians(67.0), 0.0, 0.0, 1.0))
    assert not terminated and u.is_healthy and not u.terminated


def test_hip_env_dt_is_frame_skip_physics_steps() -> None:
    """dt = frame_skip * timestep exactly, render_fps = round(1/dt), the default 2 ms at any timestep; every
    control step lasts dt, also those in which an event (touch-down, take-off, apex) falls."""
    default = gym.make(HIP_ENV_ID).unwrapped
    assert default.frame_skip == 1 and default.dt == SimConfig().timestep == 0.002
    assert default.metadata["render_fps"] == 500
    fine = gym.make(HIP_ENV_ID, sim_config=SimConfig.fine()).unwrapped
    assert fine.frame_skip == 10 and fine.dt == pytest.approx(0.002, abs=1e-15)
    env = make(HIP_ENV_ID, frame_skip=4, target_speed=4.0, damping_c=1000.0, reset_noise_scale=0.0)
    u = env.unwrapped
    assert u.dt == 4 * FAST.timestep and u.metadata["render_fps"] == round(1.0 / u.dt) == 250
    assert env.metadata["render_fps"] == 250  # what RecordVideo reads through the wrappers
    assert type(TSLIPHipEnv.metadata["render_fps"]) is int and not hasattr(make(STEP_ENV_ID).unwrapped, "dt")
    policy = VirtualPointHipPolicy(env, VirtualPoint(0.1, math.radians(10.0)), PIDGains())
    obs, _ = env.reset(seed=0)
    t, n_events = 0.0, 0
    for _ in range(200):
        obs, _, terminated, _, info = env.step(policy(obs))
        assert not terminated, info["failure"]
        h, t = info["time"] - t, info["time"]
        n_events += bool(info["events"])
        assert h == pytest.approx(u.dt, abs=1e-12)
    assert n_events >= 6


def test_truncation_comes_from_the_registration_only() -> None:
    env = make(STEP_ENV_ID, max_episode_steps=3, reset_noise_scale=0.0, damping_c=1000.0, target_speed=4.0)
    policy = PaperPolicy(env)
    obs, _ = env.reset(seed=0)
    ends = []
    for _ in range(3):
        obs, _, terminated, truncated, _ = env.step(policy(obs))
        ends.append((terminated, truncated))
    assert ends == [(False, False), (False, False), (False, True)]


# --- the paper's controller as a policy -------------------------------------------------------------------------
@pytest.mark.parametrize(("speed", "r_vp"), [(5.0, 0.4), (8.0, -0.2)])
def test_paper_policy_gives_the_gait_of_run_controller(speed: float, r_vp: float) -> None:
    """The policy takes run_controller's decisions from the same start: the same apex sequence (to rounding: the
    PID reaches the env as a weight of its gains) and the same end, on the orbit."""
    params = TSLIPParams(c=default_damping(speed))
    res = run_paper_procedure(params, speed, r_vp)
    assert res.gait.ok, res.gait.reason
    expected = [(h["y"], h["x_dot"], h["theta_deg"], h["theta_dot_deg_s"], h["theta_td_deg"]) for h in res.gait.history]

    env = make(
        STEP_ENV_ID,
        target_speed=speed,
        reset_noise_scale=0.0,
        max_episode_steps=len(expected) + 5,
        sim_config=SimConfig(),
    )
    policy = PaperPolicy(env, r_vp=r_vp, design=res.params)
    obs, _ = env.reset(seed=0)
    action = policy(obs)  # the decision at the start apex
    got = []
    while not policy.converged:
        obs, _, terminated, _, info = env.step(action)
        assert not terminated, info["failure"]
        action = policy(obs)  # the decision at this apex: what run_controller's history logs with it
        o = env.unwrapped.named_observation(obs)
        td = math.degrees(policy.controller.theta_td)
        got.append((o["y"], o["x_dot"], math.degrees(o["theta"]), math.degrees(o["theta_dot"]), td))
    assert len(got) == len(expected) > 100
    for k, (a, b) in enumerate(zip(got, expected, strict=True)):
        assert a == pytest.approx(b, abs=1e-8), k
    assert abs(got[-1][0] - res.orbit.apex.y) < 1e-5 and abs(got[-1][4] - math.degrees(res.orbit.theta_td)) < 1e-3


@pytest.mark.parametrize("speed", [4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0])
def test_paper_policy_survives_the_episode_at_every_speed(speed: float) -> None:
    """The designed controller as a policy of the per-step env, from the noisy default start, for the whole
    100-step episode (the registration's time limit), at every speed of the paper's range."""
    env = make(STEP_ENV_ID, target_speed=speed, sim_config=SimConfig())
    policy = PaperPolicy(env)
    for seed in (0, 1):
        obs, _ = env.reset(seed=seed)
        policy.reset()
        for n in range(1, 101):
            obs, _, terminated, truncated, info = env.step(policy(obs))
            assert not terminated, (seed, n, info["failure"])
            if truncated:
                break
        assert n == 100 and truncated
        assert abs(info["x_velocity"] - speed) < 0.05


def test_vp_hip_policy_runs_the_study_gait() -> None:
    """The hip env driven by the study's VP + PID law (held over 2 ms) runs steadily at the target."""
    env = make(HIP_ENV_ID, target_speed=4.0, damping_c=1000.0, reset_noise_scale=0.0)
    policy = VirtualPointHipPolicy(env, VirtualPoint(0.1, math.radians(10.0)), PIDGains())
    obs, _ = env.reset(seed=0)
    apexes = []
    for _ in range(1500):
        obs, _, terminated, _, info = env.step(policy(obs))
        assert not terminated, info["failure"]
        if "apex" in info["events"]:
            apexes.append((obs[2], obs[1]))
    assert len(apexes) >= 8
    speed, pitch = np.array(apexes[-3:]).T
    assert np.all(np.abs(speed - 4.0) < 0.05) and np.all(np.abs(pitch - math.radians(-10.0)) < math.radians(1.0))


def test_grf_of_the_env_is_the_constraint_force() -> None:
    """The GRF drawn in the frames (template law) equals MuJoCo's foot-pin force (a forward pass on a copy)."""
    env = make(HIP_ENV_ID, target_speed=4.0, damping_c=1000.0, reset_noise_scale=0.0)
    env.reset(seed=0)
    sim = env.unwrapped.sim
    checked = 0
    for i in range(400):
        _, _, terminated, _, _ = env.step(np.array([0.1 * math.sin(0.05 * i)], dtype=np.float32))
        if terminated:
            env.reset(seed=i)
        elif sim.in_stance(0) and i % 5 == 0:
            d = mujoco.MjData(sim.model)
            mujoco.mj_copyData(d, sim.model, sim.data)  # a native law travels with the copied userdata
            if not sim.native:
                laws = StanceLaws(sim.tmodel)
                laws._ud = d.userdata  # the copy's settings, as copied
                callbacks.register(d, laws, native=False)
            try:
                mujoco.mj_forward(sim.model, d)
                gx, gy = sim.tmodel.constraint_grf(d)
            finally:
                callbacks.unregister(id(d))
            _, grf = ground_reaction_force(sim)
            weight = sim.params.m * sim.params.g  # the pin's give is a fraction of the leg force (1e-4 of peak)
            assert grf == pytest.approx([gx, gy], abs=1e-3 * np.hypot(gx, gy) + 1e-4 * weight)
            checked += 1
    assert checked >= 10


# --- rendering --------------------------------------------------------------------------------------------------
def _red_pixels(img: np.ndarray) -> int:
    r, g, b = (img[..., i].astype(int) for i in range(3))
    return int(np.count_nonzero((r > 150) & (g < 90) & (b < 90)))


def test_rgb_frames_show_the_runner_and_the_grf() -> None:
    env = make(HIP_ENV_ID, render_mode="rgb_array", width=320, height=240, target_speed=4.0, damping_c=1000.0)
    env.reset(seed=0)
    try:
        flight = env.render()
    except Exception as e:  # a GL backend chosen before MUJOCO_GL was set, or missing Mesa libraries
        pytest.fail(f"headless rendering failed ({e}): set MUJOCO_GL=egl or osmesa before mujoco is imported")
    policy = VirtualPointHipPolicy(env, VirtualPoint(0.0), PIDGains())
    obs = None
    for _ in range(200):
        obs, *_ = env.step(policy(obs))
        if env.unwrapped.sim.in_stance(0) and env.unwrapped.sim.tmodel.leg_state(env.unwrapped.sim.data)[0] < 0.95:
            break
    stance = env.render()
    env.close()
    for img in (flight, stance):
        assert img.shape == (240, 320, 3) and img.dtype == np.uint8
        assert img.std() > 20.0  # not blank
        trunk = (img[..., 2].astype(int) - img[..., 0].astype(int)) > 60  # the blue trunk capsule
        assert np.count_nonzero(trunk) > 100
    assert _red_pixels(stance) > _red_pixels(flight) + 20  # the GRF arrow


# --- bad arguments ----------------------------------------------------------------------------------------------
BAD_KWARGS = [
    (ENV_IDS, {"target_speed": 0.0}, "target_speed = 0.0 m/s is out of range: allowed (0, 20] m/s"),
    (ENV_IDS, {"target_speed": "5"}, "target_speed = '5' must be a number in m/s, not str"),
    (ENV_IDS, {"theta_des": 1.2}, "theta_des = 1.2 rad is out of range: allowed [-1.0472, 1.0472] rad"),
    (ENV_IDS, {"damping": "quadratic"}, "damping = 'quadratic' is not allowed: choose one of bilinear, linear"),
    (ENV_IDS, {"damping_c": -5.0}, "damping_c = -5.0 N*s/m^2 is out of range: allowed [0, 1e+07] N*s/m^2"),
    (
        ENV_IDS,
        {"target_speed": 15.0},
        "damping_c = None: speed = 15 m/s has no default bilinear damping: tabulated for [3, 10] m/s; "
        "pass c explicitly (--c); give damping_c to the environment",
    ),
    (ENV_IDS, {"speed_reward_weight": -1.0}, "speed_reward_weight = -1.0 is out of range: allowed [0, 1e+06]"),
    (ENV_IDS, {"lean_reward_weight": math.nan}, "lean_reward_weight = nan is out of range: allowed [0, 1e+06]"),
    (ENV_IDS, {"healthy_reward": 1e7}, "healthy_reward = 10000000.0 is out of range: allowed [-1e+06, 1e+06]"),
    (ENV_IDS, {"healthy_hip_height": 1.5}, "healthy_hip_height = 1.5 m is out of range: allowed [0, 1] m"),
    (
        ENV_IDS,
        {"healthy_angle_range": (-4.0, 1.0)},
        "healthy_angle_range = (-4.0, 1.0) rad must satisfy -3.14159 <= low <= high <= 3.14159 rad",
    ),
    (
        ENV_IDS,
        {"exclude_current_positions_from_observation": 1},
        "exclude_current_positions_from_observation = 1 must be True or False",
    ),
    (ENV_IDS, {"reset_noise_scale": 1.0}, "reset_noise_scale = 1.0 is out of range: allowed [0, 0.5]"),
    (
        ENV_IDS,
        {"terrain": 3},
        "terrain = 3 must be a tslip_mj.core.terrain.Terrain, a callable (np.random.Generator) -> Terrain "
        "(e.g. functools.partial(Terrain.random_steps, max_step=0.02)), or None",
    ),
    (
        ENV_IDS,
        {"theta_td_range": (1.4, 1.0)},
        "theta_td_range = (1.4, 1.0) rad must satisfy 0.523599 <= low <= high <= 1.5708 rad",
    ),
    (ENV_IDS, {"theta_td_range": 1.2}, "theta_td_range = 1.2 must be a pair (low, high) of numbers rad"),
    (ENV_IDS, {"sim_config": "fast"}, "sim_config = 'fast' must be a tslip_mj.SimConfig or None"),
    (ENV_IDS, {"render_mode": "ansi"}, "render_mode = 'ansi' is not allowed: choose one of rgb_array"),
    (ENV_IDS, {"camera_name": "top"}, "camera_name = 'top' is not allowed: choose one of side"),
    (ENV_IDS, {"width": 4000}, "width = 4000 must be an integer in [16, 1280]"),
    (ENV_IDS, {"height": 8}, "height = 8 must be an integer in [16, 720]"),
    ((HIP_ENV_ID,), {"frame_skip": 0}, "frame_skip = 0 must be an integer in [1, 1000]"),
    ((HIP_ENV_ID,), {"frame_skip": 2.0}, "frame_skip = 2.0 must be an integer in [1, 1000]"),
    ((HIP_ENV_ID,), {"max_hip_torque": 0.0}, "max_hip_torque = 0.0 N m is out of range: allowed (0, 5000] N m"),
    (
        (HIP_ENV_ID,),
        {"sim_config": SimConfig(tau_max=100.0)},
        "max_hip_torque = 300.0 N m exceeds the model's saturation sim_config.tau_max = 100 N m",
    ),
    ((HIP_ENV_ID,), {"touchdown_action": "yes"}, "touchdown_action = 'yes' must be True or False"),
    (
        (HIP_ENV_ID,),
        {"raibert_gains": (0.0, 0.0, 0.0)},
        "raibert_gains = (0.0, 0.0, 0.0) must be a tslip_mj.RaibertGains or None",
    ),
    ((HIP_ENV_ID,), {"ctrl_cost_weight": -0.1}, "ctrl_cost_weight = -0.1 is out of range: allowed [0, 1e+06]"),
    ((HIP_ENV_ID,), {"terminate_when_unhealthy": None}, "terminate_when_unhealthy = None must be True or False"),
    ((STEP_ENV_ID,), {"r_vp_range": (-3.0, 0.0)}, "r_vp_range = (-3.0, 0.0) m must satisfy -2 <= low <= high <= 2 m"),
    (
        (STEP_ENV_ID,),
        {"theta_vp_range": (-2.0, 0.0)},
        "theta_vp_range = (-2.0, 0.0) rad must satisfy -1.5708 <= low <= high <= 1.5708 rad",
    ),
    ((STEP_ENV_ID,), {"pid_gains": {"kp": 600.0}}, "pid_gains = {'kp': 600.0} must be a tslip_mj.PIDGains or None"),
    ((STEP_ENV_ID,), {"energy_cost_weight": -1.0}, "energy_cost_weight = -1.0 is out of range: allowed [0, 1e+06]"),
    (
        (STEP_ENV_ID,),
        {"record_series": False},
        "record_series = False: energy_cost_weight > 0 needs the recorded step (hip work)",
    ),
    ((STEP_ENV_ID,), {"record_series": "yes"}, "record_series = 'yes' must be True or False"),
]  # fmt: skip


@pytest.mark.parametrize(
    ("env_id", "kwargs", "message"),
    [(env_id, kw, msg) for ids, kw, msg in BAD_KWARGS for env_id in ids],
    ids=lambda v: v if isinstance(v, str) and "/" in v else None,
)
def test_bad_kwargs_raise_clear_errors(env_id: str, kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError) as err:
        gym.make(env_id, **kwargs)
    assert str(err.value) == message


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_every_keyword_argument_has_a_bad_value_test(env_id: str) -> None:
    tested = {name for ids, kw, _ in BAD_KWARGS if env_id in ids for name in kw}
    assert tested == set(inspect.signature(ENV_CLASSES[env_id]).parameters)


# --- the documented arguments and pickling -------------------------------------------------------------------------
def _arguments_table(cls: type) -> dict[str, str]:
    """Parameter -> Default cell of the "## Arguments" table of the class docstring."""
    doc = inspect.getdoc(cls)
    section = doc.split("## Arguments", 1)[1].split("\n## ", 1)[0]
    rows = [line.split("|")[1:-1] for line in section.splitlines() if line.startswith("| `")]
    return {name.strip().strip("`"): default.strip().strip("`") for name, _, default, *_ in rows}


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_arguments_table_lists_every_keyword_argument_with_its_default(env_id: str) -> None:
    cls = ENV_CLASSES[env_id]
    params = inspect.signature(cls).parameters
    table = _arguments_table(cls)
    assert list(table) == list(params)  # every argument, in the signature's order
    for name, default in table.items():
        assert eval(default, {"radians": math.radians}) == params[name].default, name
    doc = inspect.getdoc(cls)
    for section in ("## Description", "## Action Space", "## Observation Space", "## Rewards", "## Starting State"):
        assert section in doc
    assert "## Episode End" in doc and "## Version History\n* v0: first version" in doc


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_pickled_env_resets_to_the_same_observation(env_id: str) -> None:
    """EzPickle: the env pickles by its constructor arguments; the copy is a new env with its own simulation."""
    env = make(env_id, target_speed=4.0, damping_c=1000.0, reset_noise_scale=0.02).unwrapped
    assert set(env._ezpickle_kwargs) == set(inspect.signature(type(env)).parameters)
    env.reset(seed=1)
    env.step(np.zeros(env.action_space.shape, dtype=np.float32))  # the state is not pickled
    copy = pickle.loads(pickle.dumps(env))
    assert type(copy) is type(env) and copy.sim is not env.sim and copy.sim.data is not env.sim.data
    assert copy.target_speed == 4.0 and copy.sim.params.c == 1000.0 and copy.sim.config == FAST
    a, info_a = env.reset(seed=7)
    b, info_b = copy.reset(seed=7)
    assert np.array_equal(a, b) and info_a == info_b
    action = np.full(env.action_space.shape, 0.1, dtype=np.float32)
    assert np.array_equal(env.step(action)[0], copy.step(action)[0])


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_terrain_option_gives_ground_steps_fixed_by_the_seed(env_id: str) -> None:
    """A terrain per episode from the env's rng (the seed fixes it); the reset option overrides the argument."""
    rough = functools.partial(Terrain.random_steps, n=10, max_step=0.02, start=0.5)
    env = make(env_id, terrain=rough, target_speed=5.0).unwrapped
    env.reset(seed=3)
    first = env.sim.terrain
    env.reset(seed=3)
    assert env.sim.terrain == first and not first.flat and len(first.edges) == 10
    assert all(abs(a - b) <= 0.02 + 1e-12 for a, b in zip((0.0, *first.heights), first.heights, strict=False))
    env.reset(seed=4)
    assert env.sim.terrain != first
    step = Terrain.step(1.0, -0.03)
    env.reset(seed=0, options={"terrain": step})
    assert env.sim.terrain == step
    with pytest.raises(ValueError, match=r"reset options \['speed'\] are not known: allowed \['terrain'\]"):
        env.reset(options={"speed": 3})


def test_a_step_down_in_the_step_env_lands_the_foot_on_the_lower_level() -> None:
    env = make(STEP_ENV_ID, target_speed=5.0, reset_noise_scale=0.0, sim_config=SimConfig())
    policy = PaperPolicy(env)
    obs, _ = env.reset(seed=0, options={"terrain": Terrain.step(0.3, -0.02)})
    obs, _, terminated, _, _ = env.step(policy(obs))
    assert not terminated
    s = env.unwrapped.last_step
    assert abs(s.series["foot_y"][s.event_rows["touchdown"]] + 0.02) < 1e-7
