"""Steps of the hybrid machine whose every bit is compared: compiled (in the test process) and uncompiled.

`python tests/machine_cases.py OUT.npz` runs them and writes every result; with NUMBA_DISABLE_JIT=1 in the
environment the same kernel functions run as plain Python (tests/test_machine.py runs it so).
"""

from __future__ import annotations

import math
import sys
import warnings

import mujoco
import numpy as np
from tslip_mj.controllers.hip_laws import ExternalTorque, VPLaw
from tslip_mj.controllers.pid import PIDGains
from tslip_mj.controllers.virtual_point import VirtualPoint

from tslip_mj import initial_guess
from tslip_mj.core import layout
from tslip_mj.core.params import SimConfig, TSLIPParams
from tslip_mj.core.sim import Simulation, advance_sims, run_steps
from tslip_mj.core.terrain import Terrain

THETA_DES = math.radians(-10.0)
APEX, THETA_TD = initial_guess(5.0, THETA_DES)


def state(sim: Simulation) -> np.ndarray:
    """The whole integration state, the machine's state and the legs' spring stiffness; the native callbacks'
    call counters in userdata are left out (they count only where the native callbacks run)."""
    sig = mujoco.mjtState.mjSTATE_INTEGRATION
    row = np.empty(mujoco.mj_stateSize(sim.model, sig))
    ud = sim.data.userdata
    counters = ud[[layout.U_CALLS_CONTROL, layout.U_CALLS_PASSIVE]].copy()
    ud[[layout.U_CALLS_CONTROL, layout.U_CALLS_PASSIVE]] = 0.0
    mujoco.mj_getState(sim.model, sim.data, row, sig)
    ud[[layout.U_CALLS_CONTROL, layout.U_CALLS_PASSIVE]] = counters
    return np.concatenate([row, sim._machine.S, sim.model.jnt_stiffness])


def step_arrays(prefix: str, res, sim: Simulation, out: dict) -> None:
    """Everything a step result holds, as arrays (NaN where there is no value)."""
    end = res.end
    out[prefix + "scalars"] = np.array(
        [res.t_td, res.t_to, res.t_end, res.td_foot_x, res.mean_theta, res.pid_integral]
        + (list(end) if end is not None else [math.nan] * 5)
    )
    out[prefix + "legs"] = np.concatenate([res.t_td_leg, res.t_to_leg, res.td_foot_x_leg])
    out[prefix + "events"] = np.array([t for t, _ in res.events])
    out[prefix + "status"] = np.array([res.status.value + "|" + res.reason + "|" + ",".join(n for _, n in res.events)])
    if res.series is not None:
        out[prefix + "series"] = np.column_stack([res.series[k] for k in res.series])
    out[prefix + "state"] = state(sim)


CHAINS = {
    "bilinear VP below": (TSLIPParams(c=849.0), VPLaw(VirtualPoint(-0.2, 0.0)), None, None, None),
    "linear VP above PID with integral": (
        TSLIPParams(c=45.0, damping="linear"),
        VPLaw(VirtualPoint(0.3, 0.05), PIDGains(600.0, 60.0, 50.0), THETA_DES),
        0.0,
        None,
        None,
    ),
    "torque saturated": (
        TSLIPParams(c=849.0),
        VPLaw(VirtualPoint(-0.5, 0.2), PIDGains(), THETA_DES),
        0.0,
        SimConfig(tau_max=40.0),
        None,
    ),
    "ground step down": (TSLIPParams(c=849.0), VPLaw(VirtualPoint(-0.2)), None, None, Terrain.step(0.3, -0.03)),
    "riser": (TSLIPParams(c=849.0), VPLaw(VirtualPoint(-0.2)), None, None, Terrain.step(0.55, 0.05)),
    "trunk falls": (TSLIPParams(c=849.0), VPLaw(VirtualPoint(1.5, 1.0)), None, None, None),
}


