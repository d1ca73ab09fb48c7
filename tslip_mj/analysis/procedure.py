"""The paper's two-phase controller, designed per condition and run from a documented start.

Procedure (`run_paper_procedure`) for one condition (speed, r_VP, damping, desired lean); FINDINGS.md has the
reasons and the evidence for every choice:

1. Target: the orbit of `gait.solve_orbit` and its Jacobian (on the design model, timestep >= 1e-3 s).
   Adaptation-phase gains (`control_design.choose_phase2_gains`, transient-cost objective in a stated box): the
   paper's Eq. 7 (k_vp, k_xdot0, k_xdot, k_y) unless its spectral radius with these gains is above RHO_ACCEPT,
   then the "paper+dw" variant (Eq. 7 plus k_w times the step-to-step change of the apex pitch rate).
2. Start (`control_design.start_state`): apex at the target speed, trunk at the desired lean, zero pitch rate,
   touch-down angle from the paper's Table I, apex START_CLEARANCE above touch-down height. No solved orbit.
3. Phase 1 (VP + PID, VP on the world vertical at the desired lean, ki = 0, extended Raibert law): the orbits of
   the VP + PID gait along `control_design.PID_LADDER`, and for each the predicted cost of handing over to the
   adaptation phase from it, with the hand-over VP angle that minimises that cost (closed form). Raibert gains
   per stage by the same transient-cost objective on the stage's Floquet matrix. Each stage ends when the apex
   state and touch-down angle have been within `switch_tol` of the stage orbit for `switch_steps` steps.
4. Phase 2: PID off, VP angle set to the hand-over angle, Eq. 7 [+ k_w] and the Raibert law, until the
   step-to-step change of the apex state and both angles is below `settle_tol` for `settle_steps` steps.
   With the VP at the CoM there is no VP angle and the PID torque vanishes on the orbit: the run ends with
   phase 1 settled to `settle_tol`.
5. Attempts, smallest change first: one PID stage at the rung with the smallest hand-over cost (the paper's
   structure), one stage at the stiffest rung, then the ladder from the stiffest to the best rung (variant
   "+ladder"); each with the a-priori adaptation law, then with the other. The first run that converges is
   the result; all attempts are reported (`ProcedureResult.attempts`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..controllers.pid import PIDGains
from ..controllers.state import ApexState
from ..controllers.supervisor import ControlPhase
from ..controllers.two_phase import Phase1Stage, TwoPhaseController, TwoPhaseParams
from ..core.params import SimConfig, TSLIPParams
from ..core.sim import Simulation
from ..core.status import Status
from . import control_design as cd
from .gait import Gait
from .metrics import step_metrics
from .orbit import ReturnMap, return_map_jacobian, solve_orbit


@dataclass
class Phase2Design:
    variant: str
    gains: cd.Phase2Gains
    rho: float  # closed-loop spectral radius with these gains
    rho_paper: float  # spectral radius of the paper's Eq. 7 with its (robust-objective) gains
    rho_paper_min: float  # smallest spectral radius of Eq. 7 in the box (fast but fragile gains)
    rho_dw: float | None  # spectral radius of the "paper+dw" design (None if not computed)
    multipliers: np.ndarray
    P: np.ndarray | None = None  # transient-cost matrix of the loop with these gains (control_design.cost_matrix)


@dataclass
class StageDesign:
    pid: PIDGains
    orbit: cd.Phase1Orbit
    gap: float  # predicted transient cost of phase 2 started from this stage's orbit (handover_cost)
    theta_vp2: float = math.nan  # hand-over VP angle that minimises it
    raibert: object = None
    rho: float = math.nan
    multipliers: np.ndarray | None = None


@dataclass
class Phase1Design:
    theta_vp1: float
    ladder: list[StageDesign]  # every PID of PID_LADDER whose orbit was found (stiff to soft)
    stages: list[StageDesign]  # the stages that run: stiffest found to the smallest gap
    missing: list[tuple[PIDGains, str]]  # ladder PIDs without a phase-1 orbit, and why


def design_phase2(orbit: Gait, params: TSLIPParams, variant: str = "auto") -> Phase2Design:
    """Gains of the adaptation phase at the solved orbit (transient-cost objective). Variant "auto": the paper's
    Eq. 7 unless its spectral radius with these gains is above RHO_ACCEPT (too slow or unstable), then
    "paper+dw"."""
    J, r = orbit.jacobian, orbit.r_vp
    z = np.array(
        [orbit.apex.y, orbit.apex.x_dot, orbit.apex.theta, orbit.apex.theta_dot, orbit.theta_td, orbit.theta_vp]
    )
    g_p, rho_p, rho_p_min = cd.choose_phase2_gains(J, r, "paper", z, params)
    if r == 0.0 or variant == "paper" or (variant == "auto" and rho_p <= cd.RHO_ACCEPT):
        A = cd.phase2_closed_loop(J, r, g_p)
        P = cd.phase2_cost_matrix(J, r, g_p, z, params)
        return Phase2Design("paper", g_p, rho_p, rho_p, rho_p_min, None, np.linalg.eigvals(A), P)
    g_d, rho_d, _ = cd.choose_phase2_gains(J, r, "paper+dw", z, params)
    A = cd.phase2_closed_loop(J, r, g_d)
    P = cd.phase2_cost_matrix(J, r, g_d, z, params)
    return Phase2Design("paper+dw", g_d, rho_d, rho_p, rho_p_min, rho_d, np.linalg.eigvals(A), P)


def orbit_vector(g: Gait) -> np.ndarray:
    return np.array([g.apex.y, g.apex.x_dot, g.apex.theta, g.apex.theta_dot, g.theta_td, g.theta_vp])


def ladder_orbits(
    params: TSLIPParams,
    speed: float,
    r_vp: float,
    theta_des: float,
    config: SimConfig | None,
    ladder: tuple[PIDGains, ...] = cd.PID_LADDER,
) -> tuple[list[tuple[PIDGains, cd.Phase1Orbit]], list[tuple[PIDGains, str]]]:
    """Phase 1's periodic orbits along the PID ladder, stiff to soft (each Newton solve starts from the previous
    orbit, else from the documented start). Returns (found, missing with the reason)."""
    start = cd.start_state(params, speed, theta_des)
    vp1 = cd.phase1_vp_angle(r_vp, theta_des)
    guess = start
    found, missing = [], []
    for pid in ladder:
        orb = cd.solve_phase1_orbit(params, speed, r_vp, theta_des, pid, vp1, guess, config)
        if not orb.ok and guess is not start:
            orb = cd.solve_phase1_orbit(params, speed, r_vp, theta_des, pid, vp1, start, config)
        if not orb.ok:
            missing.append((pid, orb.reason))
            continue
        found.append((pid, orb))
        guess = (orb.apex, float(orb.z[4]))
    return found, missing


def design_phase1(
    params: TSLIPParams,
    r_vp: float,
    theta_des: float,
    target: np.ndarray,
    p2: Phase2Design,
    orbits: tuple[list, list],
    gain_cache: dict | None = None,
    optimise_vp: bool = True,
    ladder_mode: str = "full",
) -> Phase1Design:
    """The stages of phase 1 for a given adaptation design: the predicted cost of handing over from each ladder
    orbit to the adaptation phase (`control_design.handover_cost`, with the VP angle that minimises it), and the
    Raibert gains of the stages that run: from the stiffest PID whose phase-1 loop is stable down to the rung with
    the smallest hand-over cost (rungs whose loop the gain search cannot make stable are skipped).
    ladder_mode "best": only the rung with the smallest hand-over cost; "stiff": only the stiffest rung (one PID,
    as in the paper; for the ablation)."""
    found_orbits, missing = orbits
    vp1 = cd.phase1_vp_angle(r_vp, theta_des)
    cache = gain_cache if gain_cache is not None else {}
    found = []
    for pid, orb in found_orbits:
        gap, vp2 = cd.handover_cost(p2.P, orb.z, vp1, target, optimise_vp)
        found.append(StageDesign(pid, orb, gap, vp2))
    out = Phase1Design(vp1, found, [], list(missing))
    if not found:
        return out
    gaps = np.array([st.gap for st in found])
    # VP at the CoM: every rung's orbit is the final orbit (no PID torque on it), one stage suffices
    j_best = 0 if r_vp == 0.0 else int(np.argmin(gaps))
    run = found[: j_best + 1]
    if ladder_mode == "best":
        run = [found[j_best]]
    elif ladder_mode == "stiff":
        run = [found[0]]
    for st in run:
        key = (st.pid.kp, st.pid.kd)
        if key not in cache:
            g, rho, _ = cd.choose_phase1_gains(st.orbit, params)
            cache[key] = (g, rho, np.linalg.eigvals(cd.phase1_closed_loop(st.orbit, g)))
        st.raibert, st.rho, st.multipliers = cache[key]
        if st.rho < 1.0:
            out.stages.append(st)
    return out


def two_phase_params(speed, r_vp, theta_des, p1: Phase1Design, p2: Phase2Design, **kw) -> TwoPhaseParams:
    stages = [Phase1Stage(st.pid, st.raibert, tuple(float(x) for x in st.orbit.z[:5])) for st in p1.stages]
    if kw.get("max_steps_adapt", 1) == 0:  # the run ends with phase 1: its last stage settles like phase 2 would
        last = stages[-1]
        stages[-1] = Phase1Stage(last.pid, last.raibert, None, kw.get("settle_tol", 1e-9))
    stages = tuple(stages)
    vp2 = p1.stages[-1].theta_vp2
    return TwoPhaseParams(
        speed=speed,
        r_vp=r_vp,
        theta_des=theta_des,
        stages=stages,
        theta_vp1=p1.theta_vp1,
        k_vp=p2.gains.k_vp,
        raibert2=p2.gains.raibert,
        k_w=p2.gains.k_w,
        theta_vp2=float(vp2) if math.isfinite(vp2) else None,
        **kw,
    )


def run_two_phase(
    params: TSLIPParams,
    tp: TwoPhaseParams,
    start: tuple[ApexState, float],
    config: SimConfig | None = None,
    on_sample=None,
    history: list | None = None,
    on_step=None,
) -> tuple[Status, str, TwoPhaseController, list[int]]:
    """Run the controller from `start` = (apex, theta_td0). Returns (status, reason, controller, steps per
    phase-1 stage + [steps of phase 2]). `history` collects, and `on_step` is handed, each step's entry."""
    apex, td0 = start
    pc = TwoPhaseController(tp, td0)
    sim = Simulation(params, config)
    sim.reset(apex, pc.theta_td)
    pc.on_apex(apex, None)
    counts = [0] * (len(tp.stages) + 1)
    n = 0
    while pc.phase is not ControlPhase.CONVERGED:
        if pc.out_of_steps:
            where = f"stage {pc.stage + 1} of phase vp_pid" if pc.phase is ControlPhase.VP_PID else "phase vp_adapt"
            return Status.NOT_CONVERGED, f"not converged in {pc.steps_in_phase} steps of {where}", pc, counts
        phase, stage = pc.phase, pc.stage
        res = sim.run_step(
            pc.theta_td,
            pc.vp,
            pc.pid,
            tp.theta_des,
            pid_state=pc.pid_state,
            on_sample=on_sample,
            record=on_sample is not None,
        )
        n += 1
        counts[stage if phase is ControlPhase.VP_PID else -1] += 1
        if not res.ok:
            return res.status, f"step {n} ({phase.value}): {res.reason}", pc, counts
        pc.on_apex(res.end, res.mean_theta)
        if history is not None or on_step is not None:
            e = res.end
            entry = {
                "step": n,
                "phase": pc.phase.value,
                "stage": pc.stage,
                "y": e.y,
                "x_dot": e.x_dot,
                "theta_deg": math.degrees(e.theta),
                "theta_dot_deg_s": math.degrees(e.theta_dot),
                "theta_td_deg": math.degrees(pc.theta_td),
                "theta_vp_deg": math.degrees(pc.theta_vp),
                "mean_theta_deg": math.degrees(res.mean_theta),
                "change": pc.last_change,
                "switch_distance": pc.switch_distance,
            }
            if history is not None:
                history.append(entry)
            if on_step is not None:
                on_step(entry)
    return Status.OK, "", pc, counts


