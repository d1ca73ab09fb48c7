"""Rerun recordings of TSLIP gaits: the sagittal-plane motion, the GRF and the virtual point, scrubbable in time.

A side channel (STYLE.md, habit 8): the logger only reads recorded samples (`StepResult.series`, a saved
`steady_step.npz`, or the rows that `Simulation.run_step(on_sample=...)` hands out); it never touches the
simulation, so results are bit-identical with logging on or off (tested).

Entry points: `tslip run ... --rrd PATH | --rerun | --rerun-serve` logs the steady gait that `run` found;
`tslip view RESULTS_DIR [--condition ...]` turns saved steady steps into a recording without simulating;
`RerunLogger.on_sample` logs a simulation live. The default blueprint (`default_blueprint()`, embedded in every
recording; `save_blueprint(path)` writes it as an .rbl) shows the sagittal world view (camera tracks the trunk),
the GRF pattern in the non-rotating hip frame (the paper's Fig. 4) and the time-series panels.

Coordinates: the sagittal plane is the z = 0 plane of a 3-D space with `RIGHT_HAND_Y_UP` (x forward, y up, the
viewer looks along -z), so positions are the simulation's (x, y) unchanged and CCW is CCW on screen. Angles are
logged in degrees (the viewer is an edge), everything else in SI units. Timelines: `sim_time` (duration, s) and
`step` (sequence: index of the apex-to-apex step); controller convergence uses `controller_step`, the orbit
solver `newton_iteration`. Every `decimation`-th physics sample is logged, plus the samples at and just before
each event (touch-down, take-off, apex). Repeated steady steps are shifted forward by the stride length and in time
by the step time. Cumulative works restart at each step's start apex. A recording of several conditions puts each
under `conditions/<condition_id>/` (escaped as an entity path part, one blueprint tab each). Sinks: `--rrd` writes
a file (the headless default); `--rerun` spawns the viewer only when a display exists, else (or when the viewer
does not start) writes a file and says so; `--rerun-serve` serves gRPC plus the wheel's web viewer.

Entity paths (relative to that prefix):

| entity path | archetype | content |
|---|---|---|
| `info` | TextDocument (static) | condition, parameters, status, key metrics |
| `world` | ViewCoordinates (static) | RIGHT_HAND_Y_UP sagittal space |
| `world/ground` | LineStrips3D (static) | ground line y = 0 |
| `world/trunk` | Transform3D | trunk body frame: translation = CoM, rotation = trunk angle theta about z |
| `world/trunk/body` | LineStrips3D (static) | trunk segment from the hip up its axis (drawing length only) |
| `world/trunk/axis` | Arrows3D (static) | trunk axis u(theta) from the CoM |
| `world/trunk/com`, `world/trunk/hip` | Points3D (static) | CoM (origin of the frame), hip at -r_hc on the axis |
| `world/trunk/vp_arm` | LineStrips3D | CoM -> target VP in the body frame (VP above: turns with the trunk) |
| `world/com_frame` | Transform3D | non-rotating frame at the CoM |
| `world/com_frame/view_target` | Points3D (static) | two invisible corners the world view's camera tracks |
| `world/com_frame/vp_arm` | LineStrips3D | CoM -> target VP in world orientation (VP below) |
| `world/com_frame/vp_estimated` | Points3D | estimated VP of the last stance (CoM frame), logged at take-off |
| `world/vp/target` | Points3D | target VP (controllers.virtual_point_position), world |
| `world/leg` | LineStrips3D | leg hip -> foot |
| `world/foot` | Points3D | foot |
| `world/com_path/step_NNNN` | LineStrips3D | CoM path of step NNNN up to the current sample |
| `world/grf/total` | Arrows3D | GRF at the foot (stance only), GRF_SCALE m per N |
| `world/grf/spring`, `.../damper`, `.../hip` | Arrows3D | its parts F_sp*e, F_dp*e, (tau_H/l)*e_perp (grf_parts) |
| `world/grf/constraint` | Arrows3D | GRF measured by MuJoCo's foot constraint (fidelity check) |
| `world/grf/foot_to_vp` | LineStrips3D | foot -> target VP (stance only) |
| `hip_frame` | ViewCoordinates (static) | non-rotating frame at the hip (Fig. 4) |
| `hip_frame/hip` | Points3D (static) | the hip (origin) |
| `hip_frame/foot`, `hip_frame/vp_target` | Points3D | foot and target VP relative to the hip (stance only) |
| `hip_frame/grf` | Arrows3D | current GRF at the foot, GRF_SCALE m per N |
| `hip_frame/grf_lines` | LineStrips3D | stance GRF lines so far, from the foot (blue: CCW moment about CoM, red: CW) |
| `hip_frame/vp_estimated` | Points3D | estimated VP of the last stance (metrics.estimate_vp, hip frame), at take-off |
| `series/trunk/theta_deg`, `series/trunk/theta_dot_deg_s` | Scalars | trunk angle (deg), rate (deg/s) |
| `series/leg/l`, `series/leg/l_dot` | Scalars | leg length (m), rate (m/s) |
| `series/leg_force/f_sp`, `.../f_dp`, `.../f_a` | Scalars | spring, damper, axial leg force (N) |
| `series/grf/x`, `series/grf/y` | Scalars | GRF components (N) |
| `series/hip_torque/vp`, `.../pid`, `.../total` | Scalars | hip torque, VP and PID parts (N m) |
| `series/power/leg`, `.../hip`, `.../damper` | Scalars | power on the body (W), metrics.powers |
| `series/work/leg`, `.../hip`, `.../damper` | Scalars | cumulative work since the step's start apex (J) |
| `series/energy/mechanical` | Scalars | metrics.mechanical_energy (J) |
| `series/phase/stance` | Scalars | 1 in stance, 0 in flight |
| `events/touchdown`, `events/takeoff`, `events/apex` | TextLog | the located events (with the state there) |
| `events/controller` | TextLog | controller phase switches (`controller_step` timeline) |
| `controller/...` | Scalars | per-step apex state, touch-down and VP angle of the settling controller |
| `solver/residual` | Scalars | Newton residual of the orbit solver (`newton_iteration` timeline) |
"""

