"""What a recording shows of a step: the static scene, and the per-sample content sent in column batches.

`send_rows` sends chosen rows of a step's series (all samples of the step so far): the trunk and its frames,
the leg, the GRF and its parts, the hip-frame GRF pattern, the CoM path, the time series, the events and the
estimated VP. It only reads the series (metrics.grf_parts, powers, ...); nothing here touches a simulation.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
import rerun as rr

from ...analysis.metrics import cumulative_work, estimate_vp, grf_parts, leg_geometry, mechanical_energy, powers
from ...controllers.virtual_point import VirtualPoint, virtual_point_position
from ...core.params import TSLIPParams
from .entities import (
    CCW,
    CW,
    ESTIMATE,
    GREY,
    GRF,
    GRF_LINE_STRIDE,
    GRF_SCALE,
    LEG,
    SERIES,
    TRUNK,
    TRUNK_TOP,
    VIEW_HALF_WIDTH,
    VP,
    Colour,
)

Series = Mapping[str, np.ndarray]


# --- which rows -----------------------------------------------------------------------------------------------
def event_rows(s: Series) -> dict[str, np.ndarray]:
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


def decimated_rows(s: Series, decimation: int, events: Mapping[str, np.ndarray] | None = None) -> np.ndarray:
    """Rows to log: every `decimation`-th sample, the last one and every event sample (both take-off rows);
    `events` are the event rows (the monopod's `event_rows` by default)."""
    n = s["t"].size
    rows = [np.arange(0, n, decimation), [n - 1]]
    for r in (event_rows(s) if events is None else events).values():
        rows.append(r)
        rows.append(r[r > 0] - 1)  # the sample before the event: last of flight at TD, last of stance at TO
    return np.unique(np.concatenate(rows).astype(np.int64))


# --- sending --------------------------------------------------------------------------------------------------
def _xyz(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Planar points as 3-D rows in the z = 0 plane."""
    return np.column_stack([x, y, np.zeros_like(x)])


def _tile(colour: Colour, n: int) -> np.ndarray:
    return np.tile(np.asarray(colour, dtype=np.uint8), (n, 1))


def _ns(t: np.ndarray) -> np.ndarray:
    """Seconds -> the timeline's nanoseconds, rounded in one place (columns and single logs must agree)."""
    return np.round(np.asarray(t, dtype=np.float64) * 1e9).astype(np.int64).astype("timedelta64[ns]")


@dataclass(frozen=True)
class Batch:
    """Where the rows of one step go: builds the timeline columns of any subset of them."""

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

    def log(self, path: str, entity: Any) -> None:
        self.rec.log(f"{self.prefix}{path}", entity)


@dataclass(frozen=True)
class Rows:
    """Rows `idx` of a step's series `s` and the geometry they are drawn with; `logged` are all rows of the
    step logged so far (a superset of `idx`). World x is shifted forward by `x_offset` (repeated steps)."""

    s: Series
    idx: np.ndarray
    logged: np.ndarray
    params: TSLIPParams
    vp: VirtualPoint
    x_offset: float

    @cached_property
    def stance(self) -> np.ndarray:
        return self.s["stance"] > 0

    @cached_property
    def ks(self) -> np.ndarray:
        """The stance rows among idx."""
        return self.idx[self.stance[self.idx]]

    @cached_property
    def lengths(self) -> np.ndarray:
        """1 for a stance row, 0 for a flight row: a row of length 0 clears a stance-only entity."""
        return self.stance[self.idx].astype(np.int64)

    @cached_property
    def hip(self) -> tuple[np.ndarray, np.ndarray]:
        """Hip position, all rows (unshifted)."""
        hx, hy, *_ = leg_geometry(self.s, self.params)
        return hx, hy

    @cached_property
    def grf(self) -> dict[str, np.ndarray]:
        return grf_parts(self.s, self.params)

    @cached_property
    def vp_points(self) -> np.ndarray:
        """The target VP (world, shifted) at rows idx."""
        x, y, th = self.s["x"][self.idx] + self.x_offset, self.s["y"][self.idx], self.s["theta"][self.idx]
        n = self.idx.size
        vpos = np.array([virtual_point_position(x[i], y[i], th[i], self.vp) for i in range(n)]).reshape(n, 2)
        return _xyz(vpos[:, 0], vpos[:, 1])

    def feet(self, rows: np.ndarray) -> np.ndarray:
        return _xyz(self.s["foot_x"][rows] + self.x_offset, self.s["foot_y"][rows])


def send_rows(b: Batch, r: Rows) -> None:
    """Everything a row shows, for rows r.idx."""
    send_body(b, r)
    send_grf(b, r)
    send_hip_frame(b, r)
    send_grf_lines(b, r)
    send_com_path(b, r)
    send_series(b, r)
    send_events(b, r)


def send_body(b: Batch, r: Rows) -> None:
    """The trunk body frame, the non-rotating CoM frame, the leg, the foot and the target VP."""
    send_frames(b, r)
    send_leg(b, r)
    send_vp_target(b, r)


def send_frames(b: Batch, r: Rows) -> None:
    """The trunk body frame and the non-rotating CoM frame."""
    s, idx, n = r.s, r.idx, r.idx.size
    x, y, th = s["x"][idx] + r.x_offset, s["y"][idx], s["theta"][idx]
    quat = np.column_stack([np.zeros(n), np.zeros(n), np.sin(0.5 * th), np.cos(0.5 * th)])
    b.send("world/trunk", idx, rr.Transform3D.columns(translation=_xyz(x, y), quaternion=quat))
    b.send("world/com_frame", idx, rr.Transform3D.columns(translation=_xyz(x, y)))


def send_leg(
    b: Batch,
    r: Rows,
    leg: str = "world/leg",
    foot: str = "world/foot",
    colour: Colour = LEG,
    radius: float = 0.006,
    swing_radius: float | None = None,
    foot_colour: Colour | None = None,
) -> None:
    """The leg hip -> foot and the foot of r's leg (`swing_radius`: the leg's width off the ground, else `radius`;
    `foot_colour`: None leaves the foot the viewer's colour)."""
    idx, n = r.idx, r.idx.size
    hx, hy = r.hip
    legs = np.stack([_xyz(hx[idx] + r.x_offset, hy[idx]), r.feet(idx)], axis=1)
    radii = np.full(n, radius) if swing_radius is None else np.where(r.stance[idx], radius, swing_radius)
    b.send(leg, idx, rr.LineStrips3D.columns(strips=legs, colors=_tile(colour, n), radii=radii))
    colours = {} if foot_colour is None else {"colors": _tile(foot_colour, n)}
    b.send(foot, idx, rr.Points3D.columns(positions=r.feet(idx), radii=np.full(n, 0.03), **colours))


def send_vp_target(b: Batch, r: Rows) -> None:
    """The target VP in the world."""
    n = r.idx.size
    cols = rr.Points3D.columns(positions=r.vp_points, colors=_tile(VP, n), radii=np.full(n, 0.03))
    b.send("world/vp/target", r.idx, cols)


def send_grf(b: Batch, r: Rows, at: str = "world/grf", total: Colour = GRF["total"]) -> None:
    """The GRF and its parts at the foot, and the line foot -> target VP (stance only), under `at`; the GRF's
    own arrow in the colour `total`."""
    g, s, ks, m = r.grf, r.s, r.ks, r.ks.size
    feet = r.feet(ks)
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
            colors=_tile(total if name == "total" else GRF[name], m),
            radii=np.full(m, 0.012 if name == "total" else 0.008),
        )
        b.send(f"{at}/{name}", r.idx, cols.partition(r.lengths))
    f2v = np.stack([feet, r.vp_points[r.stance[r.idx]]], axis=1)
    cols = rr.LineStrips3D.columns(strips=f2v, colors=_tile(VP, m), radii=np.full(m, 0.004))
    b.send(f"{at}/foot_to_vp", r.idx, cols.partition(r.lengths))


def send_hip_frame(
    b: Batch, r: Rows, at: str = "hip_frame", total: Colour = GRF["total"], vp_target: bool = True
) -> None:
    """Foot, target VP (with `vp_target`) and current GRF (in the colour `total`) in the non-rotating hip frame
    (stance only), under `at`."""
    s, ks, m = r.s, r.ks, r.ks.size
    hx, hy = r.hip
    rel_f = _xyz(s["foot_x"][ks] - hx[ks], s["foot_y"][ks] - hy[ks])
    b.send(f"{at}/foot", r.idx, rr.Points3D.columns(positions=rel_f, radii=np.full(m, 0.02)).partition(r.lengths))
    if vp_target:
        rel_v = r.vp_points[r.stance[r.idx]] - _xyz(hx[ks] + r.x_offset, hy[ks])
        cols = rr.Points3D.columns(positions=rel_v, colors=_tile(VP, m), radii=np.full(m, 0.025))
        b.send(f"{at}/vp_target", r.idx, cols.partition(r.lengths))
    vec = _xyz(r.grf["grf_x"][ks], r.grf["grf_y"][ks]) * GRF_SCALE
    cols = rr.Arrows3D.columns(vectors=vec, origins=rel_f, colors=_tile(total, m), radii=np.full(m, 0.01))
    b.send(f"{at}/grf", r.idx, cols.partition(r.lengths))


def send_grf_lines(b: Batch, r: Rows, path: str = "hip_frame/grf_lines") -> None:
    """Fig. 4: each logged stance sample's GRF line from the foot in the hip frame; a row shows those so far."""
    rows = r.ks
    if rows.size == 0:
        return
    s, g, (hx, hy) = r.s, r.grf, r.hip
    mag = np.hypot(g["grf_x"], g["grf_y"])
    lines = r.logged[::GRF_LINE_STRIDE]
    lines = lines[r.stance[lines] & (mag[lines] > 1.0)]  # below 1 N the GRF has no usable direction
    length = r.params.l0 + r.params.r_hc + abs(r.vp.r_vp) + 0.3  # m: reaches past the VP
    ox, oy = s["foot_x"][lines] - hx[lines], s["foot_y"][lines] - hy[lines]
    ux, uy = g["grf_x"][lines] / mag[lines], g["grf_y"][lines] / mag[lines]
    strips = np.stack([_xyz(ox, oy), _xyz(ox + length * ux, oy + length * uy)], axis=1)
    # the GRF's moment about the CoM: > 0 turns the trunk CCW (backward)
    moment = (s["foot_x"] - s["x"])[lines] * g["grf_y"][lines] - (s["foot_y"] - s["y"])[lines] * g["grf_x"][lines]
    colours = np.where((moment > 0.0)[:, None], np.asarray(CCW, np.uint8), np.asarray(CW, np.uint8))
    counts = np.searchsorted(lines, rows, side="right")
    sel = np.concatenate([np.arange(c, dtype=np.int64) for c in counts])
    cols = rr.LineStrips3D.columns(strips=strips[sel], colors=colours[sel], radii=np.full(sel.size, -0.5))
    b.send(path, rows, cols.partition(counts))


def send_com_path(b: Batch, r: Rows) -> None:
    """The CoM path of the step up to each row (one entity per step keeps earlier steps drawn)."""
    n = r.idx.size
    counts = np.searchsorted(r.logged, r.idx, side="right")
    pts = _xyz(r.s["x"][r.logged] + r.x_offset, r.s["y"][r.logged])
    strips = [pts[:c] for c in counts]
    cols = rr.LineStrips3D.columns(strips=strips, colors=_tile(ESTIMATE, n), radii=np.full(n, 0.004))
    b.send(f"world/com_path/step_{b.step_index:04d}", r.idx, cols)


def send_series(b: Batch, r: Rows) -> None:
    """The time-series panels (cumulative works start at the step's first sample)."""
    s, g = r.s, r.grf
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
        "energy/mechanical": mechanical_energy(s, r.params),
        "phase/stance": s["stance"],
    }
    for path, v in vals.items():
        b.send(f"series/{path}", r.idx, rr.Scalars.columns(scalars=np.asarray(v, dtype=np.float64)[r.idx]))


