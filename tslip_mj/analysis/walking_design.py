"""The walking controller of the biped designed for one condition and run onto its orbit.

Design (`design_walking_law`): the walking orbit (`orbit.solve_orbit` on the walking section, undamped, at the
condition's angle of attack) and the Jacobian of its return map give the linear step-to-step model
s' - s* = A (s - s*) + B (u - u*), s = (y, xdot, theta, theta_dot, y_dot) at the section, u = (theta_td, theta_vp).
The gain K of `controllers.walking` is the discrete LQR gain of (A, B) with the diagonal weights
`WALK_STATE_SCALE` and `WALK_INPUT_SCALE` (each entry weighted by 1/scale^2: the deviation one would accept).
With the VP at the CoM the pitch is neutral (no moment acts on the trunk) and the VP angle has no effect: the law
is the touch-down row over (y, xdot, y_dot) alone.

Run (`run_walking_controller`): from the documented start of walking, the section state of the walking orbit with
the VP at the CoM at the same speed and angle of attack (solved from `gait.initial_guess`; the condition's orbit is
continued from it in r_VP, as the walking study does), until the law has settled; the gait is then the steady step
from the last section state with the last angles, and its Floquet multipliers are those of the closed loop A - B K
at the reached state. With the VP at the CoM the start is the orbit itself.

Eq. 7 in walking (`eq7_neutral_radius`): with the VP angle adapted by Eq. 7 and the best LQR touch-down law over
the loop with the VP angle as a state, the closed loop keeps a multiplier of 1 (a family of orbits along the VP
angle); this function measures that radius for the record and the tests.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from ..controllers.walking import WalkingController, WalkingLawParams
from ..core.params import SimConfig, TSLIPParams
from ..core.sim import SampleHook, Simulation
from ..core.status import Status
from .gait import Gait, initial_guess
from .loop import Run, StepHook, drive
from .orbit import ReturnMap, gait_metrics, return_map_jacobian, solve_orbit
from .section import Section

WALK = Section("biped", "walk")
WALK_STATE_SCALE = (0.01, 0.05, 0.05, 0.5, 0.05)  # m, m/s, rad, rad/s, m/s: the weights of (y, xdot, theta, ...)
WALK_INPUT_SCALE = (math.radians(2.0), math.radians(5.0))  # rad: the weights of (theta_td, theta_vp)
MAP_ROWS = [0, 1, 2, 3, 5]  # the map's rows (y', xdot', theta', theta_dot', y_dot'); row 4 is the mean pitch
NEUTRAL_KEEP = [0, 1, 4]  # with the VP at the CoM: (y, xdot, y_dot) of the section state


def linear_model(J: np.ndarray, r_vp: float) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of the section state s over (s, u) from the walking map's Jacobian J (columns y, xdot, theta,
    theta_dot, theta_td[, theta_vp], y_dot)."""
    n = J.shape[1]
    cols_s = [0, 1, 2, 3, n - 1]
    cols_u = [4, 5] if r_vp != 0.0 else [4]
    return J[np.ix_(MAP_ROWS, cols_s)], J[np.ix_(MAP_ROWS, cols_u)]


def lqr_gain(A: np.ndarray, B: np.ndarray, q_scale, r_scale) -> np.ndarray:
    Q = np.diag(1.0 / np.square(q_scale))
    R = np.diag(1.0 / np.square(r_scale))
    P = scipy.linalg.solve_discrete_are(A, B, Q, R)
    return np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)


