"""What the walking figures read off a saved biped walking step: the legs, one stride of each leg's GRF and the
trunk pitch, and the double supports in it; and the grid's conditions without a gait.

A saved walking step goes from one section (the trailing leg vertical, VLO) to the next: the lead leg touches
down at t_td, the trailing leg takes off at t_to, and at the step's end the lead leg is vertical. The legs swap
at every step of the symmetric gait, so a stride (two steps, from the lead leg's touch-down to its next) is the
step, then the step with the legs' fields swapped, cut to start at t_td.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...analysis.metrics import grf_parts
from ...core.layout import model_variant
from ...core.params import TSLIPParams
from ...core.series import LEG_FIELDS, leg_series
from ...data import paper_value
from ...study.storage import StudyData
from .data import same

LEG_SUFFIXES = tuple(leg.suffix for leg in model_variant("biped").legs)  # ("_right", "_left"): leg 0, leg 1


@dataclass(frozen=True)
class WalkingStride:
    """One stride of a symmetric walking gait, from the lead leg's touch-down (t = 0) to its next (t = 2T).

    grf_x, grf_y: leg suffix -> GRF of that leg (N) per sample; double_support: the (start, end) times (s) of the
    stride's two double supports; lead: the suffix of the leg that touches down at t = 0.
    """

    t: np.ndarray
    theta: np.ndarray
    grf_x: dict[str, np.ndarray]
    grf_y: dict[str, np.ndarray]
    double_support: tuple[tuple[float, float], tuple[float, float]]
    lead: str
    step_time: float

    @property
    def phase_pct(self) -> np.ndarray:
        """The samples' time in % of the stride."""
        return self.t / (2.0 * self.step_time) * 100.0

    def total(self, axis: str) -> np.ndarray:
        """The sum of the legs' GRF (N) along 'x' or 'y'."""
        per_leg = self.grf_x if axis == "x" else self.grf_y
        return np.sum(list(per_leg.values()), axis=0)


def lead_leg(series: dict[str, np.ndarray]) -> str:
    """The suffix of the leg that touches down in the step: the one off the ground at the step's start (VLO)."""
    off = [s for s in LEG_SUFFIXES if f"stance{s}" in series and not series[f"stance{s}"][0] > 0]
    if len(off) != 1:
        raise ValueError("not a walking step of the biped: expected exactly one leg off the ground at its start")
    return off[0]


def swapped(series: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The step with the legs' fields exchanged (the next step of a symmetric gait, its time unchanged)."""
    out = dict(series)
    a, b = LEG_SUFFIXES  # two legs
    for f in LEG_FIELDS:
        out[f + a], out[f + b] = series[f + b], series[f + a]
    return out


def walking_stride(series: dict[str, np.ndarray], params: TSLIPParams) -> WalkingStride:
    """The stride of a saved walking step (module docstring); each leg's GRF by `metrics.grf_parts`."""
    t = np.asarray(series["t"], dtype=np.float64)
    T, t_td, t_to = float(series["t_end"]), float(series["t_td"]), float(series["t_to"])
    lead = lead_leg(series)
    i_td = int(np.searchsorted(t, t_td))
    steps = (series, swapped(series), series)
    pieces = (slice(i_td, None), slice(1, None), slice(1, i_td + 1))  # t_td..T, the swapped step, 0..t_td
    time = np.concatenate([t[pieces[k]] + k * T - t_td for k in range(3)])
    theta = np.concatenate([np.asarray(series["theta"])[sl] for sl in pieces])
    grf_x, grf_y = {}, {}
    for leg in LEG_SUFFIXES:
        gx, gy = [], []
        for s, sl in zip(steps, pieces, strict=True):
            g = grf_parts(leg_series(s, leg), params)
            gx.append(g["grf_x"][sl])
            gy.append(g["grf_y"][sl])
        grf_x[leg], grf_y[leg] = np.concatenate(gx), np.concatenate(gy)
    ds = t_to - t_td
    return WalkingStride(time, theta, grf_x, grf_y, ((0.0, ds), (T, T + ds)), lead, T)


def human_excursion_band_deg() -> tuple[float, float]:
    """The human trunk's pitch excursion, peak to peak (deg): the paper's "oscillations of up to ±2–6° in the
    sagittal plane" (Sec. I) is an amplitude about the mean, so the range max θ − min θ that `excursion_deg`
    measures is twice it, 4–12°."""
    return 2.0 * paper_value("human_trunk_amplitude_min_deg"), 2.0 * paper_value("human_trunk_amplitude_max_deg")


def no_gait(study: StudyData, speed: float | None = None) -> list[dict]:
    """The grid's rows without a gait (at one speed, or all)."""
    return [
        r
        for r in study.rows
        if r.get("status") != "ok" and (speed is None or same(r.get("speed"), speed)) and r.get("r_vp") is not None
    ]


def column_vs_radius(study: StudyData, speed: float, key: str) -> tuple[np.ndarray, np.ndarray]:
    """(r_VP, values) of one column at one speed, over the conditions that have a gait and a value."""
    pts = sorted(
        (float(r["r_vp"]), float(r[key]))
        for r in study.rows
        if same(r.get("speed"), speed) and r.get("status") == "ok" and isinstance(r.get(key), float)
    )
    return np.array([p[0] for p in pts]), np.array([p[1] for p in pts])
