"""The cost of the physics: a bare mj_step, the controlled model, the hybrid machine, one apex step, an orbit.

All on one condition (5 m/s, r_VP = -0.2 m, its periodic orbit) and measured in interleaved rounds, best kept:

- bare `mj_step` of the model (no callbacks) against the same step with the native law, both from compiled code
  over the recorded state sequence of one apex-to-apex step (set state, step; the set-state-only loop subtracted);
- the hybrid machine: a whole apex-to-apex step in the native machine, per mj_step call and per nominal physics
  step (the step time over the timestep; event location adds sub-steps), against the bare mj_step;
- one apex-to-apex step: the machine with the native callbacks, with the Python callbacks (the route beside a
  foreign callback), the exact scipy reference from the same state;
- an orbit (`solve_orbit`): native callbacks against the Python callbacks;
- a batch of apex steps (`run_steps`, numba threads) against the same steps one after the other.
"""

from __future__ import annotations

import gc
import time
import warnings

import mujoco
import numpy as np

from ..analysis.damping import default_damping
from ..analysis.orbit import solve_orbit
from ..analysis.reference import reference_step
from ..controllers.hip_laws import VPLaw
from ..controllers.limits import DEFAULT_THETA_DES
from ..controllers.virtual_point import VirtualPoint
from ..core import callbacks, capi, native
from ..core.jit import jit
from ..core.params import SimConfig, TSLIPParams
from ..core.sim import Simulation, run_steps
from .timing import Line, interleaved_best

SPEED = 5.0  # m/s
R_VP = -0.2  # m
THETA_DES = DEFAULT_THETA_DES


@jit
def _replay(m, d, states, step):
    """Set each recorded state and (if step) take one mj_step from it."""
    for i in range(states.shape[0]):
        capi.set_state(m, d, states[i])
        if step:
            capi.mj_step(m, d)


def _record_states(sim: Simulation, gait, law: VPLaw) -> np.ndarray:
    """The mjSTATE_INTEGRATION rows at the start of every physics step of one apex step (one `advance` each)."""
    sim.reset(gait.apex, gait.theta_td)
    sim.set_law(law)
    sig = mujoco.mjtState.mjSTATE_INTEGRATION
    rows = []
    for _ in range(100_000):
        row = np.empty(mujoco.mj_stateSize(sim.model, sig))
        mujoco.mj_getState(sim.model, sim.data, row, sig)
        rows.append(row)
        _, event = sim.advance()
        if event == "apex":
            break
    return np.array(rows)


def count_physics_steps(sim: Simulation, gait, law: VPLaw) -> int:
    """mj_step calls of one apex-to-apex step (event location included), from the native control callback's
    counter: RK4 calls it four times per mj_step, and the unrecorded step runs no other forward pass."""
    sim.reset(gait.apex, gait.theta_td)
    before = native.native_calls(sim.data)[0]
    res = sim.run_step(gait.theta_td, law)
    if not res.ok:
        raise RuntimeError(f"benchmark step failed: {res.reason}")
    per_step = 4 if sim.config.integrator == "RK4" else 1
    return (native.native_calls(sim.data)[0] - before) // per_step


def _mj_step_costs(sim: Simulation, states: np.ndarray, rounds: int) -> dict[str, float]:
    """µs per mj_step from compiled code: bare (no callbacks) and with the native law installed."""
    m, d = sim.model._address, sim.data._address
    native_cb = (mujoco.get_mjcb_control(), mujoco.get_mjcb_passive())

    def timed(step: bool, install: bool):
        def run() -> float:
            if install:
                mujoco.set_mjcb_control(native_cb[0])
                mujoco.set_mjcb_passive(native_cb[1])
            else:
                mujoco.set_mjcb_control(None)
                mujoco.set_mjcb_passive(None)
            t = time.perf_counter()
            _replay(m, d, states, step)
            return time.perf_counter() - t

        return run

    _replay(m, d, states[:2], True)  # compile outside the timing
    try:
        best = interleaved_best(
            {"bare": timed(True, False), "native": timed(True, True), "set": timed(False, False)}, rounds
        )
    finally:
        callbacks.ensure_installed()
    return {k: (best[k] - best["set"]) / len(states) * 1e6 for k in ("bare", "native")}


