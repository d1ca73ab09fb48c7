"""Hybrid simulation of the TSLIP template in MuJoCo: legs in the air and on the ground, with located events.

One call of `Simulation.run_step` goes from a section to the next: for running from an apex of the flight to the
next (descending flight, touch-down, stance, take-off, ascending flight), for walking from an apex of the single
support to the next (touch-down of the swing leg, double support, take-off of the trailing leg, single support).
The machine is `tslip_mj.core.machine.kernels` (compiled; NUMBA_DISABLE_JIT=1 runs the same functions
uncompiled); each event is located inside the physics step where it happens by re-integrating that step with a
shorter timestep (Illinois false position on the step length, to `SimConfig.event_tol` seconds), so it is exact to
the integrator, not to the step grid.

- Off the ground a massless leg is placed kinematically at rest length and at its angle; it is not integrated
  and exerts nothing on the trunk (its hip torque is zero, its spring is off).
- On the ground the foot is pinned by the leg's connect constraint to an anchor at the touch-down point; the leg
  spring is the joint stiffness, the damper and the hip torque come from the leg's laws through the callbacks.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Callable

import mujoco
import numpy as np

from ..controllers.hip_laws import HipLaw, VPLaw
from ..controllers.state import ApexState
from . import callbacks
from .hybrid import DIVERGED_SPEED, FALL_HIP_HEIGHT, FALL_PITCH, StepResult, fail_reason
from .laws import StanceLaws
from .layout import MONOPOD, ModelVariant
from .machine import layout as L
from .machine.runtime import Machine, advance_many, run_loops
from .model import TSLIPModel
from .params import SimConfig, TSLIPParams
from .series import series_fields
from .status import Status
from .terrain import Terrain, ground_height

SampleHook = Callable[["Simulation", tuple[float, ...]], None]
"""Called as hook(sim, row) after every recorded sample (a side channel such as Rerun)."""

_FAIL_KINDS = {L.FAIL_FOOT_BELOW: "foot_below", L.FAIL_RISER: "riser", L.FAIL_LENGTHENING: "lengthening"}
_FAIL_KINDS |= {L.FAIL_NO_LEG: "no_leg", L.FAIL_PAST_SECTION: "past_section"}
_MODE = {L.SWING: "swing", L.ARMED: "armed", L.STANCE: "stance"}


class Simulation:
    """One MuJoCo model + data with its legs' laws and its hybrid machine, stepped from section to section.

    Args:
        params: morphology and damping (Table I by default).
        config: numerics (timestep, ...).
        model: the robot, "monopod" (the paper's one-legged template) or "biped" (`tslip_mj.core.layout.MODELS`).
        gait: "run" (the section is the apex of the flight) or "walk" (the apex of the single support).
    """

    def __init__(
        self,
        params: TSLIPParams | None = None,
        config: SimConfig | None = None,
        model: str | ModelVariant = MONOPOD,
        gait: str = "run",
    ) -> None:
        self.params = params if params is not None else TSLIPParams()
        self.config = config if config is not None else SimConfig()
        self.tmodel = TSLIPModel(self.params, self.config, model)
        self.variant = self.tmodel.variant
        self.gait = gait
        self.model = self.tmodel.model
        self.data = mujoco.MjData(self.model)
        self.laws = StanceLaws(self.tmodel)
        self.laws.bind(self.data)
        self.native = callbacks.register(self.data, self.laws, native=self.config.native)  # False: Python route
        weakref.finalize(self, callbacks.unregister, id(self.data))
        self.terrain = Terrain()
        self._machine = Machine(self, gait)
        self.failure: tuple[Status, str] | None = None  # why advance() returned "fail"
        self._suffixes = tuple(leg.suffix for leg in self.variant.legs)
        self._fields = series_fields(self._suffixes)
        self.reset(ApexState(self.params.l0 + self.params.r_hc, 0.0, 0.0, 0.0), math.pi / 2)

    @property
    def n_legs(self) -> int:
        return self.variant.n_legs

    # --- the ground -----------------------------------------------------------------------------------------
    def set_terrain(self, terrain: Terrain) -> None:
        """The ground from now on (flat by default); the ground boxes of the scene are placed to show it."""
        if not isinstance(terrain, Terrain):
            raise ValueError(f"terrain = {terrain!r} must be a tslip_mj.core.terrain.Terrain")
        self.terrain = terrain
        self._machine.edges, self._machine.heights = terrain.arrays()
        self.show_ground(float(self.data.qpos[self.tmodel.ids.qx]))

    def ground_height(self, x: float) -> float:
        """Height of the ground (m) at x."""
        e, h = self._machine.edges, self._machine.heights
        return ground_height(x, e, h, e.size)

    def show_ground(self, x: float) -> None:
        """Place the scene's two ground boxes: the level at x up to the next edge ahead of x, and the one after."""
        e, h = self._machine.edges, self._machine.heights
        i = int(np.searchsorted(e, x, side="right"))  # edges at or before x: i
        near = h[i - 1] if i > 0 else 0.0
        if i < e.size:
            self.tmodel.place_ground(self.data, float(e[i]), float(near), float(h[i]))
        else:  # no edge ahead: the near box reaches beyond the view both ways
            self.tmodel.place_ground(self.data, x + self.tmodel.ground_half_length, float(near), float(near))

    # --- state -------------------------------------------------------------------------------------------
    @property
    def time(self) -> float:
        return float(self._machine.S[L.S_TIME])

    def mode(self, leg: int) -> str:
        """'swing' (in the air, held at its angle), 'armed' (waiting to land) or 'stance'."""
        return _MODE[self._machine.leg(leg, L.SL_MODE)]

    @property
    def contacts(self) -> tuple[int, ...]:
        """The legs on the ground (flight: none)."""
        return tuple(i for i in range(self.n_legs) if self._machine.leg(i, L.SL_MODE) == L.STANCE)

    def in_stance(self, leg: int = 0) -> bool:
        return self._machine.leg(leg, L.SL_MODE) == L.STANCE

    @property
    def phase_name(self) -> str:
        """'stance' (one leg on the ground), 'double_support', or in the air 'descent' (a leg armed) or 'ascent'."""
        n = len(self.contacts)
        if n:
            return "stance" if n == 1 else "double_support"
        armed = any(self._machine.leg(i, L.SL_MODE) == L.ARMED for i in range(self.n_legs))
        return "descent" if armed else "ascent"

    @property
    def next_leg(self) -> int:
        """The leg armed at the last section (or the reset): the one that lands next."""
        return int(self._machine.S[L.S_NEXT])

    def reset(
        self,
        apex: ApexState,
        theta_td: float,
        lead: int = 0,
        stance: tuple[int, float] | None = None,
    ) -> None:
        """Put the trunk at an apex state (vertical velocity zero) with leg `lead` ready for touch-down at theta_td.

        `stance` = (leg, foot_x): that leg starts in stance with its foot pinned at foot_x on the ground (the start
        of a walking step, in single support); the others are in the air at the touch-down angle.
        """
        d, tm, mc = self.data, self.tmodel, self._machine
        mujoco.mj_resetData(self.model, d)
        S = mc.S
        S[:] = 0.0
        S[L.S_NEXT] = lead
        tm.set_trunk_state(d, apex.x, apex.y, apex.theta, apex.x_dot, apex.y_dot, apex.theta_dot)
        psi = math.pi / 2 - theta_td
        for i, leg in enumerate(tm.ids.legs):
            d.eq_active[leg.eq] = 0
            self.model.jnt_stiffness[leg.jnt_leg] = 0.0
            mc.set_leg(i, L.SL_MODE, L.ARMED if i == lead else L.SWING)
            mc.set_leg(i, L.SL_PSI, psi)
            mc.set_leg(i, L.SL_LAST_TO, -math.inf)
            tm.set_leg(d, i, psi)
        self.laws.write_all()
        if stance is not None:
            self._start_in_stance(*stance)
        self.failure = None
        d.time = 0.0
        self.show_ground(apex.x)

    def _start_in_stance(self, leg: int, foot_x: float) -> None:
        d, tm, mc = self.data, self.tmodel, self._machine
        li = tm.ids.legs[leg]
        x, y, th, vx, vy, om = tm.trunk_state(d)
        hx, hy = tm.hip_position(x, y, th)
        fy = self.ground_height(foot_x)
        dx, dy = foot_x - hx, fy - hy
        l = math.hypot(dx, dy)
        psi = math.atan2(dx, -dy)
        tm.set_leg(d, leg, psi, l)
        d.mocap_pos[li.mocap_anchor] = [foot_x, 0.0, fy]
        d.eq_active[li.eq] = 1
        from .kinematics import pinned_leg_rates

        ldot, psi_dot = pinned_leg_rates(x, y, th, vx, vy, om, self.params.r_hc, l, foot_x, fy)
        d.qvel[li.vleg] = ldot
        d.qvel[li.vhip] = psi_dot - om
        self.model.jnt_stiffness[li.jnt_leg] = self.params.k
        mc.set_leg(leg, L.SL_MODE, L.STANCE)
        mc.set_leg(leg, L.SL_PSI, psi)
        self.laws.set_stance(leg, True)

    def state_moved(self) -> None:
        """Say that qpos/qvel were changed by hand: the event functions' values kept from the last physics step are
        dropped, so the next step starts from the state as it is (a foot moved below the ground then fails)."""
        S = self._machine.S
        for i in range(self.n_legs):
            S[L.s_leg(i) + L.SL_GVALID] = 0.0
        S[L.S_SEC_GVALID] = 0.0

    def apex_state(self) -> ApexState:
        x, y, th, vx, vy, om = self.tmodel.trunk_state(self.data)
        return ApexState(y=y, x_dot=vx, theta=th, theta_dot=om, x=x, y_dot=vy)

    def foot_height(self, leg: int) -> float:
        """Height of a leg's foot above the ground under it."""
        fx, fy = self.tmodel.foot_position(self.data, leg)
        return fy - self.ground_height(fx)

    # --- health ------------------------------------------------------------------------------------------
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

    def check_alive(self) -> tuple[Status, str] | None:
        """(status, reason) if the runner has fallen or the integration diverged, else None."""
        reason = self.diverged()
        if reason:
            return Status.DIVERGED, reason
        x, y, th, vx, vy, om = self.tmodel.trunk_state(self.data)
        if abs(th) > FALL_PITCH:
            return Status.FELL, f"trunk pitched to {math.degrees(th):.1f} deg (limit {math.degrees(FALL_PITCH):g} deg)"
        hip_x, hip_y = self.tmodel.hip_position(x, y, th)
        hip_above = hip_y - self.ground_height(hip_x)
        if hip_above < FALL_HIP_HEIGHT * self.params.l0:
            return Status.FELL, f"hip dropped to {hip_above:.3f} m above the ground (limit {FALL_HIP_HEIGHT:g}*l0)"
        return None

    # --- commands ------------------------------------------------------------------------------------------
    def set_touchdown_angle(self, theta_td: float, leg: int | None = None) -> None:
        """Commanded touch-down angle (rad) of a leg (default: the next to land); an armed leg moves there at once.

        An armed leg must be left with its foot above the ground (else ValueError, nothing changed): a foot placed
        below the ground line would be pinned there at the next step.
        """
        i = self.next_leg if leg is None else leg
        mc, tm, d = self._machine, self.tmodel, self.data
        psi = math.pi / 2 - theta_td
        if mc.leg(i, L.SL_MODE) == L.ARMED:
            li = tm.ids.legs[i]
            q_hip = float(d.qpos[li.qhip])
            tm.set_leg(d, i, psi)
            gap = self.foot_height(i)
            if gap <= 0.0:
                d.qpos[li.qhip] = q_hip  # put the leg back
                raise ValueError(
                    f"theta_td = {math.degrees(theta_td):.3f} deg puts the foot {-gap:.4f} m below the ground "
                    "in descent: choose a flatter leg (a smaller angle) or set it at the apex"
                )
        if mc.leg(i, L.SL_MODE) != L.STANCE:
            mc.set_leg(i, L.SL_PSI, psi)
            mc.set_leg(i, L.SL_GVALID, 0.0)

    def set_law(self, law: HipLaw, leg: int | None = None, pid_integral: float | None = None) -> None:
        """The stance hip law of a leg or of every leg; `pid_integral` (rad s) starts the PID integral, which then
        accumulates over stance (None: no integral, it stays 0)."""
        self.laws.set_law(law, leg)
        S = self._machine.S
        acc = pid_integral is not None and isinstance(law, VPLaw) and law.pid is not None
        S[L.S_PIDACC] = 1.0 if acc else 0.0
        S[L.S_PIDINT] = pid_integral if acc else 0.0
        self.laws.pid_integral = S[L.S_PIDINT]

    @property
    def law(self) -> HipLaw:
        """The hip law of the next leg to land."""
        return self.laws.law(self.next_leg)

    def forces(self, leg: int = 0) -> tuple[float, float, float, float]:
        """(f_spring, f_damper, tau_a, tau_b) the leg's laws apply now (zeros off the ground)."""
        return self.laws.forces(self.data, leg)

    # --- stepping ----------------------------------------------------------------------------------------
    def _event(self, code: int, leg: int) -> str | None:
        if code == L.EV_FAIL:
            S = self._machine.S
            name = self.variant.legs[int(S[L.S_FAIL_LEG])].label
            kind = _FAIL_KINDS[int(S[L.S_FAIL_CODE])]
            self.failure = (Status.FELL, fail_reason(kind, float(S[L.S_FAIL_VALUE]), name))
            return "fail"
        if code == L.EV_NONE:
            return None
        if code == L.EV_SECTION:
            return "apex"
        if code == L.EV_NO_APEX:
            return "no_apex"
        return ("touchdown" if code == L.EV_TD else "takeoff") + self._suffixes[leg]

    def advance(self, max_h: float | None = None) -> tuple[float, str | None]:
        """One physics step (of the configured timestep with a leg on the ground and `config.flight_dt` in the
        air, or of max_h if that is shorter); an event inside it ends the step at the event.

        Returns (h, event): the time advanced and "touchdown[_leg]", "takeoff[_leg]", "apex", "no_apex", None, or
        "fail" when the hybrid model cannot go on (`failure` says why). After "apex" the next leg is armed at its
        angle (`set_touchdown_angle` moves it).
        """
        callbacks.ensure_installed()
        h, code, leg = self._machine.advance(math.inf if max_h is None else float(max_h))
        self.data.time = self.time
        return h, self._event(code, leg)

    def advance_for(self, duration: float) -> tuple[float, str | None]:
        """Physics steps for `duration` seconds, stopping early after an event: returns (time advanced, event).

        The step after an event is the rest of the interrupted physics step, so a caller that continues until
        `duration` is used up (an environment's control period) advances exactly `duration`.
        """
        callbacks.ensure_installed()
        t, code, leg = self._machine.advance_for(float(duration))
        return t, self._event(code, leg)

    def sample(self) -> tuple[float, ...]:
        """One row of the series fields at the current state (runs a forward pass for the constraint forces)."""
        return tuple(float(v) for v in self._machine.sample_row())

    @property
    def series_fields(self) -> tuple[str, ...]:
        return self._fields

    def _prepare_step(self, theta_td: float, law: HipLaw, pid_integral: float | None) -> tuple[StepResult, float]:
        """Set a step up at the current section: the next leg at the touch-down angle, the law; (result, t0).

        The result already says FELL when the foot is under the ground at the apex.
        """
        start = self.apex_state()
        t0 = self.time
        lead = self.next_leg
        mc = self._machine
        psi = math.pi / 2 - theta_td
        mc.set_leg(lead, L.SL_MODE, L.ARMED)
        mc.set_leg(lead, L.SL_PSI, psi)
        mc.set_leg(lead, L.SL_GVALID, 0.0)
        self.tmodel.set_leg(self.data, lead, psi)
        self.set_law(law, pid_integral=pid_integral)
        mc.S[L.S_THINT] = 0.0
        n = self.n_legs
        res = StepResult(Status.OK, "", start, None, theta_td, law, lead=lead)
        res.t_td_leg, res.t_to_leg, res.td_foot_x_leg = np.full(n, math.nan), np.full(n, math.nan), np.full(n, math.nan)
        if self.foot_height(lead) <= 0.0:
            res.status, res.reason = Status.FELL, "foot below ground at apex: apex too low for this touch-down angle"
        return res, t0

    def _end_step(self, res: StepResult, t0: float, status: int) -> StepResult:
        """Fill the StepResult from the machine's arrays."""
        mc = self._machine
        S = mc.S
        if status == L.ST_ROWS_FULL:  # pragma: no cover - the buffer holds max_step_time of steps and events
            raise RuntimeError("the recording buffer of the machine is full")
        record = S[L.S_RECORD] != 0.0
        for t, code, row, leg in mc.events():
            name = self._event(code, leg)
            res.events.append((t, name))
            if record:
                res.event_rows[name] = row
        for i in range(self.n_legs):
            res.t_td_leg[i] = mc.leg(i, L.SL_T_TD)
            res.t_to_leg[i] = mc.leg(i, L.SL_T_TO)
            res.td_foot_x_leg[i] = mc.leg(i, L.SL_TD_FOOTX)
        res.t_td, res.td_foot_x = float(res.t_td_leg[res.lead]), float(res.td_foot_x_leg[res.lead])
        times = res.t_to_leg[np.isfinite(res.t_to_leg)]
        res.t_to = float(times.min()) if times.size else math.nan
        res.t_end = float(S[L.S_T_END])
        res.pid_integral = float(S[L.S_PIDINT])
        self.data.time = self.time
        if status == L.ST_OK:
            res.end = self.apex_state()
        elif status == L.ST_NO_APEX:
            res.status, res.reason = Status.NO_APEX, "no apex after take-off (vertical speed <= 0)"
        elif status == L.ST_TIMEOUT:
            res.status, res.reason = Status.TIMEOUT, f"no apex within {self.config.max_step_time} s"
        elif status == L.ST_FAIL:
            self._event(L.EV_FAIL, 0)
            res.status, res.reason = self.failure
        elif status == L.ST_UNHEALTHY:
            res.status, res.reason = self.check_alive()
        elapsed = self.time - t0
        if elapsed > 0:
            res.mean_theta = float(S[L.S_THINT]) / elapsed
        n = int(S[L.S_NROWS])
        if record and n:
            arr = mc.rows[:n].copy()
            arr[:, 0] -= t0
            res.series = {name: arr[:, i].copy() for i, name in enumerate(self._fields)}
        return res

    def run_step(
        self,
        theta_td: float,
        law: HipLaw,
        record: bool = False,
        pid_integral: float | None = None,
        on_sample: SampleHook | None = None,
    ) -> StepResult:
        """Simulate from the current section to the next with a fixed touch-down angle and hip law.

        Args:
            theta_td: touch-down leg angle from the ground (rad) of the leg that lands next.
            law: the hip law of every stance leg in this step (`controllers.hip_laws`).
            record: keep the time series (one sample per physics step and at each event; time from the
                start apex). Touch-down and take-off have two samples each, one per phase.
            pid_integral: the PID's pitch-error integral at the start (rad s), accumulated over stance and
                returned in `StepResult.pid_integral`; None: no integral.
            on_sample: called as on_sample(sim, row) after every recorded sample (side channels, e.g. Rerun).
        """
        callbacks.ensure_installed()
        res, t0 = self._prepare_step(theta_td, law, pid_integral)
        if not res.ok:
            return res
        mc = self._machine
        mc.begin_step(t0, record or on_sample is not None)
        res = self._end_step(res, t0, mc.run_loop())
        if on_sample is not None:
            for row in mc.rows[: int(mc.S[L.S_NROWS])]:
                on_sample(self, tuple(float(v) for v in row))
            if not record:
                res.series, res.event_rows = None, {}
        return res


def run_steps(
    sims: list[Simulation],
    theta_td: list[float],
    laws: list[HipLaw],
    pid_integrals: list[float | None] | None = None,
    record: bool = False,
    contact_forces: bool = True,
) -> list[StepResult]:
    """One step of each simulation, together in numba's threads.

    The same results as `sim.run_step(..., record=record)` of each, one after the other (tested). With `record`
    and not `contact_forces` the samples skip the forward pass that gives the constraint forces: the series'
    GRF columns (`grf_x_constraint`, `grf_y_constraint`) are NaN, every other column has the bits of a full
    recording. Every simulation
    needs its own model (they all do: one per Simulation).
    """
    n = len(sims)
    pid_integrals = pid_integrals if pid_integrals is not None else [None] * n
    out: list[StepResult | None] = [None] * n
    batch, t0s = [], []
    callbacks.ensure_installed()
    for i, sim in enumerate(sims):
        res, t0 = sim._prepare_step(theta_td[i], laws[i], pid_integrals[i])
        if res.ok:
            batch.append(i)
            t0s.append(t0)
        out[i] = res
    if batch:
        machines = [sims[i]._machine for i in batch]
        for mc, t0 in zip(machines, t0s, strict=True):
            mc.begin_step(t0, record, contact_forces)
        status = run_loops(machines, record)
        for j, i in enumerate(batch):
            out[i] = sims[i]._end_step(out[i], t0s[j], int(status[j]))
    return out


def advance_sims(sims: list[Simulation], left: np.ndarray) -> tuple[np.ndarray, list[str | None]]:
    """`advance_for(left[i])` of every simulation together (threads): (piece lengths, events)."""
    callbacks.ensure_installed()
    pieces, codes, legs = advance_many([s._machine for s in sims], left)
    return pieces, [s._event(int(c), int(g)) for s, c, g in zip(sims, codes, legs, strict=True)]
