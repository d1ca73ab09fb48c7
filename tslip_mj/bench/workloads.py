"""Whole jobs: the default study end to end (sweep, figures, report, a rerun with nothing to do, the first run
with a cold compiled-code cache), a study four times its size, and the Rerun side channel."""

from __future__ import annotations

import io
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ..analysis.damping import default_damping
from ..analysis.orbit import solve_orbit
from ..core.params import TSLIPParams
from ..study.runner import run_study
from ..study.spec import StudySpec
from .physics import R_VP, SPEED, THETA_DES
from .timing import Line, interleaved_best


def rerun_line() -> Line:
    """Seconds to log a steady gait to an .rrd, against the seconds to find it (the file is thrown away, so
    nothing names it)."""
    from ..outputs.rerun import RerunLogger, SinkOptions

    t0 = time.perf_counter()
    gait = solve_orbit(TSLIPParams(c=default_damping(SPEED)), SPEED, R_VP, THETA_DES)
    solve = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        logger = RerunLogger(SinkOptions(rrd=Path(tmp) / "bench.rrd"), stream=io.StringIO())
        logger.log_gait(gait)
        logger.close()
        log = time.perf_counter() - t0
    return Line("Rerun: log the steady gait to an .rrd", log, "s", solve, "solve_orbit")


def gain_grid_line(rounds: int = 5) -> Line:
    """The Floquet gain grid a study condition searches (900 closed loops at a VP off the CoM): all at once as one
    stack (`floquet.stabilising_gains`) against one candidate at a time (`stabilising_gains_reference`)."""
    from ..analysis.floquet import stabilising_gains, stabilising_gains_reference
    from ..controllers.supervisor import PaperControllerParams

    gait = solve_orbit(TSLIPParams(c=default_damping(SPEED)), SPEED, R_VP, THETA_DES)
    ctrl = PaperControllerParams(speed=SPEED, r_vp=R_VP, theta_des=THETA_DES)

    def timed(search):
        def one() -> float:
            t0 = time.perf_counter()
            search(gait.jacobian, ctrl)
            return time.perf_counter() - t0

        return one

    best = interleaved_best({"stack": timed(stabilising_gains), "loop": timed(stabilising_gains_reference)}, rounds)
    return Line("Floquet gain grid of one condition, as one stack", best["stack"] * 1e3, "ms", best["loop"] * 1e3,
                "one candidate at a time")  # fmt: skip


def study_lines(large: bool = False, cold: bool = False, workers: int | None = None) -> list[Line]:
    """`tslip study` on the default grid in a fresh folder, its parts side by side (the sweep, the figures drawn
    in the same workers, the report), a rerun of the finished study; with `cold` the whole command in a fresh
    process whose compiled-code cache is empty; with `large` the sweep of a 196-condition grid."""
    from ..cli.study import study_command

    n = workers or os.cpu_count() or 1
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        run = study_command(StudySpec(), Path(tmp) / "default", workers=n, progress=False)
        whole = time.perf_counter() - t0
        sweep = run.timings["sweep"]
        out.append(Line(f"tslip study, default grid: the whole command ({n} workers)", whole, "s"))
        out.append(Line("  its start (workers started, modules imported)", run.timings["start"], "s", whole, "whole"))
        out.append(Line("  its sweep (49 conditions + damping tuning)", sweep, "s", whole, "the whole command"))
        out.append(
            Line("  its figures (drawn side by side in the workers)", run.timings["figures"], "s", sweep, "sweep")
        )
        out.append(Line("  its claims report", run.timings["report"], "s", sweep, "sweep"))
        t0 = time.perf_counter()
        run_study(StudySpec(), Path(tmp) / "default", workers=n, progress=False)
        again = time.perf_counter() - t0
        out.append(Line("  the sweep again on the finished folder (nothing to do)", again, "s", sweep, "sweep"))
        if cold:
            out.append(_cold_line(Path(tmp), whole))
        if large:
            speeds = tuple(3.5 + 0.5 * i for i in range(14))  # 3.5 .. 10 m/s
            radii = tuple(round(-0.65 + 0.1 * i, 2) for i in range(14))  # -0.65 .. 0.65 m
            t0 = time.perf_counter()
            run_study(
                StudySpec(speeds=speeds, r_vp=radii), Path(tmp) / "large", workers=n, progress=False, extras=False
            )
            wall = time.perf_counter() - t0
            out.append(Line("tslip study sweep, 196 conditions (14 speeds x 14 radii)", wall, "s", sweep, "default"))
    return out


def _cold_line(tmp: Path, warm: float) -> Line:
    """`tslip study` in a new process with an empty compiled-code cache (a new HOME; matplotlib keeps its font
    cache, which is not this package's)."""
    import matplotlib

    env = dict(os.environ, HOME=str(tmp / "home"), MPLCONFIGDIR=matplotlib.get_cachedir())
    cmd = [sys.executable, "-m", "tslip_mj.cli", "study", "--out", str(tmp / "cold")]
    t0 = time.perf_counter()
    subprocess.run(cmd, env=env, check=True, capture_output=True)
    return Line("tslip study, first run with a cold compiled-code cache", time.perf_counter() - t0, "s", warm, "warm")
