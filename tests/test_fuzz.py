"""Property-based probes: whatever the command line or the action, the outcome is an exit code 0/1/2 or a documented
exception, never a traceback, and never a NaN in an output."""

from __future__ import annotations

import json
import math

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import tslip_mj.envs  # noqa: F401  (registers the ids)
from tslip_mj.cli import main
from tslip_mj.core.params import SimConfig

FAST = SimConfig(timestep=1e-3)
NUMBER_TEXT = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=64).map(repr),
    st.sampled_from(["nan", "-inf", "inf", "1e400", "-0", "", " ", "5,", "fast", "--json", "0x10", "1_0"]),
    st.integers(-100, 100).map(str),
)


def _no_nan(text: str) -> None:
    def refuse(c: str) -> None:
        raise AssertionError(f"the JSON output holds {c}")

    json.loads(text, parse_constant=refuse)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    speed=st.one_of(st.floats(-5, 25), NUMBER_TEXT),
    r_vp=st.one_of(st.floats(-3, 3), NUMBER_TEXT),
    c=st.one_of(st.none(), st.floats(-10, 3e4), NUMBER_TEXT),
    lean=st.one_of(st.none(), st.floats(-90, 90), NUMBER_TEXT),
    damping=st.sampled_from([None, "bilinear", "linear", "viscous"]),
)
def test_tslip_run_never_raises(capsys, speed, r_vp, c, lean, damping) -> None:
    args = ["run", "--speed", str(speed), "--r-vp", str(r_vp), "--json"]
    for opt, v in (("--c", c), ("--lean-deg", lean), ("--damping", damping)):
        if v is not None:
            args += [opt, str(v)]
    try:
        code = main(args)
    except SystemExit as e:  # argparse's own usage errors
        code = e.code
    out = capsys.readouterr()
    assert code in (0, 1, 2), (args, code, out.err)
    assert "Traceback" not in out.err
    if code in (0, 1):
        _no_nan(out.out)
        rec = json.loads(out.out)
        assert (rec["status"] == "ok") == (code == 0)
        assert code == 0 or rec["reason"]


@settings(max_examples=25, deadline=None)
@given(
    text=st.lists(NUMBER_TEXT, min_size=0, max_size=4).map(",".join),
    flag=st.sampled_from(["--speeds", "--r-vp", "--lean-deg", "--workers"]),
)
def test_tslip_study_rejects_bad_grids_cleanly(tmp_path_factory, text, flag) -> None:
    out = tmp_path_factory.mktemp("fuzz")
    # a grid that would really run is cut short: only bad input is probed here (the study is tested elsewhere)
    args = ["study", "--out", str(out / "s"), f"{flag}={text}", "--speeds=-1"] if flag != "--speeds" else None
    args = args or ["study", "--out", str(out / "s"), f"--speeds={text}", "--r-vp=9"]
    try:
        code = main(args)
    except SystemExit as e:
        code = e.code
    assert code == 2


ACTIONS = st.one_of(
    st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=0, max_size=6).map(np.array),
    st.lists(st.floats(-1e6, 1e6), min_size=1, max_size=4).map(lambda v: np.array(v, dtype=np.float32)),
    st.just(np.zeros((1, 1))),
    st.sampled_from(["x", None, [1.0, "a"]]),
)


@pytest.mark.parametrize("env_id", ["tslip_mj/TSLIPHip-v0", "tslip_mj/TSLIPStep-v0"])
def test_env_actions_are_steps_or_clear_errors(env_id) -> None:
    env = gym.make(env_id, sim_config=FAST).unwrapped
    env.reset(seed=0)
    shape = env.action_space.shape

    @settings(max_examples=60, deadline=None)
    @given(action=ACTIONS)
    def probe(action) -> None:
        if env._ended:
            env.reset(seed=1)
        valid = isinstance(action, np.ndarray) and action.shape == shape and np.all(np.isfinite(action))
        if not valid:
            with pytest.raises(ValueError, match=r"^action"):
                env.step(action)
            return
        obs, reward, terminated, truncated, info = env.step(action)
        assert np.all(np.isfinite(obs)) and math.isfinite(reward)
        assert all(math.isfinite(v) for v in info.values() if isinstance(v, float))

    probe()
    env.close()
