"""The biped's steps against the monopod's apex step, per simulated second, side by side in one run."""

from __future__ import annotations

import math
import time

from ..analysis.damping import default_damping
from ..analysis.gait import initial_guess
from ..analysis.orbit import solve_orbit
from ..analysis.section import Section
from ..controllers.hip_laws import VPLaw
from ..controllers.virtual_point import VirtualPoint
from ..core.params import TSLIPParams
from ..core.sim import Simulation
from .physics import R_VP, SPEED, THETA_DES
from .timing import Line, interleaved_best

WALK_SPEED = 1.0  # m/s
WALK_R_VP = 0.2  # m


def _step_timer(sim: Simulation, section: Section, gait):
    """A function that takes one section-to-section step of the gait and returns its CPU time (s, of this thread:
    other processes on a shared machine do not count); `.simulated` is the step's simulated time."""
    law = VPLaw(VirtualPoint(gait.r_vp, gait.theta_vp))

    def run() -> float:
        section.start(sim, gait.apex, gait.theta_td)
        t = time.thread_time()
        res = sim.run_step(gait.theta_td, law)
        wall = time.thread_time() - t
        if not res.ok:
            raise RuntimeError(f"benchmark step failed: {res.reason}")
        run.simulated = res.t_end
        return wall

    run.simulated = math.nan
    return run


def biped_lines(rounds: int = 7) -> list[Line]:
    """µs of CPU time per simulated second: a walking step and a biped running step of the biped against the
    monopod's apex step (each at its own periodic orbit)."""
    mono = solve_orbit(TSLIPParams(c=default_damping(SPEED)), SPEED, R_VP, THETA_DES)
    run_sec = Section("biped", "run")
    brun = solve_orbit(TSLIPParams(c=default_damping(SPEED)), SPEED, R_VP, THETA_DES, section=run_sec)
    walk_sec = Section("biped", "walk")
    apex, _ = initial_guess(WALK_SPEED, 0.0, walk_sec)
    walk = solve_orbit(
        TSLIPParams(c=0.0), WALK_SPEED, WALK_R_VP, 0.0, guess=(apex, math.radians(69.0), 0.0), section=walk_sec
    )
    for name, g in (("monopod", mono), ("biped running", brun), ("biped walking", walk)):
        if not g.ok:
            raise RuntimeError(f"benchmark orbit ({name}) not found: {g.reason}")
    timers = {
        "monopod": _step_timer(Simulation(mono.params), Section(), mono),
        "run": _step_timer(Simulation(brun.params, model="biped", gait="run"), run_sec, brun),
        "walk": _step_timer(Simulation(walk.params, model="biped", gait="walk"), walk_sec, walk),
    }
    for t in timers.values():
        t()  # compile outside the timing
    best = interleaved_best(timers, rounds)
    per = {k: best[k] / timers[k].simulated * 1e6 for k in timers}  # µs per simulated s
    ref = "monopod apex step"
    return [
        Line(f"monopod apex step ({SPEED:g} m/s, r_VP {R_VP:+g}), CPU per simulated s", per["monopod"], "us"),
        Line(f"biped walking step ({WALK_SPEED:g} m/s, r_VP {WALK_R_VP:+g}), CPU per simulated s", per["walk"], "us",
             per["monopod"], ref),
        Line(f"biped running step ({SPEED:g} m/s, r_VP {R_VP:+g}), CPU per simulated s", per["run"], "us",
             per["monopod"], ref),
    ]  # fmt: skip
