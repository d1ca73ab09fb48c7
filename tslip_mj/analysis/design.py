"""The design of the paper's two-phase controller for one condition: a pure step from the condition to the orbits
and the gains, a value that can be printed and saved (`ControllerDesign`); running it is the procedure's part
(`tslip_mj.analysis.procedure`).

1. Target: the orbit of `orbit.solve_orbit` and its Jacobian (on the design model, timestep >= DESIGN_TIMESTEP).
   Adaptation-phase gains (`control_design.choose_phase2_gains`, transient-cost objective in a stated box): the
   paper's Eq. 7 (k_vp, k_xdot0, k_xdot, k_y) unless its spectral radius with these gains is above RHO_ACCEPT,
   then the "paper+dw" variant (Eq. 7 plus k_w times the step-to-step change of the apex pitch rate) if its gains
   have a smaller one. With a second core the two laws' searches run side by side, the second in a forked process
   (`Background`): the same deterministic searches, so the same gains, in the longer one's wall time. Where no
   gains of the box make the adaptation loop stable with either law (`unstable_adaptation`), the orbit exists but
   the laws cannot hold it: the design ends there (`ControllerDesign.failure`, starting with UNSTABLE).
2. Phase 1 (VP + PID, VP on the world vertical at the desired lean, ki = 0, extended Raibert law): the orbits of
   the VP + PID gait along `control_design.PID_LADDER`, and for each the predicted cost of handing over to the
   adaptation phase from it, with the hand-over VP angle that minimises that cost (closed form). Raibert gains
   per stage by the same transient-cost objective on the stage's Floquet matrix.
3. Attempts, smallest change first: one PID stage at the rung with the smallest hand-over cost (the paper's
   structure), one stage at the stiffest rung, then the ladder from the stiffest to the best rung (variant
   "+ladder"); each with the a-priori adaptation law, then with the other. `ControllerDesign.attempt(k)` gives the
   k-th attempt's `TwoPhaseParams` (computed once, on first use).
"""

from __future__ import annotations

import math
import multiprocessing
import os
from dataclasses import dataclass, field

import numpy as np

from ..controllers.pid import PIDGains
from ..controllers.two_phase import SWITCH_RULES, TD_CLEARANCE, Phase1Stage, TwoPhaseParams
from ..controllers.validation import check_choice
from ..core.params import SimConfig, TSLIPParams
from . import control_design as cd
from .gait import Gait
from .orbit import apex_clearance, solve_orbit
from .section import Section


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
    rho_min: float = math.nan  # the smallest spectral radius the gain search found for this rung
    multipliers: np.ndarray | None = None


@dataclass
class Phase1Design:
    theta_vp1: float
    ladder: list[StageDesign]  # every PID of PID_LADDER whose orbit was found (stiff to soft)
    stages: list[StageDesign]  # the stages that run: stiffest found to the smallest gap
    missing: list[tuple[PIDGains, str]]  # ladder PIDs without a phase-1 orbit, and why


