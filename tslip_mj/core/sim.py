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

import math
import weakref
from collections.abc import Callable

import mujoco
import numpy as np

from ..controllers.pid import PIDGains, PIDState
from ..controllers.state import ApexState
from ..controllers.virtual_point import VirtualPoint
from . import callbacks, machine_kernels
from .hybrid import (
    DIVERGED_SPEED,
    FALL_HIP_HEIGHT,
    FALL_PITCH,
    HEALTH_CHECK_EVERY,
    LOCATE_MAX_ITER,
    RISER_TOL,
    STEP_EPS,
    Phase,
    StepResult,
    fail_reason,
)
from .law import StanceLaw
from .machine import NativeMachine, run_loops
from .model import TSLIPModel
from .params import SimConfig, TSLIPParams
from .series import SERIES_FIELDS
from .status import Status
from .terrain import Terrain, ground_height

SampleHook = Callable[["Simulation", tuple[float, ...]], None]
"""Called as hook(sim, row) after every recorded sample (a side channel such as Rerun)."""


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
        self.terrain = Terrain()
        self._edges, self._heights = self.terrain.arrays()
        # the hybrid machine in compiled code, or None: the Python machine below (the readable reference)
        self._machine: NativeMachine | None = None
        if self.native and self.config.native_machine:
            self._machine = NativeMachine(self)

    # --- the ground -----------------------------------------------------------------------------------------
    def set_terrain(self, terrain: Terrain) -> None:
        """The ground from now on (flat by default); the ground boxes of the scene are placed to show it."""
        if not isinstance(terrain, Terrain):
            raise ValueError(f"terrain = {terrain!r} must be a tslip_mj.core.terrain.Terrain")
        self.terrain = terrain
        self._edges, self._heights = terrain.arrays()
        if self._machine is not None:
            self._machine.set_terrain(self._edges, self._heights)
        self.show_ground(float(self.data.qpos[self.tmodel.ids.qx]))

    def ground_height(self, x: float) -> float:
        """Height of the ground (m) at x."""
        return ground_height(x, self._edges, self._heights, self._edges.size)

    def show_ground(self, x: float) -> None:
        """Place the scene's two ground boxes: the level at x up to the next edge ahead of x, and the one after."""
        e, h = self._edges, self._heights
        i = int(np.searchsorted(e, x, side="right"))  # edges at or before x: i
        near = h[i - 1] if i > 0 else 0.0
        if i < e.size:
            self.tmodel.place_ground(self.data, float(e[i]), float(near), float(h[i]))
        else:  # no edge ahead: the near box reaches beyond the view both ways
            self.tmodel.place_ground(self.data, x + self.tmodel.ground_half_length, float(near), float(near))

    # --- state -------------------------------------------------------------------------------------------
    def reset(self, apex: ApexState, theta_td: float) -> None:
        """Put the trunk at an apex state (vertical velocity zero) with the leg ready for touch-down."""
        mujoco.mj_resetData(self.model, self.data)
        self.tmodel.release_foot(self.data)
        self.tmodel.set_trunk_state(self.data, apex.x, apex.y, apex.theta, apex.x_dot, 0.0, apex.theta_dot)
        self._psi_flight = math.pi / 2 - theta_td
        self.tmodel.place_leg(self.data, self._psi_flight)
        self.tmodel.set_leg_spring(False)
        self._g_start = None
        self.law.stance = False
        self.phase = Phase.DESCENT
        self.time = 0.0
        self.data.time = 0.0
        self.show_ground(apex.x)

    def apex_state(self) -> ApexState:
        x, y, th, vx, _, om = self.tmodel.trunk_state(self.data)
        return ApexState(y=y, x_dot=vx, theta=th, theta_dot=om, x=x)

    # --- event functions (analytic in qpos/qvel, valid right after a step) --------------------------------
    def _foot_height(self) -> float:
        """Height of the foot above the ground under it."""
        fx, fy = self.tmodel.foot_position(self.data)
        return fy - ground_height(fx, self._edges, self._heights, self._edges.size)

    def _vy(self) -> float:
        return float(self.data.qvel[self.tmodel.ids.vz])

    def _leg_extension(self) -> float:
        return float(self.data.qpos[self.tmodel.ids.qleg])

    def _axial_force(self) -> float:
        l, ldot, _, _ = self.tmodel.leg_state(self.data)
        return self.params.k * (self.params.l0 - l) + self.law.damper_force(l, ldot)

    def _takeoff_margin(self) -> float:
        """> 0 while the leg pushes and is shorter than l0; take-off is its first crossing of zero (the leg back at
        l0, or the axial force at zero: whichever comes first). Both in force units, the spring force k*(l0 - l)
        and the axial force, so that the two branches meet with similar slopes (the root is found fast)."""
        return min(self.params.k * -self._leg_extension(), self._axial_force())

    # --- stepping ----------------------------------------------------------------------------------------
    def _after_step(self) -> None:
        if self.phase is not Phase.STANCE:
            self.tmodel.place_leg(self.data, self._psi_flight)

    def _physics_step(self, dt: float) -> None:
        """One mj_step of length dt (the model's timestep is set to it; `_locate` and `advance` restore it)."""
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
        if not (all(map(math.isfinite, d.qpos.tolist())) and all(map(math.isfinite, d.qvel.tolist()))):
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
        hip_x, hip_y = self.tmodel.hip_position(x, y, th)
        hip_above = hip_y - ground_height(hip_x, self._edges, self._heights, self._edges.size)
        if hip_above < FALL_HIP_HEIGHT * self.params.l0:
            return Status.FELL, f"hip dropped to {hip_above:.3f} m above the ground (limit {FALL_HIP_HEIGHT:g}*l0)"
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
        self._pid_state = pid_state if pid is not None else None
        self.law.configure(vp, pid, theta_des, pid_state.integral if pid_state is not None else 0.0)

    def advance(self, max_h: float | None = None) -> tuple[float, str | None]:
        """One physics step (of the configured timestep in stance and `config.flight_dt` in flight, or of max_h if
        that is shorter); an event inside it ends the step at the event.

        Returns (h, event): the time advanced and "touchdown", "takeoff", "apex", "no_apex", None, or "fail"
        when the hybrid model cannot go on (`failure` says why: a foot below the ground in descent, a touch-down
        with the leg lengthening, a foot that met the face of a step). After "apex" the next descent begins with
        the leg at the commanded angle.
        """
        if self._machine_ready():
            return self._machine.advance(max_h)
        return self._advance_python(max_h)

    def _machine_ready(self) -> bool:
        """The native machine may run: it exists, and the native callbacks are installed (with a Python law in
        the process every simulation runs the Python route, whose callbacks need the Python machine)."""
        return self._machine is not None and callbacks.native_installed()

    def _advance_python(self, max_h: float | None = None) -> tuple[float, str | None]:
        tm, d = self.tmodel, self.data
        ids = tm.ids
        base = self.config.timestep if self.phase is Phase.STANCE else self.config.flight_dt
        dt = base if max_h is None or max_h >= base else max_h
        th_a = float(d.qpos[ids.qpitch])
        mujoco.mj_getState(self.model, d, self._saved, self._sig)
        event = None
        h = dt
        g_start = self._g_start  # event function values at this state, from the end of the last step
        self._g_start = None
        if self.phase is Phase.DESCENT:
            g0 = g_start[0] if g_start is not None else self._foot_height()
            if g0 <= 0.0:  # only a caller that moved the leg or the trunk by hand gets here
                self.failure = (Status.FELL, fail_reason("foot_below", g0))
                return 0.0, "fail"
            self._physics_step(dt)
            g1 = self._foot_height()
            if g1 <= 0.0:
                h = self._locate(self._foot_height, g0, g1, dt)
                gap = self._foot_height()
                if gap < -RISER_TOL:  # the ground jumped under the foot: it met the riser of a step
                    self._fail_at(h, fail_reason("riser", gap))
                    return h, "fail"
                if self._before_switch is not None:
                    self.time += h  # the last flight sample, at the touch-down instant
                    self._before_switch()
                    self.time -= h
                tm.pin_foot(d)
                ldot = float(d.qvel[ids.vleg])
                if ldot > 0.0:  # the hip moves away from the foot: the leg would pull on the ground
                    tm.release_foot(d)
                    self._fail_at(h, fail_reason("lengthening", ldot))
                    return h, "fail"
                tm.set_leg_spring(True)
                self.law.stance = True
                self.phase = Phase.STANCE
                event = "touchdown"
            else:
                self._g_start = (g1,)
        elif self.phase is Phase.STANCE:
            g0 = g_start[0] if g_start is not None else self._takeoff_margin()
            self._physics_step(dt)
            g1 = self._takeoff_margin()
            if g0 > 0.0 >= g1:
                h = self._locate(self._takeoff_margin, g0, g1, dt)
                event = "takeoff"
            else:
                self._g_start = (g1,)
            if self._pid_state is not None:
                self._pid_state.accumulate(self.law.theta_des, th_a, float(d.qpos[ids.qpitch]), h)
                self.law.pid_integral = self._pid_state.integral
        else:  # ASCENT
            g0 = g_start[0] if g_start is not None else self._vy()
            self._physics_step(dt)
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
        self.model.opt.timestep = self.config.timestep
        return h, event

    def _fail_at(self, h: float, reason: str) -> None:
        self.time += h
        self.data.time = self.time
        self.failure = (Status.FELL, reason)

    def advance_for(self, duration: float) -> tuple[float, str | None]:
        """Physics steps for `duration` seconds, stopping early after an event: returns (time advanced, event).

        The step after an event is the rest of the interrupted physics step, so a caller that continues until
        `duration` is used up (an environment's control period) advances exactly `duration`.
        """
        if self._machine_ready():
            return self._machine.advance_for(duration)
        elapsed = 0.0
        while duration - elapsed > STEP_EPS * self.config.timestep:
            h, event = self._advance_python(duration - elapsed)
            elapsed += h
            if event is not None:
                return elapsed, event
        return elapsed, None

    def _prepare_step(
        self, theta_td: float, vp: VirtualPoint, pid: PIDGains | None, theta_des: float, pid_state: PIDState | None
    ) -> tuple[StepResult, float]:
        """Set a step up at the current apex: the leg at the touch-down angle, the hip law; (result so far, t0).

        The result already says FELL when the foot is under the ground at the apex.
        """
        start = self.apex_state()
        t0 = self.time
        self.phase = Phase.DESCENT
        self._psi_flight = math.pi / 2 - theta_td  # checked below: a foot under the ground is a failed step
        self._g_start = None
        self.tmodel.place_leg(self.data, self._psi_flight)
        self.set_hip_law(vp, pid, theta_des, pid_state)
        self._theta_integral = 0.0
        res = StepResult(Status.OK, "", start, None, theta_td, vp)
        if self._foot_height() <= 0.0:
            res.status, res.reason = Status.FELL, "foot below ground at apex: apex too low for this touch-down angle"
        return res, t0

    def _run_native(self, res: StepResult, t0: float, record: bool, on_sample: SampleHook | None) -> StepResult:
        """The loop of run_step in the native machine; a side channel gets the recorded rows after the step."""
        mc = self._machine
        mc.begin_step(t0, record or on_sample is not None)
        res = mc.end_step(res, t0, mc.run_loop())
        if on_sample is not None:
            for row in mc.rows[: int(mc.S[machine_kernels.S_NROWS])]:
                on_sample(self, tuple(float(v) for v in row))
            if not record:
                res.series, res.event_rows = None, {}
        return res

    def _takeoff(self) -> None:
        tm, d = self.tmodel, self.data
        tm.release_foot(d)
        tm.set_leg_spring(False)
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
        res, t0 = self._prepare_step(theta_td, vp, pid, theta_des, pid_state)
        if not res.ok:
            return res
        if self._machine_ready():
            return self._run_native(res, t0, record, on_sample)
        rows: list[tuple] | None = [] if record else None

        def sample() -> None:
            if rows is not None:
                row = self.sample()
                rows.append(row)
                if on_sample is not None:
                    on_sample(self, row)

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


