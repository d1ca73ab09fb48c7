"""What the commands say about their results: periodic vs stable, where a recording goes and when the result is
printed, progress against a step budget, how much of a transient is recorded, readable tables with units."""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import io
import json
import math
from contextlib import redirect_stdout
from pathlib import Path
from types import SimpleNamespace

import pytest
from tslip_mj.controllers import PaperControllerParams
from tslip_mj.controllers.two_phase import TwoPhaseParams

from tslip_mj import initial_guess, run_controller
from tslip_mj.cli import main
from tslip_mj.cli.robust import format_summary
from tslip_mj.cli.run import controller_progress, step_budget
from tslip_mj.core.params import TSLIPParams
from tslip_mj.outputs.rerun import RerunLogger, SinkOptions


def tslip(capsys, *args) -> tuple[int, str, str]:
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


# --- periodic vs stable ----------------------------------------------------------------------------------------
def test_a_periodic_gait_that_is_not_locally_stable_says_so(capsys):
    code, out, err = tslip(capsys, "run", "--speed", "10", "--r-vp", "0.4", "--json")
    rec = json.loads(out)
    assert code == 0 and rec["status"] == "ok"  # exit 0: a periodic gait was found
    assert rec["floquet_abs_max"] > 1.0 and rec["stable"] is False
    code, out, err = tslip(capsys, "run", "--speed", "10", "--r-vp", "0.4")
    assert code == 0
    assert "status: ok, a periodic gait (orbit); not locally stable: largest |Floquet multiplier| 1.00" in out
    assert ">= 1 with the gains below" in out and "gains (grid): k_vp" in out


def test_a_locally_stable_gait_says_so(capsys):
    code, out, err = tslip(capsys, "run", "--speed", "5", "--r-vp", "-0.2", "--json")
    rec = json.loads(out)
    assert code == 0 and rec["stable"] is True and rec["floquet_abs_max"] < 1.0


def test_no_gait_has_no_stability(capsys):
    code, out, err = tslip(capsys, "run", "--speed", "10", "--r-vp", "-0.4", "--c", "20000", "--json")
    rec = json.loads(out)
    assert code == 1 and rec["stable"] is None


# --- the recording --------------------------------------------------------------------------------------------
class RecordingLogger:
    """Stands for the Rerun logger: remembers what stdout held when the recording was closed (served)."""

    def __init__(self, stdout: io.StringIO) -> None:
        self.stdout = stdout
        self.at_close: str | None = None
        self.on_sample = None

    def log_gait(self, gait) -> int:
        return 0

    def close(self) -> None:
        self.at_close = self.stdout.getvalue()


def test_the_result_is_printed_before_the_recording_is_served(monkeypatch):
    import tslip_mj.cli.run

    out = io.StringIO()
    logger = RecordingLogger(out)
    monkeypatch.setattr(tslip_mj.cli.run, "logger_from_args", lambda args, prefixes: logger)
    with redirect_stdout(out):
        code = main(["run", "--speed", "5", "--r-vp", "0", "--json", "--rerun-serve"])
    assert code == 0
    assert json.loads(logger.at_close)["status"] == "ok"  # complete before serving began


def _listen_address(port: int) -> str:
    """The address a local TCP socket listens on at `port` (Linux /proc/net/tcp), e.g. '127.0.0.1'."""
    for line in Path("/proc/net/tcp").read_text().splitlines()[1:]:
        local, state = line.split()[1], line.split()[3]
        addr, p = local.split(":")
        if int(p, 16) == port and state == "0A":
            return ".".join(str(int(addr[i : i + 2], 16)) for i in (6, 4, 2, 0))
    raise AssertionError(f"nothing listens on port {port}")


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.skipif(not Path("/proc/net/tcp").exists(), reason="reads Linux's socket table")
@pytest.mark.parametrize(("host", "listens"), [(None, "127.0.0.1"), ("0.0.0.0", "0.0.0.0")])
def test_the_recording_server_binds_to_this_machine_unless_told(host, listens):
    port = _free_port()
    kw = {} if host is None else {"serve_host": host}
    sinks = SinkOptions(serve=True, serve_seconds=0.0, grpc_port=port, web_port=_free_port(), **kw)
    with RerunLogger(sinks, stream=io.StringIO()) as logger:
        assert _listen_address(port) == listens
        assert logger.urls["grpc"].startswith(f"rerun+http://{'localhost' if host else '127.0.0.1'}:{port}")


