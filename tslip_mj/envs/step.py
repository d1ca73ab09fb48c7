"""Per-step (apex-to-apex) environment: the level at which the paper's controller decides."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from gymnasium import spaces, utils

from ..analysis.control_design import PID_LADDER
from ..analysis.metrics import step_metrics
from ..controllers.hip_laws import VPLaw
from ..controllers.limits import DEFAULT_THETA_DES
from ..controllers.pid import PIDGains, PIDState
from ..controllers.state import ApexState
from ..controllers.validation import check_bool, check_pair, check_range
from ..controllers.virtual_point import R_VP_LIMIT, VirtualPoint
from ..core.params import SimConfig
from ..core.sim import StepResult
from ..core.terrain import Terrain
from .base import TSLIPEnvBase, make_simulation, start_apex
from .decisions import step_reward_terms

SPEED_SCALE = 0.5  # m/s, width of the apex-speed tracking kernel
LEAN_SCALE = math.radians(5.0)  # rad, width of the mean-pitch tracking kernel
OBSERVATION_NAMES = (
    "y",
    "x_dot",
    "theta",
    "theta_dot",
    "mean_theta",
    "theta_td",
    "r_vp",
    "theta_vp",
    "target_speed",
)
REWARD_TERMS = ("reward_speed", "reward_lean", "reward_energy", "reward_survive")
INFO_METRICS = ("duty_factor", "excursion_deg", "stance_omega_mean_deg_s", "hip_work_pos", "hip_work_net")


def _decode(a: float, lo: float, hi: float) -> float:
    """Centre plus half-width times a: the small term carries the resolution, so most values are hit exactly."""
    return min(max(0.5 * (lo + hi) + 0.5 * (hi - lo) * a, lo), hi)


class TSLIPStepEnv(TSLIPEnvBase, utils.EzPickle):
    """TSLIP running, one decision per step: touch-down angle, virtual point and PID weight, apex to apex.

    ## Description
    Each `step` runs `tslip_mj.core.sim.Simulation.run_step` from one apex to the next, exactly as the study and
    `tslip run` do: descending flight with the leg at the commanded touch-down angle, stance with the hip
    torque of the virtual-point law (plus the paper's PID stabiliser, weighted by the last action entry),
    ascending flight. The paper's controller is a policy of this env (`tslip_mj.envs.policies.PaperPolicy`).

    A step lasts from one apex to the next, so its duration varies with the gait (about 0.3 to 0.4 s at
    5 m/s; ``info["step_time"]``, s). There is no fixed control period and the env defines no ``dt``;
    ``metadata["render_fps"] = 4`` is only the frame rate of a video with one frame per step.

    ## Action Space
    ``Box(-1, 1, (4,), float32)``; each entry maps linearly from [-1, 1] onto its range (float64 actions are
    used unrounded). `decode_action` and `encode_action` convert between actions and physical values.

    | Num | Action | Range (default) | Unit |
    |-----|--------|-----------------|------|
    | 0 | touch-down leg angle from the ground, forward side | ``theta_td_range`` (55, 80) deg | rad |
    | 1 | VP radius r_VP (> 0 above the CoM, trunk frame; < 0 below, world frame) | ``r_vp_range`` (-0.4, 0.4) | m |
    | 2 | VP angle theta_VP | ``theta_vp_range`` (-30, 30) deg | rad |
    | 3 | PID weight w: the paper's PID gains times w added to the VP torque; w = 0 switches it off | (0, 1) | 1 |

    ## Observation Space
    ``Box(-inf, inf, (9,), float64)`` at the apex; with ``exclude_current_positions_from_observation=False``
    the apex x position (m) is prepended (10 entries). Names in `OBSERVATION_NAMES` (`named_observation`). The
    whole last step (`tslip_mj.core.sim.StepResult`, with its time series if ``record_series``) is `last_step`.
    After a failed step the entries 0-3 are the state where the step stopped, not an apex.

    | Num | Observation | Unit |
    |-----|-------------|------|
    | 0 | apex CoM height y | m |
    | 1 | apex forward speed | m/s |
    | 2 | apex trunk pitch theta (CCW, backward positive) | rad |
    | 3 | apex pitch rate | rad/s |
    | 4 | time-mean pitch over the last step (the start pitch after reset) | rad |
    | 5 | touch-down angle of the last step (the start angle after reset) | rad |
    | 6 | VP radius of the last step (0 after reset) | m |
    | 7 | VP angle of the last step (0 after reset) | rad |
    | 8 | target speed | m/s |

    ## Rewards
    reward = reward_speed + reward_lean + reward_energy + reward_survive, all in ``info``; on a step that
    terminates the episode all four are 0:
    - ``reward_speed`` = speed_reward_weight * exp(-((apex speed - target_speed) / 0.5 m/s)^2)
    - ``reward_lean`` = lean_reward_weight * exp(-((mean pitch over the step - theta_des) / 5 deg)^2)
    - ``reward_energy`` = -energy_cost_weight * (positive hip work of the step) / (m g l0)
    - ``reward_survive`` = healthy_reward

    ## Starting State
    The paper's controller's documented start (`tslip_mj.analysis.control_design.start_state`: speed
    target_speed, pitch theta_des, pitch rate 0, the paper's Table I touch-down angle, apex 1 cm above the
    touch-down height) plus uniform noise of half-width ``reset_noise_scale`` on height (m), speed (m/s), pitch
    (rad) and pitch rate (rad/s); with zero noise this is the start of `tslip_mj.run_controller`. The ground is
    level unless ``terrain`` (or the reset option ``options={"terrain": ...}``) gives level steps
    (`tslip_mj.core.terrain.Terrain`, or a callable of the env's ``np_random`` returning one, e.g.
    ``Terrain.random_steps``: a new ground per episode, fixed by the seed); the observed apex height is the
    CoM's height in the world.

    ## Episode End
    ### Termination
    `is_healthy` is False when the last step failed (`StepResult.status`: fell, no apex after take-off,
    diverged, timeout after ``sim_config.max_step_time``) or ended at an apex with the hip below
    ``healthy_hip_height`` or the pitch outside ``healthy_angle_range``; the episode then terminates
    (`terminated`; there is no ``terminate_when_unhealthy``). ``info["failure"]`` says why; `step` refuses until
    `reset`.

    ### Truncation
    Only by the registration's ``max_episode_steps`` (100 steps).

    ## Arguments
    Keyword arguments of the constructor, also accepted by `gymnasium.make` (``import tslip_mj.envs`` registers
    the ids; ``import tslip_mj`` alone does not import Gymnasium)::

        import gymnasium as gym
        import tslip_mj.envs

        env = gym.make("tslip_mj/TSLIPStep-v0", target_speed=4.0, damping_c=1000.0)

    Each is checked at construction: a bad value raises a ValueError that names the argument.

    | Parameter | Type | Default | Unit | Meaning (allowed values) |
    |---|---|---|---|---|
    | `target_speed` | float | `5.0` | m/s | apex speed the reward tracks; start speed; (0, 20] |
    | `theta_des` | float | `radians(-10)` | rad | desired mean pitch (< 0: forward lean), PID target; [-pi/3, pi/3] |
    | `damping_c` | float or None | `None` | N s/m^2 | leg damping c (N s/m if linear); [0, 1e7]; None: tuned (*) |
    | `damping` | str | `"bilinear"` | | damper law: `"bilinear"` (Eq. 5, c*ldot*(l0 - l)) or `"linear"` (c*ldot) |
    | `theta_td_range` | (float, float) | `(radians(55), radians(80))` | rad | range of action[0]; in [pi/6, pi/2] |
    | `r_vp_range` | (float, float) | `(-0.4, 0.4)` | m | range of action[1]; in [-2, 2] |
    | `theta_vp_range` | (float, float) | `(radians(-30), radians(30))` | rad | range of action[2]; in [-pi/2, pi/2] |
    | `pid_gains` | PIDGains or None | `None` | | PID gains at weight 1; None: 2400/240 (the design's stiffest stage) |
    | `speed_reward_weight` | float | `1.0` | 1 | weight of reward_speed; [0, 1e6] |
    | `lean_reward_weight` | float | `1.0` | 1 | weight of reward_lean; [0, 1e6] |
    | `energy_cost_weight` | float | `1.0` | 1 | weight of reward_energy; [0, 1e6]; > 0 needs `record_series` |
    | `healthy_reward` | float | `1.0` | 1 | reward_survive per step; [-1e6, 1e6] |
    | `healthy_hip_height` | float | `0.5` | m | lowest healthy hip height at the apex; [0, 1] |
    | `healthy_angle_range` | (float, float) | `(-1.0, 1.0)` | rad | healthy apex pitch; within [-pi, pi] |
    | `reset_noise_scale` | float | `0.005` | m, m/s, rad, rad/s | half-width of the start noise; [0, 0.5] |
    | `exclude_current_positions_from_observation` | bool | `True` | | leave the apex x out of the observation |
    | `terrain` | Terrain, callable or None | `None` | m | ground steps (see Starting State); None: level |
    | `record_series` | bool or None | `None` | | record each step's time series (**); None: `energy_cost_weight > 0` |
    | `sim_config` | SimConfig or None | `None` | | numerics (timestep, max_step_time, ...); None: `SimConfig()` |
    | `render_mode` | str or None | `None` | | `"rgb_array"` or None |
    | `width` | int | `480` | px | frame width; [16, 1280] |
    | `height` | int | `360` | px | frame height; [16, 720] |
    | `camera_name` | str | `"side"` | | a camera of the model (`"side"` follows the CoM) |

    (*) ``damping_c=None`` takes the study's tuned coefficient for ``target_speed`` and ``damping``
    (`tslip_mj.analysis.damping.default_damping`, from `tslip_mj/data/damping_default.csv`, written by
    ``tslip tune``; tabulated for 3 to 10 m/s). (**) The recorded step (about 2x slower) gives the hip work and
    the step metrics in ``info`` and `last_step.series` (`PaperPolicy` needs it). `PIDGains` and `SimConfig` are
    `tslip_mj.PIDGains` and `tslip_mj.SimConfig`. The env pickles by these arguments
    (`gymnasium.utils.EzPickle`): an unpickled env is a new one, to be reset; the simulation state is not
    pickled.

    ## Version History
    * v0: first version: one action (touch-down angle, VP radius and angle, PID weight) per apex-to-apex step of
      the study's `Simulation.run_step` on its MJCF model, leg damper and located events; apex observations;
      reward terms in ``info``; time limit of 100 steps in the registration.
      In tslip-mj 0.2: the start is the designed controller's documented start and the reset noise 0.005 (was
      the study's initial guess, height 1.06 m, and 0.01); the ``terrain`` argument and reset option.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(
        self,
        target_speed: float = 5.0,
        theta_des: float = DEFAULT_THETA_DES,
        damping_c: float | None = None,
        damping: str = "bilinear",
        theta_td_range: tuple[float, float] = (math.radians(55.0), math.radians(80.0)),
        r_vp_range: tuple[float, float] = (-0.4, 0.4),
        theta_vp_range: tuple[float, float] = (math.radians(-30.0), math.radians(30.0)),
        pid_gains: PIDGains | None = None,
        speed_reward_weight: float = 1.0,
        lean_reward_weight: float = 1.0,
        energy_cost_weight: float = 1.0,
        healthy_reward: float = 1.0,
        healthy_hip_height: float = 0.5,
        healthy_angle_range: tuple[float, float] = (-1.0, 1.0),
        reset_noise_scale: float = 0.005,
        exclude_current_positions_from_observation: bool = True,
        terrain: Terrain | Callable[[np.random.Generator], Terrain] | None = None,
        record_series: bool | None = None,
        sim_config: SimConfig | None = None,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 360,
        camera_name: str = "side",
    ) -> None:
        utils.EzPickle.__init__(
            self,
            target_speed=target_speed,
            theta_des=theta_des,
            damping_c=damping_c,
            damping=damping,
            theta_td_range=theta_td_range,
            r_vp_range=r_vp_range,
            theta_vp_range=theta_vp_range,
            pid_gains=pid_gains,
            speed_reward_weight=speed_reward_weight,
            lean_reward_weight=lean_reward_weight,
            energy_cost_weight=energy_cost_weight,
            healthy_reward=healthy_reward,
            healthy_hip_height=healthy_hip_height,
            healthy_angle_range=healthy_angle_range,
            reset_noise_scale=reset_noise_scale,
            exclude_current_positions_from_observation=exclude_current_positions_from_observation,
            terrain=terrain,
            record_series=record_series,
            sim_config=sim_config,
            render_mode=render_mode,
            width=width,
            height=height,
            camera_name=camera_name,
        )
        c = self._init_common(
            target_speed,
            theta_des,
            damping_c,
            damping,
            speed_reward_weight,
            lean_reward_weight,
            healthy_reward,
            healthy_hip_height,
            healthy_angle_range,
            reset_noise_scale,
            exclude_current_positions_from_observation,
            terrain,
        )
        self.ranges = (
            check_pair("theta_td_range", theta_td_range, math.radians(30.0), math.radians(90.0), "rad"),
            check_pair("r_vp_range", r_vp_range, -R_VP_LIMIT, R_VP_LIMIT, "m"),
            check_pair("theta_vp_range", theta_vp_range, -math.pi / 2, math.pi / 2, "rad"),
            (0.0, 1.0),
        )
        if pid_gains is not None and not isinstance(pid_gains, PIDGains):
            raise ValueError(f"pid_gains = {pid_gains!r} must be a tslip_mj.PIDGains or None")
        self.pid_gains = pid_gains if pid_gains is not None else PID_LADDER[0]
        self._w_energy = check_range("energy_cost_weight", energy_cost_weight, 0.0, 1e6)

        if record_series is None:
            record_series = self._w_energy > 0.0
        self.record_series = check_bool("record_series", record_series)
        if self._w_energy > 0.0 and not self.record_series:
            raise ValueError("record_series = False: energy_cost_weight > 0 needs the recorded step (hip work)")
        self.last_step: StepResult | None = None

        self.sim = make_simulation(c, damping, sim_config)
        self._init_render(render_mode, width, height, camera_name)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32)
        n_obs = len(OBSERVATION_NAMES) + (0 if self._exclude_x else 1)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(n_obs,), dtype=np.float64)
        self._pid_state = PIDState()
        self._obs = np.zeros(n_obs)
        self._energy_scale = self.sim.params.m * self.sim.params.g * self.sim.params.l0  # J

    # --- actions and observations by name ------------------------------------------------------------------
    def decode_action(self, action: np.ndarray) -> tuple[float, float, float, float]:
        """(theta_td rad, r_vp m, theta_vp rad, pid weight) of an action (checked, clipped to [-1, 1])."""
        a = self._checked_action(action)
        return tuple(_decode(float(v), lo, hi) for v, (lo, hi) in zip(a, self.ranges, strict=True))

    def encode_action(self, theta_td: float, r_vp: float, theta_vp: float, pid_weight: float) -> np.ndarray:
        """The float64 action that `decode_action` maps back onto these physical values (exactly, where a float64
        action with that image exists: the inverse map is refined by a few ulps), clipped to [-1, 1]."""
        out = np.zeros(4)
        for i, (v, (lo, hi)) in enumerate(zip((theta_td, r_vp, theta_vp, pid_weight), self.ranges, strict=True)):
            if hi == lo:
                continue
            a = min(max((v - 0.5 * (lo + hi)) / (0.5 * (hi - lo)), -1.0), 1.0)
            for _ in range(16):
                err = _decode(a, lo, hi) - v
                if err == 0.0 or abs(a) == 1.0:
                    break
                a = float(np.nextafter(a, -np.inf if err > 0.0 else np.inf))
            out[i] = a
        return out

    def named_observation(self, obs: np.ndarray) -> dict[str, float]:
        names = OBSERVATION_NAMES if self._exclude_x else ("x", *OBSERVATION_NAMES)
        return {n: float(v) for n, v in zip(names, obs, strict=True)}

    def _make_obs(self, y, x_dot, theta, theta_dot, mean_theta, theta_td, r_vp, theta_vp, x) -> np.ndarray:
        vals = [y, x_dot, theta, theta_dot, mean_theta, theta_td, r_vp, theta_vp, self.target_speed]
        if not self._exclude_x:
            vals.insert(0, x)
        return np.nan_to_num(np.array(vals, dtype=np.float64), nan=0.0, posinf=1e6, neginf=-1e6)

    def _reward_terms(self, res: StepResult, healthy: bool, recorded: bool, hip_work_pos: float):
        """The reward terms (`REWARD_TERMS`) of a step (`tslip_mj.envs.decisions.step_reward_terms`)."""
        ok = res.ok
        return step_reward_terms(
            ok,
            healthy,
            recorded,
            res.end.x_dot if ok else 0.0,
            res.mean_theta,
            hip_work_pos,
            *self._reward_constants,
        )

    @property
    def _reward_constants(self) -> tuple[float, ...]:
        """The env's constants of `step_reward_terms`, in its order after the step's values."""
        return (
            self.target_speed,
            self.theta_des,
            SPEED_SCALE,
            LEAN_SCALE,
            self._w_speed,
            self._w_lean,
            self._w_energy,
            self._healthy_reward,
            self._energy_scale,
        )

    # --- health -------------------------------------------------------------------------------------------
    @property
    def is_healthy(self) -> bool:
        """The last step reached its apex (or none was taken since `reset`) with the hip at or above
        ``healthy_hip_height`` and the pitch in ``healthy_angle_range``."""
        if self.last_step is not None and not self.last_step.ok:
            return False
        return not self._unhealthy_apex_reason(self.sim.apex_state())

    def _unhealthy_apex_reason(self, apex: ApexState) -> str:
        """Why an apex is unhealthy ('' if it is not): the hip too low or the pitch out of range."""
        hip_y = self.sim.tmodel.hip_position(apex.x, apex.y, apex.theta)[1]
        lo, hi = self._healthy_angle_range
        if hip_y < self._healthy_hip_height:
            return f"apex hip height {hip_y:.3f} m below healthy_hip_height {self._healthy_hip_height:g} m"
        if not lo <= apex.theta <= hi:
            return f"apex pitch {apex.theta:.3f} rad outside healthy_angle_range ({lo:g}, {hi:g}) rad"
        return ""

    # --- Gymnasium API ------------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        terrain = self._episode_terrain(options)
        apex, theta_td = start_apex(
            self.target_speed, self.theta_des, self._reset_noise_scale, self.np_random, self.sim.params
        )
        self.sim.reset(apex, theta_td)
        self.sim.set_terrain(terrain)
        self._pid_state.reset()
        self.last_step = None
        a = self.sim.apex_state()
        self._obs = self._make_obs(a.y, a.x_dot, a.theta, a.theta_dot, a.theta, theta_td, 0.0, 0.0, a.x)
        self._ended = False
        return self._obs.copy(), {"x_position": a.x, "x_velocity": a.x_dot}

    def step(self, action):
        self._check_running()
        theta_td, r_vp, theta_vp, w_pid = self.decode_action(action)
        g = self.pid_gains
        pid = PIDGains(g.kp * w_pid, g.kd * w_pid, g.ki * w_pid) if w_pid > 0.0 else None
        if pid is None:
            self._pid_state.reset()  # as the paper's controller does when it switches the PID off
        sim = self.sim
        t0 = sim.time
        res = sim.run_step(
            theta_td,
            VPLaw(VirtualPoint(r_vp, theta_vp), pid, self.theta_des),
            record=self.record_series,
            pid_integral=self._pid_state.integral if pid is not None else None,
        )
        if pid is not None:
            self._pid_state.integral = res.pid_integral
        self.last_step = res
        failure = res.reason if not res.ok else ""
        if res.ok:
            e = res.end
            failure = self._unhealthy_apex_reason(e)
            self._obs = self._make_obs(
                e.y, e.x_dot, e.theta, e.theta_dot, res.mean_theta, theta_td, r_vp, theta_vp, e.x
            )
        else:
            x, y, th, vx, _, om = sim.tmodel.trunk_state(sim.data)
            self._obs = self._make_obs(y, vx, th, om, res.mean_theta, theta_td, r_vp, theta_vp, x)

        info: dict[str, object] = {}
        hip_work_pos = 0.0
        recorded = res.ok and res.series is not None
        if recorded:
            m = step_metrics(res, sim.params, sim.config, keys=INFO_METRICS)
            info.update({k: float(m[k]) for k in INFO_METRICS})
            hip_work_pos = float(m["hip_work_pos"])
        terms = dict(zip(REWARD_TERMS, self._reward_terms(res, not failure, recorded, hip_work_pos), strict=True))
        reward = terms["reward_speed"] + terms["reward_lean"] + terms["reward_energy"] + terms["reward_survive"]
        x_now = sim.tmodel.trunk_state(sim.data)
        info.update(
            {
                **terms,
                "x_position": x_now[0],
                "x_velocity": x_now[3],
                "status": res.status.value,
                "failure": failure,
                "step_time": sim.time - t0,
                "mean_theta": res.mean_theta if math.isfinite(res.mean_theta) else 0.0,
                "theta_td": theta_td,
                "r_vp": r_vp,
                "theta_vp": theta_vp,
                "pid_weight": w_pid,
            }
        )
        self._ended = bool(failure)
        return self._obs.copy(), reward, self.terminated, False, info
