"""`tslip bench`: what the controlled model costs, measured side by side in one run, printed as ratios.

Lines (all on the machine at hand; the core count is printed with them):

1. µs per physics step (`mj_step`) of the fully controlled model, native callbacks vs the Python callbacks vs
   a bare `mj_step` (no callbacks) of the same model from the same recorded state sequence of one gait step.
   Measured twice: from a Python loop (`mj_setState` + `mj_step`, the `mj_setState`-only loop subtracted) and
   inside C (`mujoco.batch`, one thread, each recorded state one simulation, one step each).
2. µs per physics step of `Simulation.advance` (the hybrid machine: event functions, leg placement, event
   location) against the bare `mj_step` of line 1, and native vs Python law: this adds the Python that runs
   outside `mj_step`.
3. Wall time of one apex-to-apex step, MuJoCo (native, Python) vs the exact scipy reference.
4. Wall time to a steady gait at 5 m/s, r_VP = -0.2 m (`solve_orbit`), native vs Python law.
5. `mujoco.batch` with the native law: per-simulation-step cost on 1 and on all cores vs the serial loop.
6. Rerun: logging the steady gait to an .rrd file against the solve that found it (`tslip run --rrd`).
7. With `--study`: wall time of the default `tslip study` (49 conditions plus the damping tuning, local pool on
   all cores) in a fresh folder; with `--study-large` also a 196-condition grid, as a ratio to the default.

Benchmarks, not tests: nothing here asserts a time.
"""

from __future__ import annotations

import gc
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from ..controllers.virtual_point import VirtualPoint
from ..core import callbacks, native
from ..core.layout import S_STANCE
from ..core.params import SimConfig, TSLIPParams

SPEED = 5.0  # m/s, the benchmark condition
R_VP = -0.2  # m
THETA_DES = math.radians(-10.0)  # rad, 10 deg forward lean
C_FALLBACK = 900.0  # N s/m^2, bilinear damping when the tuned table is missing


@dataclass
class Line:
    label: str
    value: float
    unit: str
    ref: float | None = None  # value of the comparison (same unit), for the ratio
    ref_label: str = ""

    def format(self) -> str:
        text = f"{self.label:<52}{self.value:>11.3f} {self.unit:<6}"
        if self.ref is not None and self.ref > 0:
            text += f"  = {self.value / self.ref:6.2f} x {self.ref_label} ({self.ref:.3f} {self.unit})"
        return text


def _best(fn: Callable[[], float], repeat: int) -> float:
    """Smallest of `repeat` runs of fn (which returns its own elapsed seconds): the least disturbed."""
    return min(fn() for _ in range(repeat))


def _cores() -> str:
    n = os.cpu_count() or 1
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        usable = n
    return f"{n} cores ({usable} usable)"


def damping_for(speed: float) -> tuple[float, str]:
    """The shipped damping at this speed if the tuned table exists, else the fixed fallback."""
    try:
        from ..analysis.damping import default_damping

        return float(default_damping(speed)), "data/damping_default.csv"
    except (ImportError, OSError, KeyError, ValueError):
        return C_FALLBACK, "fallback (no damping table)"


def _install(path: str) -> None:
    """Install one route for a measurement: 'native', 'python' or 'none' (bare mj_step)."""
    if path == "native":
        cb = native.compiled()
        mujoco.set_mjcb_control(cb.control_ctypes)
        mujoco.set_mjcb_passive(cb.passive_ctypes)
    elif path == "python":
        control, passive = callbacks.python_dispatchers()
        mujoco.set_mjcb_control(control)
        mujoco.set_mjcb_passive(passive)
    else:
        mujoco.set_mjcb_control(None)
        mujoco.set_mjcb_passive(None)


