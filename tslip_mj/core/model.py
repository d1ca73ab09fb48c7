"""Build the MuJoCo model from the MJCF files and the parameter dataclasses; name its state.

`build_spec` is the one place where TSLIPParams and SimConfig numbers enter the model. `TSLIPModel` looks up
every id once by name and is the only code that knows which qpos/qvel entry is which: it hands out the trunk and
leg states as named tuples.
"""

from __future__ import annotations

import ctypes
import threading
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import NamedTuple

import mujoco
import numpy as np

from . import kinematics
from .layout import (
    ACTUATOR_HIP,
    ANCHOR_BODY,
    EQUALITY_STANCE,
    GROUND_FAR_BODY,
    GROUND_NEAR_BODY,
    JOINT_HIP,
    JOINT_LEG,
    JOINT_PITCH,
    JOINT_X,
    JOINT_Z,
    SHANK_BODY,
    SITE_COM,
    SITE_FOOT,
    SITE_HIP,
    THIGH_BODY,
    TRUNK_BODY,
    USERDATA_SIZE,
)
from .params import SimConfig, TSLIPParams

# MuJoCo stages this model does not use: no contacts (the stance foot is a connect constraint), no limits, no
# friction loss, no sensors, no joint damping (the damper is the passive callback), one equality (no islands).
_D = mujoco.mjtDisableBit
UNUSED_STAGES = int(
    _D.mjDSBL_CONTACT
    | _D.mjDSBL_FRICTIONLOSS
    | _D.mjDSBL_LIMIT
    | _D.mjDSBL_MIDPHASE
    | _D.mjDSBL_FILTERPARENT
    | _D.mjDSBL_EULERDAMP
    | _D.mjDSBL_SENSOR
    | _D.mjDSBL_NATIVECCD
    | _D.mjDSBL_MULTICCD
    | _D.mjDSBL_CLAMPCTRL
    | _D.mjDSBL_ISLAND
    | _D.mjDSBL_DAMPER
)
SPRING_BIT = int(_D.mjDSBL_SPRING)  # set in flight: the massless leg at rest length carries no force there

_INTEGRATORS = {
    "RK4": mujoco.mjtIntegrator.mjINT_RK4,
    "Euler": mujoco.mjtIntegrator.mjINT_EULER,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
}


def models_dir() -> Path:
    """Folder holding the MJCF files (the repository's `models/`, installed as `tslip_mj.models`)."""
    return Path(str(resources.files("tslip_mj.models")))


def scene_path() -> Path:
    return models_dir() / "scene.xml"


def build_spec(params: TSLIPParams, config: SimConfig) -> mujoco.MjSpec:
    """Load the scene and write every physical and numerical number into it."""
    spec = mujoco.MjSpec.from_file(str(scene_path()))
    spec.option.timestep = config.timestep
    spec.option.integrator = _INTEGRATORS[config.integrator]
    spec.option.gravity = [0.0, 0.0, -params.g]
    spec.option.disableflags |= UNUSED_STAGES  # bit-identical results, about 0.8x the cost of a step

    trunk = spec.body(TRUNK_BODY)
    trunk.mass = params.m
    trunk.ipos = [0.0, 0.0, 0.0]
    trunk.inertia = [params.J, params.J, params.J]
    trunk.explicitinertial = True
    trunk.pos = [0.0, 0.0, params.l0 + params.r_hc]

    thigh = spec.body(THIGH_BODY)
    thigh.pos = [0.0, 0.0, -params.r_hc]
    thigh.mass = config.leg_mass
    thigh.ipos = [0.0, 0.0, 0.0]
    thigh.inertia = [config.leg_inertia] * 3
    thigh.explicitinertial = True

    shank = spec.body(SHANK_BODY)
    shank.pos = [0.0, 0.0, -params.l0]
    shank.mass = config.foot_mass
    shank.ipos = [0.0, 0.0, 0.0]
    shank.inertia = [config.leg_inertia] * 3
    shank.explicitinertial = True

    leg = spec.joint(JOINT_LEG)
    leg.stiffness = [params.k, 0.0, 0.0]  # spring k*(l0 - l) along the leg; springref 0 is l = l0
    leg.springref = 0.0

    # Visual extents follow the morphology (no physics): trunk capsule around the CoM, leg halves.
    spec.geom("trunk").fromto = [0.0, 0.0, -params.r_hc, 0.0, 0.0, 0.5 * params.l0]
    spec.geom("leg_upper").fromto = [0.0, 0.0, 0.0, 0.0, 0.0, -0.55 * params.l0]
    spec.geom("leg_lower").fromto = [0.0, 0.0, 0.0, 0.0, 0.0, 0.55 * params.l0]
    spec.site(SITE_FOOT).pos = [0.0, 0.0, 0.0]
    spec.site("trunk_top").pos = [0.0, 0.0, 0.5 * params.l0]

    spec.nuserdata = USERDATA_SIZE  # per-simulation settings of the stance law (tslip_mj.core.layout)

    eq = spec.equality(EQUALITY_STANCE)
    eq.solref = [config.constraint_timeconst_steps * config.timestep, 1.0]
    d = config.constraint_impedance
    eq.solimp = [d, d, 0.001, 0.5, 2.0]
    return spec


