"""How robust a gait is under its controller: the basin of kicked apex states, and the largest ground steps.

Both tests run the loop the designed controller ends in (`run_paper_procedure`): for a VP off the CoM the
adaptation phase (PID off, Eq. 7 [+ k_w], Raibert law with the designed gains), for a VP at the CoM the last VP +
PID stage. The running gait is disturbed at an apex, and the loop runs until the state is back on the orbit, the
runner falls, or `max_steps` pass.

- **Basin** (`basin`): the gait runs on its orbit and, at an apex, the state (apex height, forward speed, pitch,
  pitch rate) is replaced by a quasi-random one (scrambled Sobol points, seeded) in `BasinRanges` around the
  orbit's; the controller keeps its angles and sees the kicked apex as the change from the orbit's apex.
- **Ground step** (`step_limit`): the gait runs on its orbit; the ground changes by Δh (down or up) at the foot's
  horizontal position at an apex, so the whole descent is over the new level and the foot lands on it (the
  touch-down event is on the ground under the foot, `tslip_mj.core.terrain`). Steps of 1, 2, 3, ... cm are tried
  until one does not return, then bisection to `STEP_RESOLUTION`: the largest step after which the loop returns
  to the orbit with every smaller step (on that scan) returning too.

The controller sees the apex height above the ground under the CoM (what a leg-length sensor gives), so after a
step the orbit it returns to is the same gait on the new level. "Back on the orbit": the scaled distance
max_i |s_i - s*_i| / TYPICAL_i of (apex height above ground, speed, pitch, pitch rate, touch-down angle, VP angle)
below `RETURN_TOL` for `RETURN_STEPS` consecutive apexes.

Early verdicts (`SteadyLoop.return_set`, `with_return_set`; `robustness(early=True)`, the default): a trial whose
state enters the loop's return set (a sublevel set of a quadratic Lyapunov function of the linearised loop, its
level checked against the nonlinear loop: `tslip_mj.analysis.return_set`) has returned; it stops there, and its
steps to return are the steps so far plus those of the linear loop from that state (`Trial.verdict_step` says
where it stopped). Without a return set every trial runs to its end. tests/test_robust.py holds the early verdicts
equal to full-length trials (same outcomes, steps to return within a few).
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..controllers.limits import DEFAULT_THETA_DES
from ..controllers.state import ApexState
from ..controllers.two_phase import TwoPhaseController, TwoPhaseParams
from ..controllers.validation import check_int, check_range
from ..core.params import SimConfig, TSLIPParams
from ..core.sim import Simulation, StepResult
from ..core.terrain import Terrain
from .control_design import TYPICAL
from .loop import Run, drive, drive_many, simulations
from .return_set import ReturnSet, find_return_set

RETURN_TOL = 0.01  # scaled distance to the orbit that counts as back on it (0.1 mm, 1 mm/s, 0.01 deg, ...)
RETURN_STEPS = 3  # consecutive apexes within RETURN_TOL
MAX_STEPS = 1500  # apex-to-apex steps before a trial is a timeout
STEP_RESOLUTION = 1e-3  # m, bisection of the ground step
STEP_SCAN = 0.01  # m, ground steps tried in turn before the bisection (the limit is below the first failure)
STEP_DOWN_MAX = 0.5  # m, largest step down searched
STEP_UP_MAX = 0.2  # m, largest step up searched

OUTCOMES = ("returned", "fell", "timeout")


@dataclass(frozen=True)
class BasinRanges:
    """Half-widths of the box of kicked apex states around the orbit's (uniform in each)."""

    y: float = 0.01  # m, apex height
    x_dot_fraction: float = 0.02  # of the speed
    theta: float = math.radians(5.0)  # rad
    theta_dot: float = math.radians(30.0)  # rad/s

    def __post_init__(self) -> None:
        check_range("basin y range", self.y, 0.0, 0.5, "m")
        check_range("basin x_dot_fraction", self.x_dot_fraction, 0.0, 0.9)
        check_range("basin theta range", self.theta, 0.0, math.pi / 2, "rad")
        check_range("basin theta_dot range", self.theta_dot, 0.0, 20.0, "rad/s")

    def half_widths(self, speed: float) -> np.ndarray:
        """(y, x_dot, theta, theta_dot) half-widths in SI units."""
        return np.array([self.y, self.x_dot_fraction * speed, self.theta, self.theta_dot])

    def as_dict(self, speed: float) -> dict[str, float]:
        """The ranges in the units of the reports (m, m/s, deg, deg/s): +- these around the orbit."""
        return {
            "y_m": round(self.y, 12),
            "x_dot_m_s": round(self.x_dot_fraction * speed, 12),
            "theta_deg": round(math.degrees(self.theta), 12),
            "theta_dot_deg_s": round(math.degrees(self.theta_dot), 12),
        }


