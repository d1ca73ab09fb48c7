"""The rows the claims read: the study table's, plus columns taken from each condition's saved series, and the
small selections and number formats that every evaluator and reading shares.

A row is a dict as `tslip_mj.study.tables.read_table` returns it (floats, strings, None for no value) with the
columns of SERIES_COLUMNS added by `augment_rows`.
"""

from __future__ import annotations

import math

import numpy as np

from ...analysis.metrics import estimate_vp
from ...study.storage import SavedCondition, StudyData
from ..figures.data import stance_energy, stance_mask

REL_TOL = 0.25  # a magnitude or ratio "matches the paper" within +-25 %
ANGLE_TOL_DEG = 2.0  # a touch-down angle matches within +-2 deg

SERIES_COLUMNS = (
    "hip_cum_min_J",  # most negative cumulative hip work over stance (J, <= 0)
    "hip_cum_min_phase_pct",  # where it is (% of stance)
    "hip_cum_max_phase_pct",  # where the cumulative hip work peaks (% of stance)
    "ms_phase_pct",  # mid-stance: max leg compression (% of stance)
    "omega_peak_stance_deg_s",  # stance angular rate of largest magnitude (deg/s, signed)
    "vp_est_trunk_r",  # least-squares VP of the GRF lines in the trunk frame (m, signed like vp_est_r)
    "stance_pitch_range_deg",  # max theta - min theta over stance (deg)
)


# --- the series-derived columns --------------------------------------------------------------------------------
def in_trunk_frame(series: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The step seen from the trunk: the CoM at the origin, every position turned by -theta, the leg angle
    psi - theta (so the GRF, a function of psi, turns with it). `estimate_vp(..., 'com')` of this series is the
    least-squares VP in the trunk (body) frame, where a VP above the CoM is fixed."""
    th = series["theta"]
    c, s = np.cos(th), np.sin(th)
    fx, fy = series["foot_x"] - series["x"], series["foot_y"] - series["y"]
    out = dict(series)
    out["x"], out["y"] = np.zeros_like(th), np.zeros_like(th)
    out["foot_x"], out["foot_y"] = c * fx + s * fy, -s * fx + c * fy
    out["psi"] = series["psi"] - th
    return out


def signed_radius(x: float, y: float) -> float:
    """|(x, y)| with the sign of y (> 0: above the CoM), as the table's vp_est_r."""
    return math.copysign(math.hypot(x, y), y) if math.isfinite(x) else math.nan


def series_columns(cond: SavedCondition) -> dict[str, float]:
    """The series-derived columns of one condition with a gait (see SERIES_COLUMNS)."""
    s = cond.series
    st = stance_mask(s)
    e = stance_energy(s)
    i_min, i_max = int(np.argmin(e["hip"])), int(np.argmax(e["hip"]))
    om = np.degrees(s["omega"][st])
    th = np.degrees(s["theta"][st])
    return {
        "hip_cum_min_J": float(min(e["hip"].min(), 0.0)),
        "hip_cum_min_phase_pct": float(e["phase"][i_min]),
        "hip_cum_max_phase_pct": float(e["phase"][i_max]),
        "ms_phase_pct": float(e["phase"][int(np.argmin(s["l"][st]))]),
        "omega_peak_stance_deg_s": float(om[int(np.argmax(np.abs(om)))]),
        "vp_est_trunk_r": signed_radius(*estimate_vp(in_trunk_frame(s), cond.params, "com")),
        "stance_pitch_range_deg": float(th.max() - th.min()),
    }


def augment_rows(study: StudyData) -> list[dict]:
    """The table rows, each with the series-derived columns (None where the condition has no series)."""
    out = []
    for row in study.rows:
        row = dict(row)
        cond = study.condition(str(row["condition_id"])) if row.get("status") == "ok" else None
        extra = series_columns(cond) if cond is not None and cond.ok else dict.fromkeys(SERIES_COLUMNS)
        row.update(extra)
        out.append(row)
    return out


# --- selections --------------------------------------------------------------------------------------------------
def with_gait(rows: list[dict], *keys: str) -> list[dict]:
    """Rows with a gait and a value in every key."""
    return [r for r in rows if r.get("status") == "ok" and all(isinstance(r.get(k), float) for k in keys)]


def by_condition(rows: list[dict]) -> dict[tuple[float, float], dict]:
    """The rows keyed by (speed, r_VP), rounded to 1e-6."""
    return {(round(r["speed"], 6), round(r["r_vp"], 6)): r for r in rows}


def above_below_pairs(rows: list[dict], *keys: str) -> list[tuple[dict, dict]]:
    """(above, below) rows at the same speed and the same |r_VP| > 0, sorted by speed then |r_VP|."""
    at = by_condition(with_gait(rows, *keys))
    return [(r, at[(v, -rv)]) for (v, rv), r in sorted(at.items()) if rv > 0 and (v, -rv) in at]


def curves_of(rows: list[dict], key: str, over: str = "speed") -> dict[float, list[tuple[float, float]]]:
    """Per r_VP (over='speed') or per speed (over='r_vp'): the sorted (x, value) points of one column."""
    other = "r_vp" if over == "speed" else "speed"
    out: dict[float, list[tuple[float, float]]] = {}
    for r in with_gait(rows, key):
        out.setdefault(round(r[other], 6), []).append((r[over], r[key]))
    return {k: sorted(v) for k, v in sorted(out.items())}


def increasing(values: list[float]) -> bool:
    """Strictly increasing, with at least two values."""
    return len(values) >= 2 and all(b > a for a, b in zip(values, values[1:], strict=False))


def near(ours: float, paper: float, rel: float = REL_TOL) -> bool:
    return math.isfinite(ours) and abs(ours - paper) <= rel * abs(paper)


# --- formats -----------------------------------------------------------------------------------------------------
def fmt(x: float | None, nd: int = 1) -> str:
    return "–" if x is None or not math.isfinite(x) else f"{x:.{nd}f}"


def span(vals: list[float], nd: int = 1) -> str:
    """'min … max' of the values, or '–' for none."""
    return f"{min(vals):.{nd}f} … {max(vals):.{nd}f}" if vals else "–"


def speed_list(speeds: list[float]) -> str:
    """'4, 5, 6' (the speeds as the report prints them)."""
    return ", ".join(f"{v:g}" for v in sorted(speeds))