from __future__ import annotations

import math
import os
import shutil
import socket
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO
from urllib.parse import quote

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from ...analysis.metrics import cumulative_work, estimate_vp, grf_parts, leg_geometry, mechanical_energy, powers
from ...analysis.records import gait_record
from ...controllers.virtual_point import VirtualPoint, virtual_point_position
from ...core.params import TSLIPParams
from ...core.series import SERIES_FIELDS
from ...study.storage import SavedCondition, SavedStep, load_steady, select_conditions

if TYPE_CHECKING:
    from ...analysis.gait import Gait
    from ...core.sim import Simulation

APP_ID = "tslip_mj"  # blueprints are keyed by the application id
DEFAULT_DECIMATION = 5  # log every 5th physics sample (1 ms of simulated time at dt = 2e-4 s)
DEFAULT_STEPS = 3  # repetitions of a steady step in a recording
GRF_SCALE = 4e-4  # m per N: arrow length of a force in the world and hip-frame views (2 kN -> 0.8 m)
GRF_LINE_STRIDE = 4  # hip-frame GRF lines: one per 4 logged stance samples (Fig. 4 density)
VIEW_HALF_WIDTH = 1.2  # m: half width of the world view's framing around the CoM
TRUNK_TOP = 0.45  # m above the CoM: drawing length of the trunk segment only (not a model parameter)
FALLBACK_RRD = "tslip_recording.rrd"
FLUSH_TIMEOUT = 20.0  # s: a viewer that takes no data fails the close instead of hanging
LIVE_BATCH = 50  # logged rows per send in live logging (on_sample): per-call costs dominate single rows

_GREY = (160, 160, 160)
_TRUNK = (70, 130, 230)
_LEG = (220, 220, 220)
_VP = (230, 60, 60)
_EST = (250, 210, 40)
_GRF = {
    "total": (255, 255, 255),
    "spring": (60, 200, 90),
    "damper": (240, 140, 40),
    "hip": (210, 80, 210),
    "constraint": (120, 120, 120),
}
_CCW, _CW = (80, 140, 255), (255, 90, 90)

# (entity under series/, SeriesLines name, colour)
_SERIES: tuple[tuple[str, str, tuple[int, int, int]], ...] = (
    ("trunk/theta_deg", "trunk angle (deg)", _TRUNK),
    ("trunk/theta_dot_deg_s", "trunk rate (deg/s)", _TRUNK),
    ("leg/l", "leg length (m)", _LEG),
    ("leg/l_dot", "leg rate (m/s)", _LEG),
    ("leg_force/f_sp", "F_sp (N)", _GRF["spring"]),
    ("leg_force/f_dp", "F_dp (N)", _GRF["damper"]),
    ("leg_force/f_a", "F_a (N)", _GRF["total"]),
    ("grf/x", "GRF x (N)", (240, 100, 100)),
    ("grf/y", "GRF y (N)", (100, 160, 240)),
    ("hip_torque/vp", "tau VP (N m)", _VP),
    ("hip_torque/pid", "tau PID (N m)", (90, 200, 200)),
    ("hip_torque/total", "tau hip (N m)", _GRF["hip"]),
    ("power/leg", "P leg (W)", _LEG),
    ("power/hip", "P hip (W)", _GRF["hip"]),
    ("power/damper", "P damper (W)", _GRF["damper"]),
    ("work/leg", "W leg (J)", _LEG),
    ("work/hip", "W hip (J)", _GRF["hip"]),
    ("work/damper", "W damper (J)", _GRF["damper"]),
    ("energy/mechanical", "E mech (J)", (230, 230, 120)),
    ("phase/stance", "stance", _GREY),
)
# time-series panels of the default blueprint: (origin under series/, title)
_PANELS: tuple[tuple[str, str], ...] = (
    ("trunk/theta_deg", "Trunk angle (deg)"),
    ("trunk/theta_dot_deg_s", "Trunk rate (deg/s)"),
    ("leg/l", "Leg length (m)"),
    ("leg/l_dot", "Leg rate (m/s)"),
    ("leg_force", "Leg forces F_sp, F_dp, F_a (N)"),
    ("grf", "GRF (N)"),
    ("hip_torque", "Hip torque: VP, PID parts (N m)"),
    ("power", "Power: leg, hip, damper (W)"),
    ("work", "Cumulative work in the step (J)"),
    ("energy", "Mechanical energy (J)"),
)


