"""What a recording shows of a step of a model with several legs (the biped), and which drawing a step gets.

Each leg is drawn in its own colour (`entities.LEG_COLOURS`) with the monopod's functions of `draw` run on that
leg's view of the series (`core.series.leg_series`) under the leg's own paths; besides them: the total GRF (the
sum over the legs in stance) at the point it acts at, the step's estimated VP from every stance GRF line of both
legs, the time series per leg and summed, and the contact events per leg (`events/touchdown_right`, ...). The
monopod keeps its own drawing (`draw.send_rows`) and its entity paths. Like `draw`, this only reads the series.

A steady step repeated in a recording is a period of a symmetric gait with the legs exchanged (the legs swap at
every step, `analysis.section`): copy k draws leg i with the fields of leg (i + k) mod n of the saved step.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np
import rerun as rr

from ...analysis.metrics import cumulative_work, mechanical_energy, powers
from ...controllers.virtual_point import VirtualPoint
from ...core.layout import MODELS, MONOPOD, LegNames, ModelVariant
from ...core.params import TSLIPParams
from ...core.series import LEG_FIELDS, leg_series, series_fields
from ...study.storage import SavedStep
from .draw import (
    Batch,
    Rows,
    Series,
    _tile,
    _xyz,
    decimated_rows,
    event_text,
    log_estimated_vp,
    log_vp_arm,
    send_com_path,
    send_frames,
    send_grf,
    send_grf_lines,
    send_hip_frame,
    send_leg,
    send_rows,
    send_vp_target,
)
from .entities import GRF, GRF_SCALE, LEG, LEG_COLOURS, LEGS_SUM_SERIES, SERIES, VP, Colour, leg_series_styles


# --- which model, which rows ----------------------------------------------------------------------------------
def model_of(fields: Iterable[str]) -> ModelVariant:
    """The model whose series these fields are (`core.series.series_fields` of its legs); the one with the most
    legs if several fit. ValueError when none does."""
    names = set(fields)
    missing = {v.name: [f for f in series_fields(suffixes(v)) if f not in names] for v in MODELS.values()}
    fits = [v for v in MODELS.values() if not missing[v.name]]
    if fits:
        return max(fits, key=lambda v: v.n_legs)
    nearest = min(missing, key=lambda name: len(missing[name]))
    raise ValueError(
        f"not the series of a model of this package ({', '.join(MODELS)}): "
        f"the {nearest}'s fields lack {', '.join(missing[nearest])}"
    )


def suffixes(variant: ModelVariant) -> tuple[str, ...]:
    return tuple(leg.suffix for leg in variant.legs)


def legs_event_rows(s: Series, legs: Sequence[LegNames]) -> dict[str, np.ndarray]:
    """Sample indices of the events, named as the machine names them: each leg's touch-down (its first stance
    sample) and take-off (its first sample off the ground), none at the step's first sample (the step starts in
    that phase), and the section that ends the step, `apex` (the last sample)."""
    out: dict[str, np.ndarray] = {}
    for leg in legs:
        st = s["stance" + leg.suffix] > 0
        prev = np.concatenate([st[:1], st[:-1]])
        out["touchdown" + leg.suffix] = np.flatnonzero(st & ~prev)
        out["takeoff" + leg.suffix] = np.flatnonzero(~st & prev)
    out["apex"] = np.array([s["t"].size - 1], dtype=np.int64)
    return out


def logged_rows(s: Series, decimation: int) -> np.ndarray:
    """The rows a recording logs of a step of any model (`draw.decimated_rows` with that model's events)."""
    variant = model_of(s)
    events = None if variant is MONOPOD else legs_event_rows(s, variant.legs)
    return decimated_rows(s, decimation, events)


def turned(record: SavedStep, k: int) -> SavedStep:
    """Copy k of a repeated steady step: leg i takes the fields of leg (i + k) mod n (the monopod's unchanged)."""
    variant = model_of(record.series)
    n = variant.n_legs
    if k % n == 0:
        return record
    sx = suffixes(variant)
    series = dict(record.series)
    for i, to in enumerate(sx):
        frm = sx[(i + k) % n]
        series.update({f + to: record.series[f + frm] for f in LEG_FIELDS})
    return replace(record, series=series)


def model_label(s: Series | None) -> str:
    """The model of a step's series for the info panel: '' for the monopod (or no series), else its name and legs."""
    variant = MONOPOD if s is None else model_of(s)
    if variant is MONOPOD:
        return ""
    return f"{variant.name} (legs {', '.join(leg.label for leg in variant.legs)})"


def series_styles(s: Series | None) -> tuple[tuple[str, str, Colour], ...]:
    """The time-series styles (entity under series/, name, colour) of the recording of a step with the series `s`
    (the monopod's for None: a gait without a step)."""
    variant = MONOPOD if s is None else model_of(s)
    if variant is MONOPOD:
        return SERIES
    return LEGS_SUM_SERIES + tuple(style for leg in variant.legs for style in leg_series_styles(leg.label))


def send_step(
    b: Batch,
    s: Series,
    idx: np.ndarray,
    logged: np.ndarray,
    params: TSLIPParams,
    vp: VirtualPoint,
    x_offset: float,
) -> None:
    """Rows idx of a step of any model: the monopod's drawing, or the legs' (`LegsRows`)."""
    variant = model_of(s)
    if variant is MONOPOD:
        send_rows(b, Rows(s, idx, logged, params, vp, x_offset))
    else:
        send_legs_rows(b, LegsRows(s, variant.legs, idx, logged, params, vp, x_offset))


# --- the sum of the legs' GRF ---------------------------------------------------------------------------------
def total_grf(grfs: Sequence[Mapping[str, np.ndarray]], feet: Sequence[tuple[np.ndarray, np.ndarray]]) -> dict:
    """The sum of the legs' GRF (`metrics.grf_parts` of each leg, zero off the ground) and the point it acts at.

    The point lies on the sum's line of action (its moment about the origin is the sum of the legs' moments) at
    the height of the feet weighted by their vertical forces: on level ground the centre of pressure, in single
    stance the stance foot. Where the sum carries no vertical force the point is NaN.

    Returns:
        grf_x, grf_y (N), point_x, point_y (m, in the frame of `feet`).
    """
    gx = sum(g["grf_x"] for g in grfs)
    gy = sum(g["grf_y"] for g in grfs)
    moment = sum(fx * g["grf_y"] - fy * g["grf_x"] for g, (fx, fy) in zip(grfs, feet, strict=True))
    lift = sum(fy * g["grf_y"] for g, (_, fy) in zip(grfs, feet, strict=True))
    loaded = gy > 0.0
    safe = np.where(loaded, gy, 1.0)
    py = np.where(loaded, lift / safe, math.nan)
    px = np.where(loaded, (moment + py * gx) / safe, math.nan)
    return {"grf_x": gx, "grf_y": gy, "point_x": px, "point_y": py}


def pooled(views: Sequence[Series]) -> dict[str, np.ndarray]:
    """The legs' views end to end, as one list of samples: `metrics.estimate_vp` of it pools every leg's GRF
    lines into one least-squares point."""
    return {k: np.concatenate([v[k] for v in views]) for k in views[0]}


def spring_energy(view: Series, params: TSLIPParams) -> np.ndarray:
    """The leg spring's energy (J), zero off the ground (as in `metrics.mechanical_energy`)."""
    return np.where(view["stance"] > 0, 0.5 * params.k * (params.l0 - view["l"]) ** 2, 0.0)


def legs_mechanical_energy(views: Sequence[Series], params: TSLIPParams) -> np.ndarray:
    """The trunk's kinetic and potential energy and every stance leg's spring energy (J)."""
    return mechanical_energy(views[0], params) + sum(spring_energy(v, params) for v in views[1:])


# --- sending --------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class LegsRows:
    """Rows `idx` of a step of a model with several legs (`legs`, in field order); `logged`, `x_offset` as in
    `draw.Rows`."""

    s: Series
    legs: tuple[LegNames, ...]
    idx: np.ndarray
    logged: np.ndarray
    params: TSLIPParams
    vp: VirtualPoint
    x_offset: float

    @cached_property
    def each(self) -> dict[str, Rows]:
        """Each leg's rows, by label: `draw.Rows` of that leg's view of the series."""
        return {
            leg.label: Rows(leg_series(self.s, leg.suffix), self.idx, self.logged, self.params, self.vp, self.x_offset)
            for leg in self.legs
        }

    @property
    def trunk(self) -> Rows:
        """Rows of the first leg's view, for what only reads the trunk's fields."""
        return self.each[self.legs[0].label]

    @cached_property
    def stance(self) -> np.ndarray:
        """Whether any leg is on the ground, all rows."""
        return np.logical_or.reduce([r.stance for r in self.each.values()])

    @cached_property
    def total(self) -> dict[str, np.ndarray]:
        """`total_grf` of the legs, all rows (the point unshifted)."""
        rows = list(self.each.values())
        return total_grf([r.grf for r in rows], [(r.s["foot_x"], r.s["foot_y"]) for r in rows])


def send_legs_rows(b: Batch, r: LegsRows) -> None:
    """Everything a row of a step of a model with several legs shows, for rows r.idx."""
    send_frames(b, r.trunk)
    send_vp_target(b, r.trunk)
    for label, leg in r.each.items():
        colour = LEG_COLOURS.get(label, LEG)
        send_leg(b, leg, f"world/legs/{label}", f"world/legs/{label}/foot", colour, 0.008, 0.004, colour)
        send_grf(b, leg, f"world/grf/{label}", colour)
        send_hip_frame(b, leg, f"hip_frame/legs/{label}", colour, vp_target=False)
        send_grf_lines(b, leg, f"hip_frame/legs/{label}/grf_lines")
    send_total_grf(b, r)
    send_hip_vp_target(b, r)
    send_com_path(b, r.trunk)
    send_legs_series(b, r)
    send_legs_events(b, r)


def send_total_grf(b: Batch, r: LegsRows) -> None:
    """The sum of the stance legs' GRF at the point it acts at (rows with a leg on the ground and a load)."""
    g = r.total
    shown = r.stance[r.idx] & np.isfinite(g["point_x"][r.idx])
    ks = r.idx[shown]
    m = ks.size
    cols = rr.Arrows3D.columns(
        vectors=_xyz(g["grf_x"][ks], g["grf_y"][ks]) * GRF_SCALE,
        origins=_xyz(g["point_x"][ks] + r.x_offset, g["point_y"][ks]),
        colors=_tile(GRF["total"], m),
        radii=np.full(m, 0.014),
    )
    b.send("world/grf/total", r.idx, cols.partition(shown.astype(np.int64)))


def send_hip_vp_target(b: Batch, r: LegsRows) -> None:
    """The target VP relative to the hip, while a leg is on the ground (both legs share the hip)."""
    t = r.trunk
    shown = r.stance[r.idx]
    ks = r.idx[shown]
    hx, hy = t.hip
    rel = t.vp_points[shown] - _xyz(hx[ks] + r.x_offset, hy[ks])
    cols = rr.Points3D.columns(positions=rel, colors=_tile(VP, ks.size), radii=np.full(ks.size, 0.025))
    b.send("hip_frame/vp_target", r.idx, cols.partition(shown.astype(np.int64)))


def send_legs_series(b: Batch, r: LegsRows) -> None:
    """The trunk's series, each leg's under series/legs/<leg>/, and the legs' sums (the total GRF, the powers,
    the works since the step's first sample, the mechanical energy)."""
    s, t = r.s, r.s["t"]
    vals: dict[str, np.ndarray] = {
        "trunk/theta_deg": np.degrees(s["theta"]),
        "trunk/theta_dot_deg_s": np.degrees(s["omega"]),
        "grf/x": r.total["grf_x"],
        "grf/y": r.total["grf_y"],
    }
    sums = {k: np.zeros_like(t) for k in ("leg", "hip", "damper")}
    for label, leg in r.each.items():
        v, g, pw = leg.s, leg.grf, powers(leg.s)
        works = {k: cumulative_work(pw[k], t) for k in sums}
        for k in sums:
            sums[k] = sums[k] + pw[k]
        per_leg = {
            "l": v["l"],
            "l_dot": v["ldot"],
            "leg_force/f_sp": v["f_spring"],
            "leg_force/f_dp": v["f_damper"],
            "leg_force/f_a": v["f_spring"] + v["f_damper"],
            "grf/x": g["grf_x"],
            "grf/y": g["grf_y"],
            "hip_torque/vp": v["tau_vp"],
            "hip_torque/pid": v["tau_pid"],
            "hip_torque/total": v["tau_vp"] + v["tau_pid"],
            **{f"power/{k}": pw[k] for k in sums},
            **{f"work/{k}": works[k] for k in sums},
            "stance": v["stance"],
        }
        vals.update({f"legs/{label}/{k}": x for k, x in per_leg.items()})
    vals.update({f"power/{k}": p for k, p in sums.items()})
    vals.update({f"work/{k}": cumulative_work(p, t) for k, p in sums.items()})
    vals["energy/mechanical"] = legs_mechanical_energy([leg.s for leg in r.each.values()], r.params)
    for path, x in vals.items():
        b.send(f"series/{path}", r.idx, rr.Scalars.columns(scalars=np.asarray(x, dtype=np.float64)[r.idx]))


def send_legs_events(b: Batch, r: LegsRows) -> None:
    """The VP arm at the step's first sample; each leg's touch-down and take-off and the section as text events;
    the estimated VP of the step (every stance GRF line of every leg) at the section."""
    if r.idx.size and r.idx[0] == 0:
        b.at(0)
        log_vp_arm(b, r.vp)
    wanted = set(r.idx.tolist())
    events = legs_event_rows(r.s, r.legs)
    for name, rows in events.items():
        kind, _, label = name.partition("_")
        view = r.each[label].s if label else r.trunk.s
        for row in rows:
            if int(row) not in wanted:
                continue
            b.at(int(row))
            if name == "apex":
                log_estimated_vp(b, pooled([leg.s for leg in r.each.values()]), r.params)
            text = event_text(kind, view, int(row), b.step_index, r.x_offset, label)
            b.log(f"events/{name}", rr.TextLog(text, level="INFO"))
    b.rec.reset_time()