def design_phase2(
    orbit: Gait, params: TSLIPParams, variant: str = "auto", searches: dict | None = None
) -> Phase2Design:
    """Gains of the adaptation phase at the solved orbit (transient-cost objective). Variant "auto": the paper's
    Eq. 7 unless its spectral radius with these gains is above RHO_ACCEPT (too slow or unstable) and the
    "paper+dw" gains have a smaller one, then "paper+dw". `searches` keeps each adaptation law's gain search
    (`control_design.choose_phase2_gains`, a deterministic function of the orbit) for the next call at the same
    orbit."""
    J, r = orbit.jacobian, orbit.r_vp
    z = np.array(
        [orbit.apex.y, orbit.apex.x_dot, orbit.apex.theta, orbit.apex.theta_dot, orbit.theta_td, orbit.theta_vp]
    )
    done = searches if searches is not None else {}

    def search(law: str) -> tuple[cd.Phase2Gains, float, float]:
        if isinstance(done.get(law), Background):
            got = done.pop(law).result()
            if got is not None:
                done[law] = got
        if law not in done:
            done[law] = cd.choose_phase2_gains(J, r, law, z, params)
        return done[law]

    def made(law: str, g: cd.Phase2Gains, rho: float, rho_dw: float | None) -> Phase2Design:
        A = cd.phase2_closed_loop(J, r, g)
        P = cd.phase2_cost_matrix(J, r, g, z, params)
        return Phase2Design(law, g, rho, rho_p, rho_p_min, rho_dw, np.linalg.eigvals(A), P)

    g_p, rho_p, rho_p_min = search("paper")
    if r == 0.0 or variant == "paper" or (variant == "auto" and rho_p <= cd.RHO_ACCEPT):
        return made("paper", g_p, rho_p, None)
    g_d, rho_d, _ = search("paper+dw")
    if variant == "auto" and rho_d >= rho_p:  # its search ended no faster (it holds Eq. 7 at k_w = 0): keep Eq. 7
        return made("paper", g_p, rho_p, rho_d)
    return made("paper+dw", g_d, rho_d, rho_d)


class Background:
    """fn(*args) in a forked process while this one goes on; `result()` is its value, or None if it failed (the
    caller then computes it itself). A daemonic child: it ends with this process."""

    def __init__(self, fn, *args) -> None:
        ctx = multiprocessing.get_context("fork")
        self._recv, send = ctx.Pipe(duplex=False)
        self._proc = ctx.Process(target=_serve, args=(send, fn, args), daemon=True)
        self._proc.start()
        send.close()

    @classmethod
    def start(cls, fn, *args) -> Background | None:
        """Started where a second core and fork are there and this is no daemonic worker (which may have no
        children); else None."""
        if (os.cpu_count() or 1) < 2 or multiprocessing.current_process().daemon:
            return None
        try:
            return cls(fn, *args)
        except (OSError, ValueError, AssertionError):
            return None

    def result(self):
        try:
            ok, value = self._recv.recv()
        except (EOFError, OSError):
            ok, value = False, None
        self._recv.close()
        self._proc.join()
        return value if ok else None


def _serve(conn, fn, args) -> None:
    try:
        out = (True, fn(*args))
    except Exception:
        out = (False, None)
    conn.send(out)
    conn.close()


def phase2_searches_in_background(orbit: Gait, params: TSLIPParams, searches: dict) -> None:
    """Start the "paper+dw" gain search in a second process while this one runs the "paper" search (the design
    of variant "auto" needs the second when the first is too slow, its attempts fall back on it): the same
    deterministic function, so the same result, in the wall time of the longer search instead of their sum."""
    if "paper+dw" in searches or orbit.r_vp == 0.0:
        return
    z = orbit_vector(orbit)
    bg = Background.start(cd.choose_phase2_gains, orbit.jacobian, orbit.r_vp, "paper+dw", z, params)
    if bg is not None:
        searches["paper+dw"] = bg


def settle_searches(searches: dict) -> None:
    """Wait for any search still running in the background: the design is a plain value again."""
    for law, got in list(searches.items()):
        if isinstance(got, Background):
            value = got.result()
            if value is None:
                del searches[law]
            else:
                searches[law] = value


def orbit_vector(g: Gait) -> np.ndarray:
    return np.array([g.apex.y, g.apex.x_dot, g.apex.theta, g.apex.theta_dot, g.theta_td, g.theta_vp])