# --- data -------------------------------------------------------------------------------------------------
def _xyz(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Planar points as 3-D rows in the z = 0 plane."""
    return np.column_stack([x, y, np.zeros_like(x)])


def _event_rows(s: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Sample indices of the events: first stance sample (TD), first flight sample after stance (TO) and the
    apex that ends a step (flight, vy drops from > 0 to <= 0)."""
    st = s["stance"] > 0
    vy = s["vy"]
    prev_st = np.concatenate([[False], st[:-1]])
    prev_vy = np.concatenate([[0.0], vy[:-1]])
    return {
        "touchdown": np.flatnonzero(st & ~prev_st),
        "takeoff": np.flatnonzero(~st & prev_st),
        "apex": np.flatnonzero(~st & (prev_vy > 0.0) & (vy <= 0.0)),
    }


def decimated_rows(s: Mapping[str, np.ndarray], decimation: int) -> np.ndarray:
    """Rows to log: every `decimation`-th sample, the last one and every event sample (both take-off rows)."""
    n = s["t"].size
    rows = [np.arange(0, n, decimation), [n - 1]]
    for r in _event_rows(s).values():
        rows.append(r)
        rows.append(r[r > 0] - 1)  # the sample before the event: last of flight at TD, last of stance at TO
    return np.unique(np.concatenate(rows).astype(np.int64))


# --- blueprint ------------------------------------------------------------------------------------------
def _layout(prefix: str) -> rrb.Container:
    world = rrb.Spatial3DView(
        origin=f"{prefix}world",
        name="Sagittal plane (world)",
        line_grid=rrb.LineGrid3D(visible=True, spacing=0.1, plane=rr.components.Plane3D.XY),
        eye_controls=rrb.EyeControls3D(
            kind=rrb.Eye3DKind.Orbital,
            position=(0.0, 0.7, 1.9),
            look_target=(0.0, 0.7, 0.0),
            eye_up=(0.0, 1.0, 0.0),
            tracking_entity=f"{prefix}world/com_frame/view_target",
        ),
    )
    hip = rrb.Spatial3DView(
        origin=f"{prefix}hip_frame",
        name="GRF in the non-rotating hip frame (Fig. 4)",
        line_grid=rrb.LineGrid3D(visible=True, spacing=0.1, plane=rr.components.Plane3D.XY),
        eye_controls=rrb.EyeControls3D(
            kind=rrb.Eye3DKind.Orbital,
            position=(0.0, -0.2, 2.3),
            look_target=(0.0, -0.2, 0.0),
            eye_up=(0.0, 1.0, 0.0),
        ),
    )
    panels = [rrb.TimeSeriesView(origin=f"{prefix}series/{o}", name=n) for o, n in _PANELS]
    extra = rrb.Tabs(
        rrb.TextLogView(origin=f"{prefix}events", name="Events"),
        rrb.TimeSeriesView(origin=f"{prefix}controller", name="Controller convergence"),
        rrb.TimeSeriesView(origin=f"{prefix}solver", name="Orbit solver"),
        rrb.TextDocumentView(origin=f"{prefix}info", name="Condition"),
    )
    return rrb.Horizontal(
        rrb.Vertical(world, rrb.Horizontal(hip, extra), row_shares=[3, 2]),
        rrb.Grid(*panels, grid_columns=2),
        column_shares=[3, 2],
    )


def default_blueprint(prefixes: Sequence[str] = ("",)) -> rrb.Blueprint:
    """The shipped layout: sagittal world view, hip-frame GRF pattern, time-series panels (one tab per prefix)."""
    if len(prefixes) == 1:
        root: rrb.Container = _layout(prefixes[0])
    else:
        root = rrb.Tabs(*[_layout(p) for p in prefixes])
    return rrb.Blueprint(
        root,
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(timeline="sim_time", state="expanded"),
    )


def save_blueprint(path: str | Path, prefixes: Sequence[str] = ("",)) -> Path:
    """Write the default blueprint as an .rbl file (open with `rerun recording.rrd blueprint.rbl`)."""
    p = check_writable(path, "blueprint")
    default_blueprint(prefixes).save(APP_ID, p)
    return p


# --- sinks ----------------------------------------------------------------------------------------------
def check_writable(path: str | Path, what: str = "--rrd") -> Path:
    """Create the parent folder if needed and make sure `path` can be written; ValueError otherwise."""
    p = Path(path).expanduser()
    if p.is_dir():
        raise ValueError(f"{what} {p}: is a folder, not a file")
    for anc in p.parents:
        if anc.exists():
            if not anc.is_dir():
                raise ValueError(f"{what} {p}: {anc} is a file, not a folder")
            break
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ValueError(f"{what} {p}: cannot create the folder {p.parent} ({e.strerror})") from None
    try:
        with open(p, "ab"):
            pass
    except OSError as e:
        raise ValueError(f"{what} {p}: cannot write the file ({e.strerror})") from None
    return p


def display_available() -> bool:
    """Whether a native viewer can open a window here (macOS/Windows, or X11/Wayland display set)."""
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _viewer_alive(port: int, timeout: float = 10.0) -> bool:
    """Whether a spawned viewer listens on `port` and is still there a moment later (a viewer without a
    usable display opens its port, then exits)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=0.5):
                pass
        except OSError:
            time.sleep(0.1)
            continue
        time.sleep(1.5)
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=0.5):
                return True
        except OSError:
            return False
    return False


def _rerun_cli() -> str | None:
    """The `rerun` viewer of the installed wheel, also when its bin folder is not on PATH (an unactivated venv)."""
    here = Path(sys.executable).parent / ("rerun.exe" if sys.platform == "win32" else "rerun")
    return str(here) if here.is_file() else shutil.which("rerun")


@dataclass(frozen=True)
class SinkOptions:
    """Where a recording goes; any combination. `serve_seconds` None serves until Ctrl-C on close()."""

    rrd: Path | None = None
    spawn: bool = False
    serve: bool = False
    serve_seconds: float | None = None
    grpc_port: int = 9876
    web_port: int = 9090
    viewer_port: int = 9876


# --- logger ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Batch:
    """The rows of one `_emit` call and where they go: builds the timeline columns of any subset of them."""

    rec: rr.RecordingStream
    prefix: str
    t: np.ndarray  # s, the step's sample times (all rows)
    t_offset: float
    step_index: int

    def send(self, path: str, rows: np.ndarray, cols: Any) -> None:
        times = [
            rr.TimeColumn("sim_time", duration=_ns(self.t[rows] + self.t_offset)),
            rr.TimeColumn("step", sequence=np.full(rows.size, self.step_index)),
        ]
        self.rec.send_columns(f"{self.prefix}{path}", indexes=times, columns=cols)

    def at(self, row: int) -> None:
        """Set the stream's time to one row (for the few per-event `log` calls)."""
        self.rec.set_time("sim_time", duration=_ns(self.t[row : row + 1] + self.t_offset)[0])
        self.rec.set_time("step", sequence=self.step_index)


def _ns(t: np.ndarray) -> np.ndarray:
    """Seconds -> the timeline's nanoseconds, rounded in one place (columns and single logs must agree)."""
    return np.round(np.asarray(t, dtype=np.float64) * 1e9).astype(np.int64).astype("timedelta64[ns]")


def _tile(colour: tuple[int, int, int], n: int) -> np.ndarray:
    return np.tile(np.asarray(colour, dtype=np.uint8), (n, 1))


class RerunLogger:
    """Writes TSLIP steps to one Rerun recording (its own `RecordingStream`; the global one is left alone)."""

    def __init__(
        self,
        sinks: SinkOptions,
        *,
        decimation: int = DEFAULT_DECIMATION,
        steps: int = DEFAULT_STEPS,
        prefixes: Sequence[str] = ("",),
        recording_id: str | None = None,
        fallback_rrd: str | Path = FALLBACK_RRD,
        stream: TextIO | None = None,
    ) -> None:
        """Open the sinks and send the default blueprint.

        Args:
            sinks: file / viewer / server, any combination (at least one; ValueError otherwise).
            decimation: log every n-th physics sample (event samples always).
            steps: how many copies of the steady step `log_gait` / `log_steady` write.
            prefixes: entity-path prefixes that will be logged (one blueprint tab each).
            recording_id: a fixed id makes the file reproducible (log_time is always off).
            fallback_rrd: the file written instead when a viewer is asked for but there is no display.
            stream: where notices go (stderr by default).
        """
        if isinstance(decimation, bool) or int(decimation) != decimation or decimation < 1:
            raise ValueError(f"decimation = {decimation}: must be an integer >= 1")
        if isinstance(steps, bool) or int(steps) != steps or steps < 1:
            raise ValueError(f"steps = {steps}: must be an integer >= 1")
        self.decimation = int(decimation)
        self.steps = int(steps)
        self.prefixes = tuple(prefixes)
        self.out = stream if stream is not None else sys.stderr
        self.sinks = sinks
        self.urls: dict[str, str] = {}
        self.live_prefix = self.prefixes[0]
        self._static_done: set[str] = set()
        self._live_rows: list[tuple[float, ...]] = []
        self._live_logged: list[int] = []
        self._live_pending: list[int] = []
        self._live_ctx: tuple[TSLIPParams, VirtualPoint] | None = None
        self._live_step = 0
        self._closed = False
        rrd, spawn = sinks.rrd, sinks.spawn
        if spawn and not display_available():
            rrd = rrd if rrd is not None else Path(fallback_rrd)
            print(f"tslip: no display for the Rerun viewer (DISPLAY unset): writing {rrd} instead", file=self.out)
            spawn = False
        if rrd is None and not spawn and not sinks.serve:
            raise ValueError("no Rerun sink: give a file (--rrd), a viewer (--rerun) or a server (--rerun-serve)")
        self.rrd = check_writable(rrd) if rrd is not None else None  # before anything starts
        self.rec = rr.RecordingStream(APP_ID, recording_id=recording_id)
        self.rec.set_log_time_enabled(False)
        out: list[Any] = []
        try:
            if spawn:
                rr.spawn(port=sinks.viewer_port, connect=False, recording=self.rec, executable_path=_rerun_cli())
                if _viewer_alive(sinks.viewer_port):
                    self.urls["viewer"] = f"rerun+http://127.0.0.1:{sinks.viewer_port}/proxy"
                    out.append(rr.GrpcSink(self.urls["viewer"]))
                elif self.rrd is None:
                    self.rrd = check_writable(fallback_rrd)
                    print(f"tslip: the Rerun viewer did not start: writing {self.rrd} instead", file=self.out)
                else:
                    print("tslip: the Rerun viewer did not start: writing only the file", file=self.out)
            if self.rrd is not None:
                out.append(rr.FileSink(str(self.rrd)))
            if sinks.serve:
                server = rr.GrpcServerSink(port=sinks.grpc_port)
                out.append(server)
                self.urls["grpc"] = server.uri.replace("0.0.0.0", "localhost")  # bound to all interfaces
            self.rec.set_sinks(*out, default_blueprint=default_blueprint(self.prefixes))
            if sinks.serve:
                rr.serve_web_viewer(web_port=sinks.web_port, open_browser=False, connect_to=self.urls["grpc"])
                self.urls["web"] = f"http://localhost:{sinks.web_port}/?url={quote(self.urls['grpc'], safe='')}"
        except (RuntimeError, OSError) as e:
            raise ValueError(f"rerun: cannot open the recording's sinks ({e})") from None
        if "web" in self.urls:
            print(f"tslip: serving the recording: open {self.urls['web']} in a browser", file=self.out)

    def __enter__(self) -> RerunLogger:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- static content ---------------------------------------------------------------------------------
    def _static(self, prefix: str, params: TSLIPParams) -> None:
        if prefix in self._static_done:
            return
        self._static_done.add(prefix)
        log = self.rec.log
        for space in ("world", "hip_frame"):
            log(f"{prefix}{space}", rr.ViewCoordinates.RIGHT_HAND_Y_UP, static=True)
        ground = [[[-1e3, 0.0, 0.0], [1e4, 0.0, 0.0]]]
        log(f"{prefix}world/ground", rr.LineStrips3D(ground, colors=[_GREY], radii=0.005), static=True)
        body = [[[0.0, -params.r_hc, 0.0], [0.0, TRUNK_TOP, 0.0]]]
        log(f"{prefix}world/trunk/body", rr.LineStrips3D(body, colors=[_TRUNK], radii=0.025), static=True)
        axis = rr.Arrows3D(vectors=[[0.0, 0.65, 0.0]], origins=[[0.0, 0.0, 0.0]], colors=[_GREY], radii=0.006)
        log(f"{prefix}world/trunk/axis", axis, static=True)
        log(f"{prefix}world/trunk/com", rr.Points3D([[0.0, 0.0, 0.0]], radii=0.035, colors=[_EST]), static=True)
        log(f"{prefix}world/trunk/hip", rr.Points3D([[0.0, -params.r_hc, 0.0]], radii=0.03), static=True)
        # invisible corners the world view's eye tracks: its distance follows their extent (runner and ground)
        corners = [[-VIEW_HALF_WIDTH, -1.1 * params.l0, 0.0], [VIEW_HALF_WIDTH, 0.6, 0.0]]
        log(
            f"{prefix}world/com_frame/view_target", rr.Points3D(corners, colors=[(0, 0, 0, 0)], radii=1e-4), static=True
        )
        log(f"{prefix}hip_frame/hip", rr.Points3D([[0.0, 0.0, 0.0]], radii=0.02, labels=["H"]), static=True)
        for path, name, colour in _SERIES:
            log(f"{prefix}series/{path}", rr.SeriesLines(names=name, colors=[colour]), static=True)

    def log_info(self, prefix: str, text: str) -> None:
        """The condition's description (markdown) at `info`."""
        self.rec.log(f"{prefix}info", rr.TextDocument(text, media_type="text/markdown"), static=True)

    # --- gaits and steps --------------------------------------------------------------------------------
    def log_gait(self, gait: Gait, *, prefix: str = "", steps: int | None = None) -> int:
        """A gait: its description, the controller's (or solver's) convergence, `steps` copies of the steady step.

        Returns the number of steady steps logged (0 when the gait has none).
        """
        self._static(prefix, gait.params)
        self.log_info(prefix, record_markdown(gait_record(gait)))
        self._history(prefix, gait.history)
        if not gait.ok or gait.step is None or gait.step.series is None:
            return 0
        return self.log_steady(SavedStep.from_result(gait.step), gait.params, prefix=prefix, steps=steps)

    def log_steady(self, record: SavedStep, params: TSLIPParams, *, prefix: str = "", steps: int | None = None) -> int:
        """`steps` copies of a periodic step, each shifted by one stride and one step time; returns the count."""
        n = self.steps if steps is None else int(steps)
        s = record.series
        stride = float(s["x"][-1] - s["x"][0])
        period = float(s["t"][-1] - s["t"][0])
        for k in range(n):
            self.log_step(record, params, k, t_offset=k * period, x_offset=k * stride, prefix=prefix)
        return n

    def log_step(
        self,
        record: SavedStep,
        params: TSLIPParams,
        step_index: int = 0,
        *,
        t_offset: float = 0.0,
        x_offset: float = 0.0,
        prefix: str = "",
    ) -> int:
        """One recorded step at the logger's decimation; returns the number of samples logged."""
        self._static(prefix, params)
        rows = decimated_rows(record.series, self.decimation)
        batch = _Batch(self.rec, prefix, record.series["t"], t_offset, step_index)
        self._emit(batch, record.series, rows, rows, params, record.vp, x_offset)
        return int(rows.size)

    def on_sample(self, sim: Simulation, row: Sequence[float]) -> None:
        """Live hook: `sim.run_step(..., record=True, on_sample=logger.on_sample)` logs the run as it goes.

        Reads only `row`, `sim.params` and `sim.law.vp`. Logs every `decimation`-th sample of a step and every
        event sample, sent in batches of LIVE_BATCH rows and at each event; a step ends at its apex. Times are
        the simulation's own clock (`sim.time`).
        """
        i_st, i_vy = _FIELD["stance"], _FIELD["vy"]
        prev = self._live_rows[-1] if self._live_rows else None
        self._live_rows.append(tuple(row))
        i = len(self._live_rows) - 1
        apex = prev is not None and row[i_st] <= 0.0 and prev[i_vy] > 0.0 >= row[i_vy]
        event = apex or (prev is not None and (prev[i_st] > 0.0) != (row[i_st] > 0.0))
        if i % self.decimation == 0 or event:
            self._live_logged.append(i)
            self._live_pending.append(i)
            self._live_ctx = (sim.params, sim.law.vp)
        if event or len(self._live_pending) >= LIVE_BATCH:
            self._flush_live()
        if apex:
            self._live_step += 1
            self._live_rows, self._live_logged = [], []

    def _flush_live(self) -> None:
        """Send the live rows not sent yet."""
        if not self._live_pending or self._live_ctx is None:
            return
        params, vp = self._live_ctx
        arr = np.array(self._live_rows)
        s = {name: arr[:, j] for j, name in enumerate(SERIES_FIELDS)}
        self._static(self.live_prefix, params)
        batch = _Batch(self.rec, self.live_prefix, s["t"], 0.0, self._live_step)
        pending = np.array(self._live_pending, dtype=np.int64)
        self._emit(batch, s, pending, np.array(self._live_logged, dtype=np.int64), params, vp, 0.0)
        self._live_pending = []

    def _history(self, prefix: str, history: Sequence[Mapping[str, Any]]) -> None:
        """Per-step summaries of the settling controller, or the Newton residuals of the orbit solver."""
        if not history:
            return
        rec = self.rec
        if "iteration" in history[0]:
            it = np.array([h["iteration"] for h in history], dtype=np.int64)
            res = np.array([h["residual"] for h in history], dtype=np.float64)
            rec.send_columns(
                f"{prefix}solver/residual",
                indexes=[rr.TimeColumn("newton_iteration", sequence=it)],
                columns=rr.Scalars.columns(scalars=res),
            )
            return
        steps = np.array([h.get("step", i) for i, h in enumerate(history)], dtype=np.int64)
        idx = [rr.TimeColumn("controller_step", sequence=steps)]
        keys = [k for k, v in history[0].items() if k != "step" and isinstance(v, int | float)]
        for k in keys:
            vals = np.array([h.get(k, math.nan) for h in history], dtype=np.float64)
            rec.send_columns(f"{prefix}controller/{k}", indexes=idx, columns=rr.Scalars.columns(scalars=vals))
        last = None
        for st, h in zip(steps, history, strict=True):
            phase = h.get("phase")
            if phase is not None and phase != last:
                rec.set_time("controller_step", sequence=int(st))
                rec.log(f"{prefix}events/controller", rr.TextLog(f"controller phase -> {phase}", level="INFO"))
                last = phase
        rec.reset_time()

    # --- the per-sample content -------------------------------------------------------------------------
    def _emit(
        self,
        b: _Batch,
        s: Mapping[str, np.ndarray],
        idx: np.ndarray,
        logged: np.ndarray,
        params: TSLIPParams,
        vp: VirtualPoint,
        x_offset: float,
    ) -> None:
        """Send rows `idx` of a step's series `s` (all samples of the step so far); `logged` are all rows of the
        step logged so far (a superset of `idx`): the points of the CoM path and of the hip-frame GRF lines."""
        n = idx.size
        st_all = s["stance"] > 0
        st = st_all[idx]
        ks = idx[st]
        m = int(ks.size)
        lengths = st.astype(np.int64)
        hx_all, hy_all, *_ = leg_geometry(s, params)
        x_all, hx_all, fx_all = s["x"] + x_offset, hx_all + x_offset, s["foot_x"] + x_offset
        x, y, th = x_all[idx], s["y"][idx], s["theta"][idx]
        g = grf_parts(s, params)
        vpos = np.array([virtual_point_position(x[i], y[i], th[i], vp) for i in range(n)]).reshape(n, 2)

        # trunk body frame, the non-rotating CoM frame, leg, foot, target VP
        quat = np.column_stack([np.zeros(n), np.zeros(n), np.sin(0.5 * th), np.cos(0.5 * th)])
        b.send("world/trunk", idx, rr.Transform3D.columns(translation=_xyz(x, y), quaternion=quat))
        b.send("world/com_frame", idx, rr.Transform3D.columns(translation=_xyz(x, y)))
        legs = np.stack([_xyz(hx_all[idx], hy_all[idx]), _xyz(fx_all[idx], s["foot_y"][idx])], axis=1)
        b.send("world/leg", idx, rr.LineStrips3D.columns(strips=legs, colors=_tile(_LEG, n), radii=np.full(n, 0.006)))
        feet_all = _xyz(fx_all[idx], s["foot_y"][idx])
        b.send("world/foot", idx, rr.Points3D.columns(positions=feet_all, radii=np.full(n, 0.03)))
        vp_pts = _xyz(vpos[:, 0], vpos[:, 1])
        cols = rr.Points3D.columns(positions=vp_pts, colors=_tile(_VP, n), radii=np.full(n, 0.03))
        b.send("world/vp/target", idx, cols)

        # GRF at the foot, stance only: a row of length 0 clears the arrows in flight
        feet = _xyz(fx_all[ks], s["foot_y"][ks])
        parts = {
            "total": (g["grf_x"], g["grf_y"]),
            "spring": (g["spring_x"], g["spring_y"]),
            "damper": (g["damper_x"], g["damper_y"]),
            "hip": (g["hip_x"], g["hip_y"]),
            "constraint": (s["grf_x_constraint"], s["grf_y_constraint"]),
        }
        for name, (gx, gy) in parts.items():
            cols = rr.Arrows3D.columns(
                vectors=_xyz(gx[ks], gy[ks]) * GRF_SCALE,
                origins=feet,
                colors=_tile(_GRF[name], m),
                radii=np.full(m, 0.012 if name == "total" else 0.008),
            )
            b.send(f"world/grf/{name}", idx, cols.partition(lengths))
        f2v = np.stack([feet, vp_pts[st]], axis=1)
        cols = rr.LineStrips3D.columns(strips=f2v, colors=_tile(_VP, m), radii=np.full(m, 0.004))
        b.send("world/grf/foot_to_vp", idx, cols.partition(lengths))

        # hip frame (non-rotating, at the hip): foot, target VP, current GRF
        rel_f = _xyz(fx_all[ks] - hx_all[ks], s["foot_y"][ks] - hy_all[ks])
        rel_v = vp_pts[st] - _xyz(hx_all[ks], hy_all[ks])
        b.send("hip_frame/foot", idx, rr.Points3D.columns(positions=rel_f, radii=np.full(m, 0.02)).partition(lengths))
        cols = rr.Points3D.columns(positions=rel_v, colors=_tile(_VP, m), radii=np.full(m, 0.025))
        b.send("hip_frame/vp_target", idx, cols.partition(lengths))
        vec = _xyz(g["grf_x"][ks], g["grf_y"][ks]) * GRF_SCALE
        cols = rr.Arrows3D.columns(vectors=vec, origins=rel_f, colors=_tile(_GRF["total"], m), radii=np.full(m, 0.01))
        b.send("hip_frame/grf", idx, cols.partition(lengths))

        self._grf_lines(b, s, ks, logged, st_all, g, hx_all - x_offset, hy_all, params, vp)
        self._com_path(b, idx, logged, x_all, s["y"])
        self._series(b, s, idx, g, params)
        self._events(b, s, idx, params, vp, x_offset)

    def _grf_lines(
        self,
        b: _Batch,
        s: Mapping[str, np.ndarray],
        rows: np.ndarray,
        logged: np.ndarray,
        st_all: np.ndarray,
        g: Mapping[str, np.ndarray],
        hx: np.ndarray,
        hy: np.ndarray,
        params: TSLIPParams,
        vp: VirtualPoint,
    ) -> None:
        """Fig. 4: each logged stance sample's GRF line from the foot in the hip frame; a row shows those so far."""
        if rows.size == 0:
            return
        mag = np.hypot(g["grf_x"], g["grf_y"])
        lines = logged[::GRF_LINE_STRIDE]
        lines = lines[st_all[lines] & (mag[lines] > 1.0)]  # below 1 N the GRF has no usable direction
        length = params.l0 + params.r_hc + abs(vp.r_vp) + 0.3  # m: reaches past the VP
        ox, oy = s["foot_x"][lines] - hx[lines], s["foot_y"][lines] - hy[lines]
        ux, uy = g["grf_x"][lines] / mag[lines], g["grf_y"][lines] / mag[lines]
        strips = np.stack([_xyz(ox, oy), _xyz(ox + length * ux, oy + length * uy)], axis=1)
        # the GRF's moment about the CoM: > 0 turns the trunk CCW (backward)
        moment = (s["foot_x"] - s["x"])[lines] * g["grf_y"][lines] - (s["foot_y"] - s["y"])[lines] * g["grf_x"][lines]
        colours = np.where((moment > 0.0)[:, None], np.asarray(_CCW, np.uint8), np.asarray(_CW, np.uint8))
        counts = np.searchsorted(lines, rows, side="right")
        sel = np.concatenate([np.arange(c, dtype=np.int64) for c in counts])
        cols = rr.LineStrips3D.columns(strips=strips[sel], colors=colours[sel], radii=np.full(sel.size, -0.5))
        b.send("hip_frame/grf_lines", rows, cols.partition(counts))

    def _com_path(self, b: _Batch, idx: np.ndarray, logged: np.ndarray, x: np.ndarray, y: np.ndarray) -> None:
        """The CoM path of the step up to each logged row (one entity per step keeps earlier steps drawn)."""
        counts = np.searchsorted(logged, idx, side="right")
        pts = _xyz(x[logged], y[logged])
        strips = [pts[:c] for c in counts]
        cols = rr.LineStrips3D.columns(strips=strips, colors=_tile(_EST, idx.size), radii=np.full(idx.size, 0.004))
        b.send(f"world/com_path/step_{b.step_index:04d}", idx, cols)

    def _series(
        self, b: _Batch, s: Mapping[str, np.ndarray], idx: np.ndarray, g: Mapping[str, np.ndarray], params: TSLIPParams
    ) -> None:
        """The time-series panels (cumulative works start at the step's first sample)."""
        pw = powers(s)
        t = s["t"]
        vals = {
            "trunk/theta_deg": np.degrees(s["theta"]),
            "trunk/theta_dot_deg_s": np.degrees(s["omega"]),
            "leg/l": s["l"],
            "leg/l_dot": s["ldot"],
            "leg_force/f_sp": s["f_spring"],
            "leg_force/f_dp": s["f_damper"],
            "leg_force/f_a": s["f_spring"] + s["f_damper"],
            "grf/x": g["grf_x"],
            "grf/y": g["grf_y"],
            "hip_torque/vp": s["tau_vp"],
            "hip_torque/pid": s["tau_pid"],
            "hip_torque/total": s["tau_vp"] + s["tau_pid"],
            "power/leg": pw["leg"],
            "power/hip": pw["hip"],
            "power/damper": pw["damper"],
            "work/leg": cumulative_work(pw["leg"], t),
            "work/hip": cumulative_work(pw["hip"], t),
            "work/damper": cumulative_work(pw["damper"], t),
            "energy/mechanical": mechanical_energy(s, params),
            "phase/stance": s["stance"],
        }
        for path, v in vals.items():
            b.send(f"series/{path}", idx, rr.Scalars.columns(scalars=np.asarray(v, dtype=np.float64)[idx]))

    def _events(
        self,
        b: _Batch,
        s: Mapping[str, np.ndarray],
        idx: np.ndarray,
        params: TSLIPParams,
        vp: VirtualPoint,
        x_offset: float,
    ) -> None:
        """TD/TO/apex text events, the estimated VP at take-off, the VP arm at the step's first sample."""
        rec, p, k = self.rec, b.prefix, b.step_index
        if idx.size and idx[0] == 0:
            b.at(0)
            arm = [[[0.0, 0.0, 0.0], [-vp.r_vp * math.sin(vp.theta_vp), vp.r_vp * math.cos(vp.theta_vp), 0.0]]]
            body, world = (arm, None) if vp.r_vp > 0 else (None, arm) if vp.r_vp < 0 else (None, None)
            for path, strip in (("world/trunk/vp_arm", body), ("world/com_frame/vp_arm", world)):
                if strip is None:
                    rec.log(f"{p}{path}", rr.Clear(recursive=False))
                else:
                    rec.log(f"{p}{path}", rr.LineStrips3D(strip, colors=[_VP], radii=0.006))
        wanted = set(idx.tolist())
        for name, rows in _event_rows(s).items():
            for r in rows:
                if int(r) not in wanted:
                    continue
                b.at(int(r))
                th = math.degrees(float(s["theta"][r]))
                if name == "touchdown":
                    psi = float(s["psi"][r])
                    text = (
                        f"step {k}: touch-down, trunk {th:.4f} deg, leg angle {90.0 - math.degrees(psi):.3f} deg, "
                        f"foot x {float(s['foot_x'][r]) + x_offset:.4f} m"
                    )
                elif name == "takeoff":
                    text = (
                        f"step {k}: take-off, trunk {th:.4f} deg, rate {math.degrees(float(s['omega'][r])):.3f} deg/s"
                    )
                    self._estimated_vp(b, s, params)
                else:
                    text = (
                        f"step {k}: apex, y {float(s['y'][r]):.4f} m, x_dot {float(s['vx'][r]):.4f} m/s, "
                        f"trunk {th:.4f} deg, rate {math.degrees(float(s['omega'][r])):.3f} deg/s"
                    )
                rec.log(f"{p}events/{name}", rr.TextLog(text, level="INFO"))
        rec.reset_time()

    def _estimated_vp(self, b: _Batch, s: Mapping[str, np.ndarray], params: TSLIPParams) -> None:
        """Least-squares VP of the stance in `s` (metrics.estimate_vp), in the hip frame and the CoM frame."""
        for path, frame in (("hip_frame/vp_estimated", "hip"), ("world/com_frame/vp_estimated", "com")):
            ex, ey = estimate_vp(s, params, frame)
            if math.isfinite(ex) and math.isfinite(ey):
                pts = rr.Points3D([[ex, ey, 0.0]], radii=0.035, colors=[_EST], labels=["VP est"])
                self.rec.log(f"{b.prefix}{path}", pts)
            else:
                self.rec.log(f"{b.prefix}{path}", rr.Clear(recursive=False))

    # --- end --------------------------------------------------------------------------------------------
    def close(self) -> None:
        """Flush, keep serving for `serve_seconds` (or until Ctrl-C) when serving, then close the sinks."""
        if self._closed:
            return
        self._closed = True
        self._flush_live()
        try:
            self.rec.flush(timeout_sec=FLUSH_TIMEOUT)
        except RuntimeError as e:
            self.rec.disconnect()
            where = self.urls.get("viewer", "a sink")
            raise ValueError(f"rerun: {where} did not take the recording ({e})") from None
        if "grpc" in self.urls:
            secs = self.sinks.serve_seconds
            try:
                if secs is None:
                    print("tslip: serving until Ctrl-C", file=self.out)
                    while True:
                        time.sleep(0.5)
                else:
                    time.sleep(max(0.0, secs))
            except KeyboardInterrupt:
                pass
        self.rec.disconnect()
        if self.rrd is not None:
            print(f"tslip: wrote the Rerun recording {self.rrd} (open it with: rerun {self.rrd})", file=self.out)


_FIELD = {name: i for i, name in enumerate(SERIES_FIELDS)}


# --- descriptions -------------------------------------------------------------------------------------------
def record_markdown(rec: Mapping[str, Any]) -> str:
    """A gait's JSON record (results.gait_record) as the markdown of the `info` panel."""
    p = rec.get("params", {})
    lines = [
        f"# {p.get('speed', '?')} m/s, r_VP {p.get('r_vp', '?')} m, lean {p.get('lean_deg', '?')} deg forward",
        "",
        f"status **{rec.get('status')}**"
        + (f" ({rec['reason']})" if rec.get("reason") else "")
        + f", method {rec.get('method')}",
        "",
        "| parameter | value |",
        "|---|---|",
    ]
    lines += [f"| {k} | {v} |" for k, v in p.items()]
    for key in ("theta_td_deg", "theta_vp_deg", "floquet_abs_max"):
        if rec.get(key) is not None:
            lines.append(f"| {key} | {rec[key]:.6g} |")
    metrics = rec.get("metrics") or {}
    if metrics:
        lines += ["", "| metric | value |", "|---|---|"]
        lines += [f"| {k} | {'-' if v is None else format(v, '.5g')} |" for k, v in metrics.items()]
    return "\n".join(lines) + "\n"


# --- saved results (tslip view) -----------------------------------------------------------------------------
def view_results(
    results_dir: str | Path,
    selectors: Sequence[str] | None,
    sinks: SinkOptions,
    *,
    decimation: int = DEFAULT_DECIMATION,
    steps: int = DEFAULT_STEPS,
    recording_id: str | None = None,
    stream: TextIO | None = None,
) -> list[SavedCondition]:
    """Saved steady steps -> one recording (no simulation). Several conditions go under conditions/<id>/."""
    conds = [load_steady(cid, folder) for cid, folder in select_conditions(results_dir, selectors)]
    if len(conds) == 1:
        prefixes = [""]
    else:
        prefixes = [f"conditions/{rr.escape_entity_path_part(c.condition_id)}/" for c in conds]
    logger = RerunLogger(
        sinks,
        decimation=decimation,
        steps=steps,
        prefixes=prefixes,
        recording_id=recording_id,
        fallback_rrd=Path(results_dir) / "recording.rrd",
        stream=stream,
    )
    with logger:
        for c, prefix in zip(conds, prefixes, strict=True):
            logger.log_info(prefix, f"condition `{c.condition_id}`\n\n" + record_markdown(c.record))
            logger.log_steady(c.step, c.params, prefix=prefix)
    return conds
