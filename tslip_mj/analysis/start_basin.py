"""From how many starts does the designed controller reach its gait: the start basin of `run_paper_procedure`.

The starts are a scrambled Sobol sample (seeded) of a box around the documented start (`control_design.start_state`):
apex height, forward speed, pitch and pitch rate each within `StartBox` of it; the first touch-down angle of each
start follows the start-up rule (`control_design.start_touchdown`). The controller is designed once for the
condition; every start runs the design's attempts in order (`procedure.attempt_order`: with the start-up limits,
then behind the start-up stage, then without limits; the first that converges is the start's result), the starts
of one attempt side by side (`loop.drive_many`). A start *reaches* the gait when its run converges onto the
condition's orbit: apex height within REACH_TOL_Y and the touch-down and VP angles within REACH_TOL_DEG.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import asdict, dataclass

from ..controllers.state import ApexState
from ..controllers.two_phase import TwoPhaseController
from ..core.params import SimConfig, TSLIPParams
from ..core.sim import Simulation
from ..core.status import Status
from . import control_design as cd
from .design import ControllerDesign, design_controller
from .loop import Run, drive_many
from .procedure import attempt_order, pass_fields, pass_params

REACH_TOL_Y = 1e-5  # m: a converged run's apex height off the orbit's
REACH_TOL_DEG = 1e-3  # deg: its touch-down and VP angles off the orbit's
ATTEMPT_KEYS = (
    "attempt",
    "pass",
    "startup_limits",
    "startup_stage",
    "variant",
    "reached",
    "status",
    "reason",
    "steps",
)  # of each attempt a start ran


@dataclass(frozen=True)
class StartBox:
    """Half-widths of the box of starts around the documented start."""

    y: float = 0.05  # m, apex height
    speed_frac: float = 0.2  # of the target speed
    theta_deg: float = 10.0  # deg, pitch
    theta_dot_deg_s: float = 60.0  # deg/s, pitch rate

    def ranges(self) -> dict[str, float]:
        return asdict(self)


def start_points(
    params: TSLIPParams, speed: float, theta_des: float, n: int, seed: int = 0, box: StartBox | None = None
) -> list[ApexState]:
    """n starts in the box around the documented start (scrambled Sobol, `seed`)."""
    from scipy.stats import qmc

    box = box or StartBox()
    a0, _ = cd.start_state(params, speed, theta_des)
    with warnings.catch_warnings():  # any n is allowed; a power of 2 keeps Sobol's balance properties
        warnings.filterwarnings("ignore", "The balance properties", UserWarning)
        u = 2.0 * qmc.Sobol(4, scramble=True, seed=seed).random(n) - 1.0
    return [
        ApexState(
            a0.y + box.y * dy,
            speed * (1.0 + box.speed_frac * dv),
            theta_des + math.radians(box.theta_deg * dth),
            math.radians(box.theta_dot_deg_s * dw),
        )
        for dy, dv, dth, dw in u
    ]


def start_basin(
    params: TSLIPParams,
    speed: float,
    r_vp: float,
    theta_des: float,
    config: SimConfig | None = None,
    n: int = 32,
    seed: int = 0,
    box: StartBox | None = None,
    design: ControllerDesign | None = None,
    on_trial=None,
) -> dict:
    """The start basin of one condition: {fraction, n, outcomes, ranges, seed, design_failure, trials}.

    `outcomes` counts how the starts ended (reached, or the status); each of `trials`: the start (m, m/s, deg, deg/s),
    `reached`, status, reason, the attempt and variant that ran last, its steps, the orbit error of a
    converged run, and `attempts`: every attempt it ran, in order (the fields of ATTEMPT_KEYS).
    `on_trial(k, start, outcome)` is called as each
    start's result is known (e.g. to log it)."""
    box = box or StartBox()
    if design is None:
        design = design_controller(params, speed, r_vp, theta_des, config)
    starts = start_points(params, speed, theta_des, n, seed, box)
    outcomes: list[dict | None] = [None] * n
    result = {"n": n, "seed": seed, "ranges": box.ranges(), "design_failure": design.failure}
    if design.failure:
        for k, a in enumerate(starts):
            outcomes[k] = _outcome(a, False, Status.NOT_CONVERGED, f"no controller: {design.failure}", None, 0)
        return _finish(result, outcomes)
    section = design.section
    last: dict[int, dict] = {}
    tried: dict[int, list[dict]] = {i: [] for i in range(n)}  # every attempt each start ran, in order
    todo = []
    for i, a in enumerate(starts):
        try:
            todo.append((i, cd.start_touchdown(params, speed, theta_des, a)))
        except ValueError as e:  # no attempt can start from here
            last[i] = _outcome(a, False, Status.FELL, str(e), None, 0)
    for k_att, mode in attempt_order(design):
        att = design.attempt(k_att)
        tp = pass_params(att.params, mode)
        if att.duplicate or tp is None or not todo:
            continue
        runs = [
            Run(Simulation(params, config, section.model, section.gait), TwoPhaseController(tp, td0),
                starts[i], section=section)
            for i, td0 in todo
        ]  # fmt: skip
        drive_many(runs)
        still = []
        for (i, td0), run in zip(todo, runs, strict=True):
            reached, err = _reached(run, design)
            status = Status.OK if run.outcome == "done" else run.status
            reason = run.reason if status != Status.OK else ("" if reached else "converged off the orbit")
            last[i] = _outcome(starts[i], reached, status, reason, tp.variant, run.steps, err, k_att)
            if run.controller.limited_steps:
                last[i]["variant"] += "+startup"
            last[i]["startup_limited_steps"] = run.controller.limited_steps
            last[i] |= pass_fields(mode)
            tried[i].append({k: last[i][k] for k in ATTEMPT_KEYS})
            if not reached:
                still.append((i, td0))
        todo = still
    for i in range(n):
        outcomes[i] = last.get(i) or _outcome(starts[i], False, Status.NOT_CONVERGED, "no attempt could run", None, 0)
        outcomes[i]["attempts"] = tried[i]
        if on_trial is not None:
            on_trial(i, starts[i], outcomes[i])
    return _finish(result, outcomes)


