"""The one loop that runs a per-step controller (`controllers.protocol.StepController`) on a simulation.

`drive` runs one controller from its start, `drive_many` runs many together (their simulations step in numba's
threads, `tslip_mj.core.sim.run_steps`, each deciding at its own apexes). Every controller run of the package goes
through them: the designed procedure, the fixed-gain procedure, the robustness trials, the decay checks.

At each apex the controller sees the apex state with the height above the ground under the CoM (what a
leg-length sensor gives; on level ground the height itself) and a `StepReport` of the step; it returns the next
`StepCommand`. A run ends when the controller is done or gives up (`stalled`), when a step fails, when a
`monitor` says so (e.g. "back on the orbit"), or after `max_steps`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

from ..controllers.protocol import StepCommand, StepController, StepReport
from ..controllers.state import ApexState
from ..core.sim import SampleHook, Simulation, StepResult, run_steps
from ..core.status import Status
from .metrics import estimate_vp
from .section import Section

Monitor = Callable[["Run", ApexState, StepResult], str]
"""monitor(run, apex, step) after each completed step: '' to go on, or the outcome that ends the run."""
StepHook = Callable[[dict], None]
"""Called with each step's history entry as the run goes (progress displays)."""


@dataclass
class Run:
    """One controller on one simulation from a start apex, and what became of it."""

    sim: Simulation
    controller: StepController
    start: ApexState
    max_steps: int = 1_000_000
    monitor: Monitor | None = None
    decide_at_start: bool = True  # False: the first step takes the controller's command as it stands
    controller_stops: bool = True  # the run ends when the controller is done or stalled
    section: Section | None = None  # where steps start and end (None: the monopod's running apex)
    keep_history: bool = False
    # --- what became of it ---
    steps: int = 0
    outcome: str = ""  # "done", "stalled", "failed", "max_steps", or the monitor's word; "" while running
    status: Status = Status.OK
    reason: str = ""
    apex: ApexState | None = None  # the last apex (height above the ground)
    command: StepCommand | None = None  # the controller's command at that apex
    last: StepResult | None = None
    history: list[dict] = field(default_factory=list)

    @property
    def finished(self) -> bool:
        return bool(self.outcome)


def vp_angle_from_step(step: StepResult, params, r_vp: float) -> float | None:
    """The VP angle at which the recorded stance's GRF lines met, for the radius r_vp (trunk frame above the CoM,
    using the step's mean pitch; world frame below); `params` the morphology the step ran with."""
    if r_vp == 0.0 or step.series is None:
        return None
    x, y = estimate_vp(step.series, params, "com")
    if not (math.isfinite(x) and math.isfinite(y)):
        return None
    phi = math.atan2(-x / r_vp, y / r_vp)  # V - C = r_vp * (-sin phi, cos phi)
    return phi - step.mean_theta if r_vp > 0 else phi


def begin(run: Run) -> None:
    """The decision at the start apex and the simulation put there."""
    ctrl = run.controller
    cmd = ctrl.on_apex(run.start, None) if run.decide_at_start else ctrl.command()
    (run.section or Section()).start(run.sim, run.start, cmd.theta_td)
    run.apex, run.command = run.start, cmd
    _check_stop(run)


def _check_stop(run: Run) -> None:
    ctrl = run.controller
    if run.controller_stops and ctrl.done:
        run.outcome = "done"
    elif run.controller_stops and ctrl.stalled:
        run.outcome, run.status, run.reason = "stalled", Status.NOT_CONVERGED, ctrl.stalled
    elif run.steps >= run.max_steps:
        run.outcome = "max_steps"


def finish_step(run: Run, res: StepResult, on_step: StepHook | None = None) -> None:
    """Book a step: the controller's decision at its end apex, the history, the stop rules."""
    run.steps += 1
    run.last = res
    n = run.steps
    if not res.ok:
        phase = run.controller.describe().get("phase", "")
        run.outcome, run.status = "failed", res.status
        run.reason = f"step {n} ({phase}): {res.reason}" if phase else f"step {n}: {res.reason}"
        return
    end = res.end
    apex = end._replace(y=end.y - run.sim.terrain.height(end.x))
    vp_angle = None
    if run.command.estimate_vp:
        vp_angle = vp_angle_from_step(res, run.sim.params, run.command.law.vp.r_vp)
    cmd = run.controller.on_apex(apex, StepReport(res.mean_theta, res.pid_integral, vp_angle))
    run.apex, run.command = apex, cmd
    if run.keep_history or on_step is not None:
        entry = history_entry(n, apex, res, run.controller.describe())
        if run.keep_history:
            run.history.append(entry)
        if on_step is not None:
            on_step(entry)
    if run.monitor is not None:
        word = run.monitor(run, apex, res)
        if word:
            run.outcome = word
            return
    _check_stop(run)


def history_entry(n: int, apex: ApexState, res: StepResult, desc: dict) -> dict:
    """One step of a run for histories and progress: the step, the controller's phase, the apex, its angles."""
    d = dict(desc)
    entry: dict = {"step": n, "phase": d.pop("phase", "")}
    if "stage" in d:
        entry["stage"] = d.pop("stage")
    entry |= {
        "y": apex.y,
        "x_dot": apex.x_dot,
        "theta_deg": math.degrees(apex.theta),
        "theta_dot_deg_s": math.degrees(apex.theta_dot),
        "theta_td_deg": d.pop("theta_td_deg", math.nan),
        "theta_vp_deg": d.pop("theta_vp_deg", math.nan),
        "mean_theta_deg": math.degrees(res.mean_theta),
    }
    return entry | d


def drive(
    run: Run,
    on_sample: SampleHook | None = None,
    on_step: StepHook | None = None,
    record: bool = False,
) -> Run:
    """Run one controller from its start until the run ends (module docstring). `record` keeps every step's series
    (`run.last.series` holds the last); `on_sample` is handed every sample of every step (a side channel)."""
    begin(run)
    sim = run.sim
    while not run.finished:
        cmd = run.command
        rec = record or on_sample is not None or cmd.estimate_vp
        res = sim.run_step(cmd.theta_td, cmd.law, record=rec, pid_integral=cmd.pid_integral, on_sample=on_sample)
        finish_step(run, res, on_step)
    return run


def simulations(params, config, n: int, pool: list[Simulation] | None = None) -> list[Simulation]:
    """n simulations of one model: the first n of `pool`, which is extended with new ones as needed (a run puts
    its simulation at its start, so one simulation serves run after run), or n new ones."""
    if pool is None:
        return [Simulation(params, config) for _ in range(n)]
    pool.extend(Simulation(params, config) for _ in range(n - len(pool)))
    return pool[:n]


def drive_many(runs: list[Run], on_step: Callable[[Run, StepResult], None] | None = None) -> list[Run]:
    """Run many controllers together, their simulations stepping in numba's threads (`run_steps`: the same bits
    as one after the other). Nothing is recorded; a controller that asks for a VP estimate gets none."""
    for run in runs:
        begin(run)
    while True:
        active = [r for r in runs if not r.finished]
        if not active:
            return runs
        results = run_steps(
            [r.sim for r in active],
            [r.command.theta_td for r in active],
            [r.command.law for r in active],
            [r.command.pid_integral for r in active],
        )
        for r, res in zip(active, results, strict=True):
            finish_step(r, res)
            if on_step is not None:
                on_step(r, res)
