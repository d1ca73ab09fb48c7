"""Hand-made controllers written as policies of the environments, for baselines and for equivalence tests."""

from __future__ import annotations

import math

import numpy as np

from ..analysis.control_design import PID_LADDER
from ..controllers.pid import PIDGains, pid_torque
from ..controllers.protocol import StepReport
from ..controllers.state import ApexState, StanceState
from ..controllers.supervisor import ControlPhase
from ..controllers.two_phase import TwoPhaseController, TwoPhaseParams
from ..controllers.virtual_point import VirtualPoint, virtual_point_torque
from ..core.params import SimConfig, TSLIPParams
from .biped import TSLIPBipedEnv
from .hip import TSLIPHipEnv
from .step import TSLIPStepEnv

STIFFEST_PID = PID_LADDER[0]  # the stiffest PID stage a designed controller may use (PaperPolicy's env needs it)


_DESIGNS: dict[tuple, TwoPhaseParams] = {}


def designed_controller(params: TSLIPParams, speed: float, r_vp: float, theta_des: float, config: SimConfig):
    """The paper's controller designed for a condition (`run_paper_procedure`, whose run from the documented start
    reached the gait): its TwoPhaseParams. Cached per condition in this process. ValueError if none reaches it."""
    key = (params, speed, r_vp, theta_des, config)
    if key not in _DESIGNS:
        from ..analysis.procedure import run_paper_procedure

        res = run_paper_procedure(params, speed, r_vp, theta_des, config)
        if not res.gait.ok or res.params is None:
            raise ValueError(
                f"the paper's controller does not reach the gait at {speed:g} m/s, r_vp {r_vp:+g} m: {res.gait.reason}"
            )
        _DESIGNS[key] = res.params
    return _DESIGNS[key]


class PaperPolicy:
    """The paper's two-phase controller, designed for the env's condition, as a `TSLIPStepEnv` policy.

    The design is `tslip_mj.run_controller`'s (`designed_controller`: phase-1 stages along a PID ladder, Eq. 7 or
    Eq. 7 + a pitch-rate term, its switch and stop rules); from the env's start (the documented start, plus the
    reset noise) the policy takes the decisions the controller takes: at every apex the touch-down angle, the VP
    and the PID of the current stage (as a PID weight of the env's `pid_gains`, which must therefore be at least
    the design's stiffest stage, `STIFFEST_PID` (the env's default), with the same kd/kp; ValueError otherwise).
    Stateful: call `reset()` at every `env.reset()`.
    """

    def __init__(self, env, r_vp: float = 0.0, design: TwoPhaseParams | None = None) -> None:
        u = env.unwrapped
        if not isinstance(u, TSLIPStepEnv):
            raise ValueError(f"PaperPolicy needs a TSLIPStepEnv, got {type(u).__name__}")
        if design is None:
            design = designed_controller(u.sim.params, u.target_speed, r_vp, u.theta_des, u.sim.config)
        g = u.pid_gains
        for stage in design.stages:
            p = stage.pid
            if p.kp > g.kp or p.kd > g.kd or p.ki > g.ki or abs(p.kd * g.kp - p.kp * g.kd) > 1e-9 * g.kp * g.kd:
                raise ValueError(
                    f"the env's pid_gains {g} cannot give the controller's stage PID {p} as a weight in [0, 1]: "
                    f"make the env with pid_gains={STIFFEST_PID}"
                )
        self.env = u
        self.design = design
        self.controller: TwoPhaseController | None = None

    def reset(self) -> None:
        self.controller = None

    @property
    def phase(self) -> ControlPhase | None:
        return None if self.controller is None else self.controller.phase

    @property
    def converged(self) -> bool:
        return self.phase is ControlPhase.CONVERGED

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        o = self.env.named_observation(obs)
        apex = ApexState(o["y"], o["x_dot"], o["theta"], o["theta_dot"], o.get("x", 0.0))
        if self.controller is None:
            self.controller = TwoPhaseController(self.design, o["theta_td"])
            cmd = self.controller.on_apex(apex, None)
        else:
            cmd = self.controller.on_apex(apex, StepReport(o["mean_theta"], self.controller.pid_state.integral))
        pid = cmd.law.pid
        weight = 0.0 if pid is None else pid.kp / self.env.pid_gains.kp
        return self.env.encode_action(cmd.theta_td, cmd.law.vp.r_vp, cmd.law.vp.theta_vp, weight)