@dataclass(frozen=True)
class SteadyLoop:
    """The controller that keeps a gait and the gait's orbit: what the robustness tests disturb."""

    params: TSLIPParams
    config: SimConfig
    design: TwoPhaseParams
    apex: ApexState  # the orbit's apex (on level ground at 0)
    theta_td: float
    theta_vp: float
    return_set: ReturnSet | None = None  # where a trial's return is certain (None: every trial runs to its end)

    @property
    def target(self) -> np.ndarray:
        a = self.apex
        return np.array([a.y, a.x_dot, a.theta, a.theta_dot, self.theta_td, self.theta_vp])

    @property
    def states(self) -> list[int]:
        """The states the distance counts: a VP at the CoM has no VP angle."""
        return [0, 1, 2, 3, 4] if self.design.r_vp == 0.0 else [0, 1, 2, 3, 4, 5]

    def controller(self) -> TwoPhaseController:
        """The controller in the loop the gait runs in, at the orbit's angles, having seen the orbit's apex."""
        return TwoPhaseController.at_orbit(self.design, self.apex, self.theta_td, self.theta_vp)

    @property
    def typical(self) -> np.ndarray:
        return TYPICAL[self.states]

    def deviation(self, rel: ApexState, pc: TwoPhaseController) -> np.ndarray:
        """The scaled deviation from the orbit, (s - s*) / TYPICAL over `states`, at an apex after the decision."""
        s = np.array([rel.y, rel.x_dot, rel.theta, rel.theta_dot, pc.theta_td, pc.theta_vp])
        i = self.states
        return (s[i] - self.target[i]) / TYPICAL[i]

    def distance(self, rel: ApexState, pc: TwoPhaseController) -> float:
        return float(np.max(np.abs(self.deviation(rel, pc))))


@dataclass
class Trial:
    """One disturbed run: its start (apex height above the ground, speed, pitch, pitch rate), outcome, steps."""

    start: ApexState
    outcome: str = "timeout"  # one of OUTCOMES
    steps: int = 0  # to return (returned), before the fall (fell), or run (timeout)
    reason: str = ""
    distance: list[float] = field(default_factory=list)  # scaled distance to the orbit after each step run
    verdict_step: int | None = None  # the step after which the return set gave the verdict (None: run to its end)

    def as_dict(self) -> dict:
        a = self.start
        return {
            "y_m": a.y,
            "x_dot_m_s": a.x_dot,
            "theta_deg": math.degrees(a.theta),
            "theta_dot_deg_s": math.degrees(a.theta_dot),
            "outcome": self.outcome,
            "steps": self.steps,
            "reason": self.reason,
            "verdict_step": self.verdict_step,
        }


class _Trial:
    """The monitor of one disturbed run: its Trial, and "back on the orbit" (RETURN_TOL for RETURN_STEPS apexes)."""

    def __init__(self, loop: SteadyLoop, start: ApexState, on_step=None) -> None:
        self.loop, self.trial, self.on_step = loop, Trial(start), on_step
        self.within = 0
        self.predicted = 0  # steps of the linear loop after an early verdict

    def __call__(self, run: Run, apex: ApexState, res: StepResult) -> str:
        t = self.trial
        s = self.loop.deviation(apex, run.controller)
        d = float(np.max(np.abs(s)))
        if math.isfinite(d):
            t.distance.append(d)
        if self.on_step is not None:
            self.on_step(run, res)
        self.within = self.within + 1 if d < RETURN_TOL else 0
        if self.within >= RETURN_STEPS:
            return "returned"
        if not math.isfinite(d):
            t.reason = "the state diverged"
            return "fell"
        rs = self.loop.return_set
        if rs is not None and rs.contains(s):
            t.verdict_step = run.steps
            self.predicted = rs.steps_to_return(s, self.within)
            if run.steps + self.predicted <= MAX_STEPS:
                return "returned"
            t.reason = f"not back on the orbit in {MAX_STEPS} steps"
            return "timeout"
        if run.steps >= MAX_STEPS:
            t.reason = f"not back on the orbit in {MAX_STEPS} steps"
            return "timeout"
        return ""


