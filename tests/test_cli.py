"""`tslip run`: the documented JSON, the exit codes, the error messages (in-process through `cli.main`)."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tslip_mj.analysis.metrics import METRIC_KEYS, UNITS
from tslip_mj.cli import main


def tslip(capsys, *args) -> tuple[int, str, str]:
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture(scope="module")
def run_json(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    with pytest.MonkeyPatch.context():
        import io
        from contextlib import redirect_stderr, redirect_stdout

        so, se = io.StringIO(), io.StringIO()
        with redirect_stdout(so), redirect_stderr(se):
            code = main(["run", "--speed", "5", "--r-vp", "-0.2", "--json", "--out", str(out)])
    return code, so.getvalue(), se.getvalue(), out


def test_run_json_has_the_documented_keys(run_json):
    code, stdout, stderr, out = run_json
    assert code == 0, stderr
    rec = json.loads(stdout)
    assert rec["status"] == "ok" and rec["reason"] == ""
    assert set(rec["params"]) >= {"m", "J", "k", "l0", "r_hc", "c", "damping", "r_vp", "speed", "lean_deg"}
    assert set(rec["apex"]) == {"y", "x_dot", "theta_deg", "theta_dot_deg_s"}
    assert set(METRIC_KEYS) <= set(rec["metrics"])
    for key in ("theta_td_deg", "theta_vp_deg", "floquet_abs_max"):
        assert isinstance(rec[key], float)
    assert rec["params"]["c"] == pytest.approx(849.0, rel=1e-3)  # the default damping at 5 m/s
    assert (out / "result.json").exists() and (out / "steady_step.npz").exists()


def test_run_table_is_readable_and_has_units(capsys):
    code, out, err = tslip(capsys, "run", "--speed", "5", "--r-vp", "0.2")
    assert code == 0, err
    assert "status: ok" in out
    rows = {line.split()[0]: line.split()[-1] for line in out.splitlines() if line.split() and line.split()[0] in UNITS}
    assert rows["duty_factor"] == "1" and rows["contact_time"] == "s" and rows["peak_hip_torque"] == "m"
    assert rows["excursion_deg"] == "deg" and rows["hip_work_net"] == "J"
    assert "c = 849" in out and "N s/m^2" in out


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
def test_bad_input_exit_code_2(capsys, args, message):
    try:
        code = main(["run", *args])
    except SystemExit as e:  # argparse's own errors exit 2 from parse_args
        code = e.code
    err = capsys.readouterr().err
    assert code == 2
    assert message in err
    assert "Traceback" not in err


def test_no_gait_exit_code_1(capsys):
    code, out, err = tslip(capsys, "run", "--speed", "10", "--r-vp", "-0.4", "--c", "20000", "--json")
    assert code == 1, err
    rec = json.loads(out)
    assert rec["status"] != "ok" and rec["reason"]


def test_console_script_runs_from_another_directory(tmp_path):
    """The installed `tslip` entry point (what the README's commands call) works outside the repository."""
    exe = shutil.which("tslip", path=str(Path(sys.executable).parent))
    assert exe is not None, "the tslip console script is not installed next to this interpreter"
    p = subprocess.run(
        [exe, "run", "--speed", "5", "--r-vp", "0", "--json"], cwd=tmp_path, capture_output=True, text=True, timeout=300
    )
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["status"] == "ok"
