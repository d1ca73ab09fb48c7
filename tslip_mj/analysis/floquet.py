"""Linear stability of a gait under the paper's per-step laws: closed-loop return map and gain choice.

The apex-to-apex return map linearised at an orbit (its Jacobian, from `tslip_mj.analysis.orbit`) closes with
the per-step laws: the Raibert law updates the touch-down angle from the new and the previous apex, the VP-angle
adaptation updates the VP angle from the step's mean pitch. The eigenvalues of the closed-loop matrix are the
Floquet multipliers; `stabilising_gains` picks the gains of a grid that minimise their largest modulus.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..controllers.raibert import RaibertGains
from ..controllers.supervisor import PaperControllerParams


def raibert_row(J: np.ndarray, g) -> np.ndarray:
    """theta_td' = theta_td + k_xdot0*(xdot' - v) + k_xdot*(xdot' - xdot) + k_y*(y' - y), linearised over the
    closed loop's states (the columns of J; y at 0, xdot at 1, theta_td at 4). J: rows of the map's value."""
    row = (g.k_xdot0 + g.k_xdot) * J[1] + g.k_y * J[0]
    row[4] += 1.0
    row[1] -= g.k_xdot
    row[0] -= g.k_y
    return row


def closed_loop(
    J: np.ndarray, r_vp: float, raibert, k_vp: float, k_w: float = 0.0, walking: bool = False, reduce: bool = True
) -> np.ndarray:
    """The linearised closed loop of a gait under the per-step laws, from the Jacobian J of the return map.

    J's rows are the map's value (y', xdot', theta', theta_dot', mean theta[, y_dot']), its columns the states
    (y, xdot, theta, theta_dot, theta_td[, theta_vp][, y_dot]) (`tslip_mj.analysis.section`): the theta_vp column
    for a VP off the CoM, y_dot for walking. After each step the Raibert law updates theta_td from the new and the
    previous section state, and Eq. 7 (+ k_w times the step-to-step change of the pitch rate) updates theta_vp from
    the step's mean pitch. With the VP at the CoM the pitch is neutral (no moment acts on the trunk: its multipliers
    are 1 in the template), so with `reduce` the loop is that of (y, xdot, theta_td) (walking: (y, xdot, y_dot)).
    Walking holds the touch-down angle (the angle of attack) fixed: it is not a state of its loop.
    """
    n = J.shape[1]
    A = np.zeros((n, n))
    A[:4] = J[:4]
    A[4] = raibert_row(J, raibert)
    with_vp = r_vp != 0.0 and n > (6 if walking else 5)
    if with_vp:
        A[5] = k_vp * math.copysign(1.0, r_vp) * J[4]
        A[5, 5] += 1.0
        if k_w != 0.0:
            A[5] += k_w * J[3]
            A[5, 3] -= k_w
    if walking:
        A[n - 1] = J[5]
        # the angle of attack is the walking gait's parameter, held fixed (undamped walking has no energy to spend
        # on speed control): it is not a state of the loop
        keep = [i for i in range(n) if i != 4]
        if reduce and not with_vp:
            keep = [0, 1, n - 1]
        return A[np.ix_(keep, keep)]
    if reduce and not with_vp:
        keep = [0, 1, 4]
        A = A[np.ix_(keep, keep)]
    return A


def closed_loop_matrix(J: np.ndarray, ctrl: PaperControllerParams, walking: bool = False) -> np.ndarray:
    """`closed_loop` with the steady gains of `ctrl`, over all the columns of J (no reduction at the CoM)."""
    return closed_loop(J, ctrl.r_vp, ctrl.steady_raibert, ctrl.k_vp, walking=walking, reduce=False)


# Candidate gains for the per-step laws; the paper tunes its gains per condition (Sec. IV-A).
GAIN_GRID = {
    "k_vp": (0.005, 0.01, 0.02, 0.05, 0.1),
    "k_xdot0": (0.0, -0.005, -0.01, -0.02, -0.05, -0.1),
    "k_xdot": (0.05, 0.0, -0.05, -0.1, -0.2, -0.3),
    "k_y": (-0.5, -0.2, 0.0, 0.2, 0.5),
}


def spectral_radius(A: np.ndarray) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(A))))


def _gain_candidates(ctrl: PaperControllerParams, walking: bool) -> np.ndarray:
    """The grid's gain sets (k_vp, k_xdot0, k_xdot, k_y), one per row, in the order of the nested loops over
    k_vp, k_xdot0, k_xdot, k_y (the first of equal spectral radii wins, as in a loop over them)."""
    raibert = GAIN_GRID if not walking else {"k_xdot0": (0.0,), "k_xdot": (0.0,), "k_y": (0.0,)}
    k_vps = GAIN_GRID["k_vp"] if ctrl.r_vp != 0.0 else (ctrl.k_vp,)
    return np.array(
        [(k_vp, kx0, kx, ky) for k_vp in k_vps for kx0 in raibert["k_xdot0"] for kx in raibert["k_xdot"]
         for ky in raibert["k_y"]]
    )  # fmt: skip


def closed_loops(J: np.ndarray, r_vp: float, gains: np.ndarray, walking: bool = False) -> np.ndarray:
    """`closed_loop_matrix` of every gain set (rows of `gains`: k_vp, k_xdot0, k_xdot, k_y) as one stack: the
    same arithmetic, element by element, as the matrix of each set on its own."""
    k_vp, kx0, kx, ky = gains.T
    m = gains.shape[0]
    n = J.shape[1]
    A = np.zeros((m, n, n))
    A[:, :4] = J[:4]
    row = (kx0 + kx)[:, None] * J[1] + ky[:, None] * J[0]  # `raibert_row`
    row[:, 4] += 1.0
    row[:, 1] -= kx
    row[:, 0] -= ky
    A[:, 4] = row
    if r_vp != 0.0 and n > (6 if walking else 5):
        A[:, 5] = (k_vp * math.copysign(1.0, r_vp))[:, None] * J[4]
        A[:, 5, 5] += 1.0
    if walking:
        A[:, n - 1] = J[5]
        keep = [i for i in range(n) if i != 4]
        return A[:, keep][:, :, keep]
    return A


def stabilising_gains(
    J: np.ndarray, ctrl: PaperControllerParams, walking: bool = False
) -> tuple[PaperControllerParams, float]:
    """The gains of the grid that minimise the closed-loop spectral radius at an orbit with Jacobian J.

    Returns the controller parameters with those gains and the spectral radius (< 1: locally stable). All the
    grid's closed loops are built and their eigenvalues found as one stack (`closed_loops`); the choice equals a
    loop over the grid with `closed_loop_matrix` (tested).
    """
    gains = _gain_candidates(ctrl, walking)
    rho = np.max(np.abs(np.linalg.eigvals(closed_loops(J, ctrl.r_vp, gains, walking))), axis=1)
    best = int(np.argmin(rho))  # the first of equal radii, as the loop's strict < keeps it
    k_vp, kx0, kx, ky = (float(x) for x in gains[best])
    return dataclasses.replace(ctrl, k_vp=k_vp, raibert_adapt=RaibertGains(kx0, kx, ky)), float(rho[best])


def stabilising_gains_reference(
    J: np.ndarray, ctrl: PaperControllerParams, walking: bool = False
) -> tuple[PaperControllerParams, float]:
    """`stabilising_gains` one candidate at a time, each closed loop from `closed_loop_matrix`: the readable
    definition the stacked search is held to (tests/test_gain_search.py; `tslip bench` times both)."""
    best = (math.inf, ctrl)
    for k_vp, kx0, kx, ky in _gain_candidates(ctrl, walking):
        cand = dataclasses.replace(ctrl, k_vp=float(k_vp), raibert_adapt=RaibertGains(float(kx0), float(kx), float(ky)))
        rho = spectral_radius(closed_loop_matrix(J, cand, walking))
        if rho < best[0]:
            best = (rho, cand)
    return best[1], best[0]