def run_cases() -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    warnings.simplefilter("ignore")  # uncompiled: the native callbacks are unavailable (the Python route runs)
    for name, (params, law, integral, config, terrain) in CHAINS.items():
        sim = Simulation(params, config)
        apex = APEX._replace(theta_dot=6.0) if name == "trunk falls" else APEX
        sim.reset(apex, THETA_TD)
        if terrain is not None:
            sim.set_terrain(terrain)
        for i in range(4):
            res = sim.run_step(THETA_TD, law, record=(i % 2 == 0), pid_integral=integral)
            step_arrays(f"{name}/{i}/", res, sim, out)
            if not res.ok:
                break
            integral = res.pid_integral if integral is not None else None
    # control periods with an external torque and events between (the hip env's way of stepping)
    sim = Simulation(TSLIPParams(c=849.0), SimConfig(tau_max=80.0))
    sim.reset(APEX, THETA_TD)
    rows, events = [], []
    ended = False
    for i in range(900):
        sim.laws.set_external(100.0 * math.sin(0.05 * i))  # beyond tau_max at the peaks
        left = 2e-3
        while left > 1e-12 and not ended:
            h, ev = sim.advance_for(left)
            left -= h
            if ev is not None:
                events.append(sim.time)
            if ev == "apex":
                try:
                    sim.set_touchdown_angle(THETA_TD)
                except ValueError:  # the apex is too low for the angle: the run ends (in both runs alike)
                    ended = True
            ended = ended or ev in ("fail", "no_apex")
        rows.append(state(sim))
        if ended:
            break
    out["periods/states"] = np.array(rows)
    out["periods/events"] = np.array(events)
    # a batch in threads
    sims = [Simulation(TSLIPParams(c=849.0)) for _ in range(4)]
    sims[1].set_terrain(Terrain.step(0.3, -0.02))
    tds = [THETA_TD + 0.01 * k for k in range(4)]
    for s, td in zip(sims, tds, strict=True):
        s.reset(APEX, td)
    laws = [VPLaw(VirtualPoint(-0.2, 0.01 * k)) for k in range(4)]
    for k in range(2):
        for j, res in enumerate(run_steps(sims, tds, laws)):
            step_arrays(f"batch/{k}/{j}/", res, sims[j], out)
    for k, forces in enumerate((True, False)):  # recorded in threads, with and without the constraint forces
        for j, res in enumerate(run_steps(sims, tds, laws, record=True, contact_forces=forces)):
            step_arrays(f"batch recorded/{k}/{j}/", res, sims[j], out)
    pieces, evs = advance_sims(sims, np.full(4, 0.05))
    out["batch/pieces"] = pieces
    out["batch/event_names"] = np.array([str(e) for e in evs])
    law = ExternalTorque(10.0)
    sim.set_law(law)
    out["law"] = np.array(sim.laws.law(0).params())
    # the biped: running on alternating legs, walking with double support (the section at the vertical leg)
    run = Simulation(TSLIPParams(c=849.0), model="biped")
    run.reset(APEX, THETA_TD)
    for i in range(3):
        step_arrays(f"biped run/{i}/", run.run_step(THETA_TD, VPLaw(VirtualPoint(-0.2)), record=True), run, out)
    walk = Simulation(TSLIPParams(k=13000.0, c=0.0), model="biped", gait="walk")
    start = APEX._replace(y=1.0887, x_dot=1.138, theta=0.0, theta_dot=0.14)
    walk.reset(start, math.radians(69.0), lead=1, stance=(0, walk.tmodel.hip_position(0.0, start.y, 0.0)[0]))
    for i in range(3):
        res = walk.run_step(math.radians(69.0), VPLaw(VirtualPoint(0.25), PIDGains(100.0, 10.0), 0.0), record=True)
        step_arrays(f"biped walk/{i}/", res, walk, out)
    return out


if __name__ == "__main__":
    np.savez(sys.argv[1], **run_cases())
