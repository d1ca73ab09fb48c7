"""A steady gait (or the reason there is none), and the generic start both gait searches use.

`solve_orbit` (`tslip_mj.analysis.orbit`) and `run_controller` (`tslip_mj.analysis.controller_run`) both give a
`Gait`: status and reason, the periodic apex state, the touch-down and VP angles, the Floquet multipliers of
the closed-loop return map, the recorded steady step and its metrics. A condition with no gait is a `Gait` with a
failure status and a reason; no exception escapes for a physical failure.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..controllers.state import ApexState
from ..controllers.supervisor import PaperControllerParams
from ..controllers.two_phase import TwoPhaseParams
from ..core.params import TSLIPParams
from ..core.sim import StepResult
from ..core.status import Status
from .section import Section


@dataclass
class Gait:
    """A steady gait (or the reason there is none)."""

    status: Status
    reason: str
    params: TSLIPParams
    speed: float
    r_vp: float
    theta_des: float
    method: str
    apex: ApexState | None = None
    theta_td: float = math.nan
    theta_vp: float = math.nan
    floquet: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=complex))
    floquet_open_loop: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=complex))
    step: StepResult | None = None
    metrics: dict[str, float] = field(default_factory=dict)
    map_evaluations: int = 0  # apex-to-apex steps simulated by the return-map solver (Newton and Jacobians)
    controller_steps: int = 0  # steps the paper's controller ran (method "controller"; 0 for "orbit")
    residual: float = math.nan
    controller: PaperControllerParams | TwoPhaseParams | None = None  # gains used (TwoPhaseParams: designed)
    controller_variant: str = ""  # method "controller": the law that ran ("paper", "paper+dw", "paper+ladder", ...)
    jacobian: np.ndarray | None = None  # d(y', xdot', theta', theta_dot', mean theta)/d(state, theta_td, theta_vp)
    history: list[dict[str, float]] = field(default_factory=list)
    section: Section = field(default_factory=Section)  # the model and gait (the monopod's running by default)
    procedure: dict | None = None  # method "controller" by the designed procedure: what ran and what it knew

    @property
    def ok(self) -> bool:
        return self.status is Status.OK

    @property
    def floquet_abs_max(self) -> float:
        return float(np.max(np.abs(self.floquet))) if self.floquet.size else math.nan


WALK_TOUCHDOWN_DEG = 69.0  # deg: the angle of attack of spring-mass walking (Geyer et al. 2006; Maus et al. 2010)
WALK_COMPRESSION = 0.02  # of l0: the stance leg's compression at the vertical leg orientation in those gaits


def initial_guess(speed: float, theta_des: float, section=None, params=None) -> tuple[ApexState, float]:
    """A start for either method, scaled with the leg (`params`; Table I by default): for running the touch-down
    angle interpolated over the Froude-equivalent speed v / sqrt(l0 / 1 m) and the apex 0.96 l0 + r_HC high; for
    walking (`section.walking`) the section state with the stance leg vertical and slightly compressed."""
    l0, r_hc = (params.l0, params.r_hc) if params is not None else (1.0, 0.1)
    if section is not None and section.walking:
        y = l0 * (1.0 - WALK_COMPRESSION) + r_hc * math.cos(theta_des)
        return ApexState(y=y, x_dot=speed, theta=theta_des, theta_dot=0.0), math.radians(WALK_TOUCHDOWN_DEG)
    v_eq = speed / math.sqrt(l0)  # the same Froude number v^2 / (g l0) on a 1 m leg
    theta_td = math.radians(np.interp(v_eq, [3.0, 4.0, 7.0, 10.0], [70.0, 68.5, 65.0, 62.0]))
    return ApexState(y=0.96 * l0 + r_hc, x_dot=speed, theta=theta_des, theta_dot=0.0), theta_td