def closed_loop_multipliers(J: np.ndarray, r_vp: float, K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(closed-loop, open-loop) multipliers of the walking law with gain K (2 x 5) at a map with Jacobian J, over
    the states the law acts on (with the VP at the CoM: (y, xdot, y_dot) and the touch-down row)."""
    A, B = linear_model(J, r_vp)
    if r_vp == 0.0:
        keep = NEUTRAL_KEEP
        A, B, K = A[np.ix_(keep, keep)], B[keep], K[:1, keep]
    return np.linalg.eigvals(A - B @ K), np.linalg.eigvals(A)


def walking_gain(J: np.ndarray, r_vp: float) -> tuple[np.ndarray, np.ndarray]:
    """The law's gain K (2 x 5: rows theta_td, theta_vp; zeros where a row or column does not act) and the
    closed-loop multipliers (eigenvalues of A - B K over the states the law acts on)."""
    A, B = linear_model(J, r_vp)
    K = np.zeros((2, 5))
    if r_vp == 0.0:
        keep = NEUTRAL_KEEP
        k = lqr_gain(A[np.ix_(keep, keep)], B[keep], [WALK_STATE_SCALE[i] for i in keep], WALK_INPUT_SCALE[:1])
        K[0, keep] = k[0]
    else:
        K[:] = lqr_gain(A, B, WALK_STATE_SCALE, WALK_INPUT_SCALE)
    return K, closed_loop_multipliers(J, r_vp, K)[0]


def design_walking_law(orbit: Gait) -> tuple[WalkingLawParams, np.ndarray]:
    """The walking law at a solved walking orbit (with its Jacobian) and its closed-loop multipliers."""
    if not orbit.ok or orbit.jacobian is None:
        raise ValueError(f"the walking law needs a walking orbit with its Jacobian: {orbit.reason or 'none'}")
    K, mult = walking_gain(orbit.jacobian, orbit.r_vp)
    a = orbit.apex
    law = WalkingLawParams(
        speed=orbit.speed,
        r_vp=orbit.r_vp,
        state_ref=(float(a.y), float(a.x_dot), float(a.theta), float(a.theta_dot), float(a.y_dot)),
        theta_td_ref=float(orbit.theta_td),
        theta_vp_ref=float(orbit.theta_vp) if orbit.r_vp != 0.0 else 0.0,
        gain=tuple(tuple(float(v) for v in row) for row in K),
    )
    return law, mult


EQ7_GAINS = (0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0)  # k_vp of Eq. 7 tried by `eq7_neutral_radius`


def eq7_neutral_radius(J: np.ndarray, r_vp: float) -> float:
    """The smallest closed-loop spectral radius of walking with Eq. 7 adapting the VP angle (theta_vp' = theta_vp
    + k_vp sign(r_vp) (mean theta - theta_des), k_vp of EQ7_GAINS) and an LQR touch-down law over the loop's states
    (s, theta_vp): 1 up to round-off where the orbits of the desired mean pitch form a family along the VP angle."""
    A, B = linear_model(J, r_vp)
    s = math.copysign(1.0, r_vp)
    n = J.shape[1]
    c_mean, d_td, d_vp = J[4, [0, 1, 2, 3, n - 1]], J[4, 4], J[4, 5]
    best = math.inf
    for k_vp in EQ7_GAINS:
        Ax = np.zeros((6, 6))
        Ax[:5, :5], Ax[:5, 5] = A, B[:, 1]
        Ax[5, :5], Ax[5, 5] = k_vp * s * c_mean, 1.0 + k_vp * s * d_vp
        Bx = np.concatenate([B[:, 0], [k_vp * s * d_td]])[:, None]
        try:
            k = lqr_gain(Ax, Bx, (*WALK_STATE_SCALE, math.radians(5.0)), WALK_INPUT_SCALE[:1])
        except (np.linalg.LinAlgError, ValueError):
            continue
        best = min(best, float(np.max(np.abs(np.linalg.eigvals(Ax - Bx @ k)))))
    return best


RADIUS_STEP = 0.1  # m: the walking orbit is continued out from r_VP = 0 in steps of at most this


def walking_orbits(
    params: TSLIPParams, speed: float, r_vp: float, theta_des: float, attack: float, config
) -> list[Gait]:
    """The chain of walking orbits from the neutral one (VP at the CoM) to the condition's (the last; a failed
    solve ends the chain) of walking at the angle of attack `attack` (rad): the orbit with the
    VP at the CoM from the documented start of walking, continued in r_VP to r_vp in steps of at most RADIUS_STEP
    (through the midpoint where a step is too far), as the walking study solves its grid."""
    apex, _ = initial_guess(speed, theta_des, WALK, params)
    neutral = solve_orbit(params, speed, 0.0, theta_des, config, guess=(apex, attack, 0.0), section=WALK)
    chain = [neutral]
    if r_vp == 0.0 or not neutral.ok:
        return chain
    n = math.ceil(abs(r_vp) / RADIUS_STEP - 1e-9)
    g, prev = neutral, 0.0
    for i in range(1, n + 1):
        r = r_vp * i / n
        guess = (g.apex, g.theta_td, g.theta_vp if g.r_vp != 0.0 else 0.0)
        nxt = solve_orbit(params, speed, r, theta_des, config, guess=guess, section=WALK)
        if not nxt.ok:
            mid = solve_orbit(params, speed, 0.5 * (r + prev), theta_des, config, guess=guess, section=WALK)
            if mid.ok:
                guess = (mid.apex, mid.theta_td, mid.theta_vp)
                nxt = solve_orbit(params, speed, r, theta_des, config, guess=guess, section=WALK)
        if not nxt.ok:
            nxt.reason = f"continued from r_VP = 0 to {prev:+.3g} m, then: {nxt.reason}"
            return [*chain, nxt]
        chain.append(nxt)
        g, prev = nxt, r
    return chain


def walking_stages(chain: list[Gait]) -> tuple[WalkingLawParams, ...]:
    """The laws the run follows along a chain of `walking_orbits`: one per orbit past the neutral one (which is the
    start), the last the condition's; with the VP at the CoM the neutral orbit's own law."""
    return tuple(design_walking_law(g)[0] for g in (chain[1:] or chain[:1]))


def run_walking_controller(
    params: TSLIPParams,
    speed: float,
    r_vp: float,
    theta_des: float,
    attack: float,
    config: SimConfig | None = None,
    on_sample: SampleHook | None = None,
    on_step: StepHook | None = None,
) -> Gait:
    """Design the walking law at the condition's orbit and run it from the documented start until it settles."""
    chain = walking_orbits(params, speed, r_vp, theta_des, attack, config)
    neutral, orbit = chain[0], chain[-1]
    gait = Gait(Status.NOT_CONVERGED, "", params, speed, r_vp, theta_des, "controller", controller_variant="walk-lqr")
    gait.section = WALK
    gait.map_evaluations = sum(g.map_evaluations for g in chain)
    if not orbit.ok:
        gait.status = orbit.status
        gait.reason = f"the design found no walking orbit: {orbit.reason}"
        return gait
    law, mult = design_walking_law(orbit)
    stages = walking_stages(chain)  # its last law is `law`
    start = neutral.apex  # the documented start: the walking gait with the VP at the CoM (on the orbit at r_VP = 0)
    run = Run(Simulation(params, config, WALK.model, WALK.gait), WalkingController(stages), start, section=WALK)
    run.keep_history = True
    drive(run, on_sample=on_sample, on_step=on_step)
    gait.controller_steps, gait.history = run.steps, run.history
    gait.procedure = _describe(law, mult, orbit, start, run)
    if run.outcome != "done":
        gait.status = run.status if run.outcome != "max_steps" else Status.NOT_CONVERGED
        gait.reason = run.reason or f"the walking law did not settle ({run.outcome})"
        if r_vp == 0.0 and run.outcome != "failed":
            gait.reason += (
                f"; with the VP at the CoM the hip does no net work and the touch-down angle cannot hold the energy "
                f"(closed-loop |multiplier| max {np.max(np.abs(mult)):.6f}): the gait drifts along its family"
            )
        return gait
    wc: WalkingController = run.controller
    a = wc.last_apex
    z = np.array([a.y, a.x_dot, a.theta, a.theta_dot, wc.theta_td, wc.theta_vp, a.y_dot])
    pmap = ReturnMap(params, r_vp, config, section=WALK)
    step = pmap.step(WALK.apex(z), z[4], z[5], record=True)
    if not step.ok:
        gait.status, gait.reason = step.status, f"the settled state does not repeat its step: {step.reason}"
        return gait
    gait.status, gait.reason = Status.OK, ""
    gait.apex, gait.theta_td, gait.theta_vp = WALK.apex(z), float(z[4]), float(z[5]) if r_vp != 0.0 else 0.0
    gait.step = step
    gait.metrics = gait_metrics(step, pmap.sim, WALK)
    J = return_map_jacobian(pmap, z)
    if J is not None:
        gait.jacobian = J
        gait.floquet, gait.floquet_open_loop = closed_loop_multipliers(J, r_vp, np.array(law.gain))
    gait.map_evaluations += pmap.evaluations
    gait.procedure["distance_to_orbit"] = _distance(gait, orbit)
    return gait


