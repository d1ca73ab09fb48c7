"""The per-physics-step laws: leg damper and hip torque, evaluated at every integrator stage.

`damper_force` and `stance_forces` are plain functions of floats and hold the whole law: the Python
`StanceLaw` below calls them with its settings, and the native callbacks (`tslip_mj.core.native`) compile the
same functions and call them with the settings kept in `mjData.userdata`. So the law exists once, and the two
paths give the same bits (tests/test_native.py).

`StanceLaw` is the Python side of one simulation's law: its settings (properties written through to userdata
when bound to a native data), the controllers' view of the state, and the two callbacks MuJoCo runs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from ..controllers.pid import PIDGains, pid_hip_torque, saturate, vp_pid_split
from ..controllers.state import StanceState
from ..controllers.virtual_point import VirtualPoint, vp_torque
from . import layout
from .model import TSLIPModel


def damper_force(l: float, ldot: float, c: float, l0: float, bilinear: bool) -> float:
    """Axial damper force (N, positive pushes): -c*ldot*(l0 - l) (bilinear, Eq. 5) or -c*ldot (linear)."""
    if bilinear:
        return -c * ldot * (l0 - l)
    return -c * ldot


def stance_forces(
    k: float,
    c: float,
    l0: float,
    r_hc: float,
    bilinear: bool,
    tau_max: float,
    x: float,
    y: float,
    theta: float,
    omega: float,
    l: float,
    ldot: float,
    psi: float,
    r_vp: float,
    theta_vp: float,
    pid_on: bool,
    kp: float,
    kd: float,
    ki: float,
    pid_integral: float,
    theta_des: float,
    ext_on: bool,
    tau_ext: float,
) -> tuple[float, float, float, float]:
    """(f_spring, f_damper, tau_vp, tau_pid) of the stance law at one state (N, N m).

    Morphology (k, c, l0, r_hc, bilinear) and the torque limit; the trunk CoM (x, y), pitch and its rate; the
    leg length, its rate and absolute angle psi; the VP, the PID (gains, integral, desired pitch) and an external
    hip torque that replaces VP + PID when `ext_on`. The hip torque is tau_vp + tau_pid (see `StanceForces`).
    """
    hip_x, hip_y = x + r_hc * math.sin(theta), y - r_hc * math.cos(theta)
    foot_x, foot_y = hip_x + l * math.sin(psi), hip_y - l * math.cos(psi)
    f_spring = k * (l0 - l)
    f_damper = damper_force(l, ldot, c, l0, bilinear)
    if ext_on:  # the external torque replaces VP + PID: the state does not enter it
        return f_spring, f_damper, 0.0, saturate(tau_ext, tau_max)
    tau_vp = vp_torque(x, y, theta, hip_x, hip_y, foot_x, foot_y, l, f_spring + f_damper, r_vp, theta_vp, tau_max)
    tau_pid = 0.0
    if pid_on:
        tau_pid = pid_hip_torque(theta, omega, pid_integral, kp, kd, ki, theta_des, 0.0)
        tau_vp, tau_pid = vp_pid_split(tau_vp, tau_pid, tau_max)
    return f_spring, f_damper, tau_vp, tau_pid


@dataclass(frozen=True)
class StanceForces:
    """The parts of the leg and hip action at one state (N, N m).

    `tau_vp` is the VP torque and `tau_pid` everything the hip adds to it: the PID correction (after the sum is
    saturated), or, with `StanceLaw.tau_external` set, the whole saturated external torque (`tau_vp` is then 0).
    So `tau_hip = tau_vp + tau_pid` is always the applied hip torque, as the metrics' powers and works assume.
    """

    f_spring: float
    f_damper: float
    tau_vp: float
    tau_pid: float

    @property
    def f_axial(self) -> float:
        return self.f_spring + self.f_damper

    @property
    def tau_hip(self) -> float:
        return self.tau_vp + self.tau_pid


class StanceLaw:
    """Hip torque (VP + optional PID, or an external torque) and leg damper of one simulation. Active only in stance."""

    def __init__(self, tmodel: TSLIPModel) -> None:
        self.tmodel = tmodel
        p = tmodel.params
        self._k, self._c, self._l0, self._r_hc = p.k, p.c, p.l0, p.r_hc
        self._bilinear = p.damping == "bilinear"
        self._tau_max = tmodel.config.tau_max
        self._stance = False
        self._vp = VirtualPoint(0.0)
        self._pid: PIDGains | None = None
        self._pid_integral = 0.0
        self._theta_des = 0.0
        self._tau_external: float | None = None
        self._userdata: np.ndarray | None = None  # the bound data's settings slots (native law), or None

    # --- settings (written through to userdata when bound to a native data) -----------------------------
    @property
    def stance(self) -> bool:
        return self._stance

    @stance.setter
    def stance(self, value: bool) -> None:
        self._stance = bool(value)
        self._sync()

    @property
    def vp(self) -> VirtualPoint:
        return self._vp

    @vp.setter
    def vp(self, value: VirtualPoint) -> None:
        self._vp = value
        self._sync()

    @property
    def pid(self) -> PIDGains | None:
        return self._pid

    @pid.setter
    def pid(self, value: PIDGains | None) -> None:
        self._pid = value
        self._sync()

    @property
    def pid_integral(self) -> float:
        """Integral of the pitch error (rad s); constant over a physics step."""
        return self._pid_integral

    @pid_integral.setter
    def pid_integral(self, value: float) -> None:
        self._pid_integral = float(value)
        if self._userdata is not None:
            self._userdata[layout.S_PID_INTEGRAL] = self._pid_integral

    @property
    def theta_des(self) -> float:
        return self._theta_des

    @theta_des.setter
    def theta_des(self, value: float) -> None:
        self._theta_des = float(value)
        self._sync()

    @property
    def tau_external(self) -> float | None:
        """Hip torque set from outside (N m, trunk on leg, CCW), saturated at tau_max; None: VP + PID decide."""
        return self._tau_external

    @tau_external.setter
    def tau_external(self, value: float | None) -> None:
        if value is not None:
            value = float(value)
            if not math.isfinite(value):
                raise ValueError(f"tau_external = {value!r} N m must be a finite torque or None")
        self._tau_external = value
        if self._userdata is not None:  # two slots, not _sync: an env sets this at every control step
            self._userdata[layout.S_EXT_ON] = 0.0 if value is None else 1.0
            self._userdata[layout.S_TAU_EXT] = 0.0 if value is None else value

    def configure(self, vp: VirtualPoint, pid: PIDGains | None, theta_des: float, pid_integral: float) -> None:
        """Set the hip law of a step at once (one write of the userdata settings)."""
        self._vp, self._pid, self._theta_des = vp, pid, float(theta_des)
        self._pid_integral = float(pid_integral)
        self._sync()

    @property
    def native(self) -> bool:
        """True when this law's settings are in its data's userdata (the native callbacks can run it)."""
        return self._userdata is not None

    def bind_native(self, data: mujoco.MjData) -> None:
        """Keep `data.userdata` equal to this law's settings from now on (the model must reserve the slots)."""
        if data.userdata.size < layout.USERDATA_SIZE:
            raise layout.NativeUnavailable(
                f"the model reserves {data.userdata.size} userdata slots, the native law needs {layout.USERDATA_SIZE}"
            )
        self._userdata = data.userdata[: layout.N_SETTINGS]
        self._sync()

    def _sync(self) -> None:
        """Write all settings (and the tag) into userdata: also restores them after an mj_resetData."""
        if self._userdata is not None:
            self._userdata[:] = layout.settings_block(
                self.tmodel,
                self._stance,
                self._vp,
                self._pid,
                self._pid_integral,
                self._theta_des,
                self._tau_external,
            )

    def damper_force(self, l: float, ldot: float) -> float:
        """Axial damper force (N, positive pushes) of this leg at length l and rate ldot."""
        return damper_force(l, ldot, self._c, self._l0, self._bilinear)

    def stance_state(self, data: mujoco.MjData) -> tuple[StanceState, float]:
        """The controllers' view of the state, and the leg rate ldot."""
        tm = self.tmodel
        trunk, leg = tm.trunk_state(data), tm.leg_state(data)
        hx, hy = tm.hip_position(trunk.x, trunk.y, trunk.theta)
        fx, fy = hx + leg.l * math.sin(leg.psi), hy - leg.l * math.cos(leg.psi)
        f_axial = self._k * (self._l0 - leg.l) + self.damper_force(leg.l, leg.ldot)
        return StanceState(trunk.x, trunk.y, trunk.theta, trunk.omega, hx, hy, fx, fy, leg.l, f_axial), leg.ldot

    def forces(self, data: mujoco.MjData) -> StanceForces:
        """The spring, damper and hip parts the law applies at the state in `data` (zero in flight)."""
        if not self._stance:
            return StanceForces(0.0, 0.0, 0.0, 0.0)
        tm = self.tmodel
        trunk, leg = tm.trunk_state(data), tm.leg_state(data)
        pid, vp, ext = self._pid, self._vp, self._tau_external
        return StanceForces(
            *stance_forces(
                self._k,
                self._c,
                self._l0,
                self._r_hc,
                self._bilinear,
                self._tau_max,
                trunk.x,
                trunk.y,
                trunk.theta,
                trunk.omega,
                leg.l,
                leg.ldot,
                leg.psi,
                vp.r_vp,
                vp.theta_vp,
                pid is not None,
                pid.kp if pid is not None else 0.0,
                pid.kd if pid is not None else 0.0,
                pid.ki if pid is not None else 0.0,
                self._pid_integral,
                self._theta_des,
                ext is not None,
                ext if ext is not None else 0.0,
            )
        )

    # --- what the MuJoCo callbacks run ------------------------------------------------------------------
    def control(self, data: mujoco.MjData) -> None:
        ids = self.tmodel.ids
        if not self._stance:
            data.ctrl[ids.act_hip] = 0.0
            return
        data.ctrl[ids.act_hip] = self.forces(data).tau_hip

    def passive(self, data: mujoco.MjData) -> None:
        if not self._stance:
            return
        ids = self.tmodel.ids
        l = self._l0 + data.qpos[ids.qleg]
        data.qfrc_passive[ids.vleg] += self.damper_force(l, data.qvel[ids.vleg])
