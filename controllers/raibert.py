"""Extended Raibert law for the touch-down leg angle (Sec. III of the paper, unnumbered equation).

theta_L,i = theta_L,i-1 + k_xdot0*(xdot_i - xdot_0) + k_xdot*(xdot_i - xdot_i-1) + k_y*(y_i - y_i-1),
with apex values. theta_L is measured from the ground on the forward side, so a smaller angle puts the foot
further ahead; the default gains are negative: running too fast flattens the leg and brakes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .state import ApexState
from .validation import check_range

THETA_TD_MIN = math.radians(30.0)
THETA_TD_MAX = math.radians(90.0)


@dataclass(frozen=True)
class RaibertGains:
    k_xdot0: float = -0.02  # rad / (m/s), integral of the speed error
    k_xdot: float = -0.10  # rad / (m/s), step-to-step speed change
    k_y: float = 0.0  # rad / m, step-to-step apex height change

    def __post_init__(self) -> None:
        for name in ("k_xdot0", "k_xdot", "k_y"):
            check_range(name, getattr(self, name), -10.0, 10.0)


def raibert_update(theta_td: float, apex: ApexState, prev: ApexState, xdot_target: float, g: RaibertGains) -> float:
    """Next touch-down angle (rad), clipped to [30, 90] degrees."""
    return raibert_angle(theta_td, apex.x_dot, apex.y, prev.x_dot, prev.y, xdot_target, g.k_xdot0, g.k_xdot, g.k_y)


def raibert_angle(
    theta_td: float,
    x_dot: float,
    y: float,
    prev_x_dot: float,
    prev_y: float,
    xdot_target: float,
    k_xdot0: float,
    k_xdot: float,
    k_y: float,
) -> float:
    """`raibert_update` of plain floats (compiled code calls it: `tslip_mj.core.jit.PLAIN_MODULES`)."""
    new = theta_td + k_xdot0 * (x_dot - xdot_target) + k_xdot * (x_dot - prev_x_dot) + k_y * (y - prev_y)
    return min(max(new, THETA_TD_MIN), THETA_TD_MAX)


class RaibertState:
    """Persistent state of the law: the current touch-down angle and the previous apex."""

    def __init__(self, theta_td: float) -> None:
        self.theta_td0 = theta_td
        self.theta_td = theta_td
        self.prev: ApexState | None = None

    def reset(self) -> None:
        self.theta_td = self.theta_td0
        self.prev = None

    def update(self, apex: ApexState, xdot_target: float, gains: RaibertGains) -> float:
        prev = apex if self.prev is None else self.prev
        self.theta_td = raibert_update(self.theta_td, apex, prev, xdot_target, gains)
        self.prev = apex
        return self.theta_td
