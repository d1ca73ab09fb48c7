"""Tables of readings the paper leaves open (which touch-down angle, which duty factor, which excursion and
angular velocity), why the excursion falls with speed, and why the estimated VP above the CoM misses its target.
Each is a pure function of the rows."""

from __future__ import annotations

import math
from collections.abc import Callable

from ...analysis.damping import DutyFactorBand, duty_factor_band
from .rows import ANGLE_TOL_DEG, by_condition, span, with_gait

VP_TOL = 1e-3  # m: an estimated VP "lands on the target" within 1 mm


# --- the readings the paper leaves open ------------------------------------------------------------------------
def touchdown_readings(rows: list[dict]) -> dict[str, dict[float, tuple[float, float, float, float]]]:
    """Touch-down angle at the slowest and fastest speed per r_VP, under three readings (deg).

    'ground': theta_L, the leg from the ground (the package's definition);
    'theta_L - theta_trunk': the leg angle in a frame turned by minus the trunk pitch;
    'theta_L + theta_trunk': the angle between the leg and the trunk's forward perpendicular (CCW convention).
    Returns {reading: {r_vp: (v_min, angle(v_min), v_max, angle(v_max))}}.
    """
    out: dict[str, dict[float, tuple[float, float, float, float]]] = {}
    readings: dict[str, Callable[[dict], float]] = {
        "ground": lambda r: r["theta_td_deg"],
        "theta_L - theta_trunk": lambda r: r["theta_td_deg"] - r["trunk_theta_td_deg"],
        "theta_L + theta_trunk": lambda r: r["theta_td_deg"] + r["trunk_theta_td_deg"],
    }
    ok = with_gait(rows, "theta_td_deg", "trunk_theta_td_deg")
    for name, f in readings.items():
        per: dict[float, list[tuple[float, float]]] = {}
        for r in ok:
            per.setdefault(round(r["r_vp"], 6), []).append((r["speed"], f(r)))
        out[name] = {k: (v[0][0], v[0][1], v[-1][0], v[-1][1]) for k, v in ((k, sorted(v)) for k, v in per.items())}
    return out


def td_best_note(tr: dict[str, dict[float, tuple[float, float, float, float]]]) -> str:
    """Which reading comes closest: the one matching the most radii, with its count and the r_VP = 0 values."""
    counts = {name: sum(td_matches(*x) for x in per.values()) for name, per in tr.items()}
    best = max(counts, key=counts.get, default=None)
    if best is None or counts[best] == 0:
        return ""
    r0 = tr[best].get(0.0)
    at0 = f" (r_VP = 0: {r0[1]:.1f}° → {r0[3]:.1f}°)" if r0 else ""
    return f"Closest: {best}, matching {counts[best]}/{len(tr[best])} radii{at0}. "


def td_matches(v0: float, a0: float, v1: float, a1: float) -> bool:
    """78 deg at 4 m/s -> 71 deg at 10 m/s (linear in between), within ANGLE_TOL_DEG at both ends."""
    paper = lambda v: 78.0 + (71.0 - 78.0) * (v - 4.0) / 6.0  # noqa: E731
    return abs(a0 - paper(v0)) <= ANGLE_TOL_DEG and abs(a1 - paper(v1)) <= ANGLE_TOL_DEG and v1 > v0


def magnitude_readings(rows: list[dict]) -> list[tuple[str, str, float, float, float, float]]:
    """(quantity, reading, ours above, paper above, ours below, paper below) for the pitch magnitudes."""
    ok = with_gait(rows, "excursion_deg", "stance_omega_mean_deg_s")
    up = [r for r in ok if r["r_vp"] > 0]
    dn = [r for r in ok if r["r_vp"] < 0]
    mx = lambda rs, k, f=max: f((r[k] for r in rs if isinstance(r.get(k), float)), default=math.nan)  # noqa: E731
    return [
        ("excursion", "max θ − min θ over the step", mx(up, "excursion_deg"), 5.0, mx(dn, "excursion_deg"), 14.0),
        ("excursion", "half of it (± amplitude)", mx(up, "excursion_deg") / 2, 5.0, mx(dn, "excursion_deg") / 2, 14.0),
        (
            "angular velocity",
            "mean over stance",
            mx(up, "stance_omega_mean_deg_s"),
            38.0,
            mx(dn, "stance_omega_mean_deg_s", min),
            -85.0,
        ),
        (
            "angular velocity",
            "peak in stance (Fig. 8 caption)",
            mx(up, "omega_peak_stance_deg_s"),
            38.0,
            mx(dn, "omega_peak_stance_deg_s", min),
            -85.0,
        ),
    ]