def record_states(sim, apex, theta_td: float, vp: VirtualPoint) -> np.ndarray:
    """mjSTATE_INTEGRATION rows at the start of every physics step of one apex-to-apex step (userdata too)."""
    sim.reset(apex, theta_td)
    sim.set_touchdown_angle(theta_td)
    sim.set_hip_law(vp)
    callbacks.ensure_installed()
    sig = mujoco.mjtState.mjSTATE_INTEGRATION
    rows = []
    for _ in range(100_000):
        row = np.empty(mujoco.mj_stateSize(sim.model, sig))
        mujoco.mj_getState(sim.model, sim.data, row, sig)
        rows.append(row)
        _, event = sim.advance()
        if event in ("apex", "no_apex"):
            break
    return np.array(rows)


def replay_python_loop(sim, states: np.ndarray, paths: tuple[str, ...], repeat: int) -> dict[str, float]:
    """µs per mj_step from each recorded state, per route; Python loop, the mj_setState-only loop subtracted.

    The routes are measured in interleaved rounds (the machine is shared and drifts); the best round counts.
    """
    m, d, law = sim.model, sim.data, sim.law
    sig = mujoco.mjtState.mjSTATE_INTEGRATION
    stance = []
    for row in states:  # the phase of each state, from the settings the native law keeps in userdata
        mujoco.mj_setState(m, d, row, sig)
        stance.append(bool(d.userdata[S_STANCE]))
    m.opt.timestep = sim.config.timestep

    def loop(step: bool) -> float:
        t = time.perf_counter()
        for row, flag in zip(states, stance, strict=True):
            mujoco.mj_setState(m, d, row, sig)
            if law.stance is not flag:  # the Python law reads its own flag (the native one reads userdata)
                law.stance = flag
            if step:
                mujoco.mj_step(m, d)
        return time.perf_counter() - t

    best = dict.fromkeys((*paths, "setState only"), math.inf)
    try:
        for i in range(repeat):
            for path in paths if i % 2 == 0 else paths[::-1]:  # alternate the order: no position bias
                _install(path)
                best[path] = min(best[path], loop(True))
            best["setState only"] = min(best["setState only"], loop(False))
    finally:
        callbacks.ensure_installed()
    base = best.pop("setState only")
    return {path: (t - base) / len(states) * 1e6 for path, t in best.items()}


def replay_batch(
    model: mujoco.MjModel, states: np.ndarray, runs: tuple[tuple[str, int], ...], repeat: int
) -> dict[tuple[str, int], float]:
    """µs per simulation-step: every recorded state one simulation of a mujoco.batch, each stepped once.

    runs: (route, threads) pairs, measured in interleaved rounds; the best round counts.
    """
    from mujoco.batch import Batch

    batches = {run: Batch(model, nsim=len(states), nthread=run[1]) for run in runs}
    best = dict.fromkeys(runs, math.inf)
    try:
        order = list(batches.items())
        for i in range(3 * repeat + 1):  # a round is short (one step of every state): take more of them
            for run, batch in order if i % 2 == 0 else order[::-1]:  # alternate the order: no position bias
                _install(run[0])
                batch.state[:] = states
                t = time.perf_counter()
                batch.step()
                if i > 0:  # round 0 warms up thread pools and the rows
                    best[run] = min(best[run], time.perf_counter() - t)
    finally:
        callbacks.ensure_installed()
    return {run: t / len(states) * 1e6 for run, t in best.items()}


def apex_step_walls(
    sim_native, make_python, apex, theta_td: float, vp: VirtualPoint, repeat: int
) -> tuple[dict, dict, int]:
    """Best wall time (s) of one run_step, native and Python law, in alternating rounds; their end apexes.

    The Python-law simulation exists only during its own rounds: while it exists every law runs in Python.
    """
    best = {"native": math.inf, "python": math.inf}
    ends, nsteps = {}, 0
    for _ in range(repeat):
        for name in best:
            sim = sim_native if name == "native" else make_python()
            if name == "native":
                callbacks.ensure_installed()
            sim.reset(apex, theta_td)
            t = time.perf_counter()
            res = sim.run_step(theta_td, vp)
            best[name] = min(best[name], time.perf_counter() - t)
            if not res.ok:
                raise RuntimeError(f"benchmark step failed: {res.reason}")
            ends[name], nsteps = res.end, int(round(res.t_end / sim.config.timestep))
            del sim
            gc.collect()
    callbacks.ensure_installed()
    return best, ends, nsteps


