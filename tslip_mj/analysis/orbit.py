"""Periodic gaits as fixed points of the section-to-section return map, evaluated by the MuJoCo simulation.

`ReturnMap` is the map P(y, xdot, theta, theta_dot[, y_dot]; theta_td, theta_vp) of a model and gait
(`tslip_mj.analysis.section`: the apex of the flight for running, the stance leg vertical for walking);
`solve_orbit` finds its periodic orbit at a target speed and mean pitch by damped Newton iteration and reports the
Floquet multipliers of the closed loop with the paper's per-step laws (`tslip_mj.analysis.floquet`).
"""

from __future__ import annotations

import math

import numpy as np

from ..controllers.hip_laws import VPLaw
from ..controllers.limits import DEFAULT_THETA_DES
from ..controllers.pid import PIDGains
from ..controllers.state import ApexState
from ..controllers.supervisor import PaperControllerParams
from ..controllers.virtual_point import VirtualPoint
from ..core.params import SimConfig, TSLIPParams
from ..core.sim import Simulation, StepResult
from ..core.status import Status
from .floquet import closed_loop, closed_loop_matrix, stabilising_gains
from .gait import Gait, initial_guess
from .metrics import step_metrics
from .newton import jacobian, newton
from .section import Section

ORBIT_TOL = 1e-9  # max-norm residual of a gait's periodicity (m, m/s, rad, rad/s, rad)
LOOSE_TOL = 1e-6  # a Newton run that ends above `tol` but below this is still a gait (its reason says so)
WALK_SPEED_TOL = 1e-4  # m/s: on an undamped walking orbit the speed returns by energy; the model's drift is ~1e-6


class ReturnMap:
    """The section-to-section map P(y, xdot, theta, theta_dot[, y_dot]; theta_td, theta_vp) of the MuJoCo model."""

    def __init__(
        self,
        params: TSLIPParams,
        r_vp: float,
        config: SimConfig | None = None,
        pid: PIDGains | None = None,
        theta_des: float = 0.0,
        section: Section | None = None,
    ) -> None:
        self.section = section or Section()
        self.sim = Simulation(params, config, self.section.model, self.section.gait)
        self.r_vp = r_vp
        self.pid, self.theta_des = pid, theta_des  # a PID (no integral) in the loop: the VP+PID gait
        self.evaluations = 0

    def step(self, apex: ApexState, theta_td: float, theta_vp: float, record: bool = False) -> StepResult:
        self.evaluations += 1
        self.section.start(self.sim, apex, theta_td)
        law = VPLaw(VirtualPoint(self.r_vp, theta_vp), self.pid, self.theta_des)
        return self.sim.run_step(theta_td, law, record=record)

    def __call__(self, z: np.ndarray) -> np.ndarray | None:
        """z = (y, xdot, theta, theta_dot, theta_td, theta_vp[, y_dot]) -> (y', xdot', theta', theta_dot',
        mean theta[, y_dot']).

        None where the step does not complete (or a Newton trial leaves the VP angle's range).
        """
        if not abs(z[5]) <= math.pi:
            return None
        res = self.step(self.section.apex(z), z[4], z[5])
        if not res.ok:
            return None
        e = res.end
        out = [e.y, e.x_dot, e.theta, e.theta_dot, res.mean_theta]
        return np.array(out + [e.y_dot] if self.section.walking else out)


def return_map_jacobian(pmap: ReturnMap, z: np.ndarray) -> np.ndarray | None:
    """Central-difference Jacobian of the return map at z (columns: y, xdot, theta, theta_dot, theta_td, for a VP
    off the CoM theta_vp, walking y_dot); None if a perturbed step does not complete."""
    return jacobian(pmap, z, pmap.section.state_cols(pmap.r_vp))


