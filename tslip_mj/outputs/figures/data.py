"""What the figures (and the report) read off a saved step's series and off the study's table.

Series helpers take the series of one saved apex-to-apex step (`SavedStep.series`: SERIES_FIELDS plus the
saved scalars t_td, t_to, t_end, r_vp, theta_vp); table helpers take a `StudyData`.
"""

from __future__ import annotations

import numpy as np

from ...analysis.metrics import cumulative_work, powers
from ...core.params import TSLIPParams
from ...study.storage import StudyData


# --- one step's series -------------------------------------------------------------------------------------------
def stance_mask(series: dict[str, np.ndarray]) -> np.ndarray:
    return np.asarray(series["stance"]) > 0


def stance_phase_pct(series: dict[str, np.ndarray]) -> np.ndarray:
    """Time of each stance sample in % of stance (0 = touch-down, 100 = take-off)."""
    st = stance_mask(series)
    t_td, t_to = float(series["t_td"]), float(series["t_to"])
    return (series["t"][st] - t_td) / (t_to - t_td) * 100.0


def stride_from_touchdown(series: dict[str, np.ndarray], n_steps: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """Trunk pitch (rad) over `n_steps` repeats of the periodic apex-to-apex step, from touch-down.

    Returns (phase in % of the stride of two steps, theta). The one-legged template's step repeats, so the
    stride of a biped is two copies of it.
    """
    t, th = np.asarray(series["t"]), np.asarray(series["theta"])
    T, t_td = float(series["t_end"]), float(series["t_td"])
    i_td = int(np.flatnonzero(stance_mask(series))[0])
    tau = np.concatenate([t[i_td:] - t_td, t[1 : i_td + 1] + T - t_td])
    one = np.concatenate([th[i_td:], th[1 : i_td + 1]])
    taus = np.concatenate([tau + k * T for k in range(n_steps)])
    ths = np.tile(one, n_steps)
    return taus / (2.0 * T) * 100.0, ths


def stance_energy(series: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Cumulative leg and hip work over stance (J) against % of stance, from touch-down."""
    st = stance_mask(series)
    pw = powers(series)
    t = series["t"][st]
    return {
        "phase": stance_phase_pct(series),
        "leg": cumulative_work(pw["leg"][st], t),
        "hip": cumulative_work(pw["hip"][st], t),
        "damper": cumulative_work(pw["damper"][st], t),
    }


def vp_target_hip_frame(series: dict[str, np.ndarray], params: TSLIPParams) -> tuple[float, float]:
    """Mean position (m) of the commanded VP over stance in the non-rotating hip frame."""
    st = stance_mask(series)
    th = series["theta"][st]
    r, th_vp = float(series["r_vp"]), float(series["theta_vp"])
    phi = th + th_vp if r > 0 else np.full_like(th, th_vp)
    vx = params.r_hc * -np.sin(th) + r * -np.sin(phi)
    vy = params.r_hc * np.cos(th) + r * np.cos(phi)
    return float(np.mean(vx)), float(np.mean(vy))


# --- the study's table -------------------------------------------------------------------------------------------
def same(a, b, tol: float = 1e-9) -> bool:
    """Two table values are the same number (None is never the same)."""
    return a is not None and b is not None and abs(float(a) - float(b)) < tol


def damping_law(study: StudyData) -> str:
    return next((str(r["damping"]) for r in study.rows if r.get("damping")), "bilinear")


def column_vs_speed(study: StudyData, r: float, key: str) -> tuple[np.ndarray, np.ndarray]:
    """(speeds, values) of one column at one r_VP, over the conditions that have a gait and a value."""
    pts = [
        (float(row["speed"]), float(row[key]))
        for row in study.rows
        if same(row.get("r_vp"), r) and row.get("status") == "ok" and isinstance(row.get(key), float)
    ]
    pts.sort()
    return np.array([p[0] for p in pts]), np.array([p[1] for p in pts])


def damping_per_speed(study: StudyData) -> tuple[np.ndarray, np.ndarray]:
    """(speeds, tuned c) over every row that has a c, whatever its status."""
    by = {}
    for row in study.rows:
        if isinstance(row.get("c"), float):
            by[float(row["speed"])] = float(row["c"])
    v = np.array(sorted(by))
    return v, np.array([by[x] for x in v])