def ladder_orbits(
    params: TSLIPParams,
    speed: float,
    r_vp: float,
    theta_des: float,
    config: SimConfig | None,
    ladder: tuple[PIDGains, ...] = cd.PID_LADDER,
    section: Section | None = None,
    target: Gait | None = None,
) -> tuple[list[tuple[PIDGains, cd.Phase1Orbit]], list[tuple[PIDGains, str]]]:
    """Phase 1's periodic orbits along the PID ladder, stiff to soft (each Newton solve starts from the previous
    orbit, else from the documented start, else from the `target` orbit's apex and touch-down angle). Returns
    (found, missing with the reason)."""
    start = cd.start_state(params, speed, theta_des)
    vp1 = cd.phase1_vp_angle(r_vp, theta_des)
    guess = start
    found, missing = [], []
    for pid in ladder:
        orb = cd.solve_phase1_orbit(params, speed, r_vp, theta_des, pid, vp1, guess, config, section=section)
        if not orb.ok and guess is not start:
            orb = cd.solve_phase1_orbit(params, speed, r_vp, theta_des, pid, vp1, start, config, section=section)
        if not orb.ok and target is not None and target.ok:
            near = (target.apex, target.theta_td)
            orb = cd.solve_phase1_orbit(params, speed, r_vp, theta_des, pid, vp1, near, config, section=section)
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
            g, rho, rho_min = cd.choose_phase1_gains(st.orbit, params)
            cache[key] = (g, rho, np.linalg.eigvals(cd.phase1_closed_loop(st.orbit, g)), rho_min)
        st.raibert, st.rho, st.multipliers, st.rho_min = cache[key]
        if st.rho < 1.0:
            out.stages.append(st)
    return out


DEFAULT_SWITCH_RULE = "settle"  # the paper's: phase 1 ends when the gait has settled (no pre-solved orbit needed)
SETTLE_SWITCH_TOL = 1e-5
"""The "settle" switch rule's tolerance on the step-to-step change (m, m/s, rad, rad/s): with phase 1 contracting
by rho per step the distance to its orbit is about change / (1 - rho), so 1e-5 puts the hand-over within ~1e-3 of
the orbit for rho up to 0.99, like the "orbit" rule's 1e-3."""


def two_phase_params(speed, r_vp, theta_des, p1: Phase1Design, p2: Phase2Design, **kw) -> TwoPhaseParams:
    """The controller's parameters from the two phases' designs (keyword arguments: TwoPhaseParams' settings)."""
    rule = check_choice("switch_rule", kw.pop("switch_rule", DEFAULT_SWITCH_RULE), SWITCH_RULES)
    if rule == "settle":  # the paper's rule: the stage ends when the gait has settled
        stages = [Phase1Stage(st.pid, st.raibert, None, SETTLE_SWITCH_TOL) for st in p1.stages]
    else:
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


def design_config_for(config: SimConfig | None) -> SimConfig:
    """The model the gains are designed on: the run's, with the timestep raised to DESIGN_TIMESTEP (orbits and
    Jacobians there differ from the fine model by far less than the gains care about)."""
    c = config or SimConfig()
    return c.replace(timestep=max(c.timestep, cd.DESIGN_TIMESTEP))


# VP at the CoM: there is no VP angle to adapt and the PID torque vanishes on this orbit (theta = theta_des,
# theta_dot = 0), so phase 1's orbit is the gait; with the PID off nothing holds the trunk (its pitch block is a
# Jordan block at multiplier 1: any residual pitch rate turns the trunk for ever, and the trunk drifts off within
# ~1000 steps). Phase 1 therefore settles to settle_tol and the run stops there (no adaptation phase).
NO_ADAPTATION_AT_THE_COM = {"max_steps_adapt": 0}
COM_STAGE_STEPS = 2500
"""The step budget of a VP + PID stage at the CoM, where the run ends with phase 1: a stage's and an adaptation
phase's (1000 + 1500 by default), the budget of an attempt elsewhere. Its gait contracts slowly (largest multiplier
0.989 at 10 m/s): from a corner of the start box the run is back on the orbit after ~1000 steps and settled to
1e-9 only ~1000 steps later."""
CLEARANCE_SHARE = 0.5


def startup_clearance(orbit: Gait) -> float:
    """The foot clearance at the apex below which the start-up limit flattens the touch-down angle: TD_CLEARANCE,
    or CLEARANCE_SHARE of the orbit's own clearance where that is less. A limit that acts at the orbit keeps a run
    from it: at 4 m/s, r_VP = -0.6 the orbit's foot is 8.3 mm above the ground at the apex, and with a 1 cm limit
    phase 1 locks into a two-step cycle on the limit instead of reaching its gait."""
    return min(TD_CLEARANCE, CLEARANCE_SHARE * max(apex_clearance(orbit), 0.0))