def _finish(result: dict, trials: list[dict]) -> dict:
    n = len(trials)
    result["fraction"] = sum(o["reached"] for o in trials) / n if n else math.nan
    result["trials"] = trials
    result["outcomes"] = _counts(trials)
    return result


def _reached(run: Run, design: ControllerDesign) -> tuple[bool, dict | None]:
    """Whether a run converged onto the design's orbit, and its error there."""
    if run.outcome != "done" or run.apex is None:
        return False, None
    pc = run.controller
    z = design.orbit
    err = {
        "y_m": abs(run.apex.y - z.apex.y),
        "theta_td_deg": abs(math.degrees(pc.theta_td - z.theta_td)),
        "theta_vp_deg": abs(math.degrees(pc.theta_vp - z.theta_vp)) if design.r_vp != 0.0 else 0.0,
    }
    ok = err["y_m"] < REACH_TOL_Y and max(err["theta_td_deg"], err["theta_vp_deg"]) < REACH_TOL_DEG
    return ok, err


def _outcome(a: ApexState, reached, status, reason, variant, steps, err=None, k_att=None) -> dict:
    """One start's result; `variant` that of the run's parameters (its pass's: e.g. +vpramp behind the start-up
    stage), None where no run started."""
    return {
        "start": {
            "y_m": float(a.y),
            "x_dot_m_s": float(a.x_dot),
            "theta_deg": math.degrees(a.theta),
            "theta_dot_deg_s": math.degrees(a.theta_dot),
        },
        "reached": bool(reached),
        "status": str(status),
        "reason": reason,
        "attempt": k_att,
        "variant": variant or "none",
        "steps": int(steps),
        "orbit_error": err,
    }


def summary_line(basin: dict) -> str:
    """One line: the fraction of starts that reached the gait, with its count and the box."""
    n = basin["n"]
    k = sum(o["reached"] for o in basin["trials"])
    r = basin["ranges"]
    return (
        f"start basin: {k}/{n} starts reached the gait ({100.0 * k / n:.0f} %) from the box ±{r['y'] * 100:g} cm, "
        f"±{r['speed_frac'] * 100:g} % speed, ±{r['theta_deg']:g}°, ±{r['theta_dot_deg_s']:g}°/s"
    )


def _counts(trials: list[dict]) -> dict[str, int]:
    """How many starts ended how: 'reached', or the status of those that did not."""
    out: dict[str, int] = {}
    for o in trials:
        key = "reached" if o["reached"] else o["status"]
        out[key] = out.get(key, 0) + 1
    return dict(sorted(out.items(), key=lambda kv: -kv[1]))
