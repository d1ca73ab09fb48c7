"""PID trunk-pitch stabiliser added to the VP torque while the gait settles (Eq. 6 of the paper).

Eq. 6 is the torque that pitches the trunk towards theta_des. The hip torque of this code is the torque of
the trunk on the leg (docs/conventions.md), whose reaction acts on the trunk, so the hip torque is Eq. 6 negated.
`pid_hip_torque` and `saturate` are plain functions of floats, compiled unchanged for the native stance law.
"""

from __future__ import annotations

from dataclasses import dataclass

from .validation import check_range


@dataclass(frozen=True)
class PIDGains:
    kp: float = 600.0  # N m / rad
    kd: float = 60.0  # N m s / rad
    ki: float = 0.0  # N m / (rad s)

    def __post_init__(self) -> None:
        for name in ("kp", "kd", "ki"):
            check_range(name, getattr(self, name), 0.0, 1e7)


def saturate(value: float, limit: float) -> float:
    """value clipped to [-limit, limit] (Python's min(max(value, -limit), limit), written out for numba)."""
    if -limit > value:
        value = -limit
    if limit < value:
        value = limit
    return value


def pid_hip_torque(
    theta: float, omega: float, integral: float, kp: float, kd: float, ki: float, theta_des: float, omega_des: float
) -> float:
    """Hip torque on the leg (N m) whose reaction on the trunk is kp*e + kd*e_dot + ki*integral (Eq. 6)."""
    return -kp * (theta_des - theta) - kd * (omega_des - omega) - ki * integral


def vp_pid_split(tau_vp: float, tau_pid: float, tau_max: float) -> tuple[float, float]:
    """(tau_vp, tau_pid) with the sum saturated at +-tau_max; tau_pid carries whatever the saturation removes."""
    total = saturate(tau_vp + tau_pid, tau_max)
    return tau_vp, total - tau_vp


def pid_torque(
    theta: float, omega: float, integral: float, gains: PIDGains, theta_des: float, omega_des: float = 0.0
) -> float:
    """`pid_hip_torque` with the gains of a `PIDGains`."""
    return pid_hip_torque(theta, omega, integral, gains.kp, gains.kd, gains.ki, theta_des, omega_des)


class PIDState:
    """The integral of the pitch error (rad s), accumulated over stance, one physics step at a time."""

    def __init__(self) -> None:
        self.integral = 0.0

    def reset(self) -> None:
        self.integral = 0.0

    def accumulate(self, theta_des: float, theta_a: float, theta_b: float, dt: float) -> None:
        self.integral += 0.5 * ((theta_des - theta_a) + (theta_des - theta_b)) * dt
