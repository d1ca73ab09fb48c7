"""Per-condition design of the paper's two-phase controller from the Floquet multipliers of both phases.

The paper tunes its gains per condition (Sec. IV-A). Here the tuning is a computation on Jacobians of the
MuJoCo return map (checked against the nonlinear loop by `tslip_mj.analysis.decay.decay_check`):

- **Phase 1 (VP + PID, extended Raibert law)** is a gait of its own: its return map has the PID inside every
  stance and the VP at a fixed angle (`phase1_vp_angle`). `solve_phase1_orbit` finds its periodic orbit (Newton;
  with ki != 0 the PID integral is a state and the orbit needs a zero stance mean of the pitch error, but the
  procedure uses ki = 0:
  the integral would be one more state to settle). `phase1_closed_loop` is its linearised closed loop with the Raibert
  law (states y, xdot, theta, theta_dot, theta_td).
- **Phase 2 (PID off, VP-angle adaptation Eq. 7, Raibert law)** is the orbit of `gait.solve_orbit`;
  `phase2_closed_loop` (states y, xdot, theta, theta_dot, theta_td, theta_vp) with optional k_w.

Gains are chosen in stated boxes (PHASE1_BOX, PHASE2_BOX) by a deterministic global search (differential
evolution, fixed seed, then Nelder-Mead) of `transient_cost`: the summed squared deviation of the linear loop,
scaled by TYPICAL deviations and with the foot's clearance at apex as an extra output. The smallest spectral
radius in the box (the minimax design) is also found and reported: it is fast but fragile (its multipliers
coalesce, the transient grows several-fold and the basin is smaller than the start and hand-over deviations).

Controller variants (`controllers.two_phase.TwoPhaseParams.variant`):

- ``"paper"``: Eq. 7 exactly, theta_vp += k_vp*sign(r_vp)*(mean theta - theta_des), one PID stage.
- ``"+dw"``: Eq. 7 plus a step-to-step pitch-rate term, + k_w*(theta_dot_i - theta_dot_i-1) (apex values). It
  vanishes on every periodic orbit, so the orbit is the paper's; it only damps the trunk's pitch oscillation,
  which Eq. 7 sees only through the mean pitch. A priori where Eq. 7's design has a spectral radius above
  RHO_ACCEPT (at 10 m/s, r_VP = 0.4 no Eq. 7 gain in the box, or in a box 5x as wide, gets it below 1).
- ``"+ladder"``: phase 1 in several PID stages (stiff to soft along PID_LADDER).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.linalg._umath_linalg import eigvals as _eigvals
from scipy.linalg import lapack, solve_discrete_lyapunov
from scipy.optimize import differential_evolution, minimize

from ..controllers.hip_laws import VPLaw
from ..controllers.pid import PIDGains
from ..controllers.raibert import RaibertGains
from ..controllers.state import ApexState
from ..controllers.virtual_point import VirtualPoint
from ..core.params import SimConfig, TSLIPParams
from ..core.sim import Simulation
from .floquet import closed_loop, raibert_row
from .newton import jacobian, newton
from .section import Section

# --- stated search boxes ------------------------------------------------------------------------------------
PHASE1_BOX = {"k_xdot0": (-2.0, 0.5), "k_xdot": (-2.0, 2.0), "k_y": (-10.0, 10.0)}
PHASE2_BOX = {
    "k_vp": (0.0, 2.0),
    "k_xdot0": (-2.0, 0.5),
    "k_xdot": (-2.0, 2.0),
    "k_y": (-10.0, 10.0),
    "k_w": (-1.0, 1.0),
}
# Phase 1 runs down this ladder of PID gains (stiff trunk first; kd/kp = 0.1 s, ki = 0), factor sqrt(2) per rung,
# from 2400 N m/rad to 300 N m/rad (the package's default PID, 600/60, is on it).
PID_LADDER: tuple[PIDGains, ...] = tuple(PIDGains(2400.0 * 2 ** (-j / 2), 240.0 * 2 ** (-j / 2), 0.0) for j in range(7))
RHO_STABLE = 0.999
"""A linearised loop whose spectral radius is at least this is not stable: it has no finite transient cost, and
no gains whose search ends there make a gait of it (`design.unstable_adaptation`)."""
RHO_ACCEPT = 0.97  # Eq. 7 whose (robust) design has a spectral radius above this is too slow: use "paper+dw"
DESIGN_TIMESTEP = 1e-3  # s: orbits and Jacobians for the gain design are computed at least this coarse
PHASE1_TOL = 1e-10  # max-norm residual of a VP + PID stage's orbit
PHASE1_ACCEPT = 1e-7  # a stage orbit whose Newton run ends above PHASE1_TOL but below this is still used
VARIANTS = ("paper", "paper+dw", "paper+ladder", "paper+dw+ladder")
_BASE = VARIANTS
VARIANTS += tuple(v + "+vpramp" for v in _BASE)  # "+vpramp": behind the start-up stage (`procedure.PASSES`)
VARIANTS += tuple(v + "+slowtd" for v in _BASE)  # "+slowtd": the slow pass's limit on the touch-down angle
VARIANTS += tuple(v + "+startup" for v in VARIANTS)  # "+startup": a start-up limit acted on the touch-down angle


class Phase1Map:
    """Return map of the VP + PID phase: z = (y, xdot, theta, theta_dot, theta_td, I) -> (y', xdot', theta',
    theta_dot', mean theta, I'), with the VP fixed at theta_vp1 and I the PID's pitch-error integral (rad s),
    which accumulates over stance (a state of the map when ki != 0)."""

    def __init__(self, params, r_vp, theta_vp1, pid: PIDGains, theta_des, config=None, section: Section | None = None):
        self.section = section or Section()
        self.sim = Simulation(params, config, self.section.model, self.section.gait)
        self.vp = VirtualPoint(r_vp, theta_vp1)
        self.pid, self.theta_des = pid, theta_des
        self.evaluations = 0

    def __call__(self, z: np.ndarray) -> np.ndarray | None:
        self.evaluations += 1
        self.section.start(self.sim, ApexState(z[0], z[1], z[2], z[3]), z[4])
        res = self.sim.run_step(z[4], VPLaw(self.vp, self.pid, self.theta_des), pid_integral=float(z[5]))
        if not res.ok:
            return None
        e = res.end
        return np.array([e.y, e.x_dot, e.theta, e.theta_dot, res.mean_theta, res.pid_integral])


@dataclass
class Phase1Orbit:
    ok: bool
    reason: str
    pid: PIDGains
    theta_vp1: float
    z: np.ndarray | None = None  # (y, xdot, theta, theta_dot, theta_td, I)
    out: np.ndarray | None = None  # map output at z
    J: np.ndarray | None = None  # 6 x 6: d(y', xdot', theta', theta_dot', mean theta, I')/d(z)
    evaluations: int = 0

    @property
    def apex(self) -> ApexState:
        return ApexState(*self.z[:4])

    @property
    def open_loop(self) -> np.ndarray:
        """Multipliers at a fixed touch-down angle (the integral included when ki != 0)."""
        keep = [0, 1, 2, 3, 5] if self.pid.ki != 0.0 else [0, 1, 2, 3]
        rows = [0, 1, 2, 3, 5] if self.pid.ki != 0.0 else [0, 1, 2, 3]
        return np.linalg.eigvals(self.J[np.ix_(rows, keep)])


def solve_phase1_orbit(
    params: TSLIPParams,
    speed: float,
    r_vp: float,
    theta_des: float,
    pid: PIDGains,
    theta_vp1: float,
    guess: tuple[ApexState, float],
    config: SimConfig | None = None,
    tol: float = PHASE1_TOL,
    section: Section | None = None,
) -> Phase1Orbit:
    """Periodic orbit of the VP + PID gait at forward speed `speed`.

    Unknowns: apex height, pitch, pitch rate, touch-down angle (and, with ki != 0, the integral I); equations:
    the apex returns to itself at `speed` (and the integral's change over the step is zero, i.e. the stance mean
    of the pitch error vanishes). With ki = 0 the integral does not act and is not a state.
    """
    pmap = Phase1Map(params, r_vp, theta_vp1, pid, theta_des, config, section)
    a, td = guess
    z = np.array([a.y, speed, a.theta, a.theta_dot, td, 0.0])
    with_i = pid.ki != 0.0
    unknowns = [0, 2, 3, 4] + ([5] if with_i else [])

    def res(zz):
        f = pmap(zz)
        if f is None:
            return None
        r = np.array([f[0] - zz[0], f[1] - speed, f[2] - zz[2], f[3] - zz[3]] + ([f[5] - zz[5]] if with_i else []))
        return r

    sol = newton(res, z, unknowns, tol, accept=PHASE1_ACCEPT, accept_stalled=False)
    orb = Phase1Orbit(sol.ok, "" if sol.ok else sol.reason, pid, theta_vp1, evaluations=pmap.evaluations)
    if not sol.ok:
        return orb
    orb.z = sol.z
    orb.out = pmap(sol.z)
    J = jacobian(pmap, sol.z, list(range(6)))
    if J is None:
        orb.ok, orb.reason = False, "a Jacobian step fell"
        return orb
    orb.J = J
    orb.evaluations = pmap.evaluations
    return orb


# --- closed loops -------------------------------------------------------------------------------------------
def phase1_closed_loop(orb: Phase1Orbit, g: RaibertGains) -> np.ndarray:
    """Linearised VP + PID closed loop. States (y, xdot, theta, theta_dot, theta_td[, I])."""
    with_i = orb.pid.ki != 0.0
    idx = [0, 1, 2, 3, 4] + ([5] if with_i else [])
    J = orb.J[np.ix_(range(6), idx)]
    n = len(idx)
    A = np.zeros((n, n))
    A[:4] = J[:4]
    A[4] = raibert_row(J, g)
    if with_i:
        A[5] = J[5]
    return A


@dataclass(frozen=True)
class Phase2Gains:
    k_vp: float
    raibert: RaibertGains
    k_w: float = 0.0  # rad / (rad/s): step-to-step apex pitch-rate term of the "paper+dw" variant

    @property
    def variant(self) -> str:
        return "paper" if self.k_w == 0.0 else "paper+dw"


def phase2_closed_loop(J: np.ndarray, r_vp: float, g: Phase2Gains, walking: bool = False) -> np.ndarray:
    """Linearised closed loop of the adaptation phase from the Jacobian of `orbit.solve_orbit`
    (`floquet.closed_loop`: for a VP at the CoM, whose pitch is neutral, the states are (y, xdot, theta_td))."""
    return closed_loop(J, r_vp, g.raibert, g.k_vp, g.k_w, walking)


def spectral_radius(A: np.ndarray) -> float:
    """The largest modulus of A's eigenvalues: numpy's `eigvals` kernel called without its wrapper's checks (the
    same bits; the gain searches call it ~10^5 times), the wrapper itself for anything but a finite real matrix."""
    if A.dtype == np.float64 and A.ndim == 2 and np.isfinite(A).all():
        rho = float(np.max(np.abs(_eigvals(A, signature="d->D"))))
        if math.isfinite(rho):
            return rho
    return float(np.max(np.abs(np.linalg.eigvals(A))))  # (raises on what the kernel could not do)


# Typical deviations that scale the closed-loop states in the transient cost: y, xdot, theta, theta_dot,
# theta_td, theta_vp (m, m/s, rad, rad/s, rad, rad), and the foot's clearance above the ground at apex (m).
TYPICAL = np.array([0.01, 0.1, math.radians(1.0), math.radians(10.0), math.radians(1.0), math.radians(1.0)])
TYPICAL_CLEARANCE = 0.005
# The transient cost is taken of A/gamma (decay rate at least gamma), gamma between the smallest reachable
# spectral radius rho_min and 1: gamma = rho_min + GAMMA_FRACTION*(1 - rho_min).
GAMMA_FRACTION = 1.0
PHASE1_RHO_CAP = 0.99
"""Phase 1's gains: where the transient cost's optimum has a spectral radius above this and the box has gains below
it, the cost is minimised again among the gains with at most this radius (the cost alone picked a barely excited
0.995 mode with the linear damper, a speed error decaying over ~1000 steps, which the settle rule then waits for;
`design.SETTLE_SWITCH_TOL` is made for rho up to 0.99). Where the optimum is below it, nothing changes."""


def discrete_lyapunov(a: np.ndarray, q: np.ndarray) -> np.ndarray:
    """X with a X a^H - X + q = 0: scipy's `solve_discrete_lyapunov` (its direct method, which it takes below 10
    states) without its wrapper, the same bits in a tenth of the time (the gain searches call it ~10^4 times;
    tests/test_procedure.py holds it equal to scipy's). Raises as scipy does on a singular or non-finite system."""
    n = a.shape[0]
    if n >= 10 or np.iscomplexobj(a) or np.iscomplexobj(q):
        return solve_discrete_lyapunov(a, q)
    lhs = np.eye(n * n) - (a[:, None, :, None] * a[None, :, None, :]).reshape(n * n, n * n)  # I - kron(a, a)
    if not (np.all(np.isfinite(lhs)) and np.all(np.isfinite(q))):
        raise ValueError("array must not contain infs or NaNs")
    _, _, x, info = lapack.dgesv(lhs, q.reshape(-1))
    if info > 0:
        raise np.linalg.LinAlgError("Matrix is singular.")
    return x.reshape(q.shape)


def cost_weights(typ: np.ndarray, clear_row: np.ndarray | None = None) -> np.ndarray:
    """Q = diag(1/typ^2) (+ the clearance output's weight) of `transient_cost` and `cost_matrix`."""
    Q = np.diag(1.0 / typ**2)
    if clear_row is not None:
        Q = Q + np.outer(clear_row, clear_row) / TYPICAL_CLEARANCE**2
    return Q


def cost_matrix(A: np.ndarray, typ: np.ndarray, clear_row: np.ndarray | None = None) -> np.ndarray | None:
    """P = sum_k (A^k)' Q A^k (Q as in `transient_cost`): s0' P s0 is the summed squared scaled deviation of the
    linear closed loop from the deviation s0. None if the loop is not stable."""
    if spectral_radius(A) >= RHO_STABLE:
        return None
    Q = cost_weights(typ, clear_row)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        P = discrete_lyapunov(A.T, Q)
    return P if np.all(np.isfinite(P)) else None


def transient_cost(A: np.ndarray, typ: np.ndarray, clear_row: np.ndarray | None = None) -> float:
    """Expected sum over all steps of the squared scaled deviation, from a random start with the typical
    deviations: trace(S0 P), P = sum_k (A^k)' Q A^k, Q = diag(1/typ^2) (+ the clearance output's weight).
    Infinite (1e6 + rho) for an unstable loop. Unlike the spectral radius alone, it penalises the transient
    growth of coalescing (near-defective) multipliers that a pure minimax of |lambda| produces."""
    return _transient_cost(A, typ, cost_weights(typ, clear_row))


def _transient_cost(A: np.ndarray, typ: np.ndarray, Q: np.ndarray) -> float:
    """`transient_cost` with its weights Q made once (`cost_weights`), for the gain searches."""
    rho = spectral_radius(A)
    if rho >= RHO_STABLE:
        return 1e6 + rho
    try:
        with np.errstate(all="ignore"):
            P = discrete_lyapunov(A.T, Q)
    except (np.linalg.LinAlgError, ValueError):
        return 1e6 + rho
    if not np.all(np.isfinite(P)):
        return 1e6 + rho
    return float(np.trace(np.diag(typ**2) @ P)) / A.shape[0]


class _Gains(NamedTuple):
    """Raibert gains without range validation, for searches in boxes wider than RaibertGains allows."""

    k_xdot0: float
    k_xdot: float
    k_y: float


def _raibert(x) -> RaibertGains | _Gains:
    g = _Gains(float(x[0]), float(x[1]), float(x[2]))
    return RaibertGains(*g) if all(abs(v) <= 10.0 for v in g) else g


def _minimise(f, box: list[tuple[float, float]], seed: int = 1) -> tuple[float, np.ndarray]:
    """Deterministic global search of a non-smooth objective in a box: differential evolution + Nelder-Mead."""
    de = differential_evolution(f, box, seed=seed, tol=1e-9, maxiter=200, popsize=12, polish=False)
    lo, hi = np.array([b[0] for b in box]), np.array([b[1] for b in box])
    nm = minimize(
        lambda x: f(np.clip(x, lo, hi)),
        de.x,
        method="Nelder-Mead",
        options={"xatol": 1e-7, "fatol": 1e-9, "maxiter": 3000},
    )
    x = np.clip(nm.x, lo, hi)
    fx = f(x)
    return (fx, x) if fx < de.fun else (float(de.fun), np.asarray(de.x))


def clearance_row(n: int, theta: float, theta_td: float, l0: float, r_hc: float, td_index: int = 4) -> np.ndarray:
    """Linearised foot clearance at apex, c = y - l0 sin(theta_td) - r_hc cos(theta), over n states with y at
    0, theta at 2 (if n > 3) and theta_td at td_index."""
    row = np.zeros(n)
    row[0] = 1.0
    if n > 3:
        row[2] = r_hc * math.sin(theta)
    row[td_index] = -l0 * math.cos(theta_td)
    return row


def choose_phase1_gains(
    orb: Phase1Orbit, params: TSLIPParams, objective: str = "cost", box: dict | None = None, seed: int = 1
) -> tuple[RaibertGains, float, float]:
    """Raibert gains of phase 1 in `box`: minimise `transient_cost` ("cost") or the spectral radius ("rho").
    Returns (gains, their spectral radius, the smallest spectral radius found in the box)."""
    keys = ("k_xdot0", "k_xdot", "k_y")
    box = box or PHASE1_BOX
    n = 6 if orb.pid.ki != 0.0 else 5
    typ = np.append(TYPICAL[:5], 1e-3)[:n]  # the integral's typical deviation: 1e-3 rad s
    crow = clearance_row(n, orb.z[2], orb.z[4], params.l0, params.r_hc)
    fr = lambda x: spectral_radius(phase1_closed_loop(orb, _Gains(*x)))  # noqa: E731
    rho_min, x = _minimise(fr, [box[k] for k in keys], seed)
    x_rho = x
    if objective == "cost":
        gamma = rho_min + GAMMA_FRACTION * (1.0 - rho_min)
        Q = cost_weights(typ, crow)
        f = lambda x: _transient_cost(phase1_closed_loop(orb, _Gains(*x)) / gamma, typ, Q)  # noqa: E731
        _, x = _minimise(f, [box[k] for k in keys], seed)
        rho = spectral_radius(phase1_closed_loop(orb, _Gains(*x)))
        if rho > PHASE1_RHO_CAP > rho_min:  # a slow loop where a faster one exists: the cost within the cap

            def f_cap(x) -> float:
                A = phase1_closed_loop(orb, _Gains(*x))
                r = spectral_radius(A)
                return _transient_cost(A / gamma, typ, Q) if r <= PHASE1_RHO_CAP else 1e6 + r

            _, x = _minimise(f_cap, [box[k] for k in keys], seed)
            if spectral_radius(phase1_closed_loop(orb, _Gains(*x))) > PHASE1_RHO_CAP:  # the search missed it
                x = x_rho
    g = _raibert(x)
    return g, spectral_radius(phase1_closed_loop(orb, g)), rho_min


def choose_phase2_gains(
    J: np.ndarray,
    r_vp: float,
    variant: str,
    orbit_z: np.ndarray,
    params: TSLIPParams,
    objective: str = "cost",
    box: dict | None = None,
    seed: int = 1,
) -> tuple[Phase2Gains, float, float]:
    """Gains of the adaptation phase at the orbit (y, xdot, theta, theta_dot, theta_td, theta_vp) = orbit_z
    with Jacobian J: minimise `transient_cost` ("cost") or the spectral radius ("rho") in `box`.
    Returns (gains, their spectral radius, the smallest spectral radius found in the box)."""
    box = box or PHASE2_BOX
    if J.shape[1] == 5:  # r_vp = 0: only the Raibert gains act, states (y, xdot, theta_td)
        keys = ("k_xdot0", "k_xdot", "k_y")

        def gains(x) -> Phase2Gains:
            return Phase2Gains(0.0, _Gains(*x))

        typ = TYPICAL[[0, 1, 4]]
        crow = clearance_row(3, orbit_z[2], orbit_z[4], params.l0, params.r_hc, td_index=2)
    else:
        keys = ("k_vp", "k_xdot0", "k_xdot", "k_y") + (("k_w",) if variant == "paper+dw" else ())

        def gains(x) -> Phase2Gains:
            return Phase2Gains(float(x[0]), _Gains(*x[1:4]), float(x[4]) if len(x) > 4 else 0.0)

        typ = TYPICAL
        crow = clearance_row(6, orbit_z[2], orbit_z[4], params.l0, params.r_hc)
    fr = lambda x: spectral_radius(phase2_closed_loop(J, r_vp, gains(x)))  # noqa: E731
    rho_min, x = _minimise(fr, [box[k] for k in keys], seed)
    if objective == "cost":
        gamma = rho_min + GAMMA_FRACTION * (1.0 - rho_min)
        Q = cost_weights(typ, crow)
        f = lambda x: _transient_cost(phase2_closed_loop(J, r_vp, gains(x)) / gamma, typ, Q)  # noqa: E731
        _, x = _minimise(f, [box[k] for k in keys], seed)
    g = gains(x)
    g = Phase2Gains(g.k_vp, _raibert(g.raibert), g.k_w)
    return g, spectral_radius(phase2_closed_loop(J, r_vp, g)), rho_min


def phase2_cost_matrix(J: np.ndarray, r_vp: float, g: Phase2Gains, orbit_z: np.ndarray, params: TSLIPParams):
    """`cost_matrix` of the adaptation loop with gains g; states as in `phase2_closed_loop`. None if unstable."""
    A = phase2_closed_loop(J, r_vp, g)
    if J.shape[1] == 5:
        return cost_matrix(A, TYPICAL[[0, 1, 4]], clearance_row(3, orbit_z[2], orbit_z[4], params.l0, params.r_hc, 2))
    return cost_matrix(A, TYPICAL, clearance_row(6, orbit_z[2], orbit_z[4], params.l0, params.r_hc))


def handover_cost(
    P: np.ndarray | None, z1: np.ndarray, theta_vp1: float, z2: np.ndarray, optimise_vp: bool = True
) -> tuple[float, float]:
    """Predicted transient cost s0' P s0 of the adaptation phase started from phase 1's orbit z1 (y, xdot, theta,
    theta_dot, theta_td) towards the final orbit z2 (..., theta_vp), and the hand-over VP angle: theta_vp1, or
    (optimise_vp, VP off the CoM) the angle that minimises the cost (closed form: the cost is quadratic in it).
    Returns (cost, hand-over VP angle)."""
    if P is None:
        return math.inf, theta_vp1
    s0 = np.append(z1[:5], theta_vp1) - z2[:6]
    if P.shape[0] == 3:
        s0 = s0[[0, 1, 4]]
        return float(s0 @ P @ s0), theta_vp1
    vp = theta_vp1
    if optimise_vp:
        d = -float(P[5] @ s0) / float(P[5, 5])
        s0[5] += d
        vp += d
    return float(s0 @ P @ s0), vp


# --- documented start -----------------------------------------------------------------------------------------
START_CLEARANCE = 0.01  # m: the start apex is this far above the CoM height at which the foot touches down


def start_touchdown_angle(speed: float, theta_des: float, params: TSLIPParams | None = None) -> float:
    """Touch-down angle of the start (rad, from the ground): the paper's Table I literature values, 78 deg at
    4 m/s to 71 deg at 10 m/s (a line in speed), read as the angle to the trunk's perpendicular (theta_L - theta),
    i.e. plus the desired pitch theta_des. Not from any solved orbit.

    A morphology (`params`) whose leg sweeps a larger angle in its stance than Table I's at this speed (shorter,
    softer or heavier: `equivalent_speed` above `speed`) reads the line at its equivalent speed, a flatter angle.
    The line is at the steep edge of the angles whose first step completes (docs/conventions.md), so a leg with a
    smaller sweep keeps the line's angle rather than a steeper one. Table I's speed is clipped to the line's
    4-10 m/s, and the angle to START_ANGLE_RANGE (deg)."""
    v = min(max(speed, 4.0), 10.0)  # (the line's own speeds; clipped outside)
    if params is not None:
        v = max(v, equivalent_speed(speed, params))
    lit = 78.0 - 7.0 * (v - 4.0) / 6.0
    return math.radians(min(max(lit, START_ANGLE_RANGE[0]), START_ANGLE_RANGE[1])) + theta_des


START_ANGLE_RANGE = (50.0, 85.0)  # deg: the start's touch-down angle to the trunk's perpendicular stays within


def equivalent_speed(speed: float, params: TSLIPParams) -> float:
    """The speed at which Table I's morphology has the same stance sweep v T / l0 as `params` at `speed`, with the
    stance time T ~ sqrt(m / k) of the leg's spring: speed * (sqrt(m / k) / l0) / (sqrt(m / k) / l0 of Table I)."""
    ref = TSLIPParams()
    return speed * (math.sqrt(params.m / params.k) / params.l0) / (math.sqrt(ref.m / ref.k) / ref.l0)


def start_state(params: TSLIPParams, speed: float, theta_des: float) -> tuple[ApexState, float]:
    """The documented start: apex at the target speed, trunk at the desired lean, zero pitch rate, touch-down
    angle `start_touchdown_angle`, height START_CLEARANCE above the CoM height of touch-down at that angle."""
    td = start_touchdown_angle(speed, theta_des, params)
    y = params.l0 * math.sin(td) + params.r_hc * math.cos(theta_des) + START_CLEARANCE
    return ApexState(y=y, x_dot=speed, theta=theta_des, theta_dot=0.0), td


def start_touchdown(params: TSLIPParams, speed: float, theta_des: float, apex: ApexState) -> float:
    """The first touch-down angle from any start apex (the start-up rule): the documented angle
    (`start_touchdown_angle`), made steeper or flatter only as far as needed for the foot to be START_CLEARANCE
    above the ground at the start (a low start flattens the leg, so that the first touch-down comes after the
    apex). ValueError if even a horizontal leg does not clear the ground."""
    td = start_touchdown_angle(speed, theta_des, params)
    hip_y = apex.y - params.r_hc * math.cos(apex.theta)
    room = (hip_y - START_CLEARANCE) / params.l0
    if room <= 0.0:
        raise ValueError(f"start apex height {apex.y:.3f} m: the hip is {hip_y:.3f} m high, no leg clears the ground")
    return td if math.sin(td) <= room + 1e-12 else math.asin(min(room, 1.0))  # (the documented start: its own)


def phase1_vp_angle(r_vp: float, theta_des: float) -> float:
    """VP angle of phase 1: the VP on the world vertical through the CoM when the trunk is at the desired lean
    (trunk-frame angle -theta_des above the CoM, world-frame angle 0 below)."""
    return -theta_des if r_vp > 0 else 0.0