def trial_run(
    loop: SteadyLoop, start: ApexState, terrain: Terrain | None = None, on_step=None, sim: Simulation | None = None
) -> Run:
    """One trial as a run of the loop: the controller decides at the kicked apex (the previous apex was the
    orbit's) and runs until it returns, falls or times out. `sim`: a simulation of the loop's model to run it on
    (its ground is set to `terrain`, flat if None)."""
    if sim is None:
        sim = Simulation(loop.params, loop.config)
        if terrain is not None:
            sim.set_terrain(terrain)
    else:
        sim.set_terrain(terrain if terrain is not None else Terrain())
    return Run(sim, loop.controller(), start, MAX_STEPS, _Trial(loop, start, on_step), controller_stops=False)


def _trial(run: Run) -> Trial:
    t = run.monitor.trial
    t.steps = run.steps if t.verdict_step is None else min(run.steps + run.monitor.predicted, MAX_STEPS)
    if run.outcome == "failed":
        t.outcome, t.reason = "fell", run.last.reason
    else:
        t.outcome = run.outcome if run.outcome in OUTCOMES else "timeout"
    return t


def run_trials(
    loop: SteadyLoop,
    starts: list[ApexState],
    terrains: list[Terrain | None] | None = None,
    on_step: Callable | None = None,
    sims: list[Simulation] | None = None,
) -> list[Trial]:
    """Run the loop from each start until it returns, falls or times out; the simulations step together
    (`drive_many`: numba threads), each deciding at its own apexes. `sims`: simulations to reuse
    (`tslip_mj.analysis.loop.simulations`)."""
    terrains = terrains if terrains is not None else [None] * len(starts)
    pool = simulations(loop.params, loop.config, len(starts), sims) if sims is not None else [None] * len(starts)
    runs = [trial_run(loop, s, t, on_step, sim) for s, t, sim in zip(starts, terrains, pool, strict=True)]
    return [_trial(r) for r in drive_many(runs)]


# --- the basin ------------------------------------------------------------------------------------------------
@dataclass
class BasinResult:
    ranges: BasinRanges
    speed: float
    trials: list[Trial]

    @property
    def n(self) -> int:
        return len(self.trials)

    @property
    def fraction(self) -> float:
        """Share of the trials that returned to the orbit."""
        return sum(t.outcome == "returned" for t in self.trials) / self.n if self.trials else math.nan

    @property
    def steps_median(self) -> float | None:
        steps = [t.steps for t in self.trials if t.outcome == "returned"]
        return float(np.median(steps)) if steps else None

    def summary(self) -> dict:
        counts = {o: sum(t.outcome == o for t in self.trials) for o in OUTCOMES}
        return {
            "fraction": self.fraction,
            "n": self.n,
            "steps_median": self.steps_median,
            "outcomes": counts,
            "early_verdicts": sum(t.verdict_step is not None for t in self.trials),
            "ranges": self.ranges.as_dict(self.speed),
        }


