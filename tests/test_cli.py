"""`tslip run`: the documented JSON, the exit codes, the error messages."""

import json
import subprocess
import sys

import pytest

from tslip_mj.analysis.metrics import METRIC_KEYS


def tslip(*args, timeout=300):
    return subprocess.run(
        [sys.executable, "-m", "tslip_mj.cli", *args], capture_output=True, text=True, timeout=timeout
    )


@pytest.fixture(scope="module")
def run_json(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    p = tslip("run", "--speed", "5", "--r-vp", "-0.2", "--json", "--out", str(out))
    return p, out


def test_run_json_has_the_documented_keys(run_json):
    p, out = run_json
    assert p.returncode == 0, p.stderr
    rec = json.loads(p.stdout)
    assert rec["status"] == "ok" and rec["reason"] == ""
    assert set(rec["params"]) >= {"m", "J", "k", "l0", "r_hc", "c", "damping", "r_vp", "speed", "lean_deg"}
    assert set(rec["apex"]) == {"y", "x_dot", "theta_deg", "theta_dot_deg_s"}
    assert set(METRIC_KEYS) <= set(rec["metrics"])
    for key in ("theta_td_deg", "theta_vp_deg", "floquet_abs_max"):
        assert isinstance(rec[key], float)
    assert rec["params"]["c"] == pytest.approx(849.0, rel=1e-3)  # the default damping at 5 m/s
    assert (out / "result.json").exists() and (out / "steady_step.npz").exists()


def test_run_table_is_readable(run_json):
    p = tslip("run", "--speed", "5", "--r-vp", "0.2")
    assert p.returncode == 0, p.stderr
    assert "status: ok" in p.stdout and "duty_factor" in p.stdout


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--speed", "-1", "--r-vp", "0"], "--speed = -1.0 m/s is out of range: allowed (0, 20] m/s"),
        (["--speed", "5", "--r-vp", "9"], "--r-vp = 9.0 m is out of range: allowed [-2, 2] m"),
        (["--speed", "5", "--r-vp", "0", "--c", "-3"], "c = -3.0 N*s/m^2 is out of range"),
        (["--speed", "25", "--r-vp", "0", "--c", "500"], "--speed = 25.0 m/s is out of range"),
        (["--speed", "15", "--r-vp", "0"], "speed = 15 m/s has no default bilinear damping"),
        (["--speed", "5", "--r-vp", "0", "--damping", "viscous"], "invalid choice: 'viscous'"),
        (["--speed", "fast", "--r-vp", "0"], "--speed must be a number, got 'fast'"),
    ],
)
def test_bad_input_exit_code_2(args, message):
    p = tslip("run", *args)
    assert p.returncode == 2
    assert message in p.stderr
    assert "Traceback" not in p.stderr


def test_no_gait_exit_code_1():
    p = tslip("run", "--speed", "10", "--r-vp", "-0.4", "--c", "20000", "--json")
    assert p.returncode == 1, p.stderr
    rec = json.loads(p.stdout)
    assert rec["status"] != "ok" and rec["reason"]
