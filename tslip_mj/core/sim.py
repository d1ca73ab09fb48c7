"""Hybrid simulation of the TSLIP template in MuJoCo: flight and stance, with located events.

One call of `Simulation.run_step` goes from an apex to the next apex: descending flight, touch-down (TD),
stance, take-off (TO), ascending flight. The phases are an explicit machine (`Phase`); each event is located
inside the physics step where it happens by re-integrating that step with a shorter timestep (Illinois
false position on the step length, to `SimConfig.event_tol` seconds), so it is exact to the integrator,
not to the step grid.

- Flight: the massless leg is placed kinematically at rest length and at the commanded angle; it is not
  integrated and exerts nothing on the trunk (the hip torque is zero).
- Stance: the foot is pinned by the connect constraint to an anchor at the TD point; the leg spring is the
  joint stiffness, the damper and the hip torque come from `StanceLaw` through the callbacks.
"""

from __future__ import annotations

import enum
import math
import weakref
from collections.abc import Callable
from dataclasses import dataclass, field

import mujoco
import numpy as np

from ..controllers.pid import PIDGains, PIDState
from ..controllers.state import ApexState
from ..controllers.virtual_point import VirtualPoint
from . import callbacks
from .law import StanceLaw
from .model import TSLIPModel
from .params import SimConfig, TSLIPParams
from .series import SERIES_FIELDS
from .status import Status

# Health limits of a step: beyond them the runner has fallen or the integration has diverged.
FALL_PITCH = math.radians(80.0)  # rad, |trunk pitch| beyond which the trunk has fallen over
FALL_HIP_HEIGHT = 0.3  # of l0: a hip lower than this has collapsed
DIVERGED_SPEED = 1e3  # m/s and rad/s: velocities beyond this mean the integration diverged
HEALTH_CHECK_EVERY = 8  # physics steps between health checks (a fall takes far longer than 8 steps)
LOCATE_MAX_ITER = 100  # false-position iterations per event (the bracket shrinks to event_tol in far fewer)

SampleHook = Callable[["Simulation", tuple[float, ...]], None]
"""Called as hook(sim, row) after every recorded sample (a side channel such as Rerun)."""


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