def stance_state(sim, leg: int) -> StanceState:
    """What a hip-torque law sees of a simulation's stance leg (the controllers' view of the state)."""
    tm, d = sim.tmodel, sim.data
    trunk, lg = tm.trunk_state(d), tm.leg_state(d, leg)
    hx, hy = tm.hip_position(trunk.x, trunk.y, trunk.theta)
    fx, fy = hx + lg.l * math.sin(lg.psi), hy - lg.l * math.cos(lg.psi)
    f_spring, f_damper, _, _ = sim.forces(leg)
    return StanceState(trunk.x, trunk.y, trunk.theta, trunk.omega, hx, hy, fx, fy, lg.l, f_spring + f_damper)


class VirtualPointHipPolicy:
    """The study's VP hip law (optionally with its PID) as a `TSLIPHipEnv` policy: a hand-made baseline.

    Reads the stance state from the env's simulation (as the study's law does) and returns the VP torque,
    normalised by the env's `max_hip_torque`; the env holds it over each 2 ms control step, where the study
    evaluates it at every integrator stage, so the gaits agree closely, not to the bit.
    """

    def __init__(self, env, vp: VirtualPoint, pid: PIDGains | None = None) -> None:
        u = env.unwrapped
        if not isinstance(u, TSLIPHipEnv):
            raise ValueError(f"VirtualPointHipPolicy needs a TSLIPHipEnv, got {type(u).__name__}")
        self.env, self.vp, self.pid = u, vp, pid

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        u = self.env
        action = np.zeros(u.action_space.shape, dtype=np.float32)
        if not u.sim.in_stance(0):
            return action
        s = stance_state(u.sim, 0)
        tau = virtual_point_torque(s, self.vp, u.sim.config.tau_max)
        if self.pid is not None:
            tau += pid_torque(s.theta, s.omega, 0.0, self.pid, u.theta_des)
        action[0] = np.clip(tau / u.max_hip_torque, -1.0, 1.0)
        return action


class BipedVPPolicy:
    """The VP hip law on every stance leg of the biped, as a `TSLIPBipedEnv` policy: the designed baseline.

    Per control step each leg in stance gets the torque of `virtual_point_torque` for its own foot and axial force
    (`stance_state(sim, leg)`: in double support both legs point their GRFs at the one VP), normalised by the
    env's `max_hip_torque` and clipped to [-1, 1]; a leg in the air gets 0. The env holds it over the control
    step, where the study's law is evaluated at every integrator stage. With the VP of a periodic orbit
    (`solve_orbit(..., section=Section("biped", gait))`) and the env started at the orbit's section state, the
    policy walks or runs that gait. Stateless.
    """

    def __init__(self, env, vp: VirtualPoint) -> None:
        u = env.unwrapped
        if not isinstance(u, TSLIPBipedEnv):
            raise ValueError(f"BipedVPPolicy needs a TSLIPBipedEnv, got {type(u).__name__}")
        if not isinstance(vp, VirtualPoint):
            raise ValueError(f"vp = {vp!r} must be a tslip_mj.VirtualPoint")
        self.env, self.vp = u, vp

    def torques(self) -> list[float]:
        """The VP torque of each leg (N m, trunk on leg; 0 in the air) at the env's current state, unclipped."""
        sim = self.env.sim
        tau_max = sim.config.tau_max
        return [
            virtual_point_torque(stance_state(sim, leg), self.vp, tau_max) if sim.in_stance(leg) else 0.0
            for leg in range(sim.n_legs)
        ]

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        scale = self.env.max_hip_torque
        return np.array([min(max(tau / scale, -1.0), 1.0) for tau in self.torques()], dtype=np.float32)


class BipedWalkingLawPolicy(BipedVPPolicy):
    """The walking law's VP torques on the biped (`TSLIPBipedEnv` built with the same ``walking_law``): the env
    sets every touch-down angle from the law at each section, and this policy points each stance leg's GRF at the
    VP of the law's VP angle at that section (`env.section_vp_angle`). Stateless: the angle is the env's."""

    def __init__(self, env, law) -> None:
        from ..controllers.walking import WalkingLawParams

        u = env.unwrapped
        if not isinstance(u, TSLIPBipedEnv) or u.walking_law is not law or not isinstance(law, WalkingLawParams):
            raise ValueError("BipedWalkingLawPolicy needs a walking TSLIPBipedEnv built with this walking_law")
        super().__init__(env, VirtualPoint(law.r_vp, law.theta_vp_ref))
        self.law = law

    def torques(self) -> list[float]:
        angle = self.env.section_vp_angle
        self.vp = VirtualPoint(self.law.r_vp, angle if math.isfinite(angle) else self.law.theta_vp_ref)
        return super().torques()