def finish_gait(
    gait: Gait, pmap: ReturnMap, z: np.ndarray, ctrl: PaperControllerParams, auto_gains: bool = False
) -> Gait:
    """Record the steady step from z, compute metrics and the Floquet multipliers of the closed loop (with the
    per-step gains of `ctrl`, or with the stabilising gains chosen for this orbit if auto_gains)."""
    sec = pmap.section
    step = pmap.step(sec.apex(z), z[4], z[5], record=True)
    if not step.ok:
        gait.status, gait.reason = step.status, step.reason
        return gait
    gait.apex = sec.apex(z)
    gait.theta_td, gait.theta_vp = float(z[4]), float(z[5])
    gait.step = step
    gait.metrics = gait_metrics(step, pmap.sim, sec)
    J = return_map_jacobian(pmap, z)
    if J is not None:
        walk = sec.walking
        if auto_gains:
            ctrl, _ = stabilising_gains(J, ctrl, walk)
        gait.controller = ctrl
        gait.jacobian = J
        n = J.shape[1]
        if walk:
            A = closed_loop(J, pmap.r_vp, ctrl.steady_raibert, ctrl.k_vp, walking=True)
            rows = [0, 1, 5] if pmap.r_vp == 0.0 else [0, 1, 2, 3, 5]
            cols = [0, 1, n - 1] if pmap.r_vp == 0.0 else [0, 1, 2, 3, n - 1]
            J4 = J[np.ix_(rows, cols)]
        elif pmap.r_vp == 0.0:
            # A VP at the CoM exerts no moment: pitch and pitch rate are neutral (multipliers exactly 1 in the
            # template), so the stability of the gait is that of (y, xdot, theta_td).
            keep = [0, 1, 4]
            A = closed_loop_matrix(J, ctrl)[np.ix_(keep, keep)]
            J4 = J[np.ix_([0, 1], [0, 1])]
        else:
            A, J4 = closed_loop_matrix(J, ctrl), J[:4, :4]
        gait.floquet = np.linalg.eigvals(A)
        gait.floquet_open_loop = np.linalg.eigvals(J4)
    return gait


def solve_orbit(
    params: TSLIPParams,
    speed: float,
    r_vp: float,
    theta_des: float = DEFAULT_THETA_DES,
    config: SimConfig | None = None,
    guess: tuple[ApexState, float, float] | None = None,
    controller: PaperControllerParams | None = None,
    tol: float = ORBIT_TOL,
    max_iter: int = 30,
    section: Section | None = None,
) -> Gait:
    """Periodic orbit of the apex return map by damped Newton iteration.

    The Floquet multipliers are those of the closed loop with the paper's per-step laws (Raibert and VP-angle
    adaptation) at the gains of `controller`; without it, at the gains chosen for this orbit by
    `stabilising_gains` (reported in `Gait.controller`).

    Unknowns: apex height, pitch and pitch rate, touch-down angle and VP angle; equations: the apex state
    returns to itself with forward speed `speed`, and the step's mean pitch equals `theta_des`. For a VP at the
    CoM the pitch rate is zero and the pitch is theta_des by construction, and the VP angle does not exist.
    Walking (`section`) adds the vertical velocity at the section to the unknowns and its periodicity to the
    equations.
    """
    sec = section or Section()
    if guess is None:
        a0, td0 = initial_guess(speed, theta_des, sec, params)
        gait = _solve(params, speed, r_vp, theta_des, config, (a0, td0, 0.0), controller, tol, max_iter, sec)
        if gait.ok or sec.walking:
            return gait
        return continued_orbit(params, speed, r_vp, theta_des, config, controller, tol, max_iter, sec, gait)
    return _solve(params, speed, r_vp, theta_des, config, guess, controller, tol, max_iter, sec)


CONTINUATION_MIN_STEP = 1.0 / 4096  # the smallest step of the continuation parameter s in [0, 1] of one leg
CONTINUATION_MAX_SOLVES = 60  # per path
CLEARANCE_LIMIT = 1e-3  # m: a stall with the foot this close to the ground at the apex is the gait's edge
HIGH_APEX = 2.0  # leg lengths: a stall with the apex higher than this says so (the hop grew along the path)