def duty_factor_readings(rows: list[dict], band: DutyFactorBand | None = None) -> list[tuple[str, int, int, str]]:
    """(reading, conditions inside the human band, conditions, range) for DF per stride and per step."""
    band = band or duty_factor_band()
    ok = with_gait(rows, "duty_factor")
    out = []
    for name, f in (("per stride, t_c/(2T)", 1.0), ("per step, t_c/T", 2.0)):
        vals = [(r["speed"], f * r["duty_factor"]) for r in ok]
        inside = sum(band.bounds(v)[0] <= d <= band.bounds(v)[1] for v, d in vals)
        out.append((name, inside, len(vals), span([d for _, d in vals], 3)))
    return out


def excursion_decomposition(rows: list[dict]) -> list[tuple[float, float, float, float, float, float, float]]:
    """Per r_VP != 0, slowest vs fastest speed: ratios of excursion, |mean stance rate|, contact time, their
    product |ω̄|·t_c (net pitch change over stance), and the excursion beyond it at both speeds (deg)."""
    at = by_condition(with_gait(rows, "excursion_deg", "stance_omega_mean_deg_s", "contact_time"))
    out = []
    for r in sorted({k[1] for k in at if k[1] != 0.0}):
        pts = sorted((v, row) for (v, rr), row in at.items() if rr == r)
        if len(pts) < 2:
            continue
        (_, a), (_, b) = pts[0], pts[-1]
        net = lambda x: abs(x["stance_omega_mean_deg_s"]) * x["contact_time"]  # noqa: E731
        out.append(
            (
                r,
                b["excursion_deg"] / a["excursion_deg"],
                abs(b["stance_omega_mean_deg_s"] / a["stance_omega_mean_deg_s"]),
                b["contact_time"] / a["contact_time"],
                net(b) / net(a),
                a["excursion_deg"] - net(a),
                b["excursion_deg"] - net(b),
            )
        )
    return out


# --- the estimated VP ------------------------------------------------------------------------------------------
def vp_estimate_readings(rows: list[dict]) -> list[tuple[float, str, list[float], list[float], list[float]]]:
    """Per r_VP != 0: the frame the VP is fixed in ('trunk' above the CoM, 'non-rotating' below), and over the
    speeds the estimated VP (signed radius, m) in the non-rotating CoM frame (vp_est_r), the same estimate in
    the trunk frame (vp_est_trunk_r), and the trunk's pitch range in stance (deg)."""
    ok = with_gait(rows, "vp_est_r", "vp_est_trunk_r", "stance_pitch_range_deg")
    out = []
    for r in sorted({x["r_vp"] for x in ok if x["r_vp"] != 0.0}):
        at = [x for x in ok if x["r_vp"] == r]
        out.append(
            (
                r,
                "trunk" if r > 0 else "non-rotating",
                [x["vp_est_r"] for x in at],
                [x["vp_est_trunk_r"] for x in at],
                [x["stance_pitch_range_deg"] for x in at],
            )
        )
    return out


def vp_estimate_on_target(rows: list[dict], tol: float = VP_TOL) -> tuple[int, int, int, int]:
    """(above on target in the trunk frame, above, below on target in the non-rotating frame, below): each
    estimate compared with r_VP in the frame where that VP is fixed."""
    ok = with_gait(rows, "vp_est_r", "vp_est_trunk_r")
    up = [x for x in ok if x["r_vp"] > 0]
    dn = [x for x in ok if x["r_vp"] < 0]
    return (
        sum(abs(x["vp_est_trunk_r"] - x["r_vp"]) <= tol for x in up),
        len(up),
        sum(abs(x["vp_est_r"] - x["r_vp"]) <= tol for x in dn),
        len(dn),
    )
