"""`TSLIPBiped-v0`: the API checkers, determinism, the observation's order, rewards, torques only in stance,
episode ends, the VP policy walking and running its orbits for the whole episode (each stance leg's GRF through
the VP), rendering both legs and each stance leg's GRF, argument errors, the documented arguments, pickling."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # effective only if MuJoCo is not imported yet: CI sets it

import gc
import inspect
import math
import pickle

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from tslip_mj.controllers.state import ApexState
from tslip_mj.controllers.virtual_point import VirtualPoint, virtual_point_position

from tslip_mj.analysis.damping import default_damping
from tslip_mj.analysis.orbit import solve_orbit
from tslip_mj.analysis.section import Section
from tslip_mj.core import callbacks
from tslip_mj.core.laws import StanceLaws
from tslip_mj.core.params import SimConfig, TSLIPParams
from tslip_mj.core.terrain import Terrain
from tslip_mj.envs import BIPED_ENV_ID, BIPED_MAX_EPISODE_STEPS, HIP_ENV_ID
from tslip_mj.envs.base import ground_reaction_force
from tslip_mj.envs.biped import OBSERVATION_NAMES, TSLIPBipedEnv
from tslip_mj.envs.policies import BipedVPPolicy

GAITS = ("walk", "run")
WALK_SPEED, WALK_R_VP = 1.1, 0.4  # m/s, m: the walking orbit of the issue (theta_des 0, undamped legs)
RUN_SPEED, RUN_R_VP, RUN_THETA_DES = 5.0, 0.4, math.radians(-10.0)
WALK_GUESS = (ApexState(1.071, WALK_SPEED, 0.0, 0.52), math.radians(69.0), 0.0)  # near the orbit: fewer iterations


@pytest.fixture(autouse=True)
def _collect_envs():
    """Envs left over from a test keep their laws registered: collect them, reinstall the callbacks."""
    yield
    gc.collect()
    callbacks.ensure_installed()


@pytest.fixture(scope="module")
def orbits() -> dict:
    """The periodic orbits the VP policy starts from (`solve_orbit` on the biped's sections)."""
    walk = solve_orbit(
        TSLIPParams(c=0.0), WALK_SPEED, WALK_R_VP, 0.0, section=Section("biped", "walk"), guess=WALK_GUESS
    )
    run = solve_orbit(
        TSLIPParams(c=default_damping(RUN_SPEED)), RUN_SPEED, RUN_R_VP, RUN_THETA_DES, section=Section("biped", "run")
    )
    assert walk.ok and run.ok, (walk.reason, run.reason)
    return {"walk": walk, "run": run}


def orbit_env(gait: str, orbit, **kwargs) -> gym.Env:
    """The env at the orbit's section state and touch-down angle, without reset noise."""
    return gym.make(
        BIPED_ENV_ID,
        gait=gait,
        start_state=orbit.apex,
        touchdown_angle=orbit.theta_td,
        reset_noise_scale=0.0,
        **kwargs,
    )


def rollout(env: gym.Env, seed: int, n: int, action_seed: int = 0) -> tuple[np.ndarray, list[float]]:
    """Observations and rewards of n steps of seeded random actions (stops at the end of the episode)."""
    rng = np.random.default_rng(action_seed)
    obs, _ = env.reset(seed=seed)
    out, rewards = [obs], []
    for _ in range(n):
        obs, reward, terminated, truncated, _ = env.step(rng.uniform(-0.3, 0.3, (2,)).astype(np.float32))
        out.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            break
    return np.array(out), rewards


# --- registration and defaults ------------------------------------------------------------------------------------
def test_the_id_is_registered_with_its_time_limit() -> None:
    spec = gym.spec(BIPED_ENV_ID)
    assert spec.max_episode_steps == BIPED_MAX_EPISODE_STEPS == 2500
    assert spec.entry_point == "tslip_mj.envs.biped:TSLIPBipedEnv"


def test_the_gaits_defaults() -> None:
    """Walking: 1.1 m/s, upright, undamped legs, the 69 deg angle of attack; running: 5 m/s, 10 deg forward lean,
    the tuned damping; both: 2 ms control steps and the biped's two legs."""
    walk = gym.make(BIPED_ENV_ID).unwrapped
    assert walk.gait == "walk" and walk.sim.gait == "walk" and walk.sim.variant.name == "biped"
    assert walk.target_speed == 1.1 and walk.theta_des == 0.0 and walk.sim.params.c == 0.0
    _, info = walk.reset(seed=0)
    assert info["theta_td"] == walk.theta_td == pytest.approx(math.radians(69.0), abs=1e-15)
    assert walk.sim.contacts == (0,) and walk.sim.mode(1) == "armed"  # the right leg in stance, the left armed
    run = gym.make(BIPED_ENV_ID, gait="run").unwrapped
    assert run.target_speed == 5.0 and run.theta_des == math.radians(-10.0)
    assert run.sim.params.c == default_damping(5.0) and run.sim.gait == "run"
    run.reset(seed=0)
    assert run.sim.contacts == () and run.sim.next_leg == 0
    for env in (walk, run):
        assert env.dt == 0.002 and env.metadata["render_fps"] == 500
        assert env.action_space.shape == (2,) and env.observation_space.shape == (16,)


# --- API checkers -------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("gait", GAITS)
def test_gymnasium_check_env(gait: str) -> None:
    env = gym.make(BIPED_ENV_ID, gait=gait)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


def test_gymnasium_check_env_with_rendering() -> None:
    env = gym.make(BIPED_ENV_ID, render_mode="rgb_array", width=64, height=48)
    check_env(env.unwrapped)
    env.close()


@pytest.mark.parametrize("gait", GAITS)
def test_stable_baselines3_check_env(gait: str) -> None:
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = gym.make(BIPED_ENV_ID, gait=gait)
    sb3_checker.check_env(env.unwrapped, warn=True, skip_render_check=True)
    assert env.action_space.dtype == np.float32
    assert np.all(env.action_space.low == -1.0) and np.all(env.action_space.high == 1.0)
    env.close()


# --- determinism --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("gait", GAITS)
def test_same_seed_same_actions_same_bits(gait: str) -> None:
    a, ra = rollout(gym.make(BIPED_ENV_ID, gait=gait), seed=3, n=400)
    b, rb = rollout(gym.make(BIPED_ENV_ID, gait=gait), seed=3, n=400)
    assert len(a) > 100 and a.shape == b.shape and np.array_equal(a, b) and ra == rb
    c, _ = rollout(gym.make(BIPED_ENV_ID, gait=gait), seed=4, n=1)
    assert not np.array_equal(a[0], c[0])  # the reset noise follows the seed


def test_a_hip_env_in_the_same_process_does_not_disturb_the_biped() -> None:
    """MuJoCo's callbacks are process-global: each simulation's laws are its own."""
    alone, _ = rollout(gym.make(BIPED_ENV_ID), seed=1, n=200)
    biped, hip = gym.make(BIPED_ENV_ID), gym.make(HIP_ENV_ID)
    got = [biped.reset(seed=1)[0]]
    hip.reset(seed=2)
    rng, rng_hip = np.random.default_rng(0), np.random.default_rng(5)
    for _ in range(len(alone) - 1):
        got.append(biped.step(rng.uniform(-0.3, 0.3, (2,)).astype(np.float32))[0])
        if any(hip.step(rng_hip.uniform(-0.3, 0.3, (1,)).astype(np.float32))[2:4]):
            hip.reset(seed=3)
    assert np.array_equal(np.array(got), alone)


# --- observation, action, reward ----------------------------------------------------------------------------------
@pytest.mark.parametrize("gait", GAITS)
def test_the_observation_is_the_documented_state_in_its_order(gait: str) -> None:
    env = gym.make(BIPED_ENV_ID, gait=gait, exclude_current_positions_from_observation=False)
    u = env.unwrapped
    obs, _ = env.reset(seed=0)
    for _ in range(60):
        obs, *_ = env.step(np.array([0.1, -0.1], dtype=np.float32))
    tm, d = u.sim.tmodel, u.sim.data
    x, y, th, vx, vy, om = tm.trunk_state(d)
    legs = [v for leg in (0, 1) for v in tm.leg_state(d, leg)]
    contacts = [float(u.sim.in_stance(0)), float(u.sim.in_stance(1))]
    assert obs.tolist() == [x, y, th, vx, vy, om, *legs, *contacts, u.target_speed]
    named = u.named_observation(obs)
    assert list(named) == ["x", *OBSERVATION_NAMES] and len(OBSERVATION_NAMES) == 16
    assert named["psi_left"] == tm.leg_state(d, 1).psi and named["contact_right"] == contacts[0]


def test_a_hip_torque_acts_only_on_a_leg_in_stance() -> None:
    """At the walking start the right leg is in stance and the left in the air: only the right hip gets torque."""
    env = gym.make(BIPED_ENV_ID, reset_noise_scale=0.0)
    u = env.unwrapped
    env.reset(seed=0)
    right, left = (leg.act for leg in u.sim.tmodel.ids.legs)
    q_hip = float(u.sim.data.qpos[u.sim.tmodel.ids.legs[0].qhip])
    _, _, terminated, _, info = env.step(np.array([0.5, -0.5], dtype=np.float32))
    assert not terminated and info["events"] == [] and info["contacts"] == (0,)
    assert info["hip_torques"] == (150.0, -150.0)
    assert u.sim.data.ctrl[right] == 150.0 and u.sim.data.ctrl[left] == 0.0
    dq = float(u.sim.data.qpos[u.sim.tmodel.ids.legs[0].qhip]) - q_hip
    assert info["hip_work"] == (150.0 * dq, 0.0)


@pytest.mark.parametrize("gait", GAITS)
def test_random_policy_reward_is_the_sum_of_its_terms(gait: str) -> None:
    env = gym.make(BIPED_ENV_ID, gait=gait)
    env.action_space.seed(0)
    for episode in range(2):
        env.reset(seed=episode)
        for _ in range(300):
            action = env.action_space.sample()
            _, reward, terminated, truncated, info = env.step(action)
            terms = {k: v for k, v in info.items() if k.startswith("reward_")}
            assert set(terms) == {"reward_speed", "reward_lean", "reward_ctrl", "reward_survive"}
            assert reward == pytest.approx(sum(terms.values()), abs=1e-12)
            assert terms["reward_ctrl"] == pytest.approx(-0.1 * float(np.sum(action.astype(np.float64) ** 2)))
            if terminated or truncated:
                break


# --- episode ends -------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("gait", GAITS)
def test_full_torque_on_both_hips_pitches_the_trunk_out_of_range(gait: str) -> None:
    env = gym.make(BIPED_ENV_ID, gait=gait)
    u = env.unwrapped
    env.reset(seed=0)
    for _ in range(1000):
        _, _, terminated, truncated, info = env.step(np.ones(2, dtype=np.float32))
        if terminated:
            break
    assert terminated and not truncated and u.terminated and not u.is_healthy
    assert "outside healthy_angle_range (-1, 1) rad" in info["failure"] and info["reward_survive"] == 0.0
    with pytest.raises(RuntimeError, match=r"the episode has terminated: call reset\(\) before step\(\)"):
        env.step(np.zeros(2, dtype=np.float32))
    env.reset(seed=0)
    assert u.is_healthy and not u.terminated


def test_the_walker_terminates_when_its_hip_drops() -> None:
    env = gym.make(BIPED_ENV_ID, healthy_hip_height=0.97, reset_noise_scale=0.0)
    env.reset(seed=0)
    for _ in range(500):
        _, _, terminated, _, info = env.step(np.zeros(2, dtype=np.float32))
        if terminated:
            break
    assert terminated and info["failure"].startswith("hip dropped to 0.9")
    assert info["failure"].endswith("m above the ground (healthy_hip_height 0.97 m)")


def test_a_failed_event_terminates_the_runner() -> None:
    """A vertical leg at the running apex puts the foot below the ground: the hybrid model cannot go on."""
    env = gym.make(BIPED_ENV_ID, gait="run", touchdown_angle=math.pi / 2, reset_noise_scale=0.0)
    env.reset(seed=0)
    _, reward, terminated, truncated, info = env.step(np.zeros(2, dtype=np.float32))
    assert (
        terminated
        and not truncated
        and info["events"] == ["fail"]
        and reward == pytest.approx(info["reward_speed"] + info["reward_lean"])
    )
    assert info["failure"].startswith("the right foot ") and info["failure"].endswith(
        " m below the ground in descent: no touch-down"
    )


def test_a_walking_start_keeps_its_stance_leg_compressed() -> None:
    """Height noise that would leave the stance leg at or beyond its rest length is capped 1 mm below it."""
    env = gym.make(BIPED_ENV_ID, reset_noise_scale=0.05)
    u = env.unwrapped
    capped = 0
    for seed in range(20):
        obs, _ = env.reset(seed=seed)
        o = u.named_observation(obs)
        assert o["contact_right"] == 1.0 and o["l_right"] <= 1.0 - 1e-3 + 1e-12 and o["psi_right"] == 0.0
        capped += o["l_right"] > 1.0 - 1e-3 - 1e-12
    assert 0 < capped < 20


def test_the_walking_start_pins_the_stance_foot_on_the_ground_of_the_episode() -> None:
    env = gym.make(BIPED_ENV_ID, reset_noise_scale=0.0)
    u = env.unwrapped
    obs, _ = env.reset(seed=0, options={"terrain": Terrain.step(-1.0, 0.02)})  # the start on a 2 cm higher level
    assert u.sim.tmodel.anchor_position(u.sim.data, 0)[1] == pytest.approx(0.02, abs=1e-12)
    assert u.named_observation(obs)["l_right"] == pytest.approx(1.08 - 0.1 - 0.02, abs=1e-12)
    with pytest.raises(ValueError, match=r"reset options \['speed'\] are not known: allowed \['terrain'\]"):
        env.reset(options={"speed": 3})


# --- the VP policy ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("gait", GAITS)
def test_the_vp_policy_walks_and_runs_its_orbit_for_the_whole_episode(gait: str, orbits) -> None:
    """From the orbit's section state (no reset noise), the VP of the orbit on each stance leg keeps the biped
    going until the registration's time limit, at the orbit's speed; the torques never saturate the action."""
    orbit = orbits[gait]
    env = orbit_env(gait, orbit)
    policy = BipedVPPolicy(env, VirtualPoint(orbit.r_vp, orbit.theta_vp))
    obs, _ = env.reset(seed=0)
    sections, speeds, double, peak = [], [], 0, 0.0
    for n in range(1, BIPED_MAX_EPISODE_STEPS + 1):
        peak = max(peak, *map(abs, policy.torques()))
        obs, _, terminated, truncated, info = env.step(policy(obs))
        assert not terminated, (n, info["failure"])
        speeds.append(info["x_velocity"])
        double += info["phase"] == "double_support"
        if "apex" in info["events"]:
            sections.append(env.unwrapped.sim.apex_state())
        if truncated:
            break
    assert n == BIPED_MAX_EPISODE_STEPS and truncated
    assert peak < env.unwrapped.max_hip_torque
    assert len(sections) >= (9 if gait == "walk" else 15)
    assert max(abs(s.x_dot - orbit.speed) for s in sections) < 0.01 * orbit.speed  # at the section: the orbit's
    if gait == "walk":  # the speed within a step varies by about 10 %; double support in every step
        assert max(abs(v - orbit.speed) for v in speeds) < 0.12 * orbit.speed and double > 300
    else:
        assert max(abs(s.theta - orbit.apex.theta) for s in sections) < math.radians(1.0) and double == 0


def test_in_double_support_each_legs_grf_points_at_the_vp(orbits) -> None:
    """The policy's torques, as the env applies them, turn each stance leg's GRF through the VP; the GRF the env
    draws is MuJoCo's foot-pin force."""
    orbit = orbits["walk"]
    env = orbit_env("walk", orbit)
    u = env.unwrapped
    vp = VirtualPoint(orbit.r_vp, orbit.theta_vp)
    policy = BipedVPPolicy(env, vp)
    obs, _ = env.reset(seed=0)
    checked = 0
    for _ in range(300):
        action = policy(obs)
        if u.sim.contacts == (0, 1):
            for leg in (0, 1):  # what step() sets first
                u.sim.laws.set_external(float(action[leg]) * u.max_hip_torque, leg)
            x, y, th, *_ = u.sim.tmodel.trunk_state(u.sim.data)
            vx, vy = virtual_point_position(x, y, th, vp)
            d = mujoco.MjData(u.sim.model)  # MuJoCo's pin forces: a forward pass on a copy
            mujoco.mj_copyData(d, u.sim.model, u.sim.data)  # a native law travels with the copied userdata
            if not u.sim.native:
                laws = StanceLaws(u.sim.tmodel)
                laws._ud = d.userdata  # the copy's settings, as copied
                callbacks.register(d, laws, native=False)
            try:
                mujoco.mj_forward(u.sim.model, d)
            finally:
                callbacks.unregister(id(d))
            for leg in (0, 1):
                (fx, fy), (gx, gy) = ground_reaction_force(u.sim, leg)
                miss = abs(gx * (vy - fy) - gy * (vx - fx)) / math.hypot(gx, gy)  # the VP's distance from the line
                assert miss < 1e-6, (leg, miss)  # the float32 action: a relative torque error of 1e-7
                pin = u.sim.tmodel.constraint_grf(d, leg)  # the pin's give: a fraction of the leg force
                assert pin == pytest.approx([gx, gy], abs=1e-3 * math.hypot(gx, gy) + 1e-4 * u.sim.params.m * 9.81)
            checked += 1
        obs, _, terminated, _, info = env.step(action)
        assert not terminated, info["failure"]
    assert checked > 50


def test_the_policy_needs_a_biped_env() -> None:
    with pytest.raises(ValueError, match="BipedVPPolicy needs a TSLIPBipedEnv, got TSLIPHipEnv"):
        BipedVPPolicy(gym.make(HIP_ENV_ID), VirtualPoint(0.4))
    with pytest.raises(ValueError, match=r"vp = 0.4 must be a tslip_mj.VirtualPoint"):
        BipedVPPolicy(gym.make(BIPED_ENV_ID), 0.4)


# --- rendering ----------------------------------------------------------------------------------------------------
def _grf_arrows(env: gym.Env) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """(start, direction, length) of each arrow in the last frame's scene (m)."""
    scene = env.unwrapped._frames.scene
    arrows = [scene.geoms[i] for i in range(scene.ngeom) if scene.geoms[i].type == mujoco.mjtGeom.mjGEOM_ARROW]
    return [(np.array(a.pos), np.array(a.mat).reshape(3, 3)[:, 2], float(a.size[2])) for a in arrows]


def test_frames_show_both_legs_and_each_stance_legs_grf(orbits) -> None:
    """Headless frames in single and double support: both legs in their colours, an arrow per stance leg."""
    orbit = orbits["walk"]
    env = orbit_env("walk", orbit, render_mode="rgb_array", width=320, height=240)
    u = env.unwrapped
    policy = BipedVPPolicy(env, VirtualPoint(orbit.r_vp, orbit.theta_vp))
    obs, _ = env.reset(seed=0)
    frames, run, last = {}, 0, ""
    for _ in range(300):
        obs, *_ = env.step(policy(obs))
        phase = u.sim.phase_name
        run = run + 1 if phase == last else 1
        last = phase
        if phase in frames or run < 20:  # well inside the phase: both legs loaded in double support
            continue
        try:
            frames[phase] = env.render()
        except Exception as e:  # a GL backend chosen before MUJOCO_GL was set, or missing Mesa libraries
            pytest.fail(f"headless rendering failed ({e}): set MUJOCO_GL=egl or osmesa before mujoco is imported")
        arrows = _grf_arrows(env)
        assert len(arrows) == len(u.sim.contacts)  # one arrow per stance leg, from its foot, as long as its GRF
        scale = 0.4 / (u.sim.params.m * u.sim.params.g)  # m of arrow per body weight (envs.base)
        for (start, direction, length), leg in zip(arrows, u.sim.contacts, strict=True):
            (fx, fy), (gx, gy) = ground_reaction_force(u.sim, leg)
            assert start == pytest.approx([fx, -0.08, fy], abs=1e-6)
            assert direction == pytest.approx(np.array([gx, 0.0, gy]) / math.hypot(gx, gy), abs=1e-6)
            assert length == pytest.approx(scale * math.hypot(gx, gy), rel=1e-6) and length > 0.05
    env.close()
    assert set(frames) == {"stance", "double_support"}
    for img in frames.values():
        assert img.shape == (240, 320, 3) and img.dtype == np.uint8 and img.std() > 20.0
        r, g, b = (img[int(0.55 * 240) :, :, i].astype(int) for i in range(3))  # below the trunk: the legs only
        assert np.count_nonzero((r - b > 60) & (g > 90)) > 30  # the right leg (orange)
        assert np.count_nonzero(b - r > 60) > 30  # the left leg (blue)


# --- arguments ----------------------------------------------------------------------------------------------------
BAD_KWARGS = [
    ({"gait": "hop"}, "gait = 'hop' is not allowed: choose one of run, walk"),
    ({"target_speed": 0.0}, "target_speed = 0.0 m/s is out of range: allowed (0, 20] m/s"),
    ({"target_speed": "1"}, "target_speed = '1' must be a number in m/s, not str"),
    ({"theta_des": 1.2}, "theta_des = 1.2 rad is out of range: allowed [-1.0472, 1.0472] rad"),
    ({"damping_c": -5.0}, "damping_c = -5.0 N*s/m^2 is out of range: allowed [0, 1e+07] N*s/m^2"),
    (
        {"gait": "run", "target_speed": 15.0},
        "damping_c = None: speed = 15 m/s has no default bilinear damping: tabulated for [3, 10] m/s; "
        "pass c explicitly (--c); give damping_c to the environment",
    ),
    ({"damping": "quadratic"}, "damping = 'quadratic' is not allowed: choose one of bilinear, linear"),
    ({"max_hip_torque": 0.0}, "max_hip_torque = 0.0 N m is out of range: allowed (0, 5000] N m"),
    (
        {"sim_config": SimConfig(tau_max=100.0)},
        "max_hip_torque = 300.0 N m exceeds the model's saturation sim_config.tau_max = 100 N m",
    ),
    ({"touchdown_angle": 2.0}, "touchdown_angle = 2.0 rad is out of range: allowed [0.523599, 1.5708] rad"),
    ({"walking_law": 3}, "walking_law = 3 must be a controllers.walking.WalkingLawParams"),
    ({"raibert_gains": (0.0, 0.0, 0.0)}, "raibert_gains = (0.0, 0.0, 0.0) must be a tslip_mj.RaibertGains or None"),
    (
        {"start_state": (1.07, 1.1, 0.0, 0.5)},
        "start_state = (1.07, 1.1, 0.0, 0.5) must be a tslip_mj.ApexState or None",
    ),
    (
        {"start_state": ApexState(1.07, math.nan, 0.0, 0.5)},
        "start_state = ApexState(y=1.07, x_dot=nan, theta=0.0, theta_dot=0.5, x=0.0, y_dot=0.0) must be finite",
    ),
    (
        {"start_state": ApexState(1.2, 1.1, 0.0, 0.0)},
        "start_state = ApexState(y=1.2, x_dot=1.1, theta=0.0, theta_dot=0.0, x=0.0, y_dot=0.0) puts the walking "
        "stance leg at 1.1000 m: it must be at least 1 mm shorter than l0 = 1 m (a leg at or beyond its rest length "
        "does not push)",
    ),
    ({"frame_skip": 0}, "frame_skip = 0 must be an integer in [1, 1000]"),
    ({"frame_skip": 2.0}, "frame_skip = 2.0 must be an integer in [1, 1000]"),
    ({"speed_reward_weight": -1.0}, "speed_reward_weight = -1.0 is out of range: allowed [0, 1e+06]"),
    ({"lean_reward_weight": math.nan}, "lean_reward_weight = nan is out of range: allowed [0, 1e+06]"),
    ({"ctrl_cost_weight": -0.1}, "ctrl_cost_weight = -0.1 is out of range: allowed [0, 1e+06]"),
    ({"healthy_reward": 1e7}, "healthy_reward = 10000000.0 is out of range: allowed [-1e+06, 1e+06]"),
    ({"terminate_when_unhealthy": None}, "terminate_when_unhealthy = None must be True or False"),
    ({"healthy_hip_height": 1.5}, "healthy_hip_height = 1.5 m is out of range: allowed [0, 1] m"),
    (
        {"healthy_angle_range": (-4.0, 1.0)},
        "healthy_angle_range = (-4.0, 1.0) rad must satisfy -3.14159 <= low <= high <= 3.14159 rad",
    ),
    ({"reset_noise_scale": 1.0}, "reset_noise_scale = 1.0 is out of range: allowed [0, 0.5]"),
    (
        {"exclude_current_positions_from_observation": 1},
        "exclude_current_positions_from_observation = 1 must be True or False",
    ),
    (
        {"terrain": 3},
        "terrain = 3 must be a tslip_mj.core.terrain.Terrain, a callable (np.random.Generator) -> Terrain "
        "(e.g. functools.partial(Terrain.random_steps, max_step=0.02)), or None",
    ),
    ({"sim_config": "fast"}, "sim_config = 'fast' must be a tslip_mj.SimConfig or None"),
    ({"render_mode": "ansi"}, "render_mode = 'ansi' is not allowed: choose one of rgb_array"),
    ({"width": 4000}, "width = 4000 must be an integer in [16, 1280]"),
    ({"height": 8}, "height = 8 must be an integer in [16, 720]"),
    ({"camera_name": "top"}, "camera_name = 'top' is not allowed: choose one of side"),
]


@pytest.mark.parametrize(("kwargs", "message"), BAD_KWARGS)
def test_bad_kwargs_raise_clear_errors(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError) as err:
        gym.make(BIPED_ENV_ID, **kwargs)
    assert str(err.value) == message


def test_every_keyword_argument_has_a_bad_value_test() -> None:
    tested = {name for kw, _ in BAD_KWARGS for name in kw if name != "gait" or kw[name] != "run"}
    assert tested == set(inspect.signature(TSLIPBipedEnv).parameters)


def test_the_arguments_table_lists_every_keyword_argument_with_its_default() -> None:
    doc = inspect.getdoc(TSLIPBipedEnv)
    section = doc.split("## Arguments", 1)[1].split("\n## ", 1)[0]
    rows = [line.split("|")[1:-1] for line in section.splitlines() if line.startswith("| `")]
    table = {name.strip().strip("`"): default.strip().strip("`") for name, _, default, *_ in rows}
    params = inspect.signature(TSLIPBipedEnv).parameters
    assert list(table) == list(params)  # every argument, in the signature's order
    for name, default in table.items():
        assert eval(default, {"radians": math.radians}) == params[name].default, name
    for heading in ("## Description", "## Action Space", "## Observation Space", "## Rewards", "## Starting State"):
        assert heading in doc
    assert "## Episode End" in doc and "## Version History\n* v0: first version" in doc
    observation = doc.split("## Observation Space", 1)[1].split("\n## ", 1)[0]
    names = [line.split("|")[3].strip().strip("`") for line in observation.splitlines() if line.startswith("| ")]
    assert names[1:] == list(OBSERVATION_NAMES)  # the table's rows are the observation's order


def test_pickled_env_resets_to_the_same_observation() -> None:
    env = gym.make(BIPED_ENV_ID, gait="run", target_speed=4.0, damping_c=1000.0, reset_noise_scale=0.02).unwrapped
    assert set(env._ezpickle_kwargs) == set(inspect.signature(type(env)).parameters)
    env.reset(seed=1)
    env.step(np.zeros(2, dtype=np.float32))  # the state is not pickled
    copy = pickle.loads(pickle.dumps(env))
    assert type(copy) is type(env) and copy.sim is not env.sim and copy.gait == "run"
    assert copy.target_speed == 4.0 and copy.sim.params.c == 1000.0
    a, info_a = env.reset(seed=7)
    b, info_b = copy.reset(seed=7)
    assert np.array_equal(a, b) and info_a == info_b
    action = np.full(2, 0.1, dtype=np.float32)
    assert np.array_equal(env.step(action)[0], copy.step(action)[0])


# --- the walking law as a policy -----------------------------------------------------------------------------------
def test_the_walking_law_policy_keeps_walking_where_the_fixed_vp_falls(orbits) -> None:
    """Started off the walking orbit (1 cm high, 0.1 rad/s), the fixed VP of the orbit falls within 30 s; the
    walking law (the env's touch-down angles, the policy's VP angle) walks all 30 s and settles near the orbit."""
    from tslip_mj.analysis.walking_design import design_walking_law
    from tslip_mj.envs.policies import BipedWalkingLawPolicy

    orbit = orbits["walk"]
    law, _ = design_walking_law(orbit)
    off = orbit.apex._replace(y=orbit.apex.y + 0.01, theta_dot=orbit.apex.theta_dot + 0.1)
    n_max = 15_000  # control steps of 2 ms: 30 s
    results = {}
    for name in ("fixed", "law"):
        kw = {"walking_law": law} if name == "law" else {"touchdown_angle": orbit.theta_td}
        env = TSLIPBipedEnv(gait="walk", start_state=off, reset_noise_scale=0.0, **kw)
        policy = (
            BipedWalkingLawPolicy(env, law)
            if name == "law"
            else BipedVPPolicy(env, VirtualPoint(orbit.r_vp, orbit.theta_vp))
        )
        obs, _ = env.reset(seed=0)
        sections, n = [], 0
        while n < n_max:
            n += 1
            obs, _, terminated, _, info = env.step(policy(obs))
            if "apex" in info["events"]:
                sections.append(env.sim.apex_state())
            if terminated:
                break
        results[name] = (n, terminated, sections)
        env.close()
    assert results["fixed"][1] and results["fixed"][0] < n_max
    n, terminated, sections = results["law"]
    assert not terminated and n == n_max and len(sections) > 40
    # settled near the orbit (the env holds each torque over its 2 ms control step; the orbit's law acts at every
    # integrator stage): the last sections agree, and are within 1 mm, 0.5 % of the speed, 0.01 rad/s of the orbit
    last, before = sections[-1], sections[-3]
    assert abs(last.y - before.y) < 1e-5 and abs(last.x_dot - before.x_dot) < 1e-4
    assert abs(last.y - orbit.apex.y) < 1e-3 and abs(last.x_dot - orbit.speed) < 5e-3 * orbit.speed
    assert abs(last.theta_dot - orbit.apex.theta_dot) < 0.01
    with pytest.raises(ValueError, match="walking_law sets every touch-down angle"):
        TSLIPBipedEnv(gait="run", walking_law=law)
    with pytest.raises(ValueError, match="built with this walking_law"):
        BipedWalkingLawPolicy(TSLIPBipedEnv(gait="walk"), law)
