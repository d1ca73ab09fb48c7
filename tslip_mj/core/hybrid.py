"""The vocabulary of the hybrid machine, shared by the Python machine (`sim`) and the native one (`machine`).

Phases, the result of an apex-to-apex step, the health limits of a step and the ways a step can fail.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np

from ..controllers.state import ApexState
from ..controllers.virtual_point import VirtualPoint
from .status import Status

# Health limits of a step: beyond them the runner has fallen or the integration has diverged.
FALL_PITCH = math.radians(80.0)  # rad, |trunk pitch| beyond which the trunk has fallen over
FALL_HIP_HEIGHT = 0.3  # of l0: a hip lower than this has collapsed
DIVERGED_SPEED = 1e3  # m/s and rad/s: velocities beyond this mean the integration diverged
HEALTH_CHECK_EVERY = 8  # physics steps between health checks (a fall takes far longer than 8 steps)
LOCATE_MAX_ITER = 100  # false-position iterations per event (the bracket shrinks to event_tol in far fewer)
STEP_EPS = 1e-9  # of the timestep: a time left shorter than this ends advance_for (rounding of the sums)
RISER_TOL = 1e-6  # m: a located touch-down this far below the ground under the foot met the face of a step


def fail_reason(kind: str, value: float) -> str:
    """Why the hybrid model cannot go on, for the three ways `advance` can fail."""
    if kind == "foot_below":
        return f"foot {-value:.4f} m below the ground in descent: no touch-down"
    if kind == "riser":
        return f"the foot met the face of a step {-value:.4f} m below its top: tripped"
    return f"touch-down with the leg lengthening at {value:.3g} m/s (the hip moves away from the foot): no stance"


class Phase(enum.Enum):
    DESCENT = "descent"  # flight after apex, looking for touch-down
    STANCE = "stance"
    ASCENT = "ascent"  # flight after take-off, looking for apex


@dataclass
class StepResult:
    """Outcome of one apex-to-apex step."""

    status: Status
    reason: str
    start: ApexState
    end: ApexState | None
    theta_td: float  # rad, touch-down angle used
    vp: VirtualPoint
    t_td: float = math.nan  # s, from the start apex
    t_to: float = math.nan
    t_end: float = math.nan
    mean_theta: float = math.nan  # rad, time mean over the step
    td_foot_x: float = math.nan  # m, world
    series: dict[str, np.ndarray] | None = None
    events: list[tuple[float, str]] = field(default_factory=list)
    # recorded steps: row of `series` at each event, on the side of the phase it starts (touch-down: the first
    # stance sample; take-off: the first flight sample; apex: the last sample)
    event_rows: dict[str, int] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.status is Status.OK