def _distance(reached: Gait, orbit: Gait) -> dict:
    a, b = reached.apex, orbit.apex
    return {
        "state_max": float(
            max(abs(a.y - b.y), abs(a.x_dot - b.x_dot), abs(a.theta - b.theta), abs(a.theta_dot - b.theta_dot))
        ),
        "theta_td_deg": math.degrees(abs(reached.theta_td - orbit.theta_td)),
        "theta_vp_deg": math.degrees(abs(reached.theta_vp - orbit.theta_vp)) if orbit.r_vp != 0.0 else 0.0,
    }


def _describe(law: WalkingLawParams, mult: np.ndarray, orbit: Gait, start, run: Run) -> dict:
    """What the walking procedure knew before it ran and what it did (the record's `procedure`)."""
    return {
        "structure": (
            "walking: one per-step linear law on the touch-down angle and the VP angle, (theta_td, theta_vp) = "
            "(theta_td*, theta_vp*) - K (s - s*) at the stance-leg-vertical section, until settled; no PID, no "
            "Eq. 7 (undamped walking holds its orbit under Eq. 7 only neutrally)"
        ),
        "variant": "walk-lqr",
        "design_inputs": {
            "orbit": {
                "y": orbit.apex.y,
                "x_dot": orbit.apex.x_dot,
                "theta_deg": math.degrees(orbit.apex.theta),
                "theta_dot_deg_s": math.degrees(orbit.apex.theta_dot),
                "y_dot": orbit.apex.y_dot,
                "theta_td_deg": math.degrees(orbit.theta_td),
                "theta_vp_deg": math.degrees(law.theta_vp_ref),
            },
            "gain": [list(row) for row in law.gain],
            "state_scale": list(WALK_STATE_SCALE),
            "input_scale_deg": [math.degrees(v) for v in WALK_INPUT_SCALE],
            "design_multipliers_abs_max": float(np.max(np.abs(mult))),
        },
        "start": {
            "y": start.y,
            "x_dot": start.x_dot,
            "theta_deg": math.degrees(start.theta),
            "theta_dot_deg_s": math.degrees(start.theta_dot),
            "y_dot": start.y_dot,
            "theta_td_deg": math.degrees(law.theta_td_ref),
        },
        "attempts": [{"index": 0, "status": run.status.value, "steps": run.steps, "outcome": run.outcome}],
        "first_attempt": run.outcome == "done",
        "attempts_run": 1,
    }
