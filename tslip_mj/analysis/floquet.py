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


def closed_loop_matrix(J: np.ndarray, ctrl: PaperControllerParams) -> np.ndarray:
    """Linearised closed-loop map from the open-loop Jacobian J of (y', xdot', theta', theta_dot', mean theta)
    with respect to s = (y, xdot, theta, theta_dot, theta_td[, theta_vp]).

    After each step the Raibert law updates theta_td from the new and previous apex, and the VP adaptation
    updates theta_vp from the step's mean pitch.
    """
    g = ctrl.steady_raibert
    n = J.shape[1]
    A = np.zeros((n, n))
    A[:4, :] = J[:4, :]
    # theta_td' = theta_td + k_xdot0*(xdot' - v) + k_xdot*(xdot' - xdot) + k_y*(y' - y)
    A[4, :] = (g.k_xdot0 + g.k_xdot) * J[1, :] + g.k_y * J[0, :]
    A[4, 4] += 1.0
    A[4, 1] -= g.k_xdot
    A[4, 0] -= g.k_y
    if n > 5:
        # theta_vp' = theta_vp + k_vp*sign(r_vp)*(mean theta - theta_des)
        A[5, :] = ctrl.k_vp * math.copysign(1.0, ctrl.r_vp) * J[4, :]
        A[5, 5] += 1.0
    return A


# Candidate gains for the per-step laws; the paper tunes its gains per condition (Sec. IV-A).
GAIN_GRID = {
    "k_vp": (0.005, 0.01, 0.02, 0.05, 0.1),
    "k_xdot0": (0.0, -0.005, -0.01, -0.02, -0.05, -0.1),
    "k_xdot": (0.05, 0.0, -0.05, -0.1, -0.2, -0.3),
    "k_y": (-0.5, -0.2, 0.0, 0.2, 0.5),
}


def spectral_radius(A: np.ndarray) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(A))))


def stabilising_gains(J: np.ndarray, ctrl: PaperControllerParams) -> tuple[PaperControllerParams, float]:
    """The gains of the grid that minimise the closed-loop spectral radius at an orbit with Jacobian J.

    Returns the controller parameters with those gains and the spectral radius (< 1: locally stable).
    """
    best = (math.inf, ctrl)
    for k_vp in GAIN_GRID["k_vp"] if ctrl.r_vp != 0.0 else (ctrl.k_vp,):
        for kx0 in GAIN_GRID["k_xdot0"]:
            for kx in GAIN_GRID["k_xdot"]:
                for ky in GAIN_GRID["k_y"]:
                    cand = dataclasses.replace(ctrl, k_vp=k_vp, raibert_adapt=RaibertGains(kx0, kx, ky))
                    rho = spectral_radius(closed_loop_matrix(J, cand))
                    if rho < best[0]:
                        best = (rho, cand)
    return best[1], best[0]
