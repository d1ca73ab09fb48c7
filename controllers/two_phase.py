"""The paper's two-phase controller with explicit, per-condition settings (Sec. III of the paper).

Phase 1 (VP_PID): tau_H = tau_VP + tau_PID with the VP at a fixed angle `theta_vp1`; the extended Raibert law
(incl. its apex-height term k_y) chooses every touch-down angle. Phase 1 may run in *stages*
(`Phase1Stage`): each stage has its own PID and Raibert gains and the periodic orbit of that VP + PID gait as
reference; a stage ends when the apex state and the touch-down angle have been within `switch_tol` of its
orbit for `switch_steps` consecutive steps (max norm in m, m/s, rad, rad/s). The next stage then starts (lower
PID gains), after the last stage the PID is switched off. One stage is the paper's procedure; several stages
lower the PID in steps from a stiff trunk (robust from the start) to the PID whose orbit is closest to the
final gait (small hand-over).

Phase 2 (VP_ADAPT): PID off; the VP angle starts from `theta_vp2` (the hand-over angle; default: the phase-1
angle) and is adapted once per step
by Eq. 7, theta_vp += k_vp*sign(r_vp)*(mean theta - theta_des), plus, in the "paper+dw" variant,
k_w*(theta_dot_i - theta_dot_i-1) (apex pitch rates of the last two apexes; zero on any periodic orbit); the
Raibert law (gains `raibert2`) still chooses the touch-down angle. It ends (CONVERGED) when the step-to-step
change of (y, xdot, theta, theta_dot, theta_td, theta_vp) has been below `settle_tol` for `settle_steps` steps.

Start-up limits on the touch-down angle (both phases): it changes by at most `td_rate_max` per step (the
extended law's difference terms react to the first step's arbitrary change from a start off the gait), and it is
never so steep that the foot is less than `clearance` above the ground at the apex (`leg_l0`, `leg_r_hc`: the leg
the controller runs). Near an orbit neither acts; `limited_steps` counts the steps at which one did. The start-up
ramp (`vp_ramp_steps`, off by default) moves the VP out from the CoM over the first steps of phase 1.

Pure: no MuJoCo; all persistent state is in `TwoPhaseController` (reset() restores the start). It is a
`controllers.protocol.StepController`: `on_apex(apex, report)` once per step returns the next step's command.
`at_orbit` starts it in the loop a gait runs in (the robustness tests and the decay checks disturb that loop).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .hip_laws import VPLaw
from .limits import check_r_vp, check_speed
from .pid import PIDGains, PIDState
from .protocol import StepCommand, StepReport
from .raibert import RaibertGains, RaibertState
from .state import ApexState
from .supervisor import ControlPhase
from .validation import check_range
from .virtual_point import VirtualPoint
from .vp_adaptation import vp_angle_update

TD_RATE_MAX = math.radians(3.0)  # rad: the touch-down angle changes by at most this from one step to the next
TD_CLEARANCE = 0.01  # m: the touch-down angle keeps the foot this far above the ground at the apex

SWITCH_RULES = ("settle", "orbit")
"""How a phase-1 stage ends: "settle", the step-to-step change of the apex state and touch-down angle below the
stage's tolerance for `switch_steps` steps (the paper's rule: no orbit needed); "orbit", the distance to the
stage's pre-solved periodic orbit below it."""


@dataclass(frozen=True)
class Phase1Stage:
    """One stage of phase 1: PID gains, Raibert gains, and the stage's periodic orbit (y, xdot, theta, theta_dot,
    theta_td) used by the switch criterion (None: switch when the step-to-step change is below switch_tol)."""

    pid: PIDGains
    raibert: RaibertGains
    ref: tuple[float, float, float, float, float] | None = None
    tol: float | None = None  # this stage's switch tolerance (None: TwoPhaseParams.switch_tol)