def run_bench(
    quick: bool = False,
    repeat: int = 7,
    batch_threads: int | None = None,
    echo=print,
    study: bool = False,
    study_large: bool = False,
) -> list[Line]:
    """Run every measurement and print (through `echo`) one line each; return the lines."""
    import warnings

    from ..analysis.gait import initial_guess
    from ..analysis.orbit import solve_orbit
    from ..core.sim import Simulation

    c, c_source = damping_for(SPEED)
    params = TSLIPParams(c=c)
    vp = VirtualPoint(R_VP, 0.0)
    apex, theta_td = initial_guess(SPEED, THETA_DES)
    nthreads = batch_threads or (os.cpu_count() or 1)
    echo(
        f"tslip bench: {_cores()}, mujoco {mujoco.__version__}, dt {SimConfig().timestep:g} s "
        f"{SimConfig().integrator}; condition {SPEED:g} m/s, r_vp {R_VP:+g} m, c = {c:g} ({c_source})"
    )
    lines: list[Line] = []

    def out(line: Line) -> None:
        lines.append(line)
        echo(line.format())

    t = time.perf_counter()
    reason = native.unavailable_reason()
    out(Line("native law: numba compile (once per process)", time.perf_counter() - t, "s"))
    if reason is not None:
        echo(f"native law unavailable: {reason}; native lines are skipped")

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", callbacks.NativeFallbackWarning)
        sim_n = Simulation(params, SimConfig(native=reason is None))
        states = record_states(sim_n, apex, theta_td, vp)
        echo(f"state sequence: one apex-to-apex step, {len(states)} physics steps")

        # 1. mj_step cost: controlled vs bare, same states
        paths = ("none", "python") + (("native",) if reason is None else ())
        loop = replay_python_loop(sim_n, states, paths, repeat)
        bare, py_cb, nat = loop["none"], loop["python"], loop.get("native", math.nan)
        if reason is None:
            out(Line("mj_step, native law (Python loop)", nat, "us", bare, "bare mj_step"))
        out(Line("mj_step, Python law (Python loop)", py_cb, "us", bare, "bare mj_step"))
        if reason is None:
            out(Line("mj_step, Python law vs native", py_cb, "us", nat, "native"))
            runs = (("none", 1), ("native", 1), ("native", nthreads))
            in_c = replay_batch(sim_n.model, states, runs, repeat)
            nat_c = in_c[("native", 1)]
            out(Line("mj_step in C (batch, 1 thread), native law", nat_c, "us", in_c[("none", 1)], "bare mj_step"))

        # 2. the hybrid machine per physics step (the native simulation also stands in if native is unavailable)
        walls, ends, nsteps = apex_step_walls(
            sim_n, lambda: Simulation(params, SimConfig(native=False)), apex, theta_td, vp, repeat
        )
        wall_n, wall_p = walls["native"], walls["python"]
        per_n, per_p = wall_n / nsteps * 1e6, wall_p / nsteps * 1e6
        out(Line("Simulation.advance per physics step, native law", per_n, "us", bare, "bare mj_step"))
        out(Line("Simulation.advance per physics step, Python law", per_p, "us", per_n, "native"))

        # 3. one apex-to-apex step vs the exact reference
        out(Line("apex-to-apex step, MuJoCo, native law", wall_n * 1e3, "ms"))
        out(Line("apex-to-apex step, MuJoCo, Python law", wall_p * 1e3, "ms", wall_n * 1e3, "native"))
        try:
            from ..analysis.reference import reference_step
        except ImportError:
            echo("apex-to-apex step, exact scipy reference: skipped (tslip_mj.reference not available)")
        else:

            def ref_once() -> float:
                t0 = time.perf_counter()
                reference_step(params, apex, theta_td, vp, tau_max=sim_n.config.tau_max)
                return time.perf_counter() - t0

            ref_wall = _best(ref_once, max(1, repeat // 2))
            out(Line("apex-to-apex step, exact scipy reference", ref_wall * 1e3, "ms", wall_n * 1e3, "MuJoCo native"))
            ref = reference_step(params, apex, theta_td, vp, tau_max=sim_n.config.tau_max)
            if ref.ok:
                e = ends["native"]
                echo(
                    f"  (MuJoCo vs reference at the end apex: |dy| {abs(e.y - ref.end.y):.1e} m, "
                    f"|dx_dot| {abs(e.x_dot - ref.end.x_dot):.1e} m/s, "
                    f"|dtheta| {math.degrees(abs(e.theta - ref.end.theta)):.1e} deg)"
                )

        # 4. steady gait
        def orbit(use_native: bool) -> tuple[float, str, int]:
            t0 = time.perf_counter()
            g = solve_orbit(params, SPEED, R_VP, THETA_DES, config=SimConfig(native=use_native))
            return time.perf_counter() - t0, g.status, g.n_steps

        if reason is None:
            orbit_n, status, n = orbit(True)
            out(Line(f"steady gait, solve_orbit {status} ({n} map evals), native", orbit_n, "s"))
        if not quick or reason is not None:
            orbit_p, status, n = orbit(False)
            out(
                Line(
                    f"steady gait, solve_orbit {status} ({n} map evals), Python",
                    orbit_p,
                    "s",
                    orbit_n if reason is None else None,
                    "native",
                )
            )
        callbacks.ensure_installed()

        # 5. many conditions at once
        if reason is None:
            out(Line("mujoco.batch, native law, 1 thread, per sim-step", nat_c, "us", nat, "serial mj_step loop"))
            par = in_c[("native", nthreads)]
            out(Line(f"mujoco.batch, native law, {nthreads} threads, per sim-step", par, "us", per_n, "serial advance"))

        # 6. Rerun side channel
        out(rerun_line(params))

    # 7. the study
    if study:
        for line in study_lines(large=study_large):
            out(line)
    return lines


def rerun_line(params: TSLIPParams) -> Line:
    """Seconds to log a steady gait to an .rrd, against the seconds to find it."""
    import tempfile
    from pathlib import Path

    from ..analysis.orbit import solve_orbit
    from ..outputs.rerun import RerunLogger, SinkOptions

    t0 = time.perf_counter()
    gait = solve_orbit(params, SPEED, R_VP, THETA_DES)
    solve = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        logger = RerunLogger(SinkOptions(rrd=Path(tmp) / "bench.rrd"))
        logger.log_gait(gait)
        logger.close()
        log = time.perf_counter() - t0
    return Line("Rerun: log the steady gait to an .rrd", log, "s", solve, "solve_orbit")


def study_lines(large: bool = False) -> list[Line]:
    """Wall time of the default study (and of a 196-condition grid) in fresh folders."""
    import tempfile
    from pathlib import Path

    from ..study.runner import run_study
    from ..study.spec import StudySpec

    out = []
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        run_study(StudySpec(), Path(tmp) / "default", progress=False, extras=False)
        base = time.perf_counter() - t0
        out.append(Line(f"tslip study, default grid (49 conditions, {os.cpu_count()} workers)", base, "s"))
        if large:
            speeds = tuple(3.5 + 0.5 * i for i in range(14))  # 3.5 .. 10 m/s
            radii = tuple(round(-0.65 + 0.1 * i, 2) for i in range(14))  # -0.65 .. 0.65 m
            t0 = time.perf_counter()
            run_study(StudySpec(speeds=speeds, r_vp=radii), Path(tmp) / "large", progress=False, extras=False)
            wall = time.perf_counter() - t0
            out.append(Line("tslip study, 196 conditions (14 speeds x 14 radii)", wall, "s", base, "default grid"))
    return out