def test_a_bad_serve_host_is_refused_naming_the_option(capsys):
    try:
        code = main(["run", "--speed", "5", "--r-vp", "0", "--rerun-serve", "--rerun-serve-host", "my-laptop"])
    except SystemExit as e:
        code = e.code
    err = capsys.readouterr().err
    assert code == 2 and "--rerun-serve-host must be an IP address (127.0.0.1, 0.0.0.0 for every interface)" in err


def test_the_benchmark_names_no_recording_it_throws_away(capsys):
    from tslip_mj.bench.workloads import rerun_line

    line = rerun_line()
    captured = capsys.readouterr()
    assert line.value > 0 and ".rrd" not in captured.out + captured.err


# --- the controller's transient -------------------------------------------------------------------------------
def test_controller_progress_counts_against_the_step_budget():
    limits = SimpleNamespace(**{f.name: f.default for f in dataclasses.fields(TwoPhaseParams)})
    assert (limits.max_steps_stage, limits.max_steps_adapt) == (1000, 1500)  # the documented limits
    assert step_budget(0.4) == (limits.max_steps_stage + limits.max_steps_adapt, step_budget(0.4)[1])
    # the run ends with phase 1 at r_VP = 0: its stage has an attempt's budget elsewhere
    assert step_budget(0.0)[0] == limits.max_steps_stage + limits.max_steps_adapt
    assert step_budget(0.4, stages=3)[0] == 3 * limits.max_steps_stage + limits.max_steps_adapt
    total = limits.max_steps_stage + limits.max_steps_adapt
    stream = io.StringIO()
    with controller_progress(0.4, stream=stream) as on_step:
        for k in range(1, 4):
            on_step({"step": k, "phase": "vp_pid", "stage": 0, "x_dot": 5.0})
    text = stream.getvalue().replace("\r", "\n").splitlines()[-1]  # the bar as it closed
    assert text.startswith(f"controller: 3/{total} steps of the step budget, budget: at most ")
    assert f"at most {limits.max_steps_stage} per VP + PID stage + {limits.max_steps_adapt} of VP adaptation" in text
    assert "phase vp_pid, apex speed 5.0000 m/s, at most " in text and text.endswith(" s left")
    stream = io.StringIO()
    with controller_progress(0.4, stream=stream) as on_step:
        for k in (1, 2, 3, 1):  # the next attempt starts again from the documented start
            on_step({"step": k, "phase": "vp_pid", "stage": 0, "x_dot": 5.0})
        on_step({"step": 2, "phase": "vp_pid", "stage": 1, "x_dot": 5.0})  # a ladder: a second stage
    text = stream.getvalue().replace("\r", "\n").splitlines()[-1]
    assert text.startswith(f"controller (attempt 2): 2/{total + limits.max_steps_stage} steps of the step budget")


def test_the_transient_is_recorded_every_nth_step_without_changing_it(tmp_path):
    pytest.importorskip("rerun")
    from test_rerun import read, theta_at_touchdown

    params = TSLIPParams(c=849.0)
    ctrl = PaperControllerParams(speed=5.0, r_vp=-0.2, max_steps_pid=8)
    start = (*initial_guess(5.0, ctrl.theta_des), 0.0)
    plain = run_controller(params, 5.0, -0.2, controller=ctrl, start=start)
    sizes = {}
    for every in (1, 3):
        rrd = tmp_path / f"every{every}.rrd"
        with RerunLogger(
            SinkOptions(rrd=rrd), prefixes=("transient/", ""), live_step_every=every, stream=io.StringIO()
        ) as logger:
            logged = run_controller(params, 5.0, -0.2, controller=ctrl, start=start, on_sample=logger.on_sample)
        assert plain.history == logged.history  # a side channel: the run is the same
        steps = [k for k, _ in theta_at_touchdown(read(rrd), "transient/")]
        assert steps == list(range(0, len(plain.history), every))
        sizes[every] = rrd.stat().st_size
    assert sizes[3] < 0.6 * sizes[1]


