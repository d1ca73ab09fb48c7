"""Periodic gaits as fixed points of the apex-to-apex return map, evaluated by the MuJoCo simulation.

`ReturnMap` is the map P(y, xdot, theta, theta_dot; theta_td, theta_vp); `solve_orbit` finds its periodic orbit
at a target speed and mean pitch by damped Newton iteration and reports the Floquet multipliers of the closed
loop with the paper's per-step laws (`tslip_mj.analysis.floquet`).
"""

from __future__ import annotations

import math

import numpy as np

from ..controllers.pid import PIDGains
from ..controllers.state import ApexState
from ..controllers.supervisor import PaperControllerParams
from ..controllers.virtual_point import VirtualPoint
from ..core.params import SimConfig, TSLIPParams
from ..core.sim import Simulation, StepResult
from ..core.status import Status
from .floquet import closed_loop_matrix, stabilising_gains
from .gait import Gait, initial_guess
from .metrics import step_metrics

# finite-difference steps of the map's arguments (m, m/s, rad, rad/s, rad, rad)
FD_STEP = np.array([1e-6, 1e-6, 1e-6, 1e-5, 1e-6, 1e-6])
NEWTON_FD_FACTOR = 10.0  # Newton's Jacobian uses steps this many times FD_STEP (forward differences)
NEWTON_MIN_DAMPING = 1e-3  # the damped Newton step is halved down to this fraction before it stalls
LOOSE_TOL = 1e-6  # a Newton run that ends above `tol` but below this is still a gait (its reason says so)


class ReturnMap:
    """The apex-to-apex map P(y, xdot, theta, theta_dot; theta_td, theta_vp) evaluated by the MuJoCo model."""

    def __init__(
        self,
        params: TSLIPParams,
        r_vp: float,
        config: SimConfig | None = None,
        pid: PIDGains | None = None,
        theta_des: float = 0.0,
    ) -> None:
        self.sim = Simulation(params, config)
        self.r_vp = r_vp
        self.pid, self.theta_des = pid, theta_des  # a PID (no integral) in the loop: the VP+PID gait
        self.evaluations = 0

    def step(self, apex: ApexState, theta_td: float, theta_vp: float, record: bool = False) -> StepResult:
        self.evaluations += 1
        self.sim.reset(apex, theta_td)
        vp = VirtualPoint(self.r_vp, theta_vp)
        return self.sim.run_step(theta_td, vp, self.pid, self.theta_des, record=record)

    def __call__(self, z: np.ndarray) -> np.ndarray | None:
        """z = (y, xdot, theta, theta_dot, theta_td, theta_vp) -> (y', xdot', theta', theta_dot', mean theta).

        None where the step does not complete (or a Newton trial leaves the VP angle's range).
        """
        if not abs(z[5]) <= math.pi:
            return None
        res = self.step(ApexState(z[0], z[1], z[2], z[3]), z[4], z[5])
        if not res.ok:
            return None
        e = res.end
        return np.array([e.y, e.x_dot, e.theta, e.theta_dot, res.mean_theta])


def return_map_jacobian(pmap: ReturnMap, z: np.ndarray) -> np.ndarray | None:
    """Central-difference Jacobian of the return map at z (columns: y, xdot, theta, theta_dot, theta_td and,
    for a VP off the CoM, theta_vp); None if a perturbed step does not complete."""
    cols = [0, 1, 2, 3, 4] + ([5] if pmap.r_vp != 0.0 else [])
    J = np.empty((5, len(cols)))
    for j, c in enumerate(cols):
        zp, zm = z.copy(), z.copy()
        zp[c] += FD_STEP[c]
        zm[c] -= FD_STEP[c]
        fp, fm = pmap(zp), pmap(zm)
        if fp is None or fm is None:
            return None
        J[:, j] = (fp - fm) / (2 * FD_STEP[c])
    return J


def finish_gait(
    gait: Gait, pmap: ReturnMap, z: np.ndarray, ctrl: PaperControllerParams, auto_gains: bool = False
) -> Gait:
    """Record the steady step from z, compute metrics and the Floquet multipliers of the closed loop (with the
    per-step gains of `ctrl`, or with the stabilising gains chosen for this orbit if auto_gains)."""
    step = pmap.step(ApexState(z[0], z[1], z[2], z[3]), z[4], z[5], record=True)
    if not step.ok:
        gait.status, gait.reason = step.status, step.reason
        return gait
    gait.apex = ApexState(z[0], z[1], z[2], z[3])
    gait.theta_td, gait.theta_vp = float(z[4]), float(z[5])
    gait.step = step
    gait.metrics = step_metrics(step, pmap.sim.params, pmap.sim.config)
    J = return_map_jacobian(pmap, z)
    if J is not None:
        if auto_gains:
            ctrl, _ = stabilising_gains(J, ctrl)
        gait.controller = ctrl
        gait.jacobian = J
        A = closed_loop_matrix(J, ctrl)
        if pmap.r_vp == 0.0:
            # A VP at the CoM exerts no moment: pitch and pitch rate are neutral (multipliers exactly 1 in the
            # template), so the stability of the gait is that of (y, xdot, theta_td).
            keep = [0, 1, 4]
            A, J4 = A[np.ix_(keep, keep)], J[np.ix_([0, 1], [0, 1])]
        else:
            J4 = J[:4, :4]
        gait.floquet = np.linalg.eigvals(A)
        gait.floquet_open_loop = np.linalg.eigvals(J4)
    return gait