@dataclass
class ProcedureResult:
    gait: Gait
    orbit: Gait  # solve_orbit at the run's timestep: what the controller must reach
    phase2: Phase2Design | None = None
    phase1: Phase1Design | None = None
    params: TwoPhaseParams | None = None
    steps: list[int] = field(default_factory=list)  # per phase-1 stage, then phase 2
    attempts: list[dict] = field(default_factory=list)  # every run tried (variant, status, reason, steps)
    orbit_error: dict[str, float] = field(default_factory=dict)
    seconds: dict[str, float] = field(default_factory=dict)

    @property
    def variant(self) -> str:
        if self.params is not None:
            return self.params.variant
        return self.phase2.variant if self.phase2 is not None else "none"


def design_config_for(config: SimConfig | None) -> SimConfig:
    """The model the gains are designed on: the run's, with the timestep raised to DESIGN_TIMESTEP (orbits and
    Jacobians there differ from the fine model by far less than the gains care about)."""
    c = config or SimConfig()
    return c.replace(timestep=max(c.timestep, cd.DESIGN_TIMESTEP))


def run_paper_procedure(
    params: TSLIPParams,
    speed: float,
    r_vp: float,
    theta_des: float = math.radians(-10.0),
    config: SimConfig | None = None,
    variant: str = "auto",
    on_sample=None,
    orbit: Gait | None = None,
    ladder_mode: str = "auto",
    on_step=None,
    **controller_kw,
) -> ProcedureResult:
    """Design the controller for this condition and run it from the documented start (module docstring)."""
    t0 = time.perf_counter()
    gait = Gait(Status.NOT_CONVERGED, "", params, speed, r_vp, theta_des, "controller")
    if orbit is None:
        orbit = solve_orbit(params, speed, r_vp, theta_des, config)
    out = ProcedureResult(gait, orbit)
    out.seconds["orbit"] = time.perf_counter() - t0
    if not orbit.ok or orbit.jacobian is None:
        gait.status, gait.reason = orbit.status, f"no orbit to reach: {orbit.reason}"
        return out
    dcfg = design_config_for(config)
    t1 = time.perf_counter()
    dorbit = orbit if dcfg == (config or SimConfig()) else solve_orbit(params, speed, r_vp, theta_des, dcfg)
    if not dorbit.ok or dorbit.jacobian is None:
        dorbit = orbit
    target = orbit_vector(dorbit)
    orbits = ladder_orbits(params, speed, r_vp, theta_des, dcfg)
    out.seconds["ladder"] = time.perf_counter() - t1
    if not orbits[0]:
        gait.status = Status.NOT_CONVERGED
        gait.reason = "no phase-1 (VP + PID) orbit for any PID of the ladder: " + "; ".join(
            f"{pid.kp:g}/{pid.kd:g}: {why}" for pid, why in orbits[1]
        )
        return out
    first = design_phase2(dorbit, params, variant)
    designs = {first.variant: first}
    variants = [first.variant]
    if variant == "auto" and r_vp != 0.0:  # the other adaptation law is a fall-back
        variants.append("paper+dw" if first.variant == "paper" else "paper")
    # The attempts, from the smallest change to the largest: one PID stage at the rung with the smallest
    # predicted hand-over cost, one stage at the stiffest rung, the ladder; each with the a-priori adaptation
    # law, then with the other one. A VP at the CoM needs one stage only.
    modes = [ladder_mode] if (ladder_mode != "auto" or r_vp == 0.0) else ["best", "stiff", "full"]
    plan = [(m, v) for m in modes for v in variants]
    cache: dict = {}
    start = cd.start_state(params, speed, theta_des)
    out.seconds["design"] = out.seconds["run"] = 0.0
    tried: set = set()
    for mode, vname in plan:
        t2 = time.perf_counter()
        if vname not in designs:
            designs[vname] = design_phase2(dorbit, params, vname)
        p2 = designs[vname]
        p1 = design_phase1(params, r_vp, theta_des, target, p2, orbits, cache, ladder_mode=mode)
        out.seconds["design"] += time.perf_counter() - t2
        key = (tuple((st.pid.kp, st.pid.kd) for st in p1.stages), vname)
        if key in tried:  # e.g. the best rung is the stiffest: the same run again would fail the same way
            continue
        tried.add(key)
        if not p1.stages:
            out.attempts.append(
                {
                    "variant": p2.variant,
                    "mode": mode,
                    "status": Status.NOT_CONVERGED,
                    "reason": "no stable phase-1 stage",
                    "steps": [],
                }
            )
            continue
        kw = dict(controller_kw)
        if r_vp == 0.0:
            # The VP at the CoM has no angle to adapt and the PID torque vanishes on this orbit (theta = theta_des,
            # theta_dot = 0), so phase 1's orbit is the gait; with the PID off nothing holds the trunk (its pitch
            # block is a Jordan block at multiplier 1: any residual pitch rate turns the trunk for ever, and the
            # trunk drifts off within ~1000 steps). Phase 1 therefore settles to settle_tol and the run stops there.
            kw["max_steps_adapt"] = 0
        tp = two_phase_params(speed, r_vp, theta_des, p1, p2, l0=params.l0, r_hc=params.r_hc, **kw)
        history: list = []
        t3 = time.perf_counter()
        status, reason, pc, counts = run_two_phase(params, tp, start, config, on_sample, history, on_step)
        out.seconds["run"] += time.perf_counter() - t3
        out.attempts.append({"variant": tp.variant, "mode": mode, "status": status, "reason": reason, "steps": counts})
        out.phase1, out.phase2, out.params, out.steps = p1, p2, tp, counts
        gait.controller = tp
        gait.controller_variant = tp.variant
        gait.history = history
        gait.controller_steps = sum(counts)
        if status != Status.OK:
            gait.status, gait.reason = status, reason
            continue
        _finish(gait, params, config, pc, tp, p2)
        z = orbit
        out.orbit_error = {
            "y_m": abs(gait.apex.y - z.apex.y),
            "x_dot_m_s": abs(gait.apex.x_dot - z.apex.x_dot),
            "theta_td_deg": abs(math.degrees(gait.theta_td - z.theta_td)),
            "theta_vp_deg": abs(math.degrees(gait.theta_vp - z.theta_vp)) if r_vp != 0.0 else 0.0,
            "theta_deg": abs(math.degrees(gait.apex.theta - z.apex.theta)),
            "theta_dot_deg_s": abs(math.degrees(gait.apex.theta_dot - z.apex.theta_dot)),
        }
        break
    out.seconds["total"] = time.perf_counter() - t0
    return out


