"""Per-control-step environment: the policy gives the hip torque; the leg is the study's passive spring-damper."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from gymnasium import spaces, utils

from ..controllers.limits import DEFAULT_THETA_DES
from ..controllers.raibert import RaibertGains, RaibertState
from ..controllers.validation import check_bool, check_int, check_pair, check_range
from ..core import callbacks
from ..core.hybrid import STEP_EPS
from ..core.params import SimConfig
from ..core.terrain import Terrain
from .base import TSLIPEnvBase, make_simulation, start_apex
from .decisions import hip_reward_terms

CONTROL_PERIOD = 2e-3  # s: the default control period (500 Hz)
SPEED_SCALE = 1.0  # m/s, width of the speed-tracking kernel
LEAN_SCALE = math.radians(10.0)  # rad, width of the lean-tracking kernel
REWARD_TERMS = ("reward_speed", "reward_lean", "reward_ctrl", "reward_survive")
NO_APEX = "no apex after take-off (vertical speed <= 0)"  # info["failure"] of these episode ends
FOOT_BELOW_AT_APEX = "foot below ground at apex: apex too low for this touch-down angle"


@dataclass
class _ControlStep:
    """The bookkeeping of one control step while its physics runs."""

    action0: float  # the hip-torque action entry, in [-1, 1]
    tau: float  # N m
    period: float  # s
    eps: float  # s: a time left below this is no time
    elapsed: float = 0.0
    hip_work: float = 0.0
    events: list[str] = field(default_factory=list)
    failure: str = ""
    in_stance: bool = False
    q_hip: float = 0.0

    @property
    def time_left(self) -> float:
        return self.period - self.elapsed

    @property
    def done(self) -> bool:
        return bool(self.failure) or self.period - self.elapsed <= self.eps


class TSLIPHipEnv(TSLIPEnvBase, utils.EzPickle):
    """TSLIP running with the hip torque as the action, at 500 Hz by default, on the study's model.

    ## Description
    A rigid trunk (Table I: 80 kg, 5 kg m^2) on a massless spring leg (18 kN/m, l0 = 1 m) with the study's
    bilinear (or linear) leg damper, simulated by `tslip_mj.core.sim.Simulation` with located touch-down, take-off
    and apex events. The policy sets the hip torque between trunk and leg (`tslip_mj.core.laws.StanceLaws`'s
    external torque: it replaces the study's VP + PID torque, and runs in the native stance law like every other
    simulation); it acts only in stance (in flight the massless leg carries no torque). The touch-down angle is
    chosen at every apex by the paper's extended Raibert law, or, with ``touchdown_action=True``, by a second
    action component read at the apex.

    A control step holds the action for ``frame_skip`` physics steps of ``sim_config.timestep``:
    ``dt = frame_skip * sim_config.timestep`` (1 * 2 ms = 2 ms by default; the default frame_skip keeps 2 ms for
    any timestep; in flight, which is ballistic, the physics steps are ``sim_config.flight_dt`` long, at most the
    rest of the period), and ``metadata["render_fps"] == round(1 / dt)``. Every control step lasts exactly ``dt``: a
    physics step in which an event occurs ends at the located event, the decisions due there are taken (a new
    touch-down angle at the apex), and the rest of the step follows. The physics steps of a control period run in
    compiled code (`Simulation.advance_for`), Python only at the events.

    ## Action Space
    ``Box(-1, 1, (1,), float32)``, or ``(2,)`` with ``touchdown_action=True``.

    | Num | Action | Min | Max | Unit |
    |-----|--------|-----|-----|------|
    | 0 | hip torque (trunk on leg, CCW), scaled by ``max_hip_torque`` | -1 | 1 | N m / max_hip_torque |
    | 1 | touch-down angle, mapped linearly onto ``theta_td_range`` (read at the next apex) | -1 | 1 | 1 |

    ## Observation Space
    ``Box(-inf, inf, (11,), float64)``; with ``exclude_current_positions_from_observation=False`` the CoM
    x position (m) is prepended (12 entries). Non-finite entries are replaced by 0 (NaN) or +-1e6.

    | Num | Observation | Unit |
    |-----|-------------|------|
    | 0 | CoM height y | m |
    | 1 | trunk pitch theta (CCW, backward positive) | rad |
    | 2 | CoM forward velocity | m/s |
    | 3 | CoM vertical velocity | m/s |
    | 4 | trunk pitch rate | rad/s |
    | 5 | leg length l (hip to foot) | m |
    | 6 | leg length rate | m/s |
    | 7 | leg angle from the downward vertical (positive: foot ahead) | rad |
    | 8 | leg angular rate | rad/s |
    | 9 | phase: 1 in stance, 0 in flight | 1 |
    | 10 | target speed | m/s |

    ## Rewards
    reward = reward_speed + reward_lean + reward_ctrl + reward_survive, all in ``info``, with the state at the
    end of the control step:
    - ``reward_speed`` = speed_reward_weight * exp(-((xdot - target_speed) / 1 m/s)^2)
    - ``reward_lean`` = lean_reward_weight * exp(-((theta - theta_des) / 10 deg)^2)
    - ``reward_ctrl`` = -ctrl_cost_weight * (action[0])^2
    - ``reward_survive`` = healthy_reward unless the step terminates the episode (0 then); with
      ``terminate_when_unhealthy=False`` it is paid in unhealthy states too (Hopper-v5 pays it only while healthy)

    ## Starting State
    The paper's controller's documented start (`tslip_mj.analysis.control_design.start_state`: speed
    target_speed, pitch theta_des, pitch rate 0, the paper's Table I touch-down angle, apex 1 cm above the
    touch-down height) plus uniform noise of half-width ``reset_noise_scale`` on height (m), speed (m/s), pitch
    (rad) and pitch rate (rad/s). The Raibert law takes its first decision at this apex, as
    `tslip_mj.run_controller` does; with ``touchdown_action=True`` the first touch-down angle is the start's and
    action[1] is first read at the next apex. The ground is level unless ``terrain`` (or the reset option
    ``options={"terrain": ...}``) gives level steps (`tslip_mj.core.terrain.Terrain`, or a callable of the env's
    ``np_random`` returning one, e.g. ``Terrain.random_steps``: a new ground per episode, fixed by the seed).

    ## Episode End
    ### Termination
    `is_healthy` is False when the state diverged (non-finite, MuJoCo's bad-acceleration warning, absurd
    velocities), the hip is below ``healthy_hip_height`` or the pitch is outside ``healthy_angle_range``. The
    episode terminates (`terminated`, checked after every physics step) when the state diverged, when it is
    unhealthy and ``terminate_when_unhealthy`` is True, and always when the hybrid model cannot continue: no apex
    after take-off, or the foot below the ground at an apex. ``info["failure"]`` says why; `step` refuses until
    `reset`.

    ### Truncation
    Only by the registration's ``max_episode_steps`` (2500 control steps = 5 s at the default ``dt``).

    ## Arguments
    Keyword arguments of the constructor, also accepted by `gymnasium.make` (``import tslip_mj.envs`` registers
    the ids; ``import tslip_mj`` alone does not import Gymnasium)::

        import gymnasium as gym
        import tslip_mj.envs

        env = gym.make("tslip_mj/TSLIPHip-v0", target_speed=4.0, damping_c=1000.0)

    Each is checked at construction: a bad value raises a ValueError that names the argument.

    | Parameter | Type | Default | Unit | Meaning (allowed values) |
    |---|---|---|---|---|
    | `target_speed` | float | `5.0` | m/s | speed the reward and the Raibert law track; start speed; (0, 20] |
    | `theta_des` | float | `radians(-10)` | rad | desired trunk pitch (< 0: forward lean); start pitch; [-pi/3, pi/3] |
    | `damping_c` | float or None | `None` | N s/m^2 | leg damping c (N s/m if linear); [0, 1e7]; None: tuned (*) |
    | `damping` | str | `"bilinear"` | | damper law: `"bilinear"` (Eq. 5, c*ldot*(l0 - l)) or `"linear"` (c*ldot) |
    | `max_hip_torque` | float | `300.0` | N m | hip torque at action[0] = 1; (0, 5000] and <= `sim_config.tau_max` |
    | `touchdown_action` | bool | `False` | | add action[1], the touch-down angle, in place of the Raibert law |
    | `theta_td_range` | (float, float) | `(radians(55), radians(80))` | rad | range of action[1]; in [pi/6, pi/2] |
    | `raibert_gains` | RaibertGains or None | `None` | | touch-down law's gains; None: the paper's |
    | `frame_skip` | int or None | `None` | | physics steps per control step (sets `dt`); [1, 1000]; None: 2 ms worth |
    | `speed_reward_weight` | float | `1.0` | 1 | weight of reward_speed; [0, 1e6] |
    | `lean_reward_weight` | float | `1.0` | 1 | weight of reward_lean; [0, 1e6] |
    | `ctrl_cost_weight` | float | `0.1` | 1 | weight of reward_ctrl; [0, 1e6] |
    | `healthy_reward` | float | `1.0` | 1 | reward_survive per control step; [-1e6, 1e6] |
    | `terminate_when_unhealthy` | bool | `True` | | terminate when not `is_healthy` (see Episode End) |
    | `healthy_hip_height` | float | `0.5` | m | lowest healthy hip height above the ground; [0, 1] |
    | `healthy_angle_range` | (float, float) | `(-1.0, 1.0)` | rad | healthy trunk pitch; within [-pi, pi] |
    | `reset_noise_scale` | float | `0.005` | m, m/s, rad, rad/s | half-width of the start noise; [0, 0.5] |
    | `exclude_current_positions_from_observation` | bool | `True` | | leave the CoM x out of the observation |
    | `terrain` | Terrain, callable or None | `None` | m | ground steps (see Starting State); None: level |
    | `sim_config` | SimConfig or None | `None` | | numerics (timestep, native law, tau_max); None: `SimConfig()` |
    | `render_mode` | str or None | `None` | | `"rgb_array"` or None |
    | `width` | int | `480` | px | frame width; [16, 1280] |
    | `height` | int | `360` | px | frame height; [16, 720] |
    | `camera_name` | str | `"side"` | | a camera of the model (`"side"` follows the CoM) |

    (*) ``damping_c=None`` takes the study's tuned coefficient for ``target_speed`` and ``damping``
    (`tslip_mj.analysis.damping.default_damping`, from `tslip_mj/data/damping_default.csv`, written by
    ``tslip tune``; tabulated for 3 to 10 m/s). `RaibertGains` and `SimConfig` are `tslip_mj.RaibertGains` and
    `tslip_mj.SimConfig`. ``theta_td_range`` is used only with ``touchdown_action=True``, ``raibert_gains``
    only without. The env pickles by these arguments (`gymnasium.utils.EzPickle`): an unpickled env is a new
    one, to be reset; the simulation state is not pickled.

    ## Version History
    * v0: first version: the hip torque (optionally also the touch-down angle) per 2 ms control step on the
      study's MJCF model, leg damper, foot pin and located events; the paper's extended Raibert law for the
      touch-down angle; reward terms in ``info``; time limit of 2500 control steps in the registration.
      In tslip-mj 0.2: the start is the designed controller's documented start and the reset noise 0.005 (was
      the study's initial guess, height 1.06 m, and 0.01); the ``terrain`` argument and reset option.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 500}

    def __init__(
        self,
        target_speed: float = 5.0,
        theta_des: float = DEFAULT_THETA_DES,
        damping_c: float | None = None,
        damping: str = "bilinear",
        max_hip_torque: float = 300.0,
        touchdown_action: bool = False,
        theta_td_range: tuple[float, float] = (math.radians(55.0), math.radians(80.0)),
        raibert_gains: RaibertGains | None = None,
        frame_skip: int | None = None,
        speed_reward_weight: float = 1.0,
        lean_reward_weight: float = 1.0,
        ctrl_cost_weight: float = 0.1,
        healthy_reward: float = 1.0,
        terminate_when_unhealthy: bool = True,
        healthy_hip_height: float = 0.5,
        healthy_angle_range: tuple[float, float] = (-1.0, 1.0),
        reset_noise_scale: float = 0.005,
        exclude_current_positions_from_observation: bool = True,
        terrain: Terrain | Callable[[np.random.Generator], Terrain] | None = None,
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
            max_hip_torque=max_hip_torque,
            touchdown_action=touchdown_action,
            theta_td_range=theta_td_range,
            raibert_gains=raibert_gains,
            frame_skip=frame_skip,
            speed_reward_weight=speed_reward_weight,
            lean_reward_weight=lean_reward_weight,
            ctrl_cost_weight=ctrl_cost_weight,
            healthy_reward=healthy_reward,
            terminate_when_unhealthy=terminate_when_unhealthy,
            healthy_hip_height=healthy_hip_height,
            healthy_angle_range=healthy_angle_range,
            reset_noise_scale=reset_noise_scale,
            exclude_current_positions_from_observation=exclude_current_positions_from_observation,
            terrain=terrain,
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
        self.max_hip_torque = check_range("max_hip_torque", max_hip_torque, 0.0, 5000.0, "N m", low_open=True)
        self._touchdown_action = check_bool("touchdown_action", touchdown_action)
        self._td_range = check_pair("theta_td_range", theta_td_range, math.radians(30.0), math.radians(90.0), "rad")
        if raibert_gains is not None and not isinstance(raibert_gains, RaibertGains):
            raise ValueError(f"raibert_gains = {raibert_gains!r} must be a tslip_mj.RaibertGains or None")
        self._raibert_gains = raibert_gains if raibert_gains is not None else RaibertGains()
        self._w_ctrl = check_range("ctrl_cost_weight", ctrl_cost_weight, 0.0, 1e6)
        self._terminate_when_unhealthy = check_bool("terminate_when_unhealthy", terminate_when_unhealthy)

        self.sim = make_simulation(c, damping, sim_config)
        if frame_skip is None:  # the control period of 2 ms, whatever the physics timestep
            frame_skip = max(1, round(CONTROL_PERIOD / self.sim.config.timestep))
        self.frame_skip = check_int("frame_skip", frame_skip, 1, 1000)
        if self.max_hip_torque > self.sim.config.tau_max:
            raise ValueError(
                f"max_hip_torque = {max_hip_torque!r} N m exceeds the model's saturation "
                f"sim_config.tau_max = {self.sim.config.tau_max:g} N m"
            )
        self._laws = self.sim.laws  # registered by the simulation (native unless sim_config.native is False)
        self._laws.set_external(0.0)  # the policy's torque replaces the VP + PID torque
        self._qhip = self.sim.tmodel.ids.legs[0].qhip
        self.metadata = {**type(self).metadata, "render_fps": int(round(1.0 / self.dt))}
        self._init_render(render_mode, width, height, camera_name)

        n_act = 2 if self._touchdown_action else 1
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n_act,), dtype=np.float32)
        n_obs = 11 + (0 if self._exclude_x else 1)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(n_obs,), dtype=np.float64)
        self._td_command = 0.5 * (self._td_range[0] + self._td_range[1])
        self._raibert = RaibertState(self._td_command)  # replaced at every reset
        self.theta_td = self._td_command

    # --- state --------------------------------------------------------------------------------------------
    @property
    def dt(self) -> float:
        """Control period (s): ``frame_skip`` physics steps of ``sim_config.timestep``; every step lasts it."""
        return self.frame_skip * self.sim.config.timestep

    @property
    def step_eps(self) -> float:
        """s: a control step ends when less than this is left of its period (the rounding of the sums)."""
        return STEP_EPS * self.sim.config.timestep

    @property
    def is_healthy(self) -> bool:
        """The state has not diverged, the hip is at or above ``healthy_hip_height`` and the pitch is in
        ``healthy_angle_range`` (whether or not ``terminate_when_unhealthy``)."""
        return not self.sim.diverged() and not self._out_of_range_reason()

    def _get_obs(self) -> np.ndarray:
        tm, d = self.sim.tmodel, self.sim.data
        x, y, th, vx, vy, om = tm.trunk_state(d)
        l, ldot, psi, psid = tm.leg_state(d)
        stance = 1.0 if self.sim.in_stance(0) else 0.0
        obs = [y, th, vx, vy, om, l, ldot, psi, psid, stance, self.target_speed]
        if not self._exclude_x:
            obs.insert(0, x)
        out = np.array(obs, dtype=np.float64)
        if not all(map(math.isfinite, obs)):  # a diverged state (the episode terminates): a finite observation still
            out = np.nan_to_num(out, nan=0.0, posinf=1e6, neginf=-1e6)
        return out

    def _unhealthy_reason(self) -> str:
        """Why the current state ends the episode ('' if it does not): divergence, or (with
        ``terminate_when_unhealthy``) the hip or the pitch out of its healthy range."""
        diverged = self.sim.diverged()
        if diverged or not self._terminate_when_unhealthy:
            return diverged
        return self._out_of_range_reason()

    def _out_of_range_reason(self) -> str:
        """Why the hip height or the pitch is out of its healthy range ('' if neither is)."""
        tm = self.sim.tmodel
        x, y, th, vx, vy, om = tm.trunk_state(self.sim.data)
        hip_y = tm.hip_position(x, y, th)[1]
        if hip_y < self._healthy_hip_height:
            return f"hip dropped to {hip_y:.3f} m (healthy_hip_height {self._healthy_hip_height:g} m)"
        lo, hi = self._healthy_angle_range
        if not lo <= th <= hi:
            return f"trunk pitch {th:.3f} rad outside healthy_angle_range ({lo:g}, {hi:g}) rad"
        return ""

    def _decode_td(self, a: float) -> float:
        lo, hi = self._td_range
        return min(max(0.5 * (lo + hi) + 0.5 * (hi - lo) * a, lo), hi)

    # --- Gymnasium API ------------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        terrain = self._episode_terrain(options)
        apex, theta_td = start_apex(
            self.target_speed, self.theta_des, self._reset_noise_scale, self.np_random, self.sim.params
        )
        self._raibert = RaibertState(theta_td)
        if not self._touchdown_action:
            theta_td = self._raibert.update(apex, self.target_speed, self._raibert_gains)
        self.theta_td = theta_td
        self._td_command = theta_td
        self.sim.reset(apex, theta_td)
        self._laws.set_external(0.0)
        self.sim.set_terrain(terrain)
        info = {"x_position": apex.x, "x_velocity": apex.x_dot, "theta_td": theta_td, "time": 0.0}
        self._ended = False
        return self._get_obs(), info

    def step(self, action):
        ctx = self.begin_step(action)
        sim = self.sim
        while not ctx.done:  # the whole control period, however many events fall into it
            h, event = sim.advance_for(ctx.time_left)  # stops after an event: the decisions are made here
            self.after_piece(ctx, h, event)
        return self.finish_step(ctx)

    # --- a control step in three parts (the vector env runs the middle one for many envs at once) ---------------
    def begin_step(self, action) -> _ControlStep:
        """Check the action and set the hip torque: the start of a control step."""
        self._check_running()
        a = self._checked_action(action)
        callbacks.ensure_installed()  # another simulation may have changed MuJoCo's global callbacks
        tau = float(a[0]) * self.max_hip_torque  # within +-tau_max (checked at construction): not saturated
        self._laws.set_external(tau)
        if self._touchdown_action:
            self._td_command = self._decode_td(float(a[1]))
        ctx = _ControlStep(float(a[0]), tau, self.dt, self.step_eps)
        self._start_piece(ctx)
        return ctx

    def _start_piece(self, ctx: _ControlStep) -> None:
        ctx.in_stance = self.sim.in_stance(0)
        ctx.q_hip = float(self.sim.data.qpos[self._qhip])

    def after_piece(self, ctx: _ControlStep, h: float, event: str | None) -> None:
        """Book a piece of physics (up to an event or the end of the period) and take the decision of its event."""
        sim = self.sim
        ctx.elapsed += h
        if ctx.in_stance:  # constant torque over a stance piece: W = tau * change of the hip joint angle
            ctx.hip_work += ctx.tau * (float(sim.data.qpos[self._qhip]) - ctx.q_hip)
        failure = ""
        if event is not None:
            ctx.events.append(event)
        if event == "apex":
            failure = self._next_touchdown()
        elif event == "no_apex":
            failure = NO_APEX
        elif event == "fail":
            failure = sim.failure[1]
        ctx.failure = failure or self._unhealthy_reason()
        if not ctx.done:
            self._start_piece(ctx)

    def finish_step(self, ctx: _ControlStep):
        """Observation, reward (terms in info), termination: the end of a control step."""
        sim = self.sim
        failure = ctx.failure
        obs = self._get_obs()
        x, _, th, vx, _, _ = sim.tmodel.trunk_state(sim.data)
        values = hip_reward_terms(bool(failure), vx, th, ctx.action0, *self._reward_constants)
        terms = dict(zip(REWARD_TERMS, values, strict=True))
        reward = terms["reward_speed"] + terms["reward_lean"] + terms["reward_ctrl"] + terms["reward_survive"]
        info = {
            **terms,
            "x_position": x,
            "x_velocity": vx,
            "time": sim.time,
            "phase": sim.phase_name,
            "events": ctx.events,
            "hip_torque": ctx.tau,
            "hip_work": ctx.hip_work,
            "theta_td": self.theta_td,
            "failure": failure,
        }
        self._ended = bool(failure)
        return obs, reward, self.terminated, False, info

    @property
    def _reward_constants(self) -> tuple[float, ...]:
        """The env's constants of `hip_reward_terms`, in its order after the step's values."""
        return (
            self.target_speed,
            self.theta_des,
            SPEED_SCALE,
            LEAN_SCALE,
            self._w_speed,
            self._w_lean,
            self._w_ctrl,
            self._healthy_reward,
        )

    def _next_touchdown(self) -> str:
        """At an apex: choose the touch-down angle (Raibert law or the commanded one) and check the foot clears."""
        sim = self.sim
        if self._touchdown_action:
            theta_td = self._td_command
        else:
            theta_td = self._raibert.update(sim.apex_state(), self.target_speed, self._raibert_gains)
        self.theta_td = theta_td
        try:
            sim.set_touchdown_angle(theta_td)
        except ValueError:
            return FOOT_BELOW_AT_APEX
        return ""
