"""Exact reference of one apex-to-apex step of the TSLIP template: the spec's hybrid equations, solved tightly.

This module is the independent check of the MuJoCo model, and is kept independent on purpose: it does not use
MuJoCo, nor the simulation's stance law (`tslip_mj.core.law`: its damper, saturation and state handling are
written again here from docs/conventions.md), nor its event location. It solves the equations directly, so the
MuJoCo model (`tslip_mj.core.sim`) can be held against it:

- Descending flight is analytic (ballistic CoM, constant pitch rate). The touch-down time is the first root of
  the foot height (foot at l0 and angle theta_L from the ground), located by bracketing and Brent's method.
- Stance: massless leg, foot F fixed at the touch-down point, state (x, y, theta, vx, vy, omega);
  F_a = k(l0 - l) + damper (bilinear -c*ldot*(l0 - l) or linear -c*ldot), GRF = F_a*e + (tau/l)*e_perp,
  m*a = GRF + m*g, J*theta_ddot = (F - C) x GRF. Integrated with `scipy.integrate.solve_ivp` (DOP853,
  rtol = atol = 1e-12 by default). Take-off is a located event: l = l0 while extending, or F_a = 0 falling.
- The works (hip: total, VP and PID parts, positive and negative; leg: positive and negative; damper) and the
  pitch integral are extra ODE states, so they are exact to the integrator tolerance, not quadratures of samples.
- Ascending flight and the apex are analytic.

The controllers are shared on purpose: the hip torque is `controllers.virtual_point_torque` plus, optionally,
`controllers.pid_torque` with a constant integral, the sum saturated at +-tau_max as the simulation's law does.
A comparison with the MuJoCo model therefore tests the model, not the controller.

`reference_step` returns a `ReferenceStep`; `ReferenceStep.sample(t)` gives, at any times of the step, the
same series fields as `StepResult.series` (so `tslip_mj.analysis.metrics.grf_parts`, `powers`,
`mechanical_energy` and `estimate_vp` accept it) plus the exact GRF and the powers; `reference_metrics` gives
the keys of `tslip_mj.analysis.metrics.step_metrics` (without the VP estimate), from the exact events, work
states and extrema.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, minimize_scalar

from ..controllers.pid import PIDGains, pid_torque
from ..controllers.state import ApexState, StanceState
from ..controllers.virtual_point import VirtualPoint, virtual_point_torque
from ..core.params import SimConfig, TSLIPParams
from ..core.series import SERIES_FIELDS
from ..core.status import Status

# Extra ODE states after the 6 mechanical ones (all integrals over stance).
_W_NAMES = (
    "hip_net",
    "hip_pos",
    "hip_neg",
    "hip_vp",
    "hip_pid",
    "leg_pos",
    "leg_neg",
    "damper",
    "theta_integral",
)
_NW = len(_W_NAMES)
_FLIGHT_SCAN = 1e-3  # s, bracket width when scanning the analytic foot height for the touch-down root

SAMPLE_FIELDS = SERIES_FIELDS + ("tau", "grf_x", "grf_y", "p_hip", "p_damper", "p_leg", "energy")


@dataclass(frozen=True)
class _Stance:
    """Everything the stance equations give at one state (SI units)."""

    hx: float
    hy: float
    vhx: float
    vhy: float
    l: float
    ex: float
    ey: float
    ldot: float
    psi_dot: float
    f_spring: float
    f_damper: float
    tau_vp: float
    tau_pid: float
    grf_x: float
    grf_y: float

    @property
    def f_axial(self) -> float:
        return self.f_spring + self.f_damper

    @property
    def tau(self) -> float:
        return self.tau_vp + self.tau_pid


@dataclass
class ReferenceStep:
    """One exact apex-to-apex step. Times are from the start apex (s); angles in rad."""

    status: Status
    reason: str
    params: TSLIPParams
    start: ApexState
    theta_td: float
    vp: VirtualPoint
    pid: PIDGains | None
    theta_des: float
    pid_integral: float
    tau_max: float
    t_td: float = math.nan
    t_to: float = math.nan
    t_end: float = math.nan
    end: ApexState | None = None
    mean_theta: float = math.nan
    foot: tuple[float, float] = (math.nan, math.nan)  # m, world position of the stance foot
    td_state: np.ndarray | None = None  # (x, y, theta, vx, vy, omega) at touch-down
    to_state: np.ndarray | None = None  # ... at take-off
    takeoff_event: str = ""  # "length" (l = l0) or "force" (F_a = 0)
    work: dict[str, float] = field(default_factory=dict)  # J, and the pitch integral (rad s)
    spring_energy_lost: float = 0.0  # J, spring energy still stored at a force take-off (l < l0): the massless
    # leg extends to l0 without doing work, so E(end apex) - E(start) = hip + damper work - this
    omega_zero_times: tuple[float, ...] = ()  # s, stance instants where the pitch rate crosses zero
    nfev: int = 0
    _solution: object = field(default=None, repr=False)  # scipy OdeSolution of stance, time from touch-down

    @property
    def ok(self) -> bool:
        return self.status == Status.OK

    @property
    def contact_time(self) -> float:
        return self.t_to - self.t_td

    # --- state at any time ---------------------------------------------------------------------------------
    def _stance_z(self, t: float) -> np.ndarray:
        return self._solution(t - self.t_td)

    def state(self, t: float) -> np.ndarray:
        """(x, y, theta, vx, vy, omega) at time t in [0, t_end] (flight analytic, stance dense output)."""
        g = self.params.g
        a = self.start
        if t <= self.t_td or not math.isfinite(self.t_to):
            return np.array(
                [a.x + a.x_dot * t, a.y - 0.5 * g * t * t, a.theta + a.theta_dot * t, a.x_dot, -g * t, a.theta_dot]
            )
        if t <= self.t_to:
            return np.asarray(self._stance_z(t)[:6], dtype=np.float64)
        x, y, th, vx, vy, om = self.to_state
        s = t - self.t_to
        return np.array([x + vx * s, y + vy * s - 0.5 * g * s * s, th + om * s, vx, vy - g * s, om])

    def sample(self, t: np.ndarray | float) -> dict[str, np.ndarray]:
        """All SAMPLE_FIELDS at the times t (s from the start apex). Stance includes its closed end points.

        grf_*_constraint hold the exact GRF (the reference has no constraint; the keys make the result a
        drop-in for `StepResult.series`). energy is trunk kinetic + potential + leg spring (J).
        """
        ts = np.atleast_1d(np.asarray(t, dtype=np.float64))
        out = {name: np.zeros(ts.size) for name in SAMPLE_FIELDS}
        p = self.params
        psi_descent = math.pi / 2 - self.theta_td
        psi_ascent = _leg_angle(*self._foot_hip_vector(self.to_state)) if self.to_state is not None else math.nan
        for i, ti in enumerate(ts):
            z = self.state(float(ti))
            x, y, th, vx, vy, om = z
            stance = self.t_td <= ti <= self.t_to
            row = {"t": ti, "x": x, "y": y, "theta": th, "vx": vx, "vy": vy, "omega": om}
            if stance:
                q = _stance_quantities(
                    z, self.foot, p, self.vp, self.pid, self.theta_des, self.pid_integral, self.tau_max
                )
                row.update(
                    l=q.l,
                    ldot=q.ldot,
                    psi=_leg_angle(q.ex, q.ey),
                    psi_dot=q.psi_dot,
                    foot_x=self.foot[0],
                    foot_y=self.foot[1],
                    f_spring=q.f_spring,
                    f_damper=q.f_damper,
                    tau_vp=q.tau_vp,
                    tau_pid=q.tau_pid,
                    grf_x_constraint=q.grf_x,
                    grf_y_constraint=q.grf_y,
                    stance=1.0,
                    tau=q.tau,
                    grf_x=q.grf_x,
                    grf_y=q.grf_y,
                    p_hip=q.tau * (q.psi_dot - om),
                    p_damper=q.f_damper * q.ldot,
                    p_leg=q.f_axial * q.ldot,
                )
                spring = 0.5 * p.k * (p.l0 - q.l) ** 2
            else:
                psi = psi_descent if ti <= self.t_td else psi_ascent
                hx, hy = _hip(x, y, th, p.r_hc)
                row.update(l=p.l0, psi=psi, foot_x=hx + p.l0 * math.sin(psi), foot_y=hy - p.l0 * math.cos(psi))
                spring = 0.0
            row["energy"] = 0.5 * p.m * (vx * vx + vy * vy) + 0.5 * p.J * om * om + p.m * p.g * y + spring
            for k, v in row.items():
                out[k][i] = v
        return out

    def series(self, n: int = 2001) -> dict[str, np.ndarray]:
        """Samples on a uniform grid of n points over the step, plus the touch-down and take-off instants."""
        t = np.union1d(np.linspace(0.0, self.t_end, n), [self.t_td, self.t_to])
        return self.sample(t)

    def _foot_hip_vector(self, z: np.ndarray) -> tuple[float, float]:
        hx, hy = _hip(z[0], z[1], z[2], self.params.r_hc)
        dx, dy = hx - self.foot[0], hy - self.foot[1]
        l = math.hypot(dx, dy)
        return dx / l, dy / l

    def energy(self, t: float) -> float:
        return float(self.sample(t)["energy"][0])


def _hip(x: float, y: float, theta: float, r_hc: float) -> tuple[float, float]:
    """H = C - r_HC*u(theta), u = (-sin, cos)."""
    return x + r_hc * math.sin(theta), y - r_hc * math.cos(theta)


def _leg_angle(ex: float, ey: float) -> float:
    """Absolute leg angle psi (CCW, 0 = hanging down) of the foot->hip unit vector e = (-sin psi, cos psi)."""
    return math.atan2(-ex, ey)


def _damper(params: TSLIPParams, l: float, ldot: float) -> float:
    if params.damping == "bilinear":
        return -params.c * ldot * (params.l0 - l)
    return -params.c * ldot


def hip_torque(
    s: StanceState,
    vp: VirtualPoint,
    pid: PIDGains | None,
    theta_des: float,
    pid_integral: float,
    tau_max: float,
) -> tuple[float, float]:
    """(tau_vp, tau_pid) (N m): the VP law, plus the PID whose sum with it is saturated at +-tau_max."""
    tau_vp = virtual_point_torque(s, vp, tau_max)
    if pid is None:
        return tau_vp, 0.0
    tau_pid = pid_torque(s.theta, s.omega, pid_integral, pid, theta_des)
    total = min(max(tau_vp + tau_pid, -tau_max), tau_max)
    return tau_vp, total - tau_vp


def _stance_quantities(
    z: np.ndarray,
    foot: tuple[float, float],
    p: TSLIPParams,
    vp: VirtualPoint,
    pid: PIDGains | None,
    theta_des: float,
    pid_integral: float,
    tau_max: float,
) -> _Stance:
    x, y, th, vx, vy, om = (float(v) for v in z[:6])
    fx, fy = foot
    hx, hy = _hip(x, y, th, p.r_hc)
    vhx, vhy = vx + p.r_hc * math.cos(th) * om, vy + p.r_hc * math.sin(th) * om
    dx, dy = hx - fx, hy - fy
    l = math.hypot(dx, dy)
    ex, ey = dx / l, dy / l
    ldot = vhx * ex + vhy * ey
    psi_dot = (ex * vhy - ey * vhx) / l
    f_sp = p.k * (p.l0 - l)
    f_dp = _damper(p, l, ldot)
    s = StanceState(x, y, th, om, hx, hy, fx, fy, l, f_sp + f_dp)
    tau_vp, tau_pid = hip_torque(s, vp, pid, theta_des, pid_integral, tau_max)
    f_t = (tau_vp + tau_pid) / l
    fa = f_sp + f_dp
    return _Stance(
        hx, hy, vhx, vhy, l, ex, ey, ldot, psi_dot, f_sp, f_dp, tau_vp, tau_pid, fa * ex - f_t * ey, fa * ey + f_t * ex
    )


def touchdown_time(params: TSLIPParams, apex: ApexState, theta_td: float, t_max: float) -> float:
    """First time after the apex when the analytic foot height reaches zero (nan if none before t_max)."""
    p = params
    foot_drop = p.l0 * math.sin(theta_td)

    def height(t: float) -> float:
        return apex.y - 0.5 * p.g * t * t - p.r_hc * math.cos(apex.theta + apex.theta_dot * t) - foot_drop

    if height(0.0) <= 0.0:
        return math.nan
    a = 0.0
    while a < t_max:
        b = a + _FLIGHT_SCAN
        if height(b) <= 0.0:
            return brentq(height, a, b, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200)
        a = b
    return math.nan


def reference_step(
    params: TSLIPParams,
    apex: ApexState,
    theta_td: float,
    vp: VirtualPoint,
    pid: PIDGains | None = None,
    theta_des: float = 0.0,
    tau_max: float = SimConfig().tau_max,
    pid_integral: float = 0.0,
    rtol: float = 1e-12,
    atol: float = 1e-12,
    max_step_time: float = SimConfig().max_step_time,
) -> ReferenceStep:
    """Solve one apex-to-apex step exactly (to the ODE tolerance).

    Args:
        params: the template's morphology and damping.
        apex: start state (vertical CoM velocity zero).
        theta_td: touch-down leg angle from the ground, forward side (rad).
        vp: virtual point of this stance.
        pid: PID gains added to the VP torque, or None.
        theta_des: desired pitch of the PID (rad).
        tau_max: saturation of the hip torque (N m), as in the MuJoCo path.
        pid_integral: the PID's pitch-error integral (rad s), constant over the stance.
        rtol, atol: tolerances of the stance ODE (DOP853).
        max_step_time: a step whose stance has not ended by this time (s) is a timeout.

    Returns:
        A `ReferenceStep`; its status is "ok", or "fell" / "no_apex" / "timeout" with a reason.
    """
    p = params
    res = ReferenceStep(Status.OK, "", p, apex, theta_td, vp, pid, theta_des, pid_integral, tau_max)
    t_td = touchdown_time(p, apex, theta_td, max_step_time)
    if not math.isfinite(t_td):
        res.status = Status.FELL
        res.reason = "foot below ground at apex or no touch-down within max_step_time"
        return res
    g = p.g
    z_td = np.array(
        [
            apex.x + apex.x_dot * t_td,
            apex.y - 0.5 * g * t_td * t_td,
            apex.theta + apex.theta_dot * t_td,
            apex.x_dot,
            -g * t_td,
            apex.theta_dot,
        ]
    )
    hx, hy = _hip(z_td[0], z_td[1], z_td[2], p.r_hc)
    foot = (hx + p.l0 * math.cos(theta_td), hy - p.l0 * math.sin(theta_td))
    res.t_td, res.td_state, res.foot = t_td, z_td, foot
    ctrl = (p, vp, pid, theta_des, pid_integral, tau_max)

    def rhs(_t: float, z: np.ndarray) -> np.ndarray:
        q = _stance_quantities(z, foot, *ctrl)
        om = z[5]
        ax = q.grf_x / p.m
        ay = q.grf_y / p.m - g
        alpha = ((foot[0] - z[0]) * q.grf_y - (foot[1] - z[1]) * q.grf_x) / p.J
        rate = q.psi_dot - om  # hip joint rate
        p_hip = q.tau * rate
        p_leg = q.f_axial * q.ldot
        return np.array(
            [
                z[3],
                z[4],
                om,
                ax,
                ay,
                alpha,
                p_hip,
                max(p_hip, 0.0),
                min(p_hip, 0.0),
                q.tau_vp * rate,
                q.tau_pid * rate,
                max(p_leg, 0.0),
                min(p_leg, 0.0),
                q.f_damper * q.ldot,
                z[2],
            ]
        )

    def ev_length(_t: float, z: np.ndarray) -> float:
        return _stance_quantities(z, foot, *ctrl).l - p.l0

    def ev_force(_t: float, z: np.ndarray) -> float:
        return _stance_quantities(z, foot, *ctrl).f_axial

    def ev_fell(_t: float, z: np.ndarray) -> float:
        return _hip(z[0], z[1], z[2], p.r_hc)[1] - 0.3 * p.l0

    def ev_omega(_t: float, z: np.ndarray) -> float:
        return z[5]

    ev_length.terminal, ev_length.direction = True, 1.0
    ev_force.terminal, ev_force.direction = True, -1.0
    ev_fell.terminal, ev_fell.direction = True, -1.0
    ev_omega.terminal, ev_omega.direction = False, 0.0
    z0 = np.concatenate([z_td, np.zeros(_NW)])
    sol = solve_ivp(
        rhs,
        (0.0, max_step_time - t_td),
        z0,
        method="DOP853",
        rtol=rtol,
        atol=atol,
        events=(ev_length, ev_force, ev_fell, ev_omega),
        dense_output=True,
    )
    res.nfev = int(sol.nfev)
    res._solution = sol.sol
    res.omega_zero_times = tuple(float(t) + t_td for t in sol.t_events[3])
    hit = [
        (float(sol.t_events[i][0]), name) for i, name in enumerate(("length", "force", "fell")) if sol.t_events[i].size
    ]
    if not hit:
        res.status, res.reason = Status.TIMEOUT, f"no take-off within {max_step_time} s"
        return res
    t_ev, name = min(hit)
    if name == "fell":
        res.status, res.reason = Status.FELL, "hip dropped to 0.3*l0"
        return res
    z_to = sol.y[:, -1]
    res.t_to = t_td + t_ev
    res.to_state = np.array(z_to[:6])
    res.takeoff_event = name
    res.work = {k: float(v) for k, v in zip(_W_NAMES, z_to[6:], strict=True)}
    res.work["leg_net"] = res.work["leg_pos"] + res.work["leg_neg"]
    l_to = _stance_quantities(z_to, foot, *ctrl).l
    res.spring_energy_lost = 0.5 * p.k * (p.l0 - l_to) ** 2 if name == "force" else 0.0
    x, y, th, vx, vy, om = res.to_state
    if vy <= 0.0:
        res.status, res.reason = Status.NO_APEX, "no apex after take-off (vertical speed <= 0)"
        return res
    t_up = vy / g
    res.t_end = res.t_to + t_up
    res.end = ApexState(y=y + 0.5 * vy * vy / g, x_dot=vx, theta=th + om * t_up, theta_dot=om, x=x + vx * t_up)
    a = apex
    integral = (
        a.theta * t_td + 0.5 * a.theta_dot * t_td**2 + res.work["theta_integral"] + th * t_up + 0.5 * om * t_up**2
    )
    res.mean_theta = integral / res.t_end
    return res


def _extremum(f, t0: float, t1: float, sign: float, n: int = 801) -> tuple[float, float]:
    """(t, value) of the max of sign*f on [t0, t1]: grid search refined by a bounded scalar minimisation."""
    ts = np.linspace(t0, t1, n)
    vals = np.array([sign * f(t) for t in ts])
    i = int(np.argmax(vals))
    best_t, best = float(ts[i]), float(vals[i])
    lo, hi = float(ts[max(i - 1, 0)]), float(ts[min(i + 1, n - 1)])
    if hi > lo:
        r = minimize_scalar(lambda t: -sign * f(t), bounds=(lo, hi), method="bounded", options={"xatol": 1e-13})
        if -r.fun > best:
            best_t, best = float(r.x), float(-r.fun)
    return best_t, sign * best


def reference_metrics(ref: ReferenceStep) -> dict[str, float]:
    """The keys of `tslip_mj.analysis.metrics.step_metrics` (no VP estimate) for an exact step, from its events,
    work states and located extrema."""
    if not ref.ok:
        raise ValueError("reference_metrics needs a completed step (status ok)")
    p = ref.params
    t_c, T = ref.contact_time, ref.t_end
    cand = [0.0, ref.t_td, ref.t_to, T, *ref.omega_zero_times]
    th = {t: float(ref.state(t)[2]) for t in cand}
    t_min = min(th, key=th.get)
    w = ref.work

    def stance(name: str):
        return lambda t: float(ref.sample(t)[name][0])

    a, b = ref.t_td, ref.t_to
    peak_tau = max(abs(_extremum(stance("tau"), a, b, s)[1]) for s in (1.0, -1.0))
    peak_ldot = max(abs(_extremum(stance("ldot"), a, b, s)[1]) for s in (1.0, -1.0))
    l_min = _extremum(stance("l"), a, b, -1.0)[1]
    f_sp, f_dp = stance("f_spring"), stance("f_damper")
    f_dp_peak = max(abs(_extremum(f_dp, a, b, s)[1]) for s in (1.0, -1.0))
    return {
        "duty_factor": t_c / (2.0 * T),
        "contact_time": t_c,
        "step_time": T,
        "trunk_mean_deg": math.degrees(ref.mean_theta),
        "excursion_deg": math.degrees(max(th.values()) - min(th.values())),
        "stance_omega_mean_deg_s": math.degrees(float(ref.to_state[2] - ref.td_state[2]) / t_c),
        "max_flexion_phase_pct": ((t_min - ref.t_td) % T) / (2.0 * T) * 100.0,
        "leg_work_pos": w["leg_pos"],
        "leg_work_neg": w["leg_neg"],
        "leg_work_net": w["leg_net"],
        "hip_work_pos": w["hip_pos"],
        "hip_work_neg": w["hip_neg"],
        "hip_work_net": w["hip_net"],
        "damper_work": w["damper"],
        "peak_hip_torque": peak_tau,
        "peak_leg_force": _extremum(lambda t: f_sp(t) + f_dp(t), a, b, 1.0)[1],
        "max_compression": p.l0 - l_min,
        "max_ldot": peak_ldot,
        "theta_td_deg": math.degrees(ref.theta_td),
        "spring_force_peak": p.k * (p.l0 - l_min),
        "damper_force_peak": f_dp_peak,
        "peak_grf_x": _extremum(stance("grf_x"), a, b, 1.0)[1],
        "min_grf_x": _extremum(stance("grf_x"), a, b, -1.0)[1],
        "peak_grf_y": _extremum(stance("grf_y"), a, b, 1.0)[1],
        "hip_work_vp": w["hip_vp"],
        "hip_work_pid": w["hip_pid"],
    }
