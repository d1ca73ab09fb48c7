"""Per-control-step environment on the biped: the policy gives both hip torques; the legs walk or run."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from gymnasium import spaces, utils

from ..analysis.control_design import start_state as documented_start
from ..analysis.gait import WALK_TOUCHDOWN_DEG, initial_guess
from ..analysis.section import GAITS, Section
from ..controllers.limits import DEFAULT_THETA_DES
from ..controllers.raibert import THETA_TD_MAX, THETA_TD_MIN, RaibertGains, RaibertState
from ..controllers.state import ApexState
from ..controllers.validation import check_bool, check_choice, check_int, check_range
from ..controllers.walking import WalkingLawParams, section_state, walking_command
from ..core import callbacks
from ..core.hybrid import STEP_EPS
from ..core.layout import BIPED
from ..core.model import TrunkState
from ..core.params import SimConfig
from ..core.terrain import Terrain
from .base import TSLIPEnvBase, make_simulation
from .hip import CONTROL_PERIOD, LEAN_SCALE, SPEED_SCALE

WALK_SPEED = 1.1  # m/s: the default walking target, the speed of the walking orbits in tests/test_biped.py
RUN_SPEED = 5.0  # m/s: the default running target, as in TSLIPHip-v0
MIN_WALK_COMPRESSION = 1e-3  # m: a walking start's stance leg is at least this much shorter than l0 (it pushes)

_SUFFIXES = tuple(leg.label for leg in BIPED.legs)  # ("right", "left"): legs 0 and 1
OBSERVATION_NAMES = (
    ("y", "theta", "x_dot", "y_dot", "theta_dot")
    + tuple(f"{q}_{s}" for s in _SUFFIXES for q in ("l", "l_dot", "psi", "psi_dot"))
    + tuple(f"contact_{s}" for s in _SUFFIXES)
    + ("target_speed",)
)


@dataclass
class _ControlStep:
    """The bookkeeping of one control step while its physics runs (one entry per leg where there are two)."""

    actions: tuple[float, ...]  # the action, in [-1, 1]
    taus: tuple[float, ...]  # N m
    period: float  # s
    eps: float  # s: a time left below this is no time
    elapsed: float = 0.0
    hip_work: list[float] = field(default_factory=list)  # J, per leg
    events: list[str] = field(default_factory=list)
    failure: str = ""
    stance: tuple[bool, ...] = ()
    q_hip: tuple[float, ...] = ()

    @property
    def time_left(self) -> float:
        return self.period - self.elapsed

    @property
    def done(self) -> bool:
        return bool(self.failure) or self.period - self.elapsed <= self.eps


class TSLIPBipedEnv(TSLIPEnvBase, utils.EzPickle):
    """The bipedal TSLIP walking or running with both hip torques as the action, at 500 Hz by default.

    ## Description
    The study's rigid trunk (Table I: 80 kg, 5 kg m^2) on two massless spring legs (18 kN/m, l0 = 1 m each; legs
    0 "right" and 1 "left"), simulated by `tslip_mj.core.sim.Simulation(model="biped")` with located touch-down,
    take-off and section events per leg. ``gait="walk"`` walks with double support (undamped legs by default,
    the package's walking gait); ``gait="run"`` runs on alternating legs with a flight phase (the study's tuned
    leg damping by default). The policy sets the hip torque between the trunk and each leg (the leg's external
    torque law, `tslip_mj.core.laws.StanceLaws.set_external`, run by the native stance law); a leg's torque acts
    only while that leg is in stance (a massless leg in the air carries none): a leg that lands during a control
    step gets its torque from its touch-down on. The touch-down angle of the next leg to land is set at every
    section (`info["events"]` "apex": in running the flight's apex, in walking the single stance leg vertical):
    walking, the fixed angle of attack ``touchdown_angle`` or the walking law ``walking_law``; running, the paper's
    extended Raibert law (as in `TSLIPHip-v0`). Designed controllers for it: `tslip_mj.envs.policies.BipedVPPolicy`
    (the VP law on each stance leg), which walks and runs the periodic orbits of `tslip_mj.solve_orbit` from their
    section states, and `BipedWalkingLawPolicy` (with ``walking_law``: the walking law's VP angle at each section),
    which keeps walking where the fixed VP falls off its orbit.

    A control step holds the action for ``frame_skip`` physics steps of ``sim_config.timestep``:
    ``dt = frame_skip * sim_config.timestep`` (2 ms by default, for any timestep), and
    ``metadata["render_fps"] == round(1 / dt)``. Every control step lasts exactly ``dt``: a physics step in which
    an event occurs ends at the located event, the decision due there is taken (the next touch-down angle at a
    section) and the rest of the step follows.

    ## Action Space
    ``Box(-1, 1, (2,), float32)``.

    | Num | Action | Min | Max | Unit |
    |-----|--------|-----|-----|------|
    | 0 | hip torque of the right leg (leg 0; trunk on leg, CCW) / ``max_hip_torque`` | -1 | 1 | 1 |
    | 1 | hip torque of the left leg (leg 1; trunk on leg, CCW) / ``max_hip_torque`` | -1 | 1 | 1 |

    ## Observation Space
    ``Box(-inf, inf, (16,), float64)``; with ``exclude_current_positions_from_observation=False`` the CoM x
    position (m) is prepended (17 entries). Names in `OBSERVATION_NAMES` (`named_observation`). Non-finite entries
    are replaced by 0 (NaN) or +-1e6. A leg in the air is held at rest length at its angle (its rates are 0).

    | Num | Observation | Name | Unit |
    |-----|-------------|------|------|
    | 0 | CoM height y | `y` | m |
    | 1 | trunk pitch theta (CCW, backward positive) | `theta` | rad |
    | 2 | CoM forward velocity | `x_dot` | m/s |
    | 3 | CoM vertical velocity | `y_dot` | m/s |
    | 4 | trunk pitch rate | `theta_dot` | rad/s |
    | 5 | right leg length l (hip to foot) | `l_right` | m |
    | 6 | right leg length rate | `l_dot_right` | m/s |
    | 7 | right leg angle from the downward vertical (positive: foot ahead) | `psi_right` | rad |
    | 8 | right leg angular rate | `psi_dot_right` | rad/s |
    | 9 | left leg length | `l_left` | m |
    | 10 | left leg length rate | `l_dot_left` | m/s |
    | 11 | left leg angle from the downward vertical | `psi_left` | rad |
    | 12 | left leg angular rate | `psi_dot_left` | rad/s |
    | 13 | right leg on the ground: 1, else 0 | `contact_right` | 1 |
    | 14 | left leg on the ground: 1, else 0 | `contact_left` | 1 |
    | 15 | target speed | `target_speed` | m/s |

    ## Rewards
    reward = reward_speed + reward_lean + reward_ctrl + reward_survive, all in ``info``, with the state at the
    end of the control step:
    - ``reward_speed`` = speed_reward_weight * exp(-((xdot - target_speed) / 1 m/s)^2)
    - ``reward_lean`` = lean_reward_weight * exp(-((theta - theta_des) / 10 deg)^2)
    - ``reward_ctrl`` = -ctrl_cost_weight * (action[0]^2 + action[1]^2)
    - ``reward_survive`` = healthy_reward unless the step terminates the episode (0 then)

    ``info`` also holds ``x_position`` (m), ``x_velocity`` (m/s), ``time`` (s), ``phase`` (`Simulation.phase_name`),
    ``contacts`` (the legs on the ground), ``events`` (of the control step), ``hip_torques`` (N m, per leg),
    ``hip_work`` (J per leg over the control step), ``next_leg``, ``theta_td`` (rad, the last touch-down angle set)
    and ``failure``.

    ## Starting State
    At a section of the gait, plus uniform noise of half-width ``reset_noise_scale`` on height (m), speed (m/s),
    pitch (rad) and pitch rate (rad/s). Running: the trunk at an apex, the right leg armed to land first; the
    default state is the documented start of `TSLIPHip-v0` (`tslip_mj.analysis.control_design.start_state`), and
    the Raibert law takes its first decision there from ``touchdown_angle`` (None: that start's Table I angle).
    Walking: the right leg in stance with its foot right under the hip (the leg vertical), the left leg armed
    at ``touchdown_angle``; the default state is the generic walking start of `tslip_mj.initial_guess` (stance
    leg 2 % compressed, speed target_speed, pitch theta_des, pitch rate and vertical velocity 0), and a height
    that would leave the stance leg less than 1 mm short of l0 is lowered to that. ``start_state`` replaces the
    default state, e.g. with the section state of a periodic orbit (``solve_orbit(..., section=Section("biped",
    gait)).apex``); its ``y_dot`` is used as given. The ground is level unless ``terrain`` (or the reset option
    ``options={"terrain": ...}``) gives level steps, as in `TSLIPHip-v0`.

    ## Episode End
    ### Termination
    `is_healthy` is False when the state diverged (non-finite, MuJoCo's bad-acceleration warning, absurd
    velocities), the hip is less than ``healthy_hip_height`` above the ground under it, or the pitch is outside
    ``healthy_angle_range``; it is checked at every event and at the end of every control step. The episode
    terminates (`terminated`) when the state diverged, when it is unhealthy and ``terminate_when_unhealthy``
    is True, and always when the hybrid model cannot go on (an event "fail": a foot below the ground or at a
    step's face, a touch-down with the leg lengthening, the body in the air with no leg to land on; "no_apex"
    in running; the next foot below the ground at a section). ``info["failure"]`` says why; `step` refuses until
    `reset`.

    ### Truncation
    Only by the registration's ``max_episode_steps`` (2500 control steps = 5 s at the default ``dt``).

    ## Arguments
    Keyword arguments of the constructor, also accepted by `gymnasium.make` (``import tslip_mj.envs`` registers
    the ids)::

        import gymnasium as gym
        import tslip_mj.envs

        env = gym.make("tslip_mj/TSLIPBiped-v0", gait="run", target_speed=5.0)

    Each is checked at construction: a bad value raises a ValueError that names the argument.

    | Parameter | Type | Default | Unit | Meaning (allowed values) |
    |---|---|---|---|---|
    | `gait` | str | `"walk"` | | `"walk"` (double support, undamped) or `"run"` (flight phases, damped) |
    | `target_speed` | float or None | `None` | m/s | tracked and start speed; (0, 20]; None: 1.1 walking, 5 running |
    | `theta_des` | float or None | `None` | rad | desired, start pitch; [-pi/3, pi/3]; None: 0 walk, radians(-10) run |
    | `damping_c` | float or None | `None` | N s/m^2 | leg damping (N s/m if linear); [0, 1e7]; None: walk 0, run (*) |
    | `damping` | str | `"bilinear"` | | damper law: `"bilinear"` (Eq. 5, c*ldot*(l0 - l)) or `"linear"` (c*ldot) |
    | `max_hip_torque` | float | `300.0` | N m | hip torque at an action of 1; (0, 5000], <= `sim_config.tau_max` |
    | `touchdown_angle` | float or None | `None` | rad | touch-down angle (**); [pi/6, pi/2]; None: 69 deg walking |
    | `raibert_gains` | RaibertGains or None | `None` | | running: the touch-down law's gains; None: the paper's |
    | `walking_law` | WalkingLawParams or None | `None` | | walking: touch-down angles from this law (***) |
    | `start_state` | ApexState or None | `None` | SI | the section state at reset; None: the default (Starting State) |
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

    (*) Running with ``damping_c=None`` takes the study's tuned coefficient for ``target_speed`` and ``damping``
    (`tslip_mj.analysis.damping.default_damping`; tabulated for 3 to 10 m/s). (**) Walking: the angle of every
    touch-down (None: 69 deg, the angle of attack of spring-mass walking); running: the Raibert law's first angle
    (None: the documented start's, Table I). ``raibert_gains`` is used only in running. (***) Walking with a
    `tslip_mj.controllers.walking.WalkingLawParams` (e.g. from `tslip_mj.analysis.walking_design.design_walking_law`):
    every touch-down angle is the law's at the section before it (then ``touchdown_angle`` must be None), and
    ``section_vp_angle`` is the law's VP angle there, for a policy (`BipedWalkingLawPolicy`). `RaibertGains`,
    `ApexState` and `SimConfig` are `tslip_mj.RaibertGains`, `tslip_mj.ApexState` and `tslip_mj.SimConfig`. The
    env pickles by these arguments (`gymnasium.utils.EzPickle`).

    ## Version History
    * v0: first version: both hip torques per 2 ms control step on the biped's MJCF model, walking (undamped, a
      fixed angle of attack) or running (tuned damping, the extended Raibert law); reward terms in ``info``; time
      limit of 2500 control steps in the registration.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 500}

    def __init__(
        self,
        gait: str = "walk",
        target_speed: float | None = None,
        theta_des: float | None = None,
        damping_c: float | None = None,
        damping: str = "bilinear",
        max_hip_torque: float = 300.0,
        touchdown_angle: float | None = None,
        raibert_gains: RaibertGains | None = None,
        walking_law: WalkingLawParams | None = None,
        start_state: ApexState | None = None,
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
            gait=gait,
            target_speed=target_speed,
            theta_des=theta_des,
            damping_c=damping_c,
            damping=damping,
            max_hip_torque=max_hip_torque,
            touchdown_angle=touchdown_angle,
            raibert_gains=raibert_gains,
            walking_law=walking_law,
            start_state=start_state,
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
        self.gait = check_choice("gait", gait, GAITS)
        self.walking = self.gait == "walk"
        c = self._init_common(
            (WALK_SPEED if self.walking else RUN_SPEED) if target_speed is None else target_speed,
            (0.0 if self.walking else DEFAULT_THETA_DES) if theta_des is None else theta_des,
            0.0 if damping_c is None and self.walking else damping_c,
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
        if touchdown_angle is not None:
            touchdown_angle = check_range("touchdown_angle", touchdown_angle, THETA_TD_MIN, THETA_TD_MAX, "rad")
        elif self.walking and walking_law is None:
            touchdown_angle = math.radians(WALK_TOUCHDOWN_DEG)
        if walking_law is not None:
            if not isinstance(walking_law, WalkingLawParams):
                raise ValueError(f"walking_law = {walking_law!r} must be a controllers.walking.WalkingLawParams")
            if not self.walking or touchdown_angle is not None:
                raise ValueError(
                    "walking_law sets every touch-down angle of walking: "
                    "give it with gait 'walk' and no touchdown_angle"
                )
        self._walking_law = walking_law
        self.section_vp_angle = math.nan  # the walking law's VP angle at the last section (rad)
        self._touchdown_angle = touchdown_angle  # None: running from the documented start's angle
        if raibert_gains is not None and not isinstance(raibert_gains, RaibertGains):
            raise ValueError(f"raibert_gains = {raibert_gains!r} must be a tslip_mj.RaibertGains or None")
        self._raibert_gains = raibert_gains if raibert_gains is not None else RaibertGains()
        self._w_ctrl = check_range("ctrl_cost_weight", ctrl_cost_weight, 0.0, 1e6)
        self._terminate_when_unhealthy = check_bool("terminate_when_unhealthy", terminate_when_unhealthy)

        self.sim = make_simulation(c, damping, sim_config, BIPED.name, self.gait)
        self._start_state = self._check_start_state(start_state)
        if frame_skip is None:  # the control period of 2 ms, whatever the physics timestep
            frame_skip = max(1, round(CONTROL_PERIOD / self.sim.config.timestep))
        self.frame_skip = check_int("frame_skip", frame_skip, 1, 1000)
        if self.max_hip_torque > self.sim.config.tau_max:
            raise ValueError(
                f"max_hip_torque = {max_hip_torque!r} N m exceeds the model's saturation "
                f"sim_config.tau_max = {self.sim.config.tau_max:g} N m"
            )
        self._section = Section(BIPED.name, self.gait)
        self._laws = self.sim.laws
        self._n_legs = self.sim.n_legs
        self._qhip = tuple(leg.qhip for leg in self.sim.tmodel.ids.legs)
        for leg in range(self._n_legs):
            self._laws.set_external(0.0, leg)  # the policy's torques replace the VP + PID law
        self.metadata = {**type(self).metadata, "render_fps": int(round(1.0 / self.dt))}
        self._init_render(render_mode, width, height, camera_name)

        self.action_space = spaces.Box(-1.0, 1.0, shape=(self._n_legs,), dtype=np.float32)
        n_obs = len(OBSERVATION_NAMES) + (0 if self._exclude_x else 1)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(n_obs,), dtype=np.float64)
        self._raibert = RaibertState(math.nan)  # running: made at every reset
        self.theta_td = math.nan  # the touch-down angle of the next leg to land (rad), set at reset

    def _check_start_state(self, start: ApexState | None) -> ApexState | None:
        if start is None:
            return None
        if not isinstance(start, ApexState):
            raise ValueError(f"start_state = {start!r} must be a tslip_mj.ApexState or None")
        if not all(map(math.isfinite, start)):
            raise ValueError(f"start_state = {start!r} must be finite")
        if self.walking:
            p = self.sim.params
            leg = start.y - p.r_hc * math.cos(start.theta)
            if leg > p.l0 - MIN_WALK_COMPRESSION:
                raise ValueError(
                    f"start_state = {start!r} puts the walking stance leg at {leg:.4f} m: it must be at least "
                    f"{MIN_WALK_COMPRESSION * 1e3:g} mm shorter than l0 = {p.l0:g} m (a leg at or beyond its rest "
                    "length does not push)"
                )
        return start

    # --- state --------------------------------------------------------------------------------------------
    @property
    def dt(self) -> float:
        """Control period (s): ``frame_skip`` physics steps of ``sim_config.timestep``; every step lasts it."""
        return self.frame_skip * self.sim.config.timestep

    @property
    def is_healthy(self) -> bool:
        """The state has not diverged, the hip is at least ``healthy_hip_height`` above the ground and the pitch
        is in ``healthy_angle_range`` (whether or not ``terminate_when_unhealthy``)."""
        return not self.sim.diverged() and not self._out_of_range_reason()

    def named_observation(self, obs: np.ndarray) -> dict[str, float]:
        names = OBSERVATION_NAMES if self._exclude_x else ("x", *OBSERVATION_NAMES)
        return {n: float(v) for n, v in zip(names, obs, strict=True)}

    def _get_obs(self, trunk: TrunkState | None = None, contacts: tuple[int, ...] | None = None) -> np.ndarray:
        """The observation at the current state (`trunk` and `contacts`: the sim's, if the caller has them)."""
        sim = self.sim
        tm, d = sim.tmodel, sim.data
        x, y, th, vx, vy, om = tm.trunk_state(d) if trunk is None else trunk
        contacts = sim.contacts if contacts is None else contacts
        obs = [y, th, vx, vy, om]
        for leg in range(self._n_legs):
            obs.extend(tm.leg_state(d, leg))
        obs.extend(1.0 if leg in contacts else 0.0 for leg in range(self._n_legs))
        obs.append(self.target_speed)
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
        """Why the hip height above the ground or the pitch is out of its healthy range ('' if neither is)."""
        sim = self.sim
        x, y, th, *_ = sim.tmodel.trunk_state(sim.data)
        hip_x, hip_y = sim.tmodel.hip_position(x, y, th)
        above = hip_y - sim.ground_height(hip_x)
        if above < self._healthy_hip_height:
            return f"hip dropped to {above:.3f} m above the ground (healthy_hip_height {self._healthy_hip_height:g} m)"
        lo, hi = self._healthy_angle_range
        if not lo <= th <= hi:
            return f"trunk pitch {th:.3f} rad outside healthy_angle_range ({lo:g}, {hi:g}) rad"
        return ""

    # --- Gymnasium API ------------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        terrain = self._episode_terrain(options)
        sim = self.sim
        sim.set_terrain(terrain)
        apex, theta_td = self._start_apex()
        if self.walking:
            theta_td = self._walking_touchdown(apex)
            self._section.start(sim, apex, theta_td)  # right leg in stance under the hip, left leg armed
        else:
            self._raibert = RaibertState(theta_td)
            theta_td = self._raibert.update(apex, self.target_speed, self._raibert_gains)
            sim.reset(apex, theta_td)
        self.theta_td = theta_td
        for leg in range(self._n_legs):
            self._laws.set_external(0.0, leg)
        info = {"x_position": apex.x, "x_velocity": apex.x_dot, "theta_td": theta_td, "time": 0.0}
        self._ended = False
        return self._get_obs(), info

    def _start_apex(self) -> tuple[ApexState, float]:
        """The section state of this episode (with its noise) and the touch-down angle it starts from."""
        p, speed = self.sim.params, self.target_speed
        if self.walking:
            start = self._start_state or initial_guess(speed, self.theta_des, self._section)[0]
            theta_td = self._touchdown_angle if self._walking_law is None else self._walking_law.theta_td_ref
        else:
            documented, theta_td = documented_start(p, speed, self.theta_des)
            start = self._start_state or documented
            theta_td = theta_td if self._touchdown_angle is None else self._touchdown_angle
        noise = self._reset_noise_scale
        if noise > 0.0:
            dy, dv, dth, dom = self.np_random.uniform(-noise, noise, size=4)
            start = start._replace(
                y=start.y + dy, x_dot=start.x_dot + dv, theta=start.theta + dth, theta_dot=start.theta_dot + dom
            )
        if self.walking:  # the stance leg must push: the hip at most MIN_WALK_COMPRESSION below l0 above the ground
            hip_x, _ = self.sim.tmodel.hip_position(start.x, start.y, start.theta)
            top = self.sim.ground_height(hip_x) + p.l0 - MIN_WALK_COMPRESSION + p.r_hc * math.cos(start.theta)
            start = start._replace(y=min(start.y, top))
        return start, theta_td

    def step(self, action):
        self._check_running()
        a = self._checked_action(action)
        callbacks.ensure_installed()  # another simulation may have changed MuJoCo's global callbacks
        taus = tuple(float(v) * self.max_hip_torque for v in a)  # within +-tau_max (checked at construction)
        for leg, tau in enumerate(taus):
            self._laws.set_external(tau, leg)
        eps = STEP_EPS * self.sim.config.timestep
        ctx = _ControlStep(tuple(float(v) for v in a), taus, self.dt, eps, hip_work=[0.0] * self._n_legs)
        self._start_piece(ctx)
        while not ctx.done:  # the whole control period, however many events fall into it
            h, event = self.sim.advance_for(ctx.time_left)  # stops after an event: the decisions are made here
            self._after_piece(ctx, h, event)
        return self._finish_step(ctx)

    def _start_piece(self, ctx: _ControlStep) -> None:
        q = self.sim.data.qpos
        ctx.stance = tuple(self.sim.in_stance(leg) for leg in range(self._n_legs))
        ctx.q_hip = tuple(float(q[i]) for i in self._qhip)

    def _after_piece(self, ctx: _ControlStep, h: float, event: str | None) -> None:
        """Book a piece of physics (up to an event or the end of the period) and take the decision of its event."""
        sim = self.sim
        ctx.elapsed += h
        q = sim.data.qpos
        for leg in range(self._n_legs):  # a constant torque over a stance piece: W = tau * change of the hip angle
            if ctx.stance[leg]:
                ctx.hip_work[leg] += ctx.taus[leg] * (float(q[self._qhip[leg]]) - ctx.q_hip[leg])
        failure = ""
        if event is not None:
            ctx.events.append(event)
        if event == "apex":
            failure = self._next_touchdown()
        elif event == "no_apex":
            failure = "no apex after take-off (vertical speed <= 0)"
        elif event == "fail":
            failure = sim.failure[1]
        ctx.failure = failure or self._unhealthy_reason()
        if not ctx.done:
            self._start_piece(ctx)

    def _finish_step(self, ctx: _ControlStep):
        """Observation, reward (terms in info), termination: the end of a control step."""
        sim = self.sim
        failure = ctx.failure
        trunk, contacts = sim.tmodel.trunk_state(sim.data), sim.contacts
        obs = self._get_obs(trunk, contacts)
        x, _, th, vx, _, _ = trunk
        dv = (vx - self.target_speed) / SPEED_SCALE if math.isfinite(vx) else math.inf
        dth = (th - self.theta_des) / LEAN_SCALE if math.isfinite(th) else math.inf
        terms = {
            "reward_speed": self._w_speed * math.exp(-dv * dv),
            "reward_lean": self._w_lean * math.exp(-dth * dth),
            "reward_ctrl": -self._w_ctrl * sum(a * a for a in ctx.actions),
            "reward_survive": 0.0 if failure else self._healthy_reward,
        }
        reward = terms["reward_speed"] + terms["reward_lean"] + terms["reward_ctrl"] + terms["reward_survive"]
        info = {
            **terms,
            "x_position": x,
            "x_velocity": vx,
            "time": sim.time,
            "phase": sim.phase_name,
            "contacts": contacts,
            "events": ctx.events,
            "hip_torques": ctx.taus,
            "hip_work": tuple(ctx.hip_work),
            "next_leg": sim.next_leg,
            "theta_td": self.theta_td,
            "failure": failure,
        }
        self._ended = bool(failure)
        return obs, reward, self.terminated, False, info

    @property
    def walking_law(self) -> WalkingLawParams | None:
        """The law that sets walking's touch-down angles (None: the fixed angle of attack)."""
        return self._walking_law

    def _walking_touchdown(self, section: ApexState) -> float:
        """Walking: the fixed angle of attack, or the walking law's angle at this section (its VP angle is kept in
        `section_vp_angle`)."""
        if self._walking_law is None:
            return self._touchdown_angle
        theta_td, self.section_vp_angle = walking_command(self._walking_law, section_state(section))
        return theta_td

    def _next_touchdown(self) -> str:
        """At a section: set the next leg's touch-down angle (walking: fixed; running: the Raibert law) and check
        that its foot clears the ground."""
        sim = self.sim
        if self.walking:
            theta_td = self._walking_touchdown(sim.apex_state())
        else:
            theta_td = self._raibert.update(sim.apex_state(), self.target_speed, self._raibert_gains)
        self.theta_td = theta_td
        try:
            sim.set_touchdown_angle(theta_td)
        except ValueError:
            name = sim.variant.legs[sim.next_leg].label
            return f"the {name} foot below the ground at the section: the hip is too low for this touch-down angle"
        return ""
