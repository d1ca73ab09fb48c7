"""Hand-made controllers written as policies of the environments, for baselines and for equivalence tests."""

from __future__ import annotations

import numpy as np

from ..analysis.controller_run import vp_angle_from_step
from ..controllers.pid import PIDGains, pid_torque
from ..controllers.state import ApexState
from ..controllers.supervisor import ControlPhase, PaperController, PaperControllerParams
from ..controllers.virtual_point import VirtualPoint, virtual_point_torque
from ..core.sim import Phase
from .hip import TSLIPHipEnv
from .step import TSLIPStepEnv


class PaperPolicy:
    """The paper's two-phase controller (`controllers.supervisor.PaperController`) as a `TSLIPStepEnv` policy.

    It takes the decisions `tslip_mj.run_controller` takes, from the same inputs: at the first apex of an
    episode it creates the controller with the observed touch-down angle and `theta_vp0`; at every later apex
    it passes the apex state, the step's mean pitch and, on the step that ends the VP + PID phase, the VP angle
    estimated from that step's GRF lines (`env.last_step`, so the env must record series). The action is the
    controller's touch-down angle and VP, with PID weight 1 (the paper's gains) in the VP + PID phase.
    Stateful: call `reset()` at every `env.reset()`.
    """

    def __init__(
        self,
        env,
        params: PaperControllerParams | None = None,
        r_vp: float = 0.0,
        theta_vp0: float | None = 0.0,
    ) -> None:
        u = env.unwrapped
        if not isinstance(u, TSLIPStepEnv):
            raise ValueError(f"PaperPolicy needs a TSLIPStepEnv, got {type(u).__name__}")
        if not u.record_series:
            raise ValueError("PaperPolicy needs record_series=True (it estimates the VP from the recorded step)")
        if params is None:
            params = PaperControllerParams(speed=u.target_speed, r_vp=r_vp, theta_des=u.theta_des)
        if u.pid_gains != params.pid:
            raise ValueError(f"the env's pid_gains {u.pid_gains} differ from the controller's {params.pid}")
        self.env = u
        self.params = params
        self.theta_vp0 = theta_vp0
        self.controller: PaperController | None = None
        self._estimate_next = False

    def reset(self) -> None:
        self.controller = None
        self._estimate_next = False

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
            self.controller = PaperController(self.params, o["theta_td"], self.theta_vp0)
            self.controller.on_apex(apex, None)
        else:
            step = self.env.last_step
            estimate = None
            if self._estimate_next and step is not None:
                estimate = vp_angle_from_step(step, self.env.sim.params, self.params.r_vp)
            self.controller.on_apex(apex, o["mean_theta"], estimate)
        pc = self.controller
        self._estimate_next = pc.about_to_switch
        vp = pc.vp
        return self.env.encode_action(pc.theta_td, vp.r_vp, vp.theta_vp, 1.0 if pc.pid is not None else 0.0)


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
        if u.sim.phase is not Phase.STANCE:
            return action
        s, _ = u.sim.law.stance_state(u.sim.data)
        tau = virtual_point_torque(s, self.vp, u.sim.config.tau_max)
        if self.pid is not None:
            tau += pid_torque(s.theta, s.omega, 0.0, self.pid, u.theta_des)
        action[0] = np.clip(tau / u.max_hip_torque, -1.0, 1.0)
        return action