# --- events ---------------------------------------------------------------------------------------------------
def send_events(b: Batch, r: Rows) -> None:
    """The VP arm at the step's first sample; TD/TO/apex text events and the estimated VP at take-off."""
    if r.idx.size and r.idx[0] == 0:
        b.at(0)
        log_vp_arm(b, r.vp)
    wanted = set(r.idx.tolist())
    for name, rows in event_rows(r.s).items():
        for row in rows:
            if int(row) not in wanted:
                continue
            b.at(int(row))
            if name == "takeoff":
                log_estimated_vp(b, r.s, r.params)
            b.log(f"events/{name}", rr.TextLog(event_text(name, r.s, int(row), b.step_index, r.x_offset), level="INFO"))
    b.rec.reset_time()


def event_text(name: str, s: Series, row: int, step: int, x_offset: float, leg: str = "") -> str:
    """The text of a touch-down, take-off or apex event, with the state there (`leg`: the label of the leg that
    lands or takes off, in a model with several)."""
    th = math.degrees(float(s["theta"][row]))
    rate = math.degrees(float(s["omega"][row]))
    of = f" of the {leg} leg" if leg else ""
    if name == "touchdown":
        angle = 90.0 - math.degrees(float(s["psi"][row]))
        return (
            f"step {step}: touch-down{of}, trunk {th:.4f} deg, leg angle {angle:.3f} deg, "
            f"foot x {float(s['foot_x'][row]) + x_offset:.4f} m"
        )
    if name == "takeoff":
        return f"step {step}: take-off{of}, trunk {th:.4f} deg, rate {rate:.3f} deg/s"
    return (
        f"step {step}: apex, y {float(s['y'][row]):.4f} m, x_dot {float(s['vx'][row]):.4f} m/s, "
        f"trunk {th:.4f} deg, rate {rate:.3f} deg/s"
    )


