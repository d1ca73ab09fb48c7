"""The walking controller of the biped: one linear per-step law on the touch-down angle and the VP angle.

At each section of walking (the stance leg vertical, `tslip_mj.analysis.section`) the controller reads the trunk's
state s = (y, xdot, theta, theta_dot, y_dot) and commands the next step's touch-down angle of the swing leg and the
VP angle of the stance legs:

    (theta_td, theta_vp) = (theta_td*, theta_vp*) - K (s - s*),

the orbit's values (s*, theta_td*, theta_vp*) and a gain K (2 x 5; with the VP at the CoM only the touch-down row:
the VP angle has no effect there). The gain is designed from the linearised return map of the walking orbit
(`tslip_mj.analysis.walking_design`). It is done when the step-to-step change of s and of both angles has stayed
below `settle_tol` for `settle_steps` steps.

Why a law on the VP angle and not the paper's Eq. 7: undamped walking holds an orbit under Eq. 7 only neutrally (one
closed-loop multiplier is 1: the orbits with the desired mean pitch form a family along the VP angle;
docs/conventions.md, "The biped"), so the adaptation cannot bring the gait back to one orbit.

Stages: the controller may hold a sequence of such laws, at orbits of growing VP radius from the neutral gait (VP at
the CoM) to the condition's (a continuation the run follows); a stage ends when it has settled (`stage_tol` for all
but the last, `settle_tol` for the last), and the next stage's law, with its VP radius, takes over.

Pure: no MuJoCo; all persistent state is in `WalkingController` (reset() restores the start).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .hip_laws import VPLaw
from .limits import check_r_vp, check_speed
from .protocol import StepCommand, StepReport
from .raibert import THETA_TD_MAX, THETA_TD_MIN
from .state import ApexState
from .validation import check_int, check_range
from .virtual_point import VirtualPoint

N_STATE = 5  # (y, xdot, theta, theta_dot, y_dot) at the section


@dataclass(frozen=True)
class WalkingLawParams:
    """The orbit the law holds and its gain. Angles in radians, SI units."""

    speed: float  # m/s, the orbit's speed at the section (for the record)
    r_vp: float  # m
    state_ref: tuple[float, float, float, float, float]  # s* = (y, xdot, theta, theta_dot, y_dot) of the orbit
    theta_td_ref: float  # rad, the orbit's touch-down angle (the angle of attack)
    theta_vp_ref: float  # rad, the orbit's VP angle
    gain: tuple[tuple[float, ...], ...]  # K: rows (theta_td, theta_vp), columns s
    settle_tol: float = 1e-7  # step-to-step change (m, m/s, rad, rad/s) that counts as settled
    settle_steps: int = 3
    max_steps: int = 400

    def __post_init__(self) -> None:
        check_speed(self.speed)
        check_r_vp(self.r_vp)
        if len(self.state_ref) != N_STATE:
            raise ValueError(f"state_ref has {len(self.state_ref)} entries: give {N_STATE} (y, xdot, theta, ...)")
        if len(self.gain) != 2 or any(len(row) != N_STATE for row in self.gain):
            raise ValueError(f"gain must be 2 rows of {N_STATE} (theta_td, theta_vp over the section state)")
        check_range("theta_td_ref", self.theta_td_ref, THETA_TD_MIN, THETA_TD_MAX)
        check_range("theta_vp_ref", self.theta_vp_ref, -math.pi, math.pi)
        check_range("settle_tol", self.settle_tol, 1e-12, 1.0, low_open=True)
        check_int("settle_steps", self.settle_steps, 1, 1000)
        check_int("max_steps", self.max_steps, 1, 100_000)


def section_state(apex: ApexState) -> tuple[float, float, float, float, float]:
    return (apex.y, apex.x_dot, apex.theta, apex.theta_dot, apex.y_dot)


def walking_command(p: WalkingLawParams, s: tuple[float, ...]) -> tuple[float, float]:
    """(theta_td, theta_vp) of the law at section state s; the touch-down angle clipped to [30, 90] degrees and
    the VP angle to [-pi, pi]."""
    d = [a - b for a, b in zip(s, p.state_ref, strict=True)]
    td = p.theta_td_ref - sum(k * e for k, e in zip(p.gain[0], d, strict=True))
    vp = p.theta_vp_ref - sum(k * e for k, e in zip(p.gain[1], d, strict=True))
    return min(max(td, THETA_TD_MIN), THETA_TD_MAX), min(max(vp, -math.pi), math.pi)


STAGE_TOL = 1e-4  # step-to-step change that ends a stage before the last (m, m/s, rad, rad/s)


class WalkingController:
    """Persistent state of the walking law (`controllers.protocol.StepController`): the stage that runs, its
    angles, the last section state."""

    def __init__(self, stages: WalkingLawParams | tuple[WalkingLawParams, ...], stage_tol: float = STAGE_TOL) -> None:
        self.stages = (stages,) if isinstance(stages, WalkingLawParams) else tuple(stages)
        if not self.stages:
            raise ValueError("the walking controller needs at least one stage")
        self.stage_tol = check_range("stage_tol", stage_tol, 1e-12, 1.0, low_open=True)
        self.reset()

    @property
    def params(self) -> WalkingLawParams:
        """The law of the stage that runs."""
        return self.stages[self.stage]

    def reset(self) -> None:
        self.stage = 0
        p = self.params
        self.theta_td, self.theta_vp = p.theta_td_ref, p.theta_vp_ref
        self.steps = 0
        self.steps_in_stage = 0
        self.stage_steps: list[int] = []
        self.settled_count = 0
        self.last: tuple[float, ...] | None = None
        self.last_apex: ApexState | None = None

    def command(self) -> StepCommand:
        return StepCommand(self.theta_td, VPLaw(VirtualPoint(self.params.r_vp, self.theta_vp)))

    @property
    def last_stage(self) -> bool:
        return self.stage == len(self.stages) - 1

    @property
    def done(self) -> bool:
        return self.last_stage and self.settled_count >= self.params.settle_steps

    @property
    def stalled(self) -> str:
        if self.done or self.steps_in_stage < self.params.max_steps:
            return ""
        return f"not settled in {self.steps_in_stage} steps of stage {self.stage + 1} of {len(self.stages)}"

    def describe(self) -> dict[str, float | str]:
        return {
            "phase": "walk_law",
            "stage": self.stage,
            "r_vp": self.params.r_vp,
            "theta_td_deg": math.degrees(self.theta_td),
            "theta_vp_deg": math.degrees(self.theta_vp),
        }

    def on_apex(self, apex: ApexState, report: StepReport | None) -> StepCommand:
        """The next step's angles from the section state `apex` (the report is not used: the law is static); a
        stage that has settled hands over to the next at once."""
        s = section_state(apex)
        if report is not None:
            self.steps += 1
            self.steps_in_stage += 1
        self.theta_td, self.theta_vp = walking_command(self.params, s)
        now = (*s, self.theta_td, self.theta_vp)
        changed = math.inf if self.last is None else max(abs(a - b) for a, b in zip(now, self.last, strict=True))
        self.last, self.last_apex = now, apex
        tol = self.params.settle_tol if self.last_stage else self.stage_tol
        self.settled_count = self.settled_count + 1 if changed < tol else 0
        if not self.last_stage and self.settled_count >= self.params.settle_steps:
            self.stage_steps.append(self.steps_in_stage)
            self.stage += 1
            self.steps_in_stage, self.settled_count, self.last = 0, 0, None
            self.theta_td, self.theta_vp = walking_command(self.params, s)
        return self.command()