@dataclass(frozen=True)
class TwoPhaseParams:
    """Gains, references and stopping rules of the two-phase controller. Angles in radians, SI units."""

    speed: float  # m/s, target apex speed (xdot_0 of the Raibert law)
    r_vp: float  # m
    theta_des: float  # rad, desired mean pitch
    stages: tuple[Phase1Stage, ...]  # phase 1, in order
    theta_vp1: float  # rad, VP angle of phase 1 (and the start of the adaptation)
    k_vp: float  # phase 2, Eq. 7
    raibert2: RaibertGains  # phase 2
    k_w: float = 0.0  # rad/(rad/s), "paper+dw" variant; 0 is the paper's Eq. 7
    theta_vp2: float | None = None  # rad, VP angle at the hand-over (None: keep theta_vp1)
    switch_tol: float = 1e-3  # m, m/s, rad, rad/s (max norm)
    switch_steps: int = 3
    settle_tol: float = 1e-9
    settle_steps: int = 3
    max_steps_stage: int = 1000  # per phase-1 stage
    max_steps_adapt: int = 1500
    # The start-up limits of the touch-down angle (module docstring); None turns one off
    td_rate_max: float | None = TD_RATE_MAX  # rad per step
    leg_l0: float | None = None  # m: the leg's rest length (with leg_r_hc: the clearance limit)
    leg_r_hc: float = 0.1  # m: hip below the CoM
    clearance: float = TD_CLEARANCE  # m: the foot at least this far above the ground at the apex
    # The start-up ramp of the VP radius: over the first `vp_ramp_steps` steps of phase 1 the VP moves out from the
    # CoM to r_vp in equal steps (0: off). A VP off the CoM turns a large GRF into a large pitching moment; from a
    # start far off the gait the first stances then spin the trunk faster than the PID can stop it.
    vp_ramp_steps: int = 0

    def __post_init__(self) -> None:
        check_speed(self.speed)
        check_r_vp(self.r_vp)
        check_range("theta_vp1", self.theta_vp1, -math.pi / 2, math.pi / 2, "rad")
        check_range("k_vp", self.k_vp, 0.0, 100.0)
        check_range("k_w", self.k_w, -10.0, 10.0)
        check_range("switch_tol", self.switch_tol, 1e-12, 1.0, low_open=True)
        check_range("settle_tol", self.settle_tol, 1e-14, 1.0, low_open=True)
        check_range("switch_steps", self.switch_steps, 1, 1000)
        check_range("settle_steps", self.settle_steps, 1, 1000)
        check_range("max_steps_stage", self.max_steps_stage, 1, 100_000)
        check_range("max_steps_adapt", self.max_steps_adapt, 0, 100_000)
        if not self.stages:
            raise ValueError("stages must hold at least one Phase1Stage")
        if self.td_rate_max is not None:
            check_range("td_rate_max", self.td_rate_max, 0.0, math.pi / 2, "rad", low_open=True)
        if self.leg_l0 is not None:
            check_range("leg_l0", self.leg_l0, 0.0, 10.0, "m", low_open=True)
        check_range("vp_ramp_steps", self.vp_ramp_steps, 0, 1000)

    @property
    def variant(self) -> str:
        """ "paper" (one PID stage, Eq. 7), "+dw" (pitch-rate term in the adaptation), "+ladder" (several PID
        stages in phase 1), "+vpramp" (the start-up ramp of the VP radius), "+slowtd" (a limit on the touch-down
        angle's change per step below TD_RATE_MAX)."""
        v = "paper" if self.k_w == 0.0 else "paper+dw"
        slow = self.td_rate_max is not None and self.td_rate_max < TD_RATE_MAX
        v += ("+ladder" if len(self.stages) > 1 else "") + ("+vpramp" if self.vp_ramp_steps else "")
        return v + ("+slowtd" if slow else "")

    # read by the gait records (compatibility with PaperControllerParams)
    @property
    def switch_rule(self) -> str:
        """How phase 1's stages end: "orbit" if any stage has a reference orbit, else "settle" (SWITCH_RULES)."""
        return "orbit" if any(st.ref is not None for st in self.stages) else "settle"

    @property
    def steady_raibert(self) -> RaibertGains:
        return self.raibert2

    @property
    def pid(self) -> PIDGains:
        return self.stages[-1].pid