def test_the_controller_run_records_every_tenth_step_unless_told(monkeypatch):
    import tslip_mj.cli.run
    from tslip_mj.cli import build_parser
    from tslip_mj.cli.rerun_args import logger_from_args

    seen = {}

    class Spy:
        def __init__(self, sinks, **kw):
            seen.update(kw)

    monkeypatch.setattr("tslip_mj.outputs.rerun.logger.RerunLogger", Spy)
    args = build_parser().parse_args(["run", "--speed", "5", "--r-vp", "0", "--method", "controller", "--rrd", "x"])
    logger_from_args(args)
    assert seen["live_step_every"] == 10
    args = build_parser().parse_args(
        ["run", "--speed", "5", "--r-vp", "0", "--method", "controller", "--rrd", "x", "--rerun-transient-every", "1"]
    )
    logger_from_args(args)
    assert seen["live_step_every"] == 1
    assert tslip_mj.cli.run.main  # the command that reads it


# --- readable tables ------------------------------------------------------------------------------------------
def test_the_robustness_table_is_readable_and_in_metres():
    basin = {
        "fraction": 0.75,
        "n": 4,
        "steps_median": 30.0,
        "outcomes": {"returned": 3, "fell": 1, "timeout": 0},
        "ranges": {"y_m": 0.01, "x_dot_m_s": 0.1, "theta_deg": 5.0, "theta_dot_deg_s": 30.0},
    }
    s = {
        "speed": 5.0,
        "r_vp": 0.4,
        "status": "ok",
        "reason": "",
        "controller_variant": "paper",
        "controller_steps": 400,
        "basin": basin,
        "basin_slice": basin,
        "step_down_max_m": 0.046,
        "step_down_capped": False,
        "step_down_failure": "trunk pitched to 84.6 deg (limit 80 deg)",
        "step_up_max_m": 0.021,
        "step_up_capped": False,
        "step_up_failure": None,
    }
    text = format_summary(s)
    assert "{" not in text and "cm" not in text
    assert "75.0% of 4 kicked apexes return (3 returned, 1 fell, 0 not back within the step limit" in text
    assert "kicks up to +-0.01 m apex height, +-0.1 m/s, +-5 deg pitch, +-30 deg/s pitch rate" in text
    assert "largest step down: 0.046 m; just beyond it: trunk pitched to 84.6 deg" in text
    assert "largest step up: 0.021 m" in text


# --- the study's end --------------------------------------------------------------------------------------------
def test_the_study_ends_with_the_claims_the_report_and_its_wall_time(tmp_path, monkeypatch, capsys):
    import tslip_mj.outputs.figures as figures
    import tslip_mj.study.workers as workers

    # the tasks in one thread of this process, and one figure of the eight: the test is about how the command ends
    monkeypatch.setattr(workers, "start_workers", lambda *args, **kwargs: (cf.ThreadPoolExecutor(1), None))
    monkeypatch.setattr(figures, "FIGURES", (figures.fig_trunk_pitch_over_stride,))
    grid = tmp_path / "g.toml"
    grid.write_text("[grid]\nspeeds = [5.0]\nr_vp = [-0.2, 0.0]\n[sim]\ntimestep = 1e-3\n")
    code, out, err = tslip(capsys, "study", "--grid", str(grid), "--out", str(tmp_path / "s"))
    assert code == 0, err
    last = out.strip().splitlines()[-3:]
    assert last[0].startswith("17 claims: ") and " PASS, " in last[0] and " PARTLY, " in last[0]
    assert "2 of 2 conditions with a periodic gait" in last[0]
    assert last[1] == f"report: {tmp_path / 's' / 'report.html'}"
    assert last[2].startswith("tslip study: done in ")
    assert "(start " in last[2] and ", sweep " in last[2] and ", figures " in last[2] and ", report " in last[2]
    seconds = [float(x.split()[-2]) for x in last[2].split("(")[1].rstrip(")").split(",")]
    # the command's own time holds its parts (each printed to 0.1 s: the sum may exceed it by the roundings)
    assert float(last[2].split()[4]) >= sum(seconds) - 0.05 * (len(seconds) + 1)
    assert "figures: 100%" in err.replace("\r", "\n") and "writing the claims report" in err
    assert math.isfinite(seconds[0])