def solve_orbit(
    params: TSLIPParams,
    speed: float,
    r_vp: float,
    theta_des: float = math.radians(-10.0),
    config: SimConfig | None = None,
    guess: tuple[ApexState, float, float] | None = None,
    controller: PaperControllerParams | None = None,
    tol: float = 1e-9,
    max_iter: int = 30,
) -> Gait:
    """Periodic orbit of the apex return map by damped Newton iteration.

    The Floquet multipliers are those of the closed loop with the paper's per-step laws (Raibert and VP-angle
    adaptation) at the gains of `controller`; without it, at the gains chosen for this orbit by
    `stabilising_gains` (reported in `Gait.controller`).

    Unknowns: apex height, pitch and pitch rate, touch-down angle and VP angle; equations: the apex state
    returns to itself with forward speed `speed`, and the step's mean pitch equals `theta_des`. For a VP at the
    CoM the pitch rate is zero and the pitch is theta_des by construction, and the VP angle does not exist.
    """
    auto = controller is None
    ctrl = controller or PaperControllerParams(speed=speed, r_vp=r_vp, theta_des=theta_des)
    gait = Gait(Status.NOT_CONVERGED, "", params, speed, r_vp, theta_des, "orbit")
    pmap = ReturnMap(params, r_vp, config)
    if guess is None:
        a0, td0 = initial_guess(speed, theta_des)
        guess = (a0, td0, 0.0)
    a0, td0, vp0 = guess
    z = np.array([a0.y, speed, a0.theta, a0.theta_dot, td0, vp0], dtype=np.float64)
    if r_vp == 0.0:
        unknowns, eqs = [0, 4], [0, 1]
        z[2], z[3], z[5] = theta_des, 0.0, 0.0
    else:
        unknowns, eqs = [0, 2, 3, 4, 5], [0, 1, 2, 3, 4]

    def residual(zz: np.ndarray) -> np.ndarray | None:
        f = pmap(zz)
        if f is None:
            return None
        r = f - np.array([zz[0], speed, zz[2], zz[3], theta_des])
        return r[eqs]

    r = residual(z)
    if r is None:
        gait.status, gait.reason = Status.FELL, "the initial guess does not complete a step"
        gait.map_evaluations = pmap.evaluations
        return gait
    for it in range(max_iter):
        norm = float(np.max(np.abs(r)))
        gait.history.append({"iteration": it, "residual": norm})
        if norm < tol:
            gait.status, gait.reason, gait.residual = Status.OK, "", norm
            return _counted(finish_gait(gait, pmap, z, ctrl, auto), pmap)
        J = np.empty((len(eqs), len(unknowns)))
        ok = True
        for j, c in enumerate(unknowns):
            zp = z.copy()
            h = FD_STEP[c] * NEWTON_FD_FACTOR
            zp[c] += h
            rp = residual(zp)
            if rp is None:
                ok = False
                break
            J[:, j] = (rp - r) / h
        if not ok:
            gait.reason = "a finite-difference step fell"
            break
        try:
            dz = np.linalg.lstsq(J, -r, rcond=None)[0]
        except np.linalg.LinAlgError:
            gait.reason = "singular Jacobian"
            break
        # damped step: halve until the residual decreases and the step completes
        lam = 1.0
        while lam > NEWTON_MIN_DAMPING:
            zn = z.copy()
            zn[unknowns] += lam * dz
            rn = residual(zn)
            if rn is not None and np.max(np.abs(rn)) < norm:
                z, r = zn, rn
                break
            lam *= 0.5
        else:
            gait.reason = f"Newton stalled at residual {norm:.3g}"
            break
    gait.residual = float(np.max(np.abs(r)))
    gait.map_evaluations = pmap.evaluations
    if not gait.reason:
        gait.reason = f"not converged in {max_iter} Newton iterations (residual {gait.residual:.3g})"
    if gait.residual < LOOSE_TOL:  # converged to a looser tolerance: still a gait, say so
        gait.status = Status.OK
        gait.reason = f"residual {gait.residual:.2g} above tol {tol:.0e}"
        return _counted(finish_gait(gait, pmap, z, ctrl, auto), pmap)
    return gait


def _counted(gait: Gait, pmap: ReturnMap) -> Gait:
    gait.map_evaluations = pmap.evaluations
    return gait