@dataclass
class Attempt:
    """One way to run the designed controller: its ladder mode, adaptation law, stages and parameters."""

    mode: str  # "best" (one stage at the rung with the smallest hand-over cost), "stiff" (one at the stiffest), "full"
    variant: str  # adaptation law: "paper" or "paper+dw"
    phase1: Phase1Design
    phase2: Phase2Design
    params: TwoPhaseParams | None  # None: no stable phase-1 stage
    duplicate: bool = False  # the same stages and law as an earlier attempt (it would fail the same way)


@dataclass
class ControllerDesign:
    """The design of one condition: its orbits, the ladder's stage orbits, the adaptation designs, the attempts."""

    params: TSLIPParams
    speed: float
    r_vp: float
    theta_des: float
    orbit: Gait  # at the run's timestep: what the controller must reach
    design_orbit: Gait | None = None  # at the design's timestep
    ladder: tuple[list, list] = ([], [])  # (found (pid, orbit), missing (pid, why))
    plan: list[tuple[str, str]] = field(default_factory=list)  # (mode, variant) of each attempt, in order
    failure: str = ""  # why there is nothing to run ('' if there is)
    variant_request: str = "auto"
    controller_kw: dict = field(default_factory=dict)
    section: Section = field(default_factory=lambda: Section())
    _phase2: dict = field(default_factory=dict, repr=False)
    _searches: dict = field(default_factory=dict, repr=False)  # adaptation law -> its gain search (design_phase2)
    _gains: dict = field(default_factory=dict, repr=False)
    _attempts: dict = field(default_factory=dict, repr=False)

    def phase2(self, variant: str) -> Phase2Design:
        if variant not in self._phase2:
            self._phase2[variant] = design_phase2(self.design_orbit, self.params, variant, self._searches)
        return self._phase2[variant]

    def attempt(self, k: int) -> Attempt:
        """The k-th attempt of the plan (designed on first use, then kept)."""
        if k not in self._attempts:
            mode, variant = self.plan[k]
            p2 = self.phase2(variant)
            target = orbit_vector(self.design_orbit)
            p1 = design_phase1(
                self.params, self.r_vp, self.theta_des, target, p2, self.ladder, self._gains, ladder_mode=mode
            )
            tp = None
            if p1.stages:
                kw = dict(self.controller_kw)
                if self.r_vp == 0.0:
                    kw |= NO_ADAPTATION_AT_THE_COM
                    kw.setdefault("max_steps_stage", COM_STAGE_STEPS)
                kw.setdefault("leg_l0", self.params.l0)
                kw.setdefault("leg_r_hc", self.params.r_hc)
                kw.setdefault("clearance", startup_clearance(self.design_orbit))
                tp = two_phase_params(self.speed, self.r_vp, self.theta_des, p1, p2, **kw)
            key = (tuple((st.pid.kp, st.pid.kd) for st in p1.stages), variant)
            seen = {
                (tuple((st.pid.kp, st.pid.kd) for st in a.phase1.stages), a.variant) for a in self._attempts.values()
            }
            self._attempts[k] = Attempt(mode, variant, p1, p2, tp, duplicate=key in seen)
        return self._attempts[k]


UNSTABLE = "the linearised loop cannot be made stable"
"""How the reason starts where no gains of the boxes make a designed loop stable (`unstable_adaptation`,
`unstable_stages`): the orbit exists, but the controller's laws cannot hold it."""