def log_vp_arm(b: Batch, vp: VirtualPoint) -> None:
    """CoM -> target VP: in the trunk frame for a VP above (it turns with the trunk), in the CoM frame below."""
    arm = [[[0.0, 0.0, 0.0], [-vp.r_vp * math.sin(vp.theta_vp), vp.r_vp * math.cos(vp.theta_vp), 0.0]]]
    body, world = (arm, None) if vp.r_vp > 0 else (None, arm) if vp.r_vp < 0 else (None, None)
    for path, strip in (("world/trunk/vp_arm", body), ("world/com_frame/vp_arm", world)):
        if strip is None:
            b.log(path, rr.Clear(recursive=False))
        else:
            b.log(path, rr.LineStrips3D(strip, colors=[VP], radii=0.006))


def log_estimated_vp(b: Batch, s: Series, params: TSLIPParams) -> None:
    """Least-squares VP of the stance in `s` (metrics.estimate_vp), in the hip frame and the CoM frame."""
    for path, frame in (("hip_frame/vp_estimated", "hip"), ("world/com_frame/vp_estimated", "com")):
        ex, ey = estimate_vp(s, params, frame)
        if math.isfinite(ex) and math.isfinite(ey):
            b.log(path, rr.Points3D([[ex, ey, 0.0]], radii=0.035, colors=[ESTIMATE], labels=["VP est"]))
        else:
            b.log(path, rr.Clear(recursive=False))


