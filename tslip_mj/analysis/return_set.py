"""Where a robustness trial's return to the orbit is certain: a sublevel set of a Lyapunov function of the trial
loop's linearisation, its size checked against the nonlinear loop (the early verdicts of `tslip_mj.analysis.robust`).

- **State.** At each apex, after the controller's decision, the loop a gait runs in (`robust.SteadyLoop`) is in the
  state s = (apex height above the ground under the CoM, speed, pitch, pitch rate, touch-down angle[, VP angle])
  minus the orbit's, divided by TYPICAL (the scaled deviation; its max-norm is the trial's distance to the orbit).
  The controller's memory is the last apex and these angles, so s alone fixes the next step: the loop is a map
  s -> s'.
- **Linearisation** (`linearise`): the Jacobian A of that map at the orbit by central differences of the nonlinear
  loop (steps FD_STEP); its eigenvalues are the gait's closed-loop Floquet multipliers with the designed gains.
- **Lyapunov function** (`modal_lyapunov`): V(s) = |T^-1 s|^2 with T the eigenvectors of A, each scaled to max-norm 1
  (a deviation of modal amplitude 1 is one TYPICAL unit at most), so V(A s) <= rho^2 V(s), rho the spectral radius:
  V falls on every step of the linear loop, by the most the loop allows.
- **Level** (`find_return_set`): the check of a level c runs CHECK_STEPS steps of the nonlinear loop from SAMPLES
  points of the shell V = c (seeded); none may fall and each must end with V below (1 + rho^(2 CHECK_STEPS)) / 2
  of its start. The levels of LEVELS are checked from the smallest up; the level is the last one that passes with
  every smaller one passing (none passing: no set). A state of the set then comes back into a smaller part of it
  every CHECK_STEPS steps: the loop returns to the orbit. The check samples the set and is no proof; the early
  verdicts are compared with full-length trials in tests/test_robust.py.
- **Verdict** (`ReturnSet.steps_to_return`): a trial whose state is in the set has returned; its steps to return
  are the steps so far plus those of the linear loop from that state to RETURN_STEPS apexes within RETURN_TOL (a
  prediction: within a few percent of the full run's in tests/test_robust.py).
- **No set** (`ReturnSet.reason`): a loop whose controller keeps a PID integral (a VP at the CoM, whose gait is
  kept by the last VP + PID stage) has a state s does not hold; a loop that is not locally stable or whose
  eigenvectors are nearly parallel has no such V; and a loop may fail the smallest level's check. Its trials run
  to their end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..controllers.state import ApexState
from ..controllers.two_phase import TwoPhaseController
from ..core.terrain import Terrain
from .loop import Run, drive_many, simulations

FD_STEP = 1e-3  # scaled units (1e-5 m, 1e-4 m/s, 1e-3 deg, ...): central differences of the loop map
LEVELS = tuple(2.0**k for k in range(-4, 3))  # V levels checked, smallest first: 1/16, 1/8, ..., 4
SAMPLES = 32  # points of each shell V = c the check starts from
CHECK_STEPS = 8  # steps of the nonlinear loop from each point
COND_MAX = 1e6  # eigenvector matrices worse conditioned than this (a nearly defective loop): no set
SEED = 7  # of the check's points (the set does not depend on the trials' seed)


@dataclass(frozen=True)
class ReturnSet:
    """{s : s' P s <= level} in scaled deviations from the orbit; A the linearised loop, rho its spectral radius.

    `level` 0: no set (`reason` says why: the loop keeps a state s does not hold, is not locally stable, or no
    level passed the check): trials run to their end. `checks` the evidence: one entry per level tried (level,
    points that fell, largest V ratio, the ratio allowed, passed).
    """

    A: np.ndarray
    P: np.ndarray
    rho: float
    level: float
    return_tol: float
    return_steps: int
    max_steps: int
    checks: tuple[dict, ...] = field(default_factory=tuple)
    reason: str = ""

    def value(self, s: np.ndarray) -> float:
        return float(s @ self.P @ s)

    def contains(self, s: np.ndarray) -> bool:
        return self.level > 0.0 and self.value(s) <= self.level

    def steps_to_return(self, s: np.ndarray, within: int) -> int:
        """Steps of the linear loop from s until the distance max|s| has been below return_tol for return_steps
        apexes (`within` such apexes already counted); max_steps + 1 if it takes longer."""
        for k in range(1, self.max_steps + 2):
            s = self.A @ s
            within = within + 1 if float(np.max(np.abs(s))) < self.return_tol else 0
            if within >= self.return_steps:
                return k
        return self.max_steps + 1

    def summary(self) -> dict:
        rho = self.rho if math.isfinite(self.rho) else None
        return {"level": self.level, "rho": rho, "reason": self.reason, "checks": [dict(c) for c in self.checks]}


def loop_steps(loop, starts: list[np.ndarray], steps: int, sims: list | None = None) -> list[np.ndarray | None]:
    """The scaled deviation after `steps` steps of the loop from each start (a scaled deviation: the controller at
    that apex, having decided on those angles), on flat ground; None where the runner fell. `sims`: simulations of
    the loop's model to reuse (`tslip_mj.analysis.loop.simulations`)."""
    typ, idx = loop.typical, loop.states
    pool = simulations(loop.params, loop.config, len(starts), sims)
    for sim in pool:
        sim.set_terrain(Terrain())
    runs = []
    for s, sim in zip(starts, pool, strict=True):
        z = loop.target.copy()
        z[idx] += np.asarray(s) * typ
        apex = ApexState(float(z[0]), float(z[1]), float(z[2]), float(z[3]))
        pc = TwoPhaseController.at_orbit(loop.design, apex, float(z[4]), float(z[5]))
        runs.append(Run(sim, pc, apex, steps, decide_at_start=False, controller_stops=False))
    return [loop.deviation(r.apex, r.controller) if r.outcome == "max_steps" else None for r in drive_many(runs)]


def linearise(loop, h: float = FD_STEP, sims: list | None = None) -> np.ndarray | None:
    """The Jacobian of the loop's map s -> s' at the orbit (central differences); None if a perturbed step fell."""
    n = len(loop.states)
    e = np.eye(n) * h
    ends = loop_steps(loop, list(e) + list(-e), 1, sims)
    if any(x is None for x in ends):
        return None
    return np.array([(ends[i] - ends[n + i]) / (2.0 * h) for i in range(n)]).T


def modal_lyapunov(A: np.ndarray) -> np.ndarray | None:
    """P of V(s) = |T^-1 s|^2 = s' P s (T: eigenvectors of A, each of max-norm 1); None if A's eigenvectors are
    worse conditioned than COND_MAX."""
    _, T = np.linalg.eig(A)
    T = T / np.max(np.abs(T), axis=0)
    if not np.isfinite(np.linalg.cond(T)) or np.linalg.cond(T) > COND_MAX:
        return None
    Ti = np.linalg.inv(T)
    P = np.real(Ti.conj().T @ Ti)
    return 0.5 * (P + P.T)


def shell(P: np.ndarray, level: float, rng: np.random.Generator) -> list[np.ndarray]:
    """SAMPLES points of the shell s' P s = level, uniform in direction in the coordinates where V is |.|^2."""
    u = rng.normal(size=(SAMPLES, P.shape[0]))
    u /= np.linalg.norm(u, axis=1)[:, None]
    L = np.linalg.cholesky(P)  # V(s) = |L' s|^2: s = sqrt(level) L'^-1 u is on the shell
    return [math.sqrt(level) * np.linalg.solve(L.T, row) for row in u]


def check_level(
    loop, P: np.ndarray, rho: float, level: float, rng: np.random.Generator, sims: list | None = None
) -> dict:
    """The check of one level (module docstring): SAMPLES points of the shell V = level, CHECK_STEPS steps each."""
    ends = loop_steps(loop, shell(P, level, rng), CHECK_STEPS, sims)
    allowed = 0.5 * (1.0 + rho ** (2 * CHECK_STEPS))
    fell = sum(e is None for e in ends)
    ratios = [float(e @ P @ e) / level for e in ends if e is not None]
    worst = max(ratios) if ratios else math.inf
    return {"level": level, "fell": fell, "worst_ratio": worst, "allowed": allowed,
            "passed": fell == 0 and worst <= allowed}  # fmt: skip


def find_return_set(loop, return_tol: float, return_steps: int, max_steps: int, sims: list | None = None) -> ReturnSet:
    """The return set of the loop (module docstring): linearisation, Lyapunov function and its checked level.
    `sims`: simulations of the loop's model to reuse."""
    n = len(loop.states)
    zero = np.zeros((n, n))

    def none(reason: str, A: np.ndarray = zero, rho: float = math.nan, checks=()) -> ReturnSet:
        return ReturnSet(A, zero, rho, 0.0, return_tol, return_steps, max_steps, tuple(checks), reason)

    d = loop.design
    if d.max_steps_adapt == 0 and d.stages[-1].pid.ki != 0.0:
        return none("the loop keeps a PID integral, which the state s does not hold")
    A = linearise(loop, sims=sims)
    if A is None:
        return none("a step of the linearisation fell")
    rho = float(np.max(np.abs(np.linalg.eigvals(A))))
    if rho >= 1.0:
        return none(f"the linearised loop is not stable (spectral radius {rho:.4g})", A, rho)
    P = modal_lyapunov(A)
    if P is None:
        return none(f"the linearised loop's eigenvectors are worse conditioned than {COND_MAX:g}", A, rho)
    rng = np.random.default_rng(SEED)
    checks: list[dict] = []
    level = 0.0
    for c in LEVELS:
        checks.append(check_level(loop, P, rho, c, rng, sims))
        if not checks[-1]["passed"]:
            break
        level = c
    if level == 0.0:
        return none(f"no level passed the check (the smallest: {LEVELS[0]:g})", A, rho, checks)
    return ReturnSet(A, P, rho, level, return_tol, return_steps, max_steps, tuple(checks))
