"""Whole jobs: the default study, a study four times its size, and the Rerun side channel."""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

from ..analysis.damping import default_damping
from ..analysis.orbit import solve_orbit
from ..core.params import TSLIPParams
from ..study.runner import run_study
from ..study.spec import StudySpec
from .physics import R_VP, SPEED, THETA_DES
from .timing import Line


def rerun_line() -> Line:
    """Seconds to log a steady gait to an .rrd, against the seconds to find it."""
    from ..outputs.rerun import RerunLogger, SinkOptions

    t0 = time.perf_counter()
    gait = solve_orbit(TSLIPParams(c=default_damping(SPEED)), SPEED, R_VP, THETA_DES)
    solve = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        logger = RerunLogger(SinkOptions(rrd=Path(tmp) / "bench.rrd"))
        logger.log_gait(gait)
        logger.close()
        log = time.perf_counter() - t0
    return Line("Rerun: log the steady gait to an .rrd", log, "s", solve, "solve_orbit")


def study_lines(large: bool = False, workers: int | None = None) -> list[Line]:
    """Wall time of the default study (and of a 196-condition grid) in fresh folders."""
    n = workers or os.cpu_count() or 1
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        run_study(StudySpec(), Path(tmp) / "default", workers=n, progress=False, extras=False)
        base = time.perf_counter() - t0
        out.append(Line(f"tslip study, default grid (49 conditions, {n} workers)", base, "s"))
        if large:
            speeds = tuple(3.5 + 0.5 * i for i in range(14))  # 3.5 .. 10 m/s
            radii = tuple(round(-0.65 + 0.1 * i, 2) for i in range(14))  # -0.65 .. 0.65 m
            t0 = time.perf_counter()
            run_study(
                StudySpec(speeds=speeds, r_vp=radii), Path(tmp) / "large", workers=n, progress=False, extras=False
            )
            wall = time.perf_counter() - t0
            out.append(Line("tslip study, 196 conditions (14 speeds x 14 radii)", wall, "s", base, "default grid"))
    return out
