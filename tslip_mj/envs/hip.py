"""Per-control-step environment: the policy gives the hip torque; the leg is the study's passive spring-damper."""

from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces

from ..controllers.raibert import RaibertGains, RaibertState
from ..controllers.validation import check_bool, check_int, check_pair, check_range
from ..core import callbacks
from ..core.params import SimConfig
from ..core.sim import Phase
from .base import TSLIPEnvBase, make_simulation, start_apex

SPEED_SCALE = 1.0  # m/s, width of the speed-tracking kernel
LEAN_SCALE = math.radians(10.0)  # rad, width of the lean-tracking kernel


class TSLIPHipEnv(TSLIPEnvBase):
    """TSLIP running with the hip torque as the action, at 500 Hz, on the study's model.

    ## Description
    A rigid trunk (Table I: 80 kg, 5 kg m^2) on a massless spring leg (18 kN/m, l0 = 1 m) with the study's
    bilinear (or linear) leg damper, simulated by `tslip_mj.core.sim.Simulation` with located touch-down, take-off and
    apex events. The policy sets the hip torque between trunk and leg (`StanceLaw.tau_external`: it replaces the
    study's VP + PID torque, and runs in the native stance law like every other simulation); it acts only in
    stance (in flight the massless leg carries no torque). The touch-down angle is chosen at every apex by the
    paper's extended Raibert law, or, with ``touchdown_action=True``, by a second action component read at the apex.

    ## Action Space
    ``Box(-1, 1, (1,), float32)``, or ``(2,)`` with ``touchdown_action=True``.

    | Num | Action | Min | Max | Unit |
    |-----|--------|-----|-----|------|
    | 0 | hip torque (trunk on leg, CCW), scaled by ``max_hip_torque`` | -1 | 1 | N m / max_hip_torque |
    | 1 | touch-down angle, mapped linearly onto ``theta_td_range`` (read at the next apex) | -1 | 1 | 1 |

    ## Observation Space
    ``Box(-inf, inf, (11,), float64)``; with ``exclude_current_positions_from_observation=False`` the CoM
    x position (m) is prepended (12 entries).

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
    reward = reward_speed + reward_lean + reward_ctrl + reward_survive, all in ``info``:
    - ``reward_speed`` = speed_reward_weight * exp(-((xdot - target_speed) / 1 m/s)^2)
    - ``reward_lean`` = lean_reward_weight * exp(-((theta - theta_des) / 10 deg)^2)
    - ``reward_ctrl`` = -ctrl_cost_weight * (action[0])^2
    - ``reward_survive`` = healthy_reward while healthy

    ## Starting State
    The study's start apex for the target speed (`tslip_mj.analysis.gait.initial_guess`: height 1.06 m, pitch theta_des,
    speed target_speed) plus uniform noise of half-width ``reset_noise_scale`` on height (m), speed (m/s), pitch
    (rad) and pitch rate (rad/s); the Raibert law takes its first decision at this apex, as `run_controller` does.

    ## Episode End
    Terminated on a fall: the hip below ``healthy_hip_height``, the pitch outside ``healthy_angle_range``
    (these two only with ``terminate_when_unhealthy``), and always when the hybrid model cannot continue: no
    apex after take-off, the foot below the ground at apex, or a non-finite state. Truncation only by the
    registration's ``max_episode_steps`` (2500 control steps = 5 s).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 500}

    def __init__(
        self,
        target_speed: float = 5.0,
        theta_des: float = math.radians(-10.0),
        damping_c: float | None = None,
        damping: str = "bilinear",
        max_hip_torque: float = 300.0,
        touchdown_action: bool = False,
        theta_td_range: tuple[float, float] = (math.radians(55.0), math.radians(80.0)),
        raibert_gains: RaibertGains | None = None,
        frame_skip: int = 10,
        speed_reward_weight: float = 1.0,
        lean_reward_weight: float = 1.0,
        ctrl_cost_weight: float = 0.1,
        healthy_reward: float = 1.0,
        terminate_when_unhealthy: bool = True,
        healthy_hip_height: float = 0.5,
        healthy_angle_range: tuple[float, float] = (-1.0, 1.0),
        reset_noise_scale: float = 0.01,
        exclude_current_positions_from_observation: bool = True,
        sim_config: SimConfig | None = None,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 360,
        camera_name: str = "side",
    ) -> None:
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
        )
        self.max_hip_torque = check_range("max_hip_torque", max_hip_torque, 0.0, 5000.0, "N m", low_open=True)
        self._touchdown_action = check_bool("touchdown_action", touchdown_action)
        self._td_range = check_pair("theta_td_range", theta_td_range, math.radians(30.0), math.radians(90.0), "rad")
        if raibert_gains is not None and not isinstance(raibert_gains, RaibertGains):
            raise ValueError(f"raibert_gains = {raibert_gains!r} must be a controllers.RaibertGains or None")
        self._raibert_gains = raibert_gains if raibert_gains is not None else RaibertGains()
        self.frame_skip = check_int("frame_skip", frame_skip, 1, 1000)
        self._w_ctrl = check_range("ctrl_cost_weight", ctrl_cost_weight, 0.0, 1e6)
        self._terminate_when_unhealthy = check_bool("terminate_when_unhealthy", terminate_when_unhealthy)

        self.sim = make_simulation(c, damping, sim_config)
        if self.max_hip_torque > self.sim.config.tau_max:
            raise ValueError(
                f"max_hip_torque = {max_hip_torque!r} N m exceeds the model's saturation "
                f"sim_config.tau_max = {self.sim.config.tau_max:g} N m"
            )
        self._law = self.sim.law  # registered by the simulation (native unless sim_config.native is False)
        self._law.tau_external = 0.0  # the policy's torque replaces the VP + PID torque
        self.dt = self.frame_skip * self.sim.config.timestep  # s, nominal (a step ending at an event is shorter)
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
    def _get_obs(self) -> np.ndarray:
        tm, d = self.sim.tmodel, self.sim.data
        x, y, th, vx, vy, om = tm.trunk_state(d)
        l, ldot, psi, psid = tm.leg_state(d)
        stance = 1.0 if self.sim.phase is Phase.STANCE else 0.0
        obs = [y, th, vx, vy, om, l, ldot, psi, psid, stance, self.target_speed]
        if not self._exclude_x:
            obs.insert(0, x)
        return np.nan_to_num(np.array(obs, dtype=np.float64), nan=0.0, posinf=1e6, neginf=-1e6)

    def _unhealthy_reason(self) -> str:
        tm = self.sim.tmodel
        x, y, th, vx, vy, om = tm.trunk_state(self.sim.data)
        diverged = self.sim.diverged()
        if diverged:
            return diverged
        if not self._terminate_when_unhealthy:
            return ""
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
        apex, theta_td = start_apex(self.target_speed, self.theta_des, self._reset_noise_scale, self.np_random)
        self._raibert = RaibertState(theta_td)
        if not self._touchdown_action:
            theta_td = self._raibert.update(apex, self.target_speed, self._raibert_gains)
        self.theta_td = theta_td
        self._td_command = theta_td
        self._law.tau_external = 0.0
        self.sim.reset(apex, theta_td)
        info = {"x_position": apex.x, "x_velocity": apex.x_dot, "theta_td": theta_td, "time": 0.0}
        self._ended = False
        return self._get_obs(), info

    def step(self, action):
        self._check_running()
        a = self._checked_action(action)
        sim, d = self.sim, self.sim.data
        callbacks.ensure_installed()  # another simulation may have changed MuJoCo's global callbacks
        qhip = sim.tmodel.ids.qhip
        tau = float(a[0]) * self.max_hip_torque  # within +-tau_max (checked at construction): not saturated
        self._law.tau_external = tau
        if self._touchdown_action:
            self._td_command = self._decode_td(float(a[1]))
        events: list[str] = []
        hip_work = 0.0
        failure = ""
        for _ in range(self.frame_skip):
            in_stance = sim.phase is Phase.STANCE
            q0 = float(d.qpos[qhip])
            _, event = sim.advance()
            if in_stance:  # constant torque over the sub-step: W = tau * change of the hip joint angle
                hip_work += tau * (float(d.qpos[qhip]) - q0)
            if event is not None:
                events.append(event)
            if event == "apex":
                failure = self._next_touchdown()
            elif event == "no_apex":
                failure = "no apex after take-off (vertical speed <= 0)"
            failure = failure or self._unhealthy_reason()
            if failure:
                break
        obs = self._get_obs()
        x, _, th, vx, _, _ = sim.tmodel.trunk_state(d)
        dv = (vx - self.target_speed) / SPEED_SCALE if math.isfinite(vx) else math.inf
        dth = (th - self.theta_des) / LEAN_SCALE if math.isfinite(th) else math.inf
        terms = {
            "reward_speed": self._w_speed * math.exp(-dv * dv),
            "reward_lean": self._w_lean * math.exp(-dth * dth),
            "reward_ctrl": -self._w_ctrl * float(a[0]) ** 2,
            "reward_survive": 0.0 if failure else self._healthy_reward,
        }
        reward = terms["reward_speed"] + terms["reward_lean"] + terms["reward_ctrl"] + terms["reward_survive"]
        info = {
            **terms,
            "x_position": x,
            "x_velocity": vx,
            "time": sim.time,
            "phase": sim.phase.value,
            "events": events,
            "hip_torque": tau,
            "hip_work": hip_work,
            "theta_td": self.theta_td,
            "failure": failure,
        }
        self._ended = bool(failure)
        return obs, reward, bool(failure), False, info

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
            return "foot below ground at apex: apex too low for this touch-down angle"
        return ""