def _finish(gait: Gait, params, config, pc: TwoPhaseController, tp: TwoPhaseParams, p2: Phase2Design) -> None:
    """Record the steady step at the converged apex with the final settings; Floquet multipliers of the
    adaptation loop with the gains that ran (controller_variant included)."""
    pmap = ReturnMap(params, tp.r_vp, config)
    a = pc.last_apex
    z = np.array([a.y, a.x_dot, a.theta, a.theta_dot, pc.theta_td, pc.theta_vp])
    step = pmap.step(ApexState(*z[:4]), z[4], z[5], record=True)
    gait.status, gait.reason = Status.OK, ""
    gait.apex = ApexState(*z[:4])
    gait.theta_td = float(z[4])
    gait.theta_vp = float(z[5]) if tp.r_vp != 0.0 else 0.0
    gait.step = step
    gait.metrics = step_metrics(step, params, config)
    J = return_map_jacobian(pmap, z)
    if J is not None:
        gait.jacobian = J
        J4 = J[np.ix_([0, 1], [0, 1])] if tp.r_vp == 0.0 else J[:4, :4]
        gait.floquet_open_loop = np.linalg.eigvals(J4)
        if tp.max_steps_adapt == 0:  # the run ended in phase 1 (r_vp = 0): the loop that runs has the PID on
            last = tp.stages[-1]
            orb = cd.solve_phase1_orbit(
                params, tp.speed, tp.r_vp, tp.theta_des, last.pid, tp.theta_vp1, (gait.apex, gait.theta_td), config
            )
            if orb.ok:
                gait.floquet = np.linalg.eigvals(cd.phase1_closed_loop(orb, last.raibert))
        else:
            gait.floquet = np.linalg.eigvals(cd.phase2_closed_loop(J, tp.r_vp, p2.gains))