def sobol_starts(loop: SteadyLoop, n: int, seed: int, ranges: BasinRanges, dims: tuple[int, ...] = (0, 1, 2, 3)):
    """n kicked apex states: scrambled Sobol points (seeded) in the box around the orbit's apex, in the
    coordinates `dims` of (y, x_dot, theta, theta_dot); the others stay at the orbit's."""
    from scipy.stats import qmc

    sampler = qmc.Sobol(d=len(dims), scramble=True, seed=seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # balance properties need a power of 2: any n is fine here
        u = sampler.random(n)
    a = loop.apex
    centre = np.array([a.y, a.x_dot, a.theta, a.theta_dot])
    half = ranges.half_widths(loop.design.speed)
    out = []
    for row in u:
        s = centre.copy()
        s[list(dims)] += (2.0 * row - 1.0) * half[list(dims)]
        out.append(ApexState(float(s[0]), float(s[1]), float(s[2]), float(s[3])))
    return out


def basin(
    loop: SteadyLoop,
    n: int = 64,
    seed: int = 0,
    ranges: BasinRanges | None = None,
    dims: tuple[int, ...] = (0, 1, 2, 3),
    on_step: Callable | None = None,
    sims: list[Simulation] | None = None,
) -> BasinResult:
    """The basin test (module docstring): n Sobol-sampled kicked apexes, each run until it returns, falls or
    times out. `dims` picks the kicked coordinates (e.g. (2, 3): a pitch x pitch-rate slice); `sims`:
    simulations to reuse (`tslip_mj.analysis.loop.simulations`)."""
    check_int("trials", n, 1, 100_000)
    ranges = ranges or BasinRanges()
    starts = sobol_starts(loop, n, seed, ranges, dims)
    return BasinResult(ranges, loop.design.speed, run_trials(loop, starts, on_step=on_step, sims=sims))


# --- ground steps ---------------------------------------------------------------------------------------------
def step_terrain(loop: SteadyLoop, dh: float) -> Terrain:
    """The ground step of height dh (> 0 up, < 0 down) at the foot's horizontal position at the orbit's apex."""
    sim = Simulation(loop.params, loop.config)
    sim.reset(loop.apex, loop.theta_td)
    foot_x, _ = sim.tmodel.foot_position(sim.data)
    return Terrain.step(foot_x, dh)


@dataclass
class StepLimit:
    """The largest ground step (m) after which the loop returned, and the evidence of the search."""

    direction: str  # "down" or "up"
    largest_m: float  # largest Δh that returned (0.0 if even STEP_RESOLUTION failed)
    bound_m: float | None  # smallest Δh that did not return (None: even the search's maximum returned)
    tried: list[tuple[float, str, int]]  # (Δh, outcome, steps) of every run, in order
    failure: str = ""  # why the run at bound_m did not return

    def as_dict(self) -> dict:
        return {
            "direction": self.direction,
            "largest_m": self.largest_m,
            "bound_m": self.bound_m,
            "failure": self.failure,
            "tried": [{"dh_m": h, "outcome": o, "steps": s} for h, o, s in self.tried],
        }


def step_limit(
    loop: SteadyLoop,
    direction: str,
    resolution: float = STEP_RESOLUTION,
    maximum: float | None = None,
    scan: float = STEP_SCAN,
    sims: list[Simulation] | None = None,
) -> StepLimit:
    """The largest step `direction` ("down"/"up") after which the loop returns to the orbit, every smaller one
    returning too: steps of `scan`, `2 scan`, ... until the first that does not return (or `maximum`), then
    bisection between the last that returned and it, to `resolution`."""
    if direction not in ("down", "up"):
        raise ValueError(f"direction = {direction!r} is not allowed: choose down or up")
    sign = -1.0 if direction == "down" else 1.0
    top = maximum if maximum is not None else (STEP_DOWN_MAX if direction == "down" else STEP_UP_MAX)
    check_range("resolution", resolution, 1e-6, 0.1, "m")
    check_range("scan", scan, resolution, 1.0, "m")
    tried: list[tuple[float, str, int]] = []
    reasons: dict[float, str] = {}

    def returns(h: float) -> bool:
        trial = run_trials(loop, [loop.apex], [step_terrain(loop, sign * h)], sims=sims)[0]
        tried.append((h, trial.outcome, trial.steps))
        reasons[h] = trial.reason
        return trial.outcome == "returned"

    lo, hi = 0.0, None
    k = 1
    while hi is None:
        h = round(min(k * scan, top), 9)
        if not returns(h):
            hi = h
        elif h >= top:
            return StepLimit(direction, h, None, tried)
        else:
            lo, k = h, k + 1
    while hi - lo > resolution:
        mid = round(round(0.5 * (lo + hi) / resolution) * resolution, 9)  # on the resolution's grid
        if not lo < mid < hi:
            mid = 0.5 * (lo + hi)
        if returns(mid):
            lo = mid
        else:
            hi = mid
    return StepLimit(direction, lo, hi, tried, reasons.get(hi, ""))


def steady_loop(procedure, config: SimConfig | None = None) -> SteadyLoop | None:
    """The SteadyLoop of a `run_paper_procedure` result (run with `config`) whose run converged, else None."""
    g = procedure.gait
    if not g.ok or procedure.params is None:
        return None
    vp = g.theta_vp if g.r_vp != 0.0 else 0.0
    return SteadyLoop(g.params, config or SimConfig(), procedure.params, g.apex, g.theta_td, vp)


def with_return_set(loop: SteadyLoop, sims: list[Simulation] | None = None) -> SteadyLoop:
    """The loop with its return set (`tslip_mj.analysis.return_set`): trials in it end with an early verdict.
    `sims`: simulations to reuse (`tslip_mj.analysis.loop.simulations`)."""
    found = find_return_set(loop, RETURN_TOL, RETURN_STEPS, MAX_STEPS, sims)
    return dataclasses.replace(loop, return_set=found)


def record_run(loop: SteadyLoop, start: ApexState, terrain: Terrain | None, max_steps: int = MAX_STEPS):
    """One trial run step by step with every step recorded (for the Rerun recording), to its end (no early
    verdict): (Trial, [StepResult])."""
    steps: list[StepResult] = []
    loop = dataclasses.replace(loop, return_set=None)
    run = trial_run(loop, start, terrain, on_step=lambda run, res: steps.append(res))
    run.max_steps = max_steps
    drive(run, record=True)
    if run.outcome == "failed":
        steps.append(run.last)
    return _trial(run), steps


# --- the whole test of one condition --------------------------------------------------------------------------
SLICE_DIMS = (2, 3)  # the basin slice: pitch x pitch rate, apex height and speed at the orbit's


def robustness(
    params: TSLIPParams,
    speed: float,
    r_vp: float,
    theta_des: float = DEFAULT_THETA_DES,
    config: SimConfig | None = None,
    trials: int = 64,
    seed: int = 0,
    slice_trials: int = 0,
    ranges: BasinRanges | None = None,
    procedure=None,
    on_stage: Callable[[str], None] | None = None,
    early: bool = True,
) -> tuple[dict, SteadyLoop | None, dict]:
    """Design and run the controller, then the basin (and its pitch x pitch-rate slice) and both step limits;
    with `early`, trials that enter the loop's return set end there (`with_return_set`), else every trial runs
    to its end. `procedure`: a `run_paper_procedure` result of this condition (run with `config`) to reuse.

    Returns (summary, loop, details): `summary` holds the plain values of the reports (`status`, `reason`,
    `speed`, `r_vp`, `controller_variant`, `controller_steps`, `basin` {fraction, n, steps_median, outcomes,
    early_verdicts, ranges}, `step_down_max_m`, `step_up_max_m`, `return_set` {level, rho, checks}, ...),
    `details` every trial and every tried step height.
    """
    import time

    from .procedure import run_paper_procedure

    config = config or SimConfig()
    check_int("trials", trials, 1, 100_000)
    check_int("slice_trials", slice_trials, 0, 100_000)
    ranges = ranges or BasinRanges()
    stage = on_stage or (lambda _name: None)
    t0 = time.perf_counter()
    seconds: dict[str, float] = {}
    if procedure is None:
        stage("design and run of the controller")
        procedure = run_paper_procedure(params, speed, r_vp, theta_des, config)
    seconds["controller"] = time.perf_counter() - t0
    g = procedure.gait
    summary: dict = {
        "status": g.status.value,
        "reason": g.reason,
        "speed": speed,
        "r_vp": r_vp,
        "controller_variant": g.controller_variant or None,
        "controller_steps": g.controller_steps,
        "floquet_abs_max": _finite(g.floquet_abs_max) if g.ok else None,
        "basin": None,
        "basin_slice": None,
        "step_down_max_m": None,
        "step_up_max_m": None,
        "seed": seed,
        "return_set": None,
    }
    details: dict = {"trials": [], "slice_trials": [], "step_down": None, "step_up": None}
    loop = steady_loop(procedure, config)
    if loop is None:
        summary["seconds"] = seconds
        return summary, None, details
    sims: list[Simulation] = []  # one simulation per concurrent trial, reused by every test below
    if early:
        t = time.perf_counter()
        stage("return set of the loop (linearisation, Lyapunov level checked on the nonlinear loop)")
        loop = with_return_set(loop, sims)
        summary["return_set"] = loop.return_set.summary()
        seconds["return_set"] = time.perf_counter() - t
    t = time.perf_counter()
    stage(f"basin: {trials} kicked apexes")
    b = basin(loop, trials, seed, ranges, sims=sims)
    summary["basin"] = b.summary()
    details["trials"] = [tr.as_dict() for tr in b.trials]
    details["trial_distances"] = [tr.distance for tr in b.trials]
    seconds["basin"] = time.perf_counter() - t
    if slice_trials:
        t = time.perf_counter()
        stage(f"basin slice (pitch x pitch rate): {slice_trials} kicked apexes")
        s = basin(loop, slice_trials, seed + 1, ranges, dims=SLICE_DIMS, sims=sims)
        summary["basin_slice"] = s.summary()
        details["slice_trials"] = [tr.as_dict() for tr in s.trials]
        seconds["basin_slice"] = time.perf_counter() - t
    for direction in ("down", "up"):
        t = time.perf_counter()
        stage(f"largest step {direction} (scan by {STEP_SCAN * 1e2:g} cm, bisection to {STEP_RESOLUTION * 1e3:g} mm)")
        lim = step_limit(loop, direction, sims=sims)
        summary[f"step_{direction}_max_m"] = lim.largest_m
        summary[f"step_{direction}_capped"] = lim.bound_m is None
        summary[f"step_{direction}_failure"] = lim.failure
        details[f"step_{direction}"] = lim.as_dict()
        seconds[f"step_{direction}"] = time.perf_counter() - t
    seconds["total"] = time.perf_counter() - t0
    summary["seconds"] = seconds
    return summary, loop, details


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None