CALLBACK_LOCK = threading.RLock()
"""Held while MuJoCo's process-global callbacks are changed (here and in `tslip_mj.core.callbacks`)."""


def _is_native(callback: object) -> bool:
    return callback is None or isinstance(callback, ctypes._CFuncPtr)


def compile_spec(spec: mujoco.MjSpec) -> mujoco.MjModel:
    """Compile a spec while simulations may be stepping in other threads.

    The compiler runs forward passes on an internal mjData. Native callbacks (the package's own, found by
    their userdata tag) leave that data alone and stay installed, so other threads keep their law. Python
    callbacks cannot be called with it: they are lifted for the compilation, under `CALLBACK_LOCK`, and put
    back (a thread stepping with the Python law meanwhile would miss its law: the Python law is the fallback).
    """
    with CALLBACK_LOCK:
        control, passive = mujoco.get_mjcb_control(), mujoco.get_mjcb_passive()
        if _is_native(control) and _is_native(passive):
            return spec.compile()
        mujoco.set_mjcb_control(None)
        mujoco.set_mjcb_passive(None)
        try:
            return spec.compile()
        finally:
            mujoco.set_mjcb_control(control)
            mujoco.set_mjcb_passive(passive)


def build_model(params: TSLIPParams, config: SimConfig) -> mujoco.MjModel:
    return compile_spec(build_spec(params, config))


@dataclass(frozen=True)
class Ids:
    """Indices looked up once by name."""

    qx: int
    qz: int
    qpitch: int
    qhip: int
    qleg: int
    vx: int
    vz: int
    vpitch: int
    vhip: int
    vleg: int
    act_hip: int
    eq_stance: int
    mocap_anchor: int
    mocap_ground_near: int
    mocap_ground_far: int
    site_foot: int
    site_hip: int
    site_com: int
    body_trunk: int
    body_thigh: int
    body_shank: int


def lookup_ids(model: mujoco.MjModel) -> Ids:
    def j(name: str) -> mujoco._structs._MjModelJointViews:
        return model.joint(name)

    anchor = model.body(ANCHOR_BODY)
    return Ids(
        qx=int(j(JOINT_X).qposadr[0]),
        qz=int(j(JOINT_Z).qposadr[0]),
        qpitch=int(j(JOINT_PITCH).qposadr[0]),
        qhip=int(j(JOINT_HIP).qposadr[0]),
        qleg=int(j(JOINT_LEG).qposadr[0]),
        vx=int(j(JOINT_X).dofadr[0]),
        vz=int(j(JOINT_Z).dofadr[0]),
        vpitch=int(j(JOINT_PITCH).dofadr[0]),
        vhip=int(j(JOINT_HIP).dofadr[0]),
        vleg=int(j(JOINT_LEG).dofadr[0]),
        act_hip=model.actuator(ACTUATOR_HIP).id,
        eq_stance=model.equality(EQUALITY_STANCE).id,
        mocap_anchor=int(model.body_mocapid[anchor.id]),
        mocap_ground_near=int(model.body_mocapid[model.body(GROUND_NEAR_BODY).id]),
        mocap_ground_far=int(model.body_mocapid[model.body(GROUND_FAR_BODY).id]),
        site_foot=model.site(SITE_FOOT).id,
        site_hip=model.site(SITE_HIP).id,
        site_com=model.site(SITE_COM).id,
        body_trunk=model.body(TRUNK_BODY).id,
        body_thigh=model.body(THIGH_BODY).id,
        body_shank=model.body(SHANK_BODY).id,
    )


class TrunkState(NamedTuple):
    """Trunk CoM position and velocity and pitch (planar: x forward, y up; pitch CCW, backward positive)."""

    x: float  # m
    y: float  # m
    theta: float  # rad
    vx: float  # m/s
    vy: float  # m/s
    omega: float  # rad/s


class LegState(NamedTuple):
    """Leg length and its rate, absolute leg angle from the downward vertical (positive: foot ahead) and its rate."""

    l: float  # m
    ldot: float  # m/s
    psi: float  # rad
    psi_dot: float  # rad/s