def unstable_adaptation(first: Phase2Design, searches: dict, r_vp: float) -> str:
    """Why no gains of the box make the adaptation loop stable: '' if the a-priori law's gains do (or the VP is at
    the CoM, where no adaptation phase runs), else the smallest spectral radius the gain search found with each law
    (`control_design.RHO_STABLE` and above: not stable)."""
    if r_vp == 0.0 or first.rho < cd.RHO_STABLE:
        return ""
    found = {"Eq. 7": first.rho_paper_min}
    dw = searches.get("paper+dw")
    if isinstance(dw, tuple):
        found["Eq. 7 + k_w"] = dw[2]
    if min(found.values()) < cd.RHO_STABLE:
        return ""
    radii = ", ".join(f"{rho:.4f} with {law}" for law, rho in found.items())
    return (
        f"{UNSTABLE} in the adaptation phase: the smallest spectral radius the gain search found is {radii} "
        f"(stable: below {cd.RHO_STABLE:g})"
    )


def unstable_stages(p1: Phase1Design) -> str:
    """Why an attempt has no phase-1 stage: the smallest spectral radius the gain search found at each PID rung
    it searched (none below 1)."""
    radii = ", ".join(
        f"{st.rho_min:.4f} at PID {st.pid.kp:.4g}/{st.pid.kd:.4g}" for st in p1.ladder if math.isfinite(st.rho_min)
    )
    return f"{UNSTABLE} in phase 1: no PID rung's loop made stable by the gain search (smallest radius {radii})"


def _key(p1: Phase1Design, variant: str) -> tuple:
    """What makes two attempts the same run: their stages' PIDs and the adaptation law."""
    return tuple((st.pid.kp, st.pid.kd) for st in p1.stages), variant


def design_controller(
    params: TSLIPParams,
    speed: float,
    r_vp: float,
    theta_des: float,
    config: SimConfig | None = None,
    variant: str = "auto",
    orbit: Gait | None = None,
    ladder_mode: str = "auto",
    section: Section | None = None,
    **controller_kw,
) -> ControllerDesign:
    """The design of the two-phase controller for one condition (module docstring): the orbit to reach, the stage
    orbits along the PID ladder, and the plan of attempts with the a-priori adaptation law first."""
    section = section or Section()
    if orbit is None:
        orbit = solve_orbit(params, speed, r_vp, theta_des, config, section=section)
    out = ControllerDesign(params, speed, r_vp, theta_des, orbit, variant_request=variant, controller_kw=controller_kw)
    out.section = section
    if not orbit.ok or orbit.jacobian is None:
        out.failure = f"no orbit to reach: {orbit.reason}"
        return out
    dcfg = design_config_for(config)
    same = dcfg == (config or SimConfig())
    dorbit = orbit if same else solve_orbit(params, speed, r_vp, theta_des, dcfg, section=section)
    out.design_orbit = dorbit if dorbit.ok and dorbit.jacobian is not None else orbit
    out.ladder = ladder_orbits(params, speed, r_vp, theta_des, dcfg, section=section, target=out.design_orbit)
    if not out.ladder[0]:
        out.failure = "no phase-1 (VP + PID) orbit for any PID of the ladder: " + "; ".join(
            f"{pid.kp:g}/{pid.kd:g}: {why}" for pid, why in out.ladder[1]
        )
        return out
    if variant == "auto":
        phase2_searches_in_background(out.design_orbit, params, out._searches)
    try:
        first = out.phase2(variant)
    finally:
        settle_searches(out._searches)
    if variant == "auto":
        out.failure = unstable_adaptation(first, out._searches, r_vp)
        if out.failure:
            return out
    variants = [first.variant]
    if variant == "auto" and r_vp != 0.0:  # the other adaptation law is a fall-back
        variants.append("paper+dw" if first.variant == "paper" else "paper")
    # The attempts, from the smallest change to the largest: one PID stage at the rung with the smallest
    # predicted hand-over cost, one stage at the stiffest rung, the ladder; each with the a-priori adaptation
    # law, then with the other one. A VP at the CoM needs one stage only.
    modes = [ladder_mode] if (ladder_mode != "auto" or r_vp == 0.0) else ["best", "stiff", "full"]
    out.plan = [(m, v) for m in modes for v in variants]
    return out
