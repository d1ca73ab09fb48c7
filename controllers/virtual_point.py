"""Virtual-point (VP) hip torque: redirect the ground reaction force through a point V near the CoM.

Conventions (docs/conventions.md): V = C + r_vp * (-sin(phi), cos(phi)) with phi = theta + theta_vp for
r_vp > 0 (VP above the CoM, angle in the trunk frame) and phi = theta_vp for r_vp < 0 (VP below, angle in the
world frame); r_vp = 0 puts V at the CoM. With the leg unit vector e (foot -> hip) and beta the signed angle from
e to r_FV = V - F, the massless leg makes the GRF F_a*e + (tau/l)*e_perp, so tau = F_a * l * tan(beta) makes it
parallel to r_FV (Eq. 3 of the paper, written with tan(beta) = (e x r_FV) / (e . r_FV)).

`vp_position` and `vp_torque` are plain functions of floats: the Python stance law calls them, and the native
stance law compiles the very same functions (`tslip_mj.core.native`), so the law exists once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .state import StanceState
from .validation import check_range

R_VP_LIMIT = 2.0  # m: a VP further than this from the CoM is outside any sensible running posture


@dataclass(frozen=True)
class VirtualPoint:
    """A VP target: radius r_vp (m; > 0 above, < 0 below the CoM) and angle theta_vp (rad)."""

    r_vp: float
    theta_vp: float = 0.0

    def __post_init__(self) -> None:
        # stored as checked floats: -0.0 becomes 0.0, the VP at the CoM
        object.__setattr__(self, "r_vp", check_range("r_vp", self.r_vp, -R_VP_LIMIT, R_VP_LIMIT, "m"))
        object.__setattr__(self, "theta_vp", check_range("theta_vp", self.theta_vp, -math.pi, math.pi, "rad"))

    @property
    def frame(self) -> str:
        """'body' for a VP above the CoM, 'world' for one below (or at) it."""
        return "body" if self.r_vp > 0 else "world"


def vp_position(com_x: float, com_y: float, theta: float, r_vp: float, theta_vp: float) -> tuple[float, float]:
    """World position (m) of the VP of radius r_vp and angle theta_vp for a trunk at (com_x, com_y, theta)."""
    phi = theta + theta_vp if r_vp > 0 else theta_vp
    return com_x - r_vp * math.sin(phi), com_y + r_vp * math.cos(phi)


def vp_torque(
    com_x: float,
    com_y: float,
    theta: float,
    hip_x: float,
    hip_y: float,
    foot_x: float,
    foot_y: float,
    l: float,
    f_axial: float,
    r_vp: float,
    theta_vp: float,
    tau_max: float,
) -> float:
    """Hip torque (N m, trunk on leg, CCW) that points the GRF at the VP, saturated at +-tau_max.

    The law is singular where r_FV is perpendicular to the leg (e . r_FV -> 0): wherever the exact torque
    would exceed tau_max, and where the VP lies at or beyond that perpendicular (e . r_FV <= 0, where no GRF
    with a pushing leg can point at it), the torque is tau_max with the sign of F_a * (e x r_FV): the sign
    that turns the GRF towards the VP, continuous with the exact law on the side it is defined. A leg without
    force (F_a = 0) gets no torque.
    """
    ex, ey = (hip_x - foot_x) / l, (hip_y - foot_y) / l
    vx, vy = vp_position(com_x, com_y, theta, r_vp, theta_vp)
    rx, ry = vx - foot_x, vy - foot_y
    cross = ex * ry - ey * rx
    dot = ex * rx + ey * ry
    num = f_axial * l * cross
    if num == 0.0:
        return 0.0
    if dot <= 0.0 or abs(num) >= tau_max * dot:
        return math.copysign(tau_max, num)
    return num / dot


def virtual_point_position(com_x: float, com_y: float, theta: float, vp: VirtualPoint) -> tuple[float, float]:
    """`vp_position` for a `VirtualPoint`."""
    return vp_position(com_x, com_y, theta, vp.r_vp, vp.theta_vp)


def virtual_point_torque(s: StanceState, vp: VirtualPoint, tau_max: float) -> float:
    """`vp_torque` for a `StanceState` and a `VirtualPoint`."""
    return vp_torque(
        s.com_x, s.com_y, s.theta, s.hip_x, s.hip_y, s.foot_x, s.foot_y, s.l, s.f_axial, vp.r_vp, vp.theta_vp, tau_max
    )