class TSLIPModel:
    """A compiled model with named access to the template's state.

    Planar coordinates: x forward, y up (MuJoCo's z). The trunk pitch theta and the absolute leg angle
    psi = theta + q_hip are counter-clockwise positive; psi = 0 is a leg hanging straight down, and the
    touch-down angle theta_L of the spec (from the ground, forward side) is psi = pi/2 - theta_L.
    """

    def __init__(self, params: TSLIPParams, config: SimConfig | None = None) -> None:
        self.params = params
        self.config = config if config is not None else SimConfig()
        self.model = build_model(params, self.config)
        self.ids = lookup_ids(self.model)
        # The trunk body frame starts at (0, 0, l0 + r_hc); slide joints measure from there.
        self.z0 = params.l0 + params.r_hc

    # --- trunk -------------------------------------------------------------------------------------------
    def trunk_state(self, data: mujoco.MjData) -> TrunkState:
        """The trunk CoM and pitch."""
        i, q, v = self.ids, data.qpos, data.qvel
        return TrunkState(
            float(q[i.qx]),
            float(q[i.qz]) + self.z0,
            float(q[i.qpitch]),
            float(v[i.vx]),
            float(v[i.vz]),
            float(v[i.vpitch]),
        )

    def set_trunk_state(
        self, data: mujoco.MjData, x: float, y: float, theta: float, vx: float, vy: float, omega: float
    ) -> None:
        i = self.ids
        data.qpos[i.qx], data.qpos[i.qz], data.qpos[i.qpitch] = x, y - self.z0, theta
        data.qvel[i.vx], data.qvel[i.vz], data.qvel[i.vpitch] = vx, vy, omega

    def hip_position(self, x: float, y: float, theta: float) -> tuple[float, float]:
        return kinematics.hip_position(x, y, theta, self.params.r_hc)

    # --- leg ---------------------------------------------------------------------------------------------
    def leg_state(self, data: mujoco.MjData) -> LegState:
        """Leg length and rate, absolute leg angle and rate."""
        i, q, v = self.ids, data.qpos, data.qvel
        return LegState(
            self.params.l0 + float(q[i.qleg]),
            float(v[i.vleg]),
            float(q[i.qpitch] + q[i.qhip]),
            float(v[i.vpitch] + v[i.vhip]),
        )

    def place_leg(self, data: mujoco.MjData, psi: float) -> None:
        """Flight: put the massless leg at rest length and absolute angle psi, not rotating in the world."""
        i = self.ids
        data.qpos[i.qleg] = 0.0
        data.qvel[i.vleg] = 0.0
        data.qpos[i.qhip] = psi - data.qpos[i.qpitch]
        data.qvel[i.vhip] = -data.qvel[i.vpitch]

    def foot_position(self, data: mujoco.MjData) -> tuple[float, float]:
        """Foot from the kinematic chain (not from the constraint anchor)."""
        trunk, leg = self.trunk_state(data), self.leg_state(data)
        return kinematics.foot_position(trunk.x, trunk.y, trunk.theta, self.params.r_hc, leg.l, leg.psi)

    def pin_foot(self, data: mujoco.MjData) -> tuple[float, float]:
        """Touch-down: anchor the foot where it is and give the leg joints the rates of a fixed foot."""
        fx, fy = self.foot_position(data)
        i = self.ids
        data.mocap_pos[i.mocap_anchor] = [fx, 0.0, fy]
        data.eq_active[i.eq_stance] = 1
        x, y, th, vx, vy, om = self.trunk_state(data)
        ldot, psi_dot = kinematics.pinned_leg_rates(
            x, y, th, vx, vy, om, self.params.r_hc, self.leg_state(data).l, fx, fy
        )
        data.qvel[i.vleg] = ldot
        data.qvel[i.vhip] = psi_dot - om
        return fx, fy

    def release_foot(self, data: mujoco.MjData) -> None:
        data.eq_active[self.ids.eq_stance] = 0

    def set_leg_spring(self, on: bool) -> None:
        """The leg spring acts in stance only: in flight the massless leg is at rest length and carries nothing,
        but MuJoCo's leg joints would couple the spring to the trunk inside an RK4 step."""
        if on:
            self.model.opt.disableflags &= ~SPRING_BIT
        else:
            self.model.opt.disableflags |= SPRING_BIT

    @property
    def ground_half_length(self) -> float:
        """m: how far each ground box reaches from its centre."""
        return float(self.model.geom(GROUND_NEAR_BODY).size[0])

    def place_ground(self, data: mujoco.MjData, x_edge: float, level_near: float, level_far: float) -> None:
        """Draw the ground: the level `level_near` up to x_edge and `level_far` beyond (the two ground boxes)."""
        half = self.model.geom(GROUND_NEAR_BODY).size
        data.mocap_pos[self.ids.mocap_ground_near] = [x_edge - half[0], 0.0, level_near - half[2]]
        data.mocap_pos[self.ids.mocap_ground_far] = [x_edge + half[0], 0.0, level_far - half[2]]

    def anchor_position(self, data: mujoco.MjData) -> tuple[float, float]:
        p = data.mocap_pos[self.ids.mocap_anchor]
        return float(p[0]), float(p[2])

    def constraint_grf(self, data: mujoco.MjData) -> tuple[float, float]:
        """GRF (x, y) the pinned foot passes to the leg, from the connect constraint's force.

        Needs a forward pass at this state. The foot body's own weight (its mass is a numerical device, the
        template's leg is massless) is taken off: the foot is at rest, so the rest of the force is the leg's.
        """
        rows = np.flatnonzero(
            (data.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY) & (data.efc_id == self.ids.eq_stance)
        )
        if rows.size == 0:
            return 0.0, 0.0
        f = data.efc_force[rows]
        # connect rows are world x, y, z: the force of the constraint on body1, the foot
        weight = self.config.foot_mass * self.params.g
        return float(f[0]), float(f[2]) - weight
