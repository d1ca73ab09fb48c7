"""The hybrid machine is one set of kernel functions: compiled and uncompiled they give the same bits.

The uncompiled run is the same functions with NUMBA_DISABLE_JIT=1 (in a child process: the switch is read at
import), where MuJoCo is reached through ctypes and the laws through the Python callbacks. Compared: every step
result, every recorded series, the whole mjSTATE_INTEGRATION vector and the machine's state after each step,
control periods with events inside them, and a batch stepped in threads (tests/machine_cases.py).
"""

from __future__ import annotations

import gc
import math
import os
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest
from machine_cases import APEX, THETA_TD, run_cases  # noqa: I001 - the helper beside the tests
from tslip_mj.controllers.hip_laws import VPLaw
from tslip_mj.controllers.virtual_point import VirtualPoint

from tslip_mj.core import capi, native
from tslip_mj.core.params import TSLIPParams
from tslip_mj.core.sim import Simulation, run_steps

pytestmark = pytest.mark.skipif(native.unavailable_reason() is not None, reason="numba cfunc unavailable here")
CASES = Path(__file__).with_name("machine_cases.py")


@pytest.fixture(scope="module")
def compiled_and_uncompiled(tmp_path_factory):
    gc.collect()
    out = tmp_path_factory.mktemp("uncompiled") / "cases.npz"
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    subprocess.run([sys.executable, str(CASES), str(out)], check=True, env=env, timeout=900, cwd=CASES.parent)
    return run_cases(), dict(np.load(out))


def test_compiled_machine_equals_the_same_functions_uncompiled(compiled_and_uncompiled) -> None:
    compiled, uncompiled = compiled_and_uncompiled
    assert compiled.keys() == uncompiled.keys()
    assert len(compiled) > 60
    for key in compiled:
        np.testing.assert_array_equal(uncompiled[key], compiled[key], err_msg=key)


def test_the_cases_cover_events_failures_and_the_pid_integral(compiled_and_uncompiled) -> None:
    compiled, _ = compiled_and_uncompiled
    statuses = " ".join(str(v[0]) for k, v in compiled.items() if k.endswith("status"))
    for word in ("ok||touchdown,takeoff,apex", "met the face of a step", "trunk pitched"):
        assert word in statuses
    integral = [compiled[f"linear VP above PID with integral/{i}/scalars"][5] for i in range(4)]
    assert integral[0] != 0.0 and integral[3] != integral[0]  # the PID integral accumulates and is carried on
    assert compiled["periods/events"].size >= 6


def test_struct_offsets_match_the_bindings_in_stance() -> None:
    sim = Simulation(TSLIPParams(c=849.0))
    sim.reset(APEX, THETA_TD)
    sim.set_law(VPLaw(VirtualPoint(-0.2)))
    for _ in range(1000):
        if sim.advance()[1] == "touchdown":
            break
    assert sim.contacts == (0,)
    mujoco.mj_forward(sim.model, sim.data)  # constraint rows exist: the efc pointers are checked too
    assert sim.data.nefc == 3
    capi.check_offsets(capi.offsets(), sim.model, sim.data)


def test_a_control_period_with_events_lasts_exactly_its_duration() -> None:
    sim = Simulation(TSLIPParams(c=849.0))
    sim.reset(APEX, THETA_TD)
    sim.set_law(VPLaw(VirtualPoint(-0.2)))
    period = 2e-3
    for _ in range(400):
        t0, left = sim.time, period
        while left > 1e-12:
            h, ev = sim.advance_for(left)
            left -= h
            if ev == "apex":
                sim.set_touchdown_angle(THETA_TD)
            assert ev not in ("fail", "no_apex")
        assert sim.time - t0 == pytest.approx(period, abs=1e-15)


def test_the_phase_is_the_set_of_legs_on_the_ground() -> None:
    sim = Simulation(TSLIPParams(c=849.0))
    sim.reset(APEX, THETA_TD)
    sim.set_law(VPLaw(VirtualPoint(-0.2)))
    seen = []
    for _ in range(2000):
        _, ev = sim.advance()
        seen.append((ev, sim.contacts, sim.phase_name))
        if ev == "apex":
            break
    names = [s for ev, c, s in seen if ev is not None]
    assert [ev for ev, _, _ in seen if ev is not None] == ["touchdown", "takeoff", "apex"]
    assert names == ["stance", "ascent", "descent"]
    assert {c for _, c, _ in seen} == {(), (0,)}
    assert math.isfinite(sim.time)


def test_a_recorded_batch_equals_the_steps_one_by_one() -> None:
    """run_steps(record=True) in threads gives each step's series of run_step(record=True); without the contact
    forces the GRF columns are NaN and every other column keeps its bits."""

    def sims():
        out = [Simulation(TSLIPParams(c=849.0)) for _ in range(3)]
        for k, s in enumerate(out):
            s.reset(APEX, THETA_TD + 0.01 * k)
        return out

    laws = [VPLaw(VirtualPoint(-0.2, 0.01 * k)) for k in range(3)]
    tds = [THETA_TD + 0.01 * k for k in range(3)]
    one = [s.run_step(td, law, record=True) for s, td, law in zip(sims(), tds, laws, strict=True)]
    full = run_steps(sims(), tds, laws, record=True)
    bare = run_steps(sims(), tds, laws, record=True, contact_forces=False)
    grf = ("grf_x_constraint", "grf_y_constraint")
    for a, b, c in zip(one, full, bare, strict=True):
        assert a.ok and a.series.keys() == b.series.keys() == c.series.keys()
        for key in a.series:
            np.testing.assert_array_equal(b.series[key], a.series[key], err_msg=key)
            if key in grf:
                assert np.isnan(c.series[key]).all() and np.any(a.series[key] != 0.0)
            else:
                np.testing.assert_array_equal(c.series[key], a.series[key], err_msg=key)
        assert a.end == b.end == c.end and a.events == b.events == c.events