class Simulation:
    """One MuJoCo model + data with its stance law, stepped apex to apex."""

    def __init__(self, params: TSLIPParams | None = None, config: SimConfig | None = None) -> None:
        self.params = params if params is not None else TSLIPParams()
        self.config = config if config is not None else SimConfig()
        self.tmodel = TSLIPModel(self.params, self.config)
        # --- stance-law registration (issue 6): native callbacks with the settings in data.userdata ---
        self.model = self.tmodel.model
        self.data = mujoco.MjData(self.model)
        self.law = StanceLaw(self.tmodel)
        self.native = callbacks.register(self.data, self.law, native=self.config.native)  # False: Python law
        weakref.finalize(self, callbacks.unregister, id(self.data))
        # --- end of stance-law registration ---
        self._sig = mujoco.mjtState.mjSTATE_INTEGRATION
        self._saved = np.empty(mujoco.mj_stateSize(self.model, self._sig))
        self.phase = Phase.DESCENT
        self._psi_flight = 0.0
        self._pid_state: PIDState | None = None
        self._before_switch: Callable[[], None] | None = None
        self._g_start: tuple[float, ...] | None = None  # event values at the current state (see advance)
        self._theta_integral = 0.0
        self.time = 0.0
        self.failure: tuple[Status, str] | None = None  # why advance() returned "fail"

    # --- state -------------------------------------------------------------------------------------------
    def reset(self, apex: ApexState, theta_td: float) -> None:
        """Put the trunk at an apex state (vertical velocity zero) with the leg ready for touch-down."""
        mujoco.mj_resetData(self.model, self.data)
        self.tmodel.release_foot(self.data)
        self.tmodel.set_trunk_state(self.data, apex.x, apex.y, apex.theta, apex.x_dot, 0.0, apex.theta_dot)
        self._psi_flight = math.pi / 2 - theta_td
        self.tmodel.place_leg(self.data, self._psi_flight)
        self._g_start = None
        self.law.stance = False
        self.phase = Phase.DESCENT
        self.time = 0.0
        self.data.time = 0.0

    def apex_state(self) -> ApexState:
        x, y, th, vx, _, om = self.tmodel.trunk_state(self.data)
        return ApexState(y=y, x_dot=vx, theta=th, theta_dot=om, x=x)

    # --- event functions (analytic in qpos/qvel, valid right after a step) --------------------------------
    def _foot_height(self) -> float:
        return self.tmodel.foot_position(self.data)[1]

    def _vy(self) -> float:
        return float(self.data.qvel[self.tmodel.ids.vz])

    def _leg_extension(self) -> float:
        return float(self.data.qpos[self.tmodel.ids.qleg])

    def _axial_force(self) -> float:
        l, ldot, _, _ = self.tmodel.leg_state(self.data)
        return self.params.k * (self.params.l0 - l) + self.law.damper_force(l, ldot)

    # --- stepping ----------------------------------------------------------------------------------------
    def _after_step(self) -> None:
        if self.phase is not Phase.STANCE:
            self.tmodel.place_leg(self.data, self._psi_flight)

    def _physics_step(self, dt: float | None = None) -> None:
        """One mj_step of the configured timestep, or of a shorter dt (event location; restored after)."""
        if dt is not None:
            self.model.opt.timestep = dt
        mujoco.mj_step(self.model, self.data)
        self._after_step()

    def _locate(self, g, g0: float, g1: float, dt: float) -> float:
        """Re-integrate the last step (saved in self._saved) to the root of g; return the step length used.

        g0, g1 = g at the start and the end of the full step, which must bracket a root (g0 on one side of zero,
        g1 on the other or at zero). Illinois false position on the sub-step length until the bracket is below
        event_tol; on return the data hold the state at the end of the bracket, where g has changed sign. The
        model's timestep is restored however this ends.
        """
        if not ((g0 > 0.0) != (g1 > 0.0) or (g1 == 0.0 and g0 != 0.0)):
            raise RuntimeError(f"event location needs a sign change over the step: g = {g0!r} -> {g1!r}")
        try:
            lo, hi, glo, ghi = 0.0, dt, g0, g1
            side = 0
            for _ in range(LOCATE_MAX_ITER):
                if hi - lo <= self.config.event_tol:
                    break
                tau = hi - ghi * (hi - lo) / (ghi - glo) if ghi != glo else 0.5 * (lo + hi)
                if not (lo < tau < hi):
                    tau = 0.5 * (lo + hi)
                mujoco.mj_setState(self.model, self.data, self._saved, self._sig)
                self._physics_step(tau)
                gt = g()
                if gt == 0.0:
                    hi = tau
                    break
                if (gt > 0.0) == (g0 > 0.0):
                    lo, glo = tau, gt
                    if side == -1:
                        ghi *= 0.5
                    side = -1
                else:
                    hi, ghi = tau, gt
                    if side == 1:
                        glo *= 0.5
                    side = 1
            mujoco.mj_setState(self.model, self.data, self._saved, self._sig)
            self._physics_step(hi)
        finally:
            self.model.opt.timestep = self.config.timestep
        self._g_start = None  # the state moved to the event: the cached event values are stale
        return hi

    def diverged(self) -> str:
        """Why the integration has diverged ('' if it has not): a non-finite state, MuJoCo's bad-acceleration
        warning (MuJoCo then resets the state, which would hide the divergence), or absurd velocities."""
        d = self.data
        if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
            return "state became non-finite"
        if d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0:
            return "MuJoCo reported a bad acceleration (the integration diverged)"
        _, _, _, vx, vy, om = self.tmodel.trunk_state(d)
        if max(abs(vx), abs(vy), abs(om)) > DIVERGED_SPEED:
            return f"velocities above {DIVERGED_SPEED:g} (m/s, rad/s)"
        return ""

    def _check_alive(self) -> tuple[Status, str] | None:
        reason = self.diverged()
        if reason:
            return Status.DIVERGED, reason
        x, y, th, vx, vy, om = self.tmodel.trunk_state(self.data)
        if abs(th) > FALL_PITCH:
            return Status.FELL, f"trunk pitched to {math.degrees(th):.1f} deg (limit {math.degrees(FALL_PITCH):g} deg)"
        hip_y = self.tmodel.hip_position(x, y, th)[1]
        if hip_y < FALL_HIP_HEIGHT * self.params.l0:
            return Status.FELL, f"hip dropped to {hip_y:.3f} m (limit {FALL_HIP_HEIGHT:g}*l0)"
        return None

    def set_touchdown_angle(self, theta_td: float) -> None:
        """Commanded touch-down angle (rad); in descent the leg moves there at once.

        In descent the new leg must leave the foot above the ground (else ValueError, nothing changed): a foot
        placed below the ground line would be pinned there at the next step.
        """
        psi = math.pi / 2 - theta_td
        if self.phase is Phase.DESCENT:
            q_hip = float(self.data.qpos[self.tmodel.ids.qhip])
            self.tmodel.place_leg(self.data, psi)
            foot_y = self._foot_height()
            if foot_y <= 0.0:
                self.data.qpos[self.tmodel.ids.qhip] = q_hip  # put the leg back
                raise ValueError(
                    f"theta_td = {math.degrees(theta_td):.3f} deg puts the foot {-foot_y:.4f} m below the ground "
                    "in descent: choose a flatter leg (a smaller angle) or set it at the apex"
                )
        self._psi_flight = psi
        self._g_start = None

    def set_hip_law(
        self, vp: VirtualPoint, pid: PIDGains | None = None, theta_des: float = 0.0, pid_state: PIDState | None = None
    ) -> None:
        """Settings of the stance hip torque: VP target, optional PID (gains, desired pitch, integral state)."""
        law = self.law
        law.vp, law.pid, law.theta_des = vp, pid, theta_des
        self._pid_state = pid_state if pid is not None else None
        law.pid_integral = pid_state.integral if pid_state is not None else 0.0

    def advance(self) -> tuple[float, str | None]:
        """One physics step; an event inside it ends the step at the event.

        Returns (h, event): the time advanced and "touchdown", "takeoff", "apex", "no_apex", None, or "fail"
        when the hybrid model cannot go on (`failure` says why: a foot below the ground in descent, a touch-down
        with the leg lengthening). After "apex" the next descent begins with the leg at the commanded angle.
        """
        tm, d, dt = self.tmodel, self.data, self.config.timestep
        ids = tm.ids
        th_a = float(d.qpos[ids.qpitch])
        mujoco.mj_getState(self.model, d, self._saved, self._sig)
        event = None
        h = dt
        g_start = self._g_start  # event function values at this state, from the end of the last step
        self._g_start = None
        if self.phase is Phase.DESCENT:
            g0 = g_start[0] if g_start is not None else self._foot_height()
            if g0 <= 0.0:  # only a caller that moved the leg or the trunk by hand gets here
                self.failure = (Status.FELL, f"foot {-g0:.4f} m below the ground in descent: no touch-down")
                return 0.0, "fail"
            self._physics_step()
            g1 = self._foot_height()
            if g1 <= 0.0:
                h = self._locate(self._foot_height, g0, g1, dt)
                if self._before_switch is not None:
                    self.time += h  # the last flight sample, at the touch-down instant
                    self._before_switch()
                    self.time -= h
                tm.pin_foot(d)
                ldot = float(d.qvel[ids.vleg])
                if ldot > 0.0:  # the hip moves away from the foot: the leg would pull on the ground
                    tm.release_foot(d)
                    self.time += h
                    d.time = self.time
                    self.failure = (
                        Status.FELL,
                        f"touch-down with the leg lengthening at {ldot:.3g} m/s (the hip moves away from the "
                        "foot): no stance",
                    )
                    return h, "fail"
                self.law.stance = True
                self.phase = Phase.STANCE
                event = "touchdown"
            else:
                self._g_start = (g1,)
        elif self.phase is Phase.STANCE:
            if g_start is not None:
                e0, f0 = g_start
            else:
                e0, f0 = self._leg_extension(), self._axial_force()
            self._physics_step()
            e1, f1 = self._leg_extension(), self._axial_force()
            cand = []
            if e0 < 0.0 <= e1:
                cand.append((self._locate(self._leg_extension, e0, e1, dt), self._leg_extension, e0, e1))
            if f0 > 0.0 >= f1:
                cand.append((self._locate(self._axial_force, f0, f1, dt), self._axial_force, f0, f1))
            if cand:
                cand.sort(key=lambda c: c[0])
                if len(cand) > 1:  # the later one was located last: go back to the earlier
                    self._locate(*cand[0][1:], dt)
                h = cand[0][0]
                event = "takeoff"
            else:
                self._g_start = (e1, f1)
            if self._pid_state is not None:
                self._pid_state.accumulate(self.law.theta_des, th_a, float(d.qpos[ids.qpitch]), h)
                self.law.pid_integral = self._pid_state.integral
        else:  # ASCENT
            g0 = g_start[0] if g_start is not None else self._vy()
            self._physics_step()
            g1 = self._vy()
            if g1 <= 0.0:
                h = self._locate(self._vy, g0, g1, dt)
                d.qvel[ids.vz] = 0.0  # the section is vy = 0; the located state is within event_tol of it
                event = "apex"
            else:
                self._g_start = (g1,)
        self.time += h
        d.time = self.time
        self._theta_integral += 0.5 * (th_a + float(d.qpos[ids.qpitch])) * h
        if event == "takeoff":
            if self._before_switch is not None:
                self._before_switch()
            self._takeoff()
            if self._vy() <= 0.0:
                event = "no_apex"
        elif event == "apex":
            self.phase = Phase.DESCENT
            tm.place_leg(d, self._psi_flight)
        return h, event

    def _takeoff(self) -> None:
        tm, d = self.tmodel, self.data
        tm.release_foot(d)
        self.law.stance = False
        self.phase = Phase.ASCENT
        self._psi_flight = tm.leg_state(d).psi  # the leg keeps its take-off angle until the next apex
        tm.place_leg(d, self._psi_flight)

    def sample(self) -> tuple[float, ...]:
        """One row of SERIES_FIELDS at the current state (runs a forward pass for the constraint force)."""
        tm, d, law = self.tmodel, self.data, self.law
        mujoco.mj_forward(self.model, d)
        x, y, th, vx, vy, om = tm.trunk_state(d)
        l, ldot, psi, psid = tm.leg_state(d)
        fx, fy = tm.foot_position(d)
        f = law.forces(d)
        stance = self.phase is Phase.STANCE
        gx, gy = tm.constraint_grf(d) if stance else (0.0, 0.0)
        return (self.time, x, y, th, vx, vy, om, l, ldot, psi, psid, fx, fy) + (
            f.f_spring,
            f.f_damper,
            f.tau_vp,
            f.tau_pid,
            gx,
            gy,
            float(stance),
        )

    def run_step(
        self,
        theta_td: float,
        vp: VirtualPoint,
        pid: PIDGains | None = None,
        theta_des: float = 0.0,
        record: bool = False,
        pid_state: PIDState | None = None,
        on_sample: SampleHook | None = None,
    ) -> StepResult:
        """Simulate from the current apex to the next one with a fixed TD angle and VP (and optional PID).

        Args:
            theta_td: touch-down leg angle from the ground (rad).
            vp: virtual point used during this stance.
            pid: PID gains added to the VP torque, or None.
            theta_des: desired trunk pitch of the PID (rad).
            record: keep the time series (one sample per physics step and at each event; time from the
                start apex). Touch-down and take-off have two samples each, one per phase.
            pid_state: a `controllers.pid.PIDState` whose integral accumulates over stance.
            on_sample: called as on_sample(sim, row) after every recorded sample (side channels, e.g. Rerun).
        """
        cfg = self.config
        callbacks.ensure_installed()
        start = self.apex_state()
        t0 = self.time
        self.phase = Phase.DESCENT
        self._psi_flight = math.pi / 2 - theta_td  # checked below: a foot under the ground is a failed step
        self._g_start = None
        self.tmodel.place_leg(self.data, self._psi_flight)
        self.set_hip_law(vp, pid, theta_des, pid_state)
        self._theta_integral = 0.0
        res = StepResult(Status.OK, "", start, None, theta_td, vp)
        rows: list[tuple] | None = [] if record else None

        def sample() -> None:
            if rows is not None:
                row = self.sample()
                rows.append(row)
                if on_sample is not None:
                    on_sample(self, row)

        if self._foot_height() <= 0.0:
            res.status, res.reason = (
                Status.FELL,
                "foot below ground at apex: apex too low for this touch-down angle",
            )
            return res
        sample()
        # Both sides of each phase switch are sampled: the powers jump there, and works integrate exactly.
        self._before_switch = sample if rows is not None else None
        n_steps = 0
        try:
            while True:
                if self.time - t0 > cfg.max_step_time:
                    res.status, res.reason = Status.TIMEOUT, f"no apex within {cfg.max_step_time} s"
                    break
                _, event = self.advance()
                t = self.time - t0
                if event == "fail":
                    res.status, res.reason = self.failure
                    break
                if event is not None:
                    name = "takeoff" if event == "no_apex" else event
                    res.events.append((t, name))
                    if rows is not None:
                        res.event_rows[name] = len(rows)  # the sample() below
                if event == "touchdown":
                    res.t_td = t
                    res.td_foot_x = self.tmodel.anchor_position(self.data)[0]
                elif event in ("takeoff", "no_apex"):
                    res.t_to = t
                    if event == "no_apex":
                        res.status, res.reason = Status.NO_APEX, "no apex after take-off (vertical speed <= 0)"
                        sample()
                        break
                elif event == "apex":
                    res.t_end = t
                    res.end = self.apex_state()
                    sample()
                    break
                sample()
                n_steps += 1
                if event is not None or n_steps % HEALTH_CHECK_EVERY == 0:
                    failure = self._check_alive()
                    if failure is not None:
                        res.status, res.reason = failure
                        break
        finally:
            self._before_switch = None
        elapsed = self.time - t0
        if elapsed > 0:
            res.mean_theta = self._theta_integral / elapsed
        if rows:
            arr = np.array(rows, dtype=np.float64)
            arr[:, 0] -= t0
            res.series = {name: arr[:, i].copy() for i, name in enumerate(SERIES_FIELDS)}
        return res