def physics_lines(rounds: int = 7, quick: bool = False) -> list[Line]:
    c = default_damping(SPEED)
    params = TSLIPParams(c=c)
    cfg = SimConfig()
    gait = solve_orbit(params, SPEED, R_VP, THETA_DES)
    vp = VPLaw(VirtualPoint(R_VP, gait.theta_vp))
    lines: list[Line] = []
    nat = Simulation(params, cfg)
    states = _record_states(nat, gait, vp)
    costs = _mj_step_costs(nat, states, rounds)
    lines.append(
        Line("mj_step with the native law, compiled loop", costs["native"], "us", costs["bare"], "bare mj_step")
    )

    def apex_step(sim: Simulation):
        def run() -> float:
            sim.reset(gait.apex, gait.theta_td)
            t = time.perf_counter()
            res = sim.run_step(gait.theta_td, vp)
            el = time.perf_counter() - t
            if not res.ok:
                raise RuntimeError(f"benchmark step failed: {res.reason}")
            return el

        return run

    def reference() -> float:
        t = time.perf_counter()
        reference_step(params, gait.apex, gait.theta_td, vp.vp, tau_max=cfg.tau_max)
        return time.perf_counter() - t

    apex_step(nat)()  # compile outside the timing
    walls = interleaved_best({"native": apex_step(nat), "scipy": reference}, max(3, rounds // 2))
    n_calls = count_physics_steps(nat, gait, vp)
    nat.reset(gait.apex, gait.theta_td)
    res = nat.run_step(gait.theta_td, vp)
    n_nominal = res.t_end / cfg.timestep
    per_call = walls["native"] / n_calls * 1e6
    lines.append(Line("hybrid machine (native), per mj_step call", per_call, "us", costs["native"], "mj_step + law"))
    lines.append(Line("hybrid machine (native), per mj_step call", per_call, "us", costs["bare"], "bare mj_step"))
    lines.append(
        Line(
            f"hybrid machine (native), per nominal step ({n_calls:.0f} calls / {n_nominal:.0f} steps)",
            walls["native"] / n_nominal * 1e6,
            "us",
            costs["bare"],
            "bare mj_step",
        )
    )
    lines.append(
        Line("apex-to-apex step, native machine", walls["native"] * 1e3, "ms", walls["scipy"] * 1e3, "exact scipy step")
    )

    # a batch of apex steps in threads against one after the other
    n = 64
    sims = [Simulation(params, cfg) for _ in range(n)]

    def batch(parallel: bool):
        def run() -> float:
            for s in sims:
                s.reset(gait.apex, gait.theta_td)
            t = time.perf_counter()
            if parallel:
                run_steps(sims, [gait.theta_td] * n, [vp] * n)
            else:
                for s in sims:
                    s.run_step(gait.theta_td, vp)
            return time.perf_counter() - t

        return run

    batch(True)()
    b = interleaved_best({"threads": batch(True), "serial": batch(False)}, max(3, rounds // 2))
    lines.append(
        Line(
            f"{n} apex steps, run_steps (numba threads)",
            b["threads"] * 1e3,
            "ms",
            b["serial"] * 1e3,
            "one after the other",
        )
    )

    if not quick:

        def orbit(config: SimConfig):
            def run() -> float:
                t = time.perf_counter()
                solve_orbit(params, SPEED, R_VP, THETA_DES, config=config)
                return time.perf_counter() - t

            return run

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", callbacks.NativeFallbackWarning)
            o = interleaved_best({"native": orbit(cfg), "python": orbit(cfg.replace(native=False))}, 2)
        gc.collect()
        callbacks.ensure_installed()
        lines.append(Line(f"steady gait (solve_orbit, {gait.map_evaluations} steps), native", o["native"], "s"))
        lines.append(Line("steady gait, Python callbacks", o["python"], "s", o["native"], "native callbacks"))
    return lines