def continued_orbit(
    params: TSLIPParams,
    speed: float,
    r_vp: float,
    theta_des: float,
    config: SimConfig | None,
    controller: PaperControllerParams | None,
    tol: float,
    max_iter: int,
    section: Section,
    direct: Gait,
) -> Gait:
    """The orbit continued from the paper's condition nearest to it: Table I's morphology, the paper's lean and
    r_VP = 0 at this speed, damping law and c, moved to this condition along a straight line in (m, J, k, l0, r_HC,
    lean, r_VP) with s from 0 to 1; where that stalls, again in three legs, each a straight line in its parameters:
    the morphology, then r_VP, then the lean (at r_VP = 0 a damped gait needs the paper's lean to be powered, so
    the lean moves last). Each orbit warm-starts the next; the step in s grows after a solve and halves after a
    failure. Used when the direct solve from `initial_guess` fails
    (`direct`, returned if the continuation fails too). The gait's reason says that it was continued, and in how
    many solves; a stalled continuation says where, and whether the last orbit had its foot within
    CLEARANCE_LIMIT of the ground at the apex (the edge of the gaits whose leg is set at the apex)."""
    base = TSLIPParams().replace(c=params.c, damping=params.damping, g=params.g)
    names = ("m", "J", "k", "l0", "r_hc")
    if all(getattr(base, n) == getattr(params, n) for n in names) and theta_des == DEFAULT_THETA_DES and r_vp == 0:
        return direct  # the start is the condition itself: nothing to continue from

    def morphology(s: float):
        p = base.replace(**{n: getattr(base, n) + s * (getattr(params, n) - getattr(base, n)) for n in names})
        return (p if s < 1.0 else params), DEFAULT_THETA_DES, 0.0

    def radius(s: float):
        return params, DEFAULT_THETA_DES, s * r_vp

    def lean(s: float):
        return params, DEFAULT_THETA_DES + s * (theta_des - DEFAULT_THETA_DES), r_vp

    p0, th0, _ = morphology(0.0)
    g = solve_orbit(p0, speed, 0.0, th0, config, section=section, tol=tol, max_iter=max_iter)
    solves, evaluations = 1, g.map_evaluations
    if not g.ok:
        return direct

    def straight(s: float):
        p = morphology(s)[0]
        return p, DEFAULT_THETA_DES + s * (theta_des - DEFAULT_THETA_DES), s * r_vp

    legs = [("the morphology", morphology), ("r_VP", radius), ("the lean", lean)]
    paths = [
        ("all at once", [("the straight line", straight)]),
        ("in legs", [leg for k, leg in enumerate(legs) if _moves(k, params, base, names, r_vp, theta_des)]),
    ]
    g0, tried = g, []
    for name, path in paths:
        got, solves, ev, why = _continue(path, g0, speed, config, controller, tol, max_iter, section, solves)
        evaluations += ev
        if got is not None:
            got.map_evaluations = evaluations + direct.map_evaluations
            note = f"continued from Table I ({name}: {', '.join(w for w, _ in path)}) in {solves} solves"
            got.reason = f"{got.reason}; {note}" if got.reason else note
            return got
        tried.append(f"{name}: {why}")
    direct.reason += "; continued from Table I " + "; ".join(tried)
    return direct


def _continue(path, g: Gait, speed, config, controller, tol, max_iter, section, solves: int):
    """Follow the legs of one continuation path from orbit g; (the orbit or None, solves so far, map evaluations,
    why it stalled). Along a leg each guess is the secant through the last two orbits, extrapolated to the next s
    (the last orbit itself at the leg's first step)."""
    evaluations, budget = 0, solves + CONTINUATION_MAX_SOLVES
    for n_leg, (what, at) in enumerate(path):
        last = n_leg == len(path) - 1
        s, ds, behind = 0.0, 0.25, None  # behind: (s, unknowns) of the orbit before g on this leg
        while s < 1.0 and solves < budget:
            s1 = min(1.0, s + ds)
            p1, th1, r1 = at(s1)
            z = _orbit_unknowns(g, th1, r1)
            if behind is not None:
                z = z + (z - behind[1]) * (s1 - s) / (s - behind[0])
            guess = (ApexState(y=z[0], x_dot=speed, theta=z[1], theta_dot=z[2]), z[3], z[4])
            ctrl = controller if (s1 == 1.0 and last) else None
            g1 = _solve(p1, speed, r1, th1, config, guess, ctrl, tol, max_iter, section)
            solves += 1
            evaluations += g1.map_evaluations
            if g1.ok:
                behind = (s, _orbit_unknowns(g, th1, r1))
                s, g, ds = s1, g1, min(2 * ds, 0.5)
            elif ds / 2 < CONTINUATION_MIN_STEP:
                break
            else:
                ds /= 2
        if s < 1.0:
            why = f"{what} to s = {s:.3g} of 1 in {solves} solves, then stalled"
            edge = apex_clearance(g)
            if edge < CLEARANCE_LIMIT:
                why += (
                    f" with the foot {edge * 1e3:.2g} mm above the ground at the apex (lean "
                    f"{math.degrees(-g.theta_des):.3g} deg, r_VP {g.r_vp:+.3g} m): the edge of the gaits whose leg is "
                    "set at its touch-down angle at the apex"
                )
            elif g.apex.y > HIGH_APEX * g.params.l0:
                why += f" with the apex {g.apex.y:.3g} m high ({g.apex.y / g.params.l0:.2g} leg lengths): the hop grew"
            return None, solves, evaluations, why
    return g, solves, evaluations, ""


