"""The paper's two-phase controller, designed per condition and run from a documented start.

`run_paper_procedure` for one condition (speed, r_VP, damping, desired lean):

1. Design (`tslip_mj.analysis.design.design_controller`, a pure step): the orbit to reach, the stage orbits along
   the PID ladder, the adaptation-phase gains, the plan of attempts.
2. Start (`control_design.start_state`): apex at the target speed, trunk at the desired lean, zero pitch rate,
   touch-down angle from the paper's Table I (read at the leg's equivalent speed where the leg sweeps more than
   Table I's), apex START_CLEARANCE above touch-down height. No solved orbit.
3. Run the attempts in the passes of PASSES through the one loop (`tslip_mj.analysis.loop.drive`): phase 1
   (VP + PID; a stage ends when the step-to-step change has been below its tolerance for `switch_steps` steps, or
   with the orbit rule when the apex state and touch-down angle are that close to the stage's orbit), the
   hand-over, phase 2 (PID off, Eq. 7 [+ k_w] and the Raibert law, until the step-to-step change of the apex state
   and both angles is below `settle_tol` for `settle_steps` steps). With the VP at the CoM there is no VP angle and
   the PID torque vanishes on the orbit: the run ends with phase 1 settled to `settle_tol`.
4. The first attempt that converges is the result; all attempts are reported (`ProcedureResult.attempts`).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..controllers.limits import DEFAULT_THETA_DES
from ..controllers.state import ApexState
from ..controllers.supervisor import ControlPhase
from ..controllers.two_phase import TwoPhaseController, TwoPhaseParams
from ..controllers.validation import check_choice
from ..core.params import SimConfig, TSLIPParams
from ..core.sim import Simulation
from ..core.status import Status
from . import control_design as cd
from .design import ControllerDesign, Phase1Design, Phase2Design, design_controller, unstable_stages
from .gait import Gait
from .loop import Run, drive
from .orbit import ReturnMap, gait_metrics, return_map_jacobian
from .section import Section


@dataclass
class ProcedureResult:
    gait: Gait
    orbit: Gait  # solve_orbit at the run's timestep: what the controller must reach
    design: ControllerDesign | None = None
    phase2: Phase2Design | None = None
    phase1: Phase1Design | None = None
    params: TwoPhaseParams | None = None
    steps: list[int] = field(default_factory=list)  # per phase-1 stage, then phase 2
    attempts: list[dict] = field(default_factory=list)  # every run tried (variant, status, reason, steps)
    orbit_error: dict[str, float] = field(default_factory=dict)
    seconds: dict[str, float] = field(default_factory=dict)

    @property
    def variant(self) -> str:
        if self.gait.controller_variant:
            return self.gait.controller_variant
        if self.params is not None:
            return self.params.variant
        return self.phase2.variant if self.phase2 is not None else "none"


def has_startup_limits(tp: TwoPhaseParams) -> bool:
    return tp.td_rate_max is not None or tp.leg_l0 is not None


def startup_limits_text(tp: TwoPhaseParams) -> str:
    """The start-up limits of `tp` in words, with their values."""
    parts = []
    if tp.td_rate_max is not None:
        parts.append(f"at most {math.degrees(tp.td_rate_max):.3g} deg change per step")
    if tp.leg_l0 is not None:
        parts.append(f"the foot at least {tp.clearance * 1e3:.3g} mm above the ground at the apex")
    return "start-up limits on the touch-down angle (" + "; ".join(parts) + ")" if parts else "no start-up limits"


def without_startup_limits(tp: TwoPhaseParams) -> TwoPhaseParams:
    return dataclasses.replace(tp, td_rate_max=None, leg_l0=None)


PASSES = ("limits", "stage", "slow", "free")
"""The passes over the design's attempts, in order: "limits", each attempt with its start-up limits; "stage", for a
start none of them carries to the gait, each attempt behind the start-up stage (`startup_stage`); "slow", each
attempt with the touch-down angle's change limited to SLOW_TD_RATE per step (`slow_touchdown`); "free", the same
attempts without any start-up limit (at a few starts the limits hold the touch-down angle back too long)."""
STAGE_RAMP_STEPS = 10  # steps of the start-up stage's VP ramp (from the CoM out to r_VP)
STAGE_TD_RATE = math.radians(6.0)  # rad: the start-up stage's limit on the change of the touch-down angle per step
SLOW_TD_RATE = math.radians(1.5)  # rad: the slow pass's limit on the change of the touch-down angle per step


def attempt_order(design: ControllerDesign, passes: tuple[str, ...] = PASSES) -> list[tuple[int, str]]:
    """The attempts in the order they run: (plan index, pass), every attempt of the plan in each of `passes` (a
    subsequence of `PASSES`)."""
    for mode in passes:
        check_choice("passes", mode, PASSES)
    n = len(design.plan)
    return [(k, mode) for mode in PASSES if mode in passes for k in range(n)]


def startup_stage(tp: TwoPhaseParams) -> TwoPhaseParams:
    """The attempt behind the start-up stage: the VP moves out from the CoM over the first STAGE_RAMP_STEPS steps
    (a VP off the CoM turns the large GRF of a start far off the gait into a pitching moment that spins the trunk
    within two steps at 10 m/s, r_VP = -0.6), and the touch-down angle may change by STAGE_TD_RATE per step (the
    3 deg limit brakes a low start, whose first leg must be flat, to a stop at 4 m/s). The clearance limit stays."""
    ramp = STAGE_RAMP_STEPS if tp.r_vp != 0.0 else 0
    return dataclasses.replace(tp, vp_ramp_steps=ramp, td_rate_max=STAGE_TD_RATE)


def slow_touchdown(tp: TwoPhaseParams) -> TwoPhaseParams:
    """The attempt of the slow pass: the touch-down angle may change by SLOW_TD_RATE per step (half the limits
    pass's). At 10 m/s, r_VP = +0.6, a start 9 % fast locks the loop into a period-2 cycle on the 3 deg limit (the
    angle alternating 55.7/58.7 deg, the speed 9.6/9.8 m/s) in every attempt of the first two passes; released
    from that cycle, the loop falls within a few steps. The clearance limit stays; variant "+slowtd"."""
    return dataclasses.replace(tp, td_rate_max=SLOW_TD_RATE)


def pass_fields(mode: str) -> dict:
    """What an attempt's record says of its pass: the pass, and whether its start-up limits were on and whether it
    ran behind the start-up stage (both follow from the pass)."""
    return {"pass": mode, "startup_limits": mode != "free", "startup_stage": mode == "stage"}


def pass_params(tp: TwoPhaseParams | None, mode: str) -> TwoPhaseParams | None:
    """The attempt's parameters in a pass of `PASSES`; None where the pass has nothing to change (no limits to take
    off, or no controller)."""
    if tp is None:
        return None
    if mode == "stage":
        return startup_stage(tp)
    if mode == "slow":
        return slow_touchdown(tp)
    if mode == "free":
        return without_startup_limits(tp) if has_startup_limits(tp) else None
    return tp


def run_paper_procedure(
    params: TSLIPParams,
    speed: float,
    r_vp: float,
    theta_des: float = DEFAULT_THETA_DES,
    config: SimConfig | None = None,
    variant: str = "auto",
    on_sample=None,
    orbit: Gait | None = None,
    ladder_mode: str = "auto",
    on_step=None,
    section: Section | None = None,
    start: ApexState | tuple[ApexState, float] | None = None,
    design: ControllerDesign | None = None,
    passes: tuple[str, ...] = PASSES,
    **controller_kw,
) -> ProcedureResult:
    """Design the controller for this condition (`design.design_controller`) and run its attempts from the
    documented start (or `start`: an apex state, optionally with the first touch-down angle; without one, the
    start-up rule `control_design.start_touchdown` chooses it) through the one loop (`tslip_mj.analysis.loop`);
    the first that converges is the result. A `design` made before (for this condition) is run as it is, e.g.
    from many starts. `passes`: which of `PASSES` run (all by default)."""
    t0 = time.perf_counter()
    gait = Gait(Status.NOT_CONVERGED, "", params, speed, r_vp, theta_des, "controller", section=section or Section())
    section = section or Section()
    if design is None:
        design = design_controller(
            params, speed, r_vp, theta_des, config, variant, orbit, ladder_mode, section, **controller_kw
        )
    out = ProcedureResult(gait, design.orbit, design=design)
    if design.failure:
        gait.status = design.orbit.status if not design.orbit.ok else Status.NOT_CONVERGED
        gait.reason = design.failure
        gait.procedure = describe(out, None)
        return out
    if start is None:
        start = cd.start_state(params, speed, theta_des)
    elif isinstance(start, ApexState):
        start = (start, cd.start_touchdown(params, speed, theta_des, start))
    out.seconds["design"] = time.perf_counter() - t0
    out.seconds["run"] = 0.0
    for k, mode in attempt_order(design, passes):
        t2 = time.perf_counter()
        att = design.attempt(k)
        out.seconds["design"] += time.perf_counter() - t2
        if att.duplicate:  # e.g. the best rung is the stiffest: the same run again would fail the same way
            continue
        tp = pass_params(att.params, mode)
        if mode != "limits" and tp is None:
            continue  # a later pass: only attempts it changes
        if att.params is None:
            out.attempts.append(
                {
                    "variant": att.phase2.variant,
                    "mode": att.mode,
                    **pass_fields(mode),
                    "status": Status.NOT_CONVERGED,
                    "reason": unstable_stages(att.phase1),
                    "steps": [],
                }  # fmt: skip
            )
            continue
        t3 = time.perf_counter()
        sim = Simulation(params, config, section.model, section.gait)
        run = Run(sim, TwoPhaseController(tp, start[1]), start[0], keep_history=True, section=section)
        drive(run, on_sample=on_sample, on_step=on_step)
        out.seconds["run"] += time.perf_counter() - t3
        counts = stage_counts(run, len(tp.stages))
        status = Status.OK if run.outcome == "done" else run.status
        out.attempts.append(
            {
                "variant": tp.variant,
                "mode": att.mode,
                "status": status,
                "reason": run.reason,
                "steps": counts,
                **pass_fields(mode),
                "startup_limited_steps": run.controller.limited_steps,
            }
        )
        out.phase1, out.phase2, out.params, out.steps = att.phase1, att.phase2, tp, counts
        gait.controller = tp
        gait.controller_variant = tp.variant + ("+startup" if run.controller.limited_steps else "")
        gait.history = run.history
        gait.controller_steps = sum(counts)
        if status != Status.OK:
            gait.status, gait.reason = status, run.reason
            continue
        _finish(gait, params, config, run.controller, tp, att.phase2, section)
        z = design.orbit
        out.orbit_error = {
            "y_m": abs(gait.apex.y - z.apex.y),
            "x_dot_m_s": abs(gait.apex.x_dot - z.apex.x_dot),
            "theta_td_deg": abs(math.degrees(gait.theta_td - z.theta_td)),
            "theta_vp_deg": abs(math.degrees(gait.theta_vp - z.theta_vp)) if r_vp != 0.0 else 0.0,
            "theta_deg": abs(math.degrees(gait.apex.theta - z.apex.theta)),
            "theta_dot_deg_s": abs(math.degrees(gait.apex.theta_dot - z.apex.theta_dot)),
        }
        break
    if not gait.ok and not gait.reason:  # no attempt ran a step: say why each did not
        why = sorted({a["reason"] for a in out.attempts if a.get("reason")})
        gait.reason = "no attempt ran: " + ("; ".join(why) if why else "every attempt repeated an earlier one")
    out.seconds["total"] = time.perf_counter() - t0
    gait.procedure = describe(out, start)
    return out


DESIGN_INPUTS = (
    "the condition's periodic orbit (Newton on the return map) and its Jacobian",
    "phase 1's periodic orbits along the PID ladder and their Jacobians",
    "gains minimising the linearised closed loop's transient cost (discrete Lyapunov trace) in stated boxes",
    "the hand-over VP angle minimising the predicted transient of phase 2",
)


def describe(res: ProcedureResult, start) -> dict:
    """What reached the gait (or tried to), said exactly: the structure that ran, what the design knew before the
    run, the switch rule, every attempt in order and whether the result is the first attempt's."""
    tp = res.params
    ran = [a for a in res.attempts if a.get("steps")]
    first_ok = bool(res.attempts) and res.attempts[0]["status"] == Status.OK
    a, td = start if start is not None else (None, None)
    rule = tp.switch_rule if tp is not None else None
    stages = len(tp.stages) if tp is not None else 0
    structure = (
        f"phase 1: VP + PID with the extended Raibert law in {stages} PID stage(s), each ending by the "
        + ("step-to-step change (settled)" if rule == "settle" else "distance to the stage's pre-solved orbit")
        + "; then PID off and Eq. 7"
        + (" + k_w * (change of the apex pitch rate)" if tp is not None and tp.k_w != 0.0 else "")
        + " with the Raibert law"
        if tp is not None and tp.max_steps_adapt > 0
        else f"phase 1 only: VP + PID with the extended Raibert law in {stages} PID stage(s), settled"
    )
    if tp is not None:
        structure += "; " + startup_limits_text(tp)
        if tp.vp_ramp_steps:
            structure += (
                f"; start-up stage: the VP moved out from the CoM to r_VP over the first {tp.vp_ramp_steps} steps"
            )
    return {
        "structure": structure if tp is not None else "none (no controller could be designed)",
        "variant": res.variant,
        "switch_rule": rule,
        "design_inputs": list(DESIGN_INPUTS),
        "start": None
        if a is None
        else {
            "y_m": float(a.y),
            "x_dot_m_s": float(a.x_dot),
            "theta_deg": math.degrees(a.theta),
            "theta_dot_deg_s": math.degrees(a.theta_dot),
            "theta_td_deg": math.degrees(td),
        },
        "attempts": [
            {k: (str(v) if k == "status" else v) for k, v in att.items()} | {"index": i}
            for i, att in enumerate(res.attempts)
        ],
        "first_attempt": first_ok,
        "attempts_run": len(ran),
    }


