"""Robustness tests in a Rerun recording (`tslip robust --rrd`): every trial, and the ground-step runs with the
terrain drawn.

| entity path | content |
|---|---|
| `basin/trials/NNN/distance` | scaled distance to the orbit after each step of trial NNN (timeline `trial_step`) |
| `basin/starts` | the kicked apexes (pitch, pitch rate in deg, deg/s), coloured by outcome (timeline `trial`) |
| `basin/outcome` | one text line per trial: its kick, outcome and steps (timeline `trial`) |
| `step_down/…`, `step_up/…` | the run after the largest step that returned, every step recorded, with the terrain at
  `world/ground` (the usual world, hip-frame and series entities under the prefix) |
"""

from __future__ import annotations

import numpy as np
import rerun as rr

from ...core.terrain import Terrain
from ...study.storage import SavedStep
from .logger import RerunLogger

OUTCOME_COLOURS = {"returned": (27, 120, 55), "fell": (178, 24, 43), "timeout": (150, 150, 150)}
STEP_PREFIXES = ("step_down/", "step_up/")
MAX_LOGGED_STEPS = 60  # steps of each ground-step run in the recording (the transient; the rest is the orbit)


def log_trials(logger: RerunLogger, trials: list[dict], distances: list[list[float]]) -> None:
    """Each basin trial: its start, outcome and its distance to the orbit step by step."""
    rec = logger.rec
    for i, (t, dist) in enumerate(zip(trials, distances, strict=True)):
        rec.set_time("trial", sequence=i)
        colour = OUTCOME_COLOURS[t["outcome"]]
        rec.log(
            "basin/starts",
            rr.Points2D([[t["theta_deg"], t["theta_dot_deg_s"]]], colors=[colour], radii=0.4, labels=[f"{i}"]),
        )
        text = (
            f"trial {i}: y {t['y_m']:.4f} m, x_dot {t['x_dot_m_s']:.3f} m/s, theta {t['theta_deg']:.2f} deg, "
            f"theta_dot {t['theta_dot_deg_s']:.1f} deg/s -> {t['outcome']} after {t['steps']} steps"
            + (f" ({t['reason']})" if t["reason"] else "")
        )
        rec.log("basin/outcome", rr.TextLog(text, level="INFO" if t["outcome"] == "returned" else "WARN"))
        if dist:
            rec.send_columns(
                f"basin/trials/{i:03d}/distance",
                indexes=[rr.TimeColumn("trial_step", sequence=np.arange(1, len(dist) + 1))],
                columns=rr.Scalars.columns(scalars=np.asarray(dist, dtype=np.float64)),
            )
    rec.reset_time()


def log_start_trials(logger: RerunLogger, trials: list[dict]) -> None:
    """Each start of a start basin (`analysis.start_basin`), like the basin's trials: its start in the pitch x
    pitch-rate plane coloured by its outcome, and a text line, at `start_basin/...` on the `trial` timeline."""
    rec = logger.rec
    for i, t in enumerate(trials):
        rec.set_time("trial", sequence=i)
        outcome = "returned" if t["reached"] else ("fell" if t["status"] == "fell" else "timeout")
        a = t["start"]
        rec.log(
            "start_basin/starts",
            rr.Points2D([[a["theta_deg"], a["theta_dot_deg_s"]]], colors=[OUTCOME_COLOURS[outcome]], radii=0.4,
                        labels=[f"{i}"]),
        )  # fmt: skip
        text = (
            f"start {i}: y {a['y_m']:.4f} m, x_dot {a['x_dot_m_s']:.3f} m/s, theta {a['theta_deg']:.2f} deg, "
            f"theta_dot {a['theta_dot_deg_s']:.1f} deg/s -> {'reached' if t['reached'] else t['status']} after "
            f"{t['steps']} steps (attempt {t['attempt']}, {t['variant']})" + (f": {t['reason']}" if t["reason"] else "")
        )
        rec.log("start_basin/outcome", rr.TextLog(text, level="INFO" if t["reached"] else "WARN"))
    rec.reset_time()


def log_terrain(logger: RerunLogger, prefix: str, terrain: Terrain, x_range: tuple[float, float]) -> None:
    """The ground profile (level steps) at `{prefix}world/ground`, replacing the flat line of the static scene."""
    lo, hi = x_range
    pts = [[lo, 0.0, 0.0]]
    h = 0.0
    for e, nh in zip(terrain.edges, terrain.heights, strict=True):
        pts += [[e, h, 0.0], [e, nh, 0.0]]
        h = nh
    pts.append([hi, h, 0.0])
    logger.rec.log(f"{prefix}world/ground", rr.LineStrips3D([pts], colors=[(160, 160, 160)], radii=0.008), static=True)


def log_step_run(logger: RerunLogger, prefix: str, params, steps: list, terrain: Terrain) -> None:
    """A recorded ground-step run: its first MAX_LOGGED_STEPS steps and the terrain."""
    logged = [s for s in steps[:MAX_LOGGED_STEPS] if s.series is not None]
    for k, res in enumerate(logged):
        logger.log_step(SavedStep.from_result(res), params, k, prefix=prefix)
    if logged:
        x0 = float(logged[0].series["x"][0]) - 5.0
        x1 = float(logged[-1].series["x"][-1]) + 5.0
        log_terrain(logger, prefix, terrain, (x0, x1))