def _orbit_unknowns(g: Gait, theta_des: float, r_vp: float) -> np.ndarray:
    """(apex y, theta, theta_dot, theta_td, theta_vp) of orbit g, as the guess at a condition with this lean and
    r_VP (a VP that leaves the CoM starts on the world vertical, `phase1_vp_angle`'s rule)."""
    vp = g.theta_vp if g.r_vp != 0.0 else (-theta_des if r_vp > 0 else 0.0)
    a = g.apex
    return np.array([a.y, a.theta, a.theta_dot, g.theta_td, vp])


def _moves(k: int, params, base, names, r_vp: float, theta_des: float) -> bool:
    """Whether leg k of the continuation changes anything (0 morphology, 1 r_VP, 2 lean)."""
    if k == 0:
        return any(getattr(base, n) != getattr(params, n) for n in names)
    return r_vp != 0.0 if k == 1 else theta_des != DEFAULT_THETA_DES


def apex_clearance(g: Gait) -> float:
    """Height of the foot above level ground at a running gait's apex, with the leg at its touch-down angle (m)."""
    from ..core.kinematics import hip_position

    p, a = g.params, g.apex
    return hip_position(0.0, a.y, a.theta, p.r_hc)[1] - p.l0 * math.sin(g.theta_td)


def _solve(params, speed, r_vp, theta_des, config, guess, controller, tol, max_iter, sec) -> Gait:
    """Newton from `guess` (the body of `solve_orbit`)."""
    auto = controller is None
    ctrl = controller or PaperControllerParams(speed=speed, r_vp=r_vp, theta_des=theta_des)
    gait = Gait(Status.NOT_CONVERGED, "", params, speed, r_vp, theta_des, "orbit", section=sec)
    pmap = ReturnMap(params, r_vp, config, section=sec)
    a0, td0, vp0 = guess
    z = np.array([a0.y, speed, a0.theta, a0.theta_dot, td0, vp0] + ([a0.y_dot] if sec.walking else []))
    walk = sec.walking
    if r_vp == 0.0:
        z[2], z[3], z[5] = theta_des, 0.0, 0.0
    if walk:
        # Walking is undamped (docs/conventions.md): the energy is conserved, so the speed at the section follows
        # from the other states and is set by the start (z[1] = speed), not solved for; the touch-down angle is
        # the gait's parameter (the angle of attack), not an unknown. The equations are the periodicity of
        # (y, theta, theta_dot, y_dot) and the mean pitch; the speed's periodicity holds by energy (checked below).
        unknowns, eqs = ([0, 6], [0, 5]) if r_vp == 0.0 else ([0, 2, 3, 5, 6], [0, 2, 3, 4, 5])
    elif r_vp == 0.0:
        unknowns, eqs = [0, 4], [0, 1]
    else:
        unknowns, eqs = [0, 2, 3, 4, 5], [0, 1, 2, 3, 4]

    def residual(zz: np.ndarray) -> np.ndarray | None:
        f = pmap(zz)
        if f is None:
            return None
        r = f - np.array([zz[0], speed, zz[2], zz[3], theta_des] + ([zz[6]] if walk else []))
        return r[eqs]

    sol = newton(residual, z, unknowns, tol, accept=LOOSE_TOL, max_iter=max_iter)
    gait.history, gait.residual = sol.history, sol.residual
    gait.map_evaluations = pmap.evaluations
    if not math.isfinite(sol.residual):
        gait.status, gait.reason = Status.FELL, sol.reason
        return gait
    if not sol.ok:
        gait.reason = sol.reason
        return gait
    gait.status, gait.reason = Status.OK, sol.reason
    if walk:
        f = pmap(sol.z)
        drift = abs(f[1] - speed) if f is not None else math.inf
        if drift > WALK_SPEED_TOL:
            gait.status = Status.NOT_CONVERGED
            gait.reason = f"the walking step's end speed is {drift:.2g} m/s off the start's (energy not conserved?)"
            return gait
    return _counted(finish_gait(gait, pmap, sol.z, ctrl, auto), pmap)


def gait_metrics(step: StepResult, sim: Simulation, section: Section) -> dict[str, float]:
    """The metrics of a recorded periodic step: the monopod's (`metrics.step_metrics`), or a biped's
    (`tslip_mj.analysis.biped_metrics`: per stride of two symmetric steps)."""
    if section.model == "monopod":
        return step_metrics(step, sim.params, sim.config)
    from .biped_metrics import biped_step_metrics

    return biped_step_metrics(step, sim, section)


def _counted(gait: Gait, pmap: ReturnMap) -> Gait:
    gait.map_evaluations = pmap.evaluations
    return gait