def _apex_dist(a: ApexState, b: ApexState) -> float:
    return max(abs(a.y - b.y), abs(a.x_dot - b.x_dot), abs(a.theta - b.theta), abs(a.theta_dot - b.theta_dot))


class TwoPhaseController:
    """Persistent state of the two-phase controller; `on_apex(apex, report)` once per step gives the command."""

    def __init__(self, params: TwoPhaseParams, theta_td0: float) -> None:
        self.params = params
        self.raibert = RaibertState(theta_td0)
        self.pid_state = PIDState()
        self.reset()

    @classmethod
    def at_orbit(cls, params: TwoPhaseParams, apex: ApexState, theta_td: float, theta_vp: float):
        """The controller in the loop a gait runs in, at the orbit's angles, having seen the orbit's apex: in phase 2
        (or, with no adaptation phase, in the last phase-1 stage), so that its next decision reacts to a change
        from the orbit's apex."""
        pc = cls(params, theta_td)
        if params.max_steps_adapt == 0:  # e.g. a VP at the CoM: the last VP + PID stage keeps the gait
            pc.stage = len(params.stages) - 1
        else:
            pc.start_adaptation()
            pc.theta_vp = theta_vp
        pc.raibert.prev = apex
        pc.last_apex = apex
        return pc

    def reset(self) -> None:
        self.raibert.reset()
        self.pid_state.reset()
        self.theta_vp = self.params.theta_vp1
        self.phase = ControlPhase.VP_PID
        self.stage = 0
        self.steps_in_phase = 0  # steps in the current stage (phase 1) or in phase 2
        self.count = 0  # consecutive steps meeting the current criterion
        self.last_apex: ApexState | None = None
        self.last_change = math.inf
        self.switch_distance = math.inf
        self.limited_steps = 0  # steps at which a start-up limit changed the Raibert law's angle
        self.steps_run = 0  # steps since the start

    @property
    def theta_td(self) -> float:
        return self.raibert.theta_td

    @property
    def vp(self) -> VirtualPoint:
        n = self.params.vp_ramp_steps
        if n and self.phase is ControlPhase.VP_PID and self.steps_run < n:
            return VirtualPoint(self.params.r_vp * (self.steps_run + 1) / n, self.theta_vp)
        return VirtualPoint(self.params.r_vp, self.theta_vp)

    @property
    def pid(self) -> PIDGains | None:
        if self.phase is ControlPhase.VP_PID or (
            self.phase is ControlPhase.CONVERGED and self.params.max_steps_adapt == 0
        ):
            return self.params.stages[self.stage].pid  # (a run that ended in phase 1 keeps its PID)
        return None

    def command(self) -> StepCommand:
        """The next step: the touch-down angle, the VP (+ PID) law, the PID integral (with the PID on)."""
        pid = self.pid
        law = VPLaw(self.vp, pid, self.params.theta_des)
        return StepCommand(self.theta_td, law, self.pid_state.integral if pid is not None else None)

    @property
    def done(self) -> bool:
        return self.phase is ControlPhase.CONVERGED

    @property
    def out_of_steps(self) -> bool:
        p = self.params
        if self.phase is ControlPhase.VP_PID:
            return self.steps_in_phase >= p.max_steps_stage
        if self.phase is ControlPhase.VP_ADAPT:
            return self.steps_in_phase >= p.max_steps_adapt
        return False

    @property
    def stalled(self) -> str:
        if not self.out_of_steps:
            return ""
        where = f"stage {self.stage + 1} of phase vp_pid" if self.phase is ControlPhase.VP_PID else "phase vp_adapt"
        return f"not converged in {self.steps_in_phase} steps of {where}"

    def describe(self) -> dict[str, float | str | int]:
        """The controller's state after a decision, for histories and progress (angles in degrees)."""
        return {
            "phase": self.phase.value,
            "stage": self.stage,
            "theta_td_deg": math.degrees(self.theta_td),
            "theta_vp_deg": math.degrees(self.theta_vp),
            "change": self.last_change,
            "switch_distance": self.switch_distance,
        }

    def _limit_touchdown(self, apex: ApexState, td_old: float) -> None:
        """The start-up limits on the Raibert law's angle: at most td_rate_max from the last one, and steep enough
        only as far as the foot stays `clearance` above the ground at this apex. Inactive near an orbit; counted
        in `limited_steps` when they act."""
        p = self.params
        td = self.raibert.theta_td
        new = td
        if p.td_rate_max is not None:
            new = min(max(new, td_old - p.td_rate_max), td_old + p.td_rate_max)
        if p.leg_l0 is not None:
            room = (apex.y - p.leg_r_hc * math.cos(apex.theta) - p.clearance) / p.leg_l0
            if 0.0 < room < 1.0:
                new = min(new, math.asin(room))
        if new != td:
            self.raibert.theta_td = new
            self.limited_steps += 1

    def start_adaptation(self) -> None:
        """The hand-over: PID off; the VP angle is set to theta_vp2 (or kept) and the adaptation starts from it."""
        if self.params.theta_vp2 is not None:
            self.theta_vp = self.params.theta_vp2
        self.phase = ControlPhase.VP_ADAPT if self.params.max_steps_adapt > 0 else ControlPhase.CONVERGED
        self.steps_in_phase = 0
        self.count = 0
        self.pid_state.reset()

    def on_apex(self, apex: ApexState, report: StepReport | None) -> StepCommand:
        """Decide the next step at a new apex; `report` of the step that ended here (None at the start apex)."""
        p = self.params
        mean_theta = None if report is None else report.mean_theta
        if report is not None:
            self.pid_state.integral = report.pid_integral if self.pid is not None else self.pid_state.integral
        prev = self.last_apex
        td_old, vp_old = self.raibert.theta_td, self.theta_vp
        # The adaptation keeps running after convergence: with the VP angle frozen the VP gait is (in this
        # model, at some conditions) open-loop unstable, e.g. |lambda| = 1.03 at 10 m/s, r_vp = 0.2.
        if self.phase in (ControlPhase.VP_ADAPT, ControlPhase.CONVERGED) and mean_theta is not None:
            vp = vp_angle_update(self.theta_vp, mean_theta, p.theta_des, p.r_vp, p.k_vp)
            if p.k_w != 0.0 and prev is not None:
                vp += p.k_w * (apex.theta_dot - prev.theta_dot)
            self.theta_vp = min(max(vp, -math.pi / 2), math.pi / 2)
        gains = p.stages[self.stage].raibert if self.phase is ControlPhase.VP_PID else p.raibert2
        if self.phase is ControlPhase.CONVERGED and p.max_steps_adapt == 0:
            gains = p.stages[-1].raibert  # a run that ended in phase 1 (r_vp = 0) keeps its phase-1 law
        self.raibert.update(apex, p.speed, gains)
        self._limit_touchdown(apex, td_old)
        self.last_apex = apex
        if prev is None:  # the start apex: no step yet
            return self.command()
        self.steps_in_phase += 1
        self.steps_run += 1
        change = max(_apex_dist(apex, prev), abs(self.raibert.theta_td - td_old), abs(self.theta_vp - vp_old))
        self.last_change = change
        if self.phase is ControlPhase.VP_PID:
            st = p.stages[self.stage]
            if st.ref is not None:
                y, xd, th, thd, td = st.ref
                d = max(_apex_dist(apex, ApexState(y, xd, th, thd)), abs(self.raibert.theta_td - td))
            else:
                d = change
            self.switch_distance = d
            self.count = self.count + 1 if d < (st.tol if st.tol is not None else p.switch_tol) else 0
            if self.count >= p.switch_steps:
                if self.stage + 1 < len(p.stages):
                    self.stage += 1  # next PID stage: the PID integral restarts
                    self.steps_in_phase = 0
                    self.count = 0
                    self.pid_state.reset()
                else:
                    self.start_adaptation()
        elif self.phase is ControlPhase.VP_ADAPT:
            self.count = self.count + 1 if change < p.settle_tol else 0
            if self.count >= p.settle_steps:
                self.phase = ControlPhase.CONVERGED
        return self.command()