def run_steps(
    sims: list[Simulation],
    theta_td: list[float],
    vps: list[VirtualPoint],
    pids: list[PIDGains | None] | None = None,
    theta_des: float = 0.0,
    pid_states: list[PIDState | None] | None = None,
) -> list[StepResult]:
    """One apex-to-apex step of each simulation (not recorded), the native ones together in numba's threads.

    The same results as `sim.run_step(...)` of each, one after the other (tested); simulations without the native
    machine run their Python machine here. Every simulation needs its own model (they all do: one per Simulation).
    """
    n = len(sims)
    pids = pids if pids is not None else [None] * n
    pid_states = pid_states if pid_states is not None else [None] * n
    out: list[StepResult | None] = [None] * n
    batch, t0s = [], []
    callbacks.ensure_installed()
    for i, sim in enumerate(sims):
        if not sim._machine_ready():
            out[i] = sim.run_step(theta_td[i], vps[i], pids[i], theta_des, pid_state=pid_states[i])
            continue
        res, t0 = sim._prepare_step(theta_td[i], vps[i], pids[i], theta_des, pid_states[i])
        if res.ok:
            batch.append(i)
            t0s.append(t0)
        out[i] = res
    if batch:
        machines = [sims[i]._machine for i in batch]
        for mc, t0 in zip(machines, t0s, strict=True):
            mc.begin_step(t0, record=False)
        status = run_loops(machines)
        for j, i in enumerate(batch):
            out[i] = machines[j].end_step(out[i], t0s[j], int(status[j]))
    return out