# --- the static scene -----------------------------------------------------------------------------------------
def log_static(
    rec: rr.RecordingStream,
    prefix: str,
    params: TSLIPParams,
    series: Sequence[tuple[str, str, Colour]] = SERIES,
) -> None:
    """What does not move: view coordinates, ground, the trunk's drawing in its frame, the styles of `series`
    (entity under series/, name, colour; the monopod's by default)."""

    def log(path: str, entity: Any) -> None:
        rec.log(f"{prefix}{path}", entity, static=True)

    for space in ("world", "hip_frame"):
        log(space, rr.ViewCoordinates.RIGHT_HAND_Y_UP)
    log("world/ground", rr.LineStrips3D([[[-1e3, 0.0, 0.0], [1e4, 0.0, 0.0]]], colors=[GREY], radii=0.005))
    body = [[[0.0, -params.r_hc, 0.0], [0.0, TRUNK_TOP, 0.0]]]
    log("world/trunk/body", rr.LineStrips3D(body, colors=[TRUNK], radii=0.025))
    log(
        "world/trunk/axis",
        rr.Arrows3D(vectors=[[0.0, 0.65, 0.0]], origins=[[0.0, 0.0, 0.0]], colors=[GREY], radii=0.006),
    )
    log("world/trunk/com", rr.Points3D([[0.0, 0.0, 0.0]], radii=0.035, colors=[ESTIMATE]))
    log("world/trunk/hip", rr.Points3D([[0.0, -params.r_hc, 0.0]], radii=0.03))
    # invisible corners the world view's eye tracks: its distance follows their extent (runner and ground)
    corners = [[-VIEW_HALF_WIDTH, -1.1 * params.l0, 0.0], [VIEW_HALF_WIDTH, 0.6, 0.0]]
    log("world/com_frame/view_target", rr.Points3D(corners, colors=[(0, 0, 0, 0)], radii=1e-4))
    log("hip_frame/hip", rr.Points3D([[0.0, 0.0, 0.0]], radii=0.02, labels=["H"]))
    for path, name, colour in series:
        log(f"series/{path}", rr.SeriesLines(names=name, colors=[colour]))