def stage_counts(run: Run, n_stages: int) -> list[int]:
    """Steps the run spent in each phase-1 stage, then in phase 2 (from the phase and stage before each step)."""
    counts = [0] * (n_stages + 1)
    before = [("vp_pid", 0)] + [(e["phase"], e.get("stage", 0)) for e in run.history]
    for phase, stage in before[: run.steps]:
        counts[stage if phase == ControlPhase.VP_PID.value else -1] += 1
    return counts


def _finish(gait: Gait, params, config, pc: TwoPhaseController, tp: TwoPhaseParams, p2: Phase2Design, section) -> None:
    """Record the steady step at the converged apex with the final settings; Floquet multipliers of the
    adaptation loop with the gains that ran (controller_variant included)."""
    pmap = ReturnMap(params, tp.r_vp, config, section=section)
    a = pc.last_apex
    z = np.array(
        [a.y, a.x_dot, a.theta, a.theta_dot, pc.theta_td, pc.theta_vp] + ([a.y_dot] if section.walking else [])
    )
    step = pmap.step(section.apex(z), z[4], z[5], record=True)
    gait.status, gait.reason = Status.OK, ""
    gait.apex = section.apex(z)
    gait.theta_td = float(z[4])
    gait.theta_vp = float(z[5]) if tp.r_vp != 0.0 else 0.0
    gait.step = step
    gait.metrics = gait_metrics(step, pmap.sim, section)
    J = return_map_jacobian(pmap, z)
    if J is not None:
        gait.jacobian = J
        if section.walking:
            n = J.shape[1]
            rows = [0, 1, 5] if tp.r_vp == 0.0 else [0, 1, 2, 3, 5]
            cols = [0, 1, n - 1] if tp.r_vp == 0.0 else [0, 1, 2, 3, n - 1]
            J4 = J[np.ix_(rows, cols)]
        else:
            J4 = J[np.ix_([0, 1], [0, 1])] if tp.r_vp == 0.0 else J[:4, :4]
        gait.floquet_open_loop = np.linalg.eigvals(J4)
        if tp.max_steps_adapt == 0:  # the run ended in phase 1 (r_vp = 0): the loop that runs has the PID on
            last = tp.stages[-1]
            orb = cd.solve_phase1_orbit(
                params,
                tp.speed,
                tp.r_vp,
                tp.theta_des,
                last.pid,
                tp.theta_vp1,
                (gait.apex, gait.theta_td),
                config,
                section=section,
            )
            if orb.ok:
                gait.floquet = np.linalg.eigvals(cd.phase1_closed_loop(orb, last.raibert))
        else:
            gait.floquet = np.linalg.eigvals(cd.phase2_closed_loop(J, tp.r_vp, p2.gains, section.walking))
