"""The paper's claims about the gait and the trunk's pitch: direction, size and speed trend of the pitching,
duty factor, touch-down angle and the Table II ratios. Each evaluator is a pure function of the rows."""

from __future__ import annotations

import math

from ...analysis.damping import DutyFactorBand, duty_factor_band
from .claim import Claim
from .readings import td_matches, touchdown_readings
from .rows import ANGLE_TOL_DEG, above_below_pairs, curves_of, fmt, increasing, near, span, with_gait


def claim_pitch_direction(rows: list[dict]) -> Claim:
    """(a) VP above -> backward pitching in stance (mean stance rate > 0), below -> forward (< 0)."""
    ok = [r for r in with_gait(rows, "stance_omega_mean_deg_s") if r["r_vp"] != 0.0]
    good = [r for r in ok if math.copysign(1.0, r["r_vp"]) * r["stance_omega_mean_deg_s"] > 0]
    up = [r["stance_omega_mean_deg_s"] for r in ok if r["r_vp"] > 0]
    dn = [r["stance_omega_mean_deg_s"] for r in ok if r["r_vp"] < 0]
    return Claim(
        "a",
        "(a) direction of pitching: VP above → backward, below → forward",
        "above: backward (ω̄ > 0); below: forward (ω̄ < 0)",
        f"mean stance ω above {span(up)} deg/s, below {span(dn)} deg/s",
        len(good),
        len(ok),
    )


def claim_excursion_below_larger(rows: list[dict]) -> Claim:
    """(b) At equal |r_VP| and speed, the excursion is larger for the VP below than above."""
    pairs = above_below_pairs(rows, "excursion_deg")
    good = [1 for a, b in pairs if b["excursion_deg"] > a["excursion_deg"]]
    ratio = [b["excursion_deg"] / a["excursion_deg"] for a, b in pairs if a["excursion_deg"] > 0]
    return Claim(
        "b",
        "(b) excursion larger below than above at equal |r_VP|",
        "below > above",
        f"below/above ratio {span(ratio, 2)}",
        len(good),
        len(pairs),
    )


def claim_excursion_grows_with_speed(rows: list[dict]) -> Claim:
    """(c, excursion) At a fixed r_VP != 0 the excursion increases with speed (strictly, over the grid)."""
    curves = {r: c for r, c in curves_of(rows, "excursion_deg").items() if r != 0.0 and len(c) >= 2}
    good = [r for r, c in curves.items() if increasing([y for _, y in c])]
    ratio = [c[-1][1] / c[0][1] for c in curves.values() if c[0][1] > 0]
    v0 = min((c[0][0] for c in curves.values()), default=math.nan)
    v1 = max((c[-1][0] for c in curves.values()), default=math.nan)
    note = ""
    if len(good) < len(curves):
        note = (
            f"Our excursion DEcreases with speed for {len(curves) - len(good)} of {len(curves)} radii "
            f"(exc({v1:g})/exc({v0:g}) = {span(ratio, 2)}); see 'Why the excursion falls with speed'."
        )
    return Claim(
        "c1",
        "(c) excursion grows with speed at fixed VP",
        "increases with speed",
        f"exc({v1:g} m/s)/exc({v0:g} m/s) = {span(ratio, 2)}",
        len(good),
        len(curves),
        note,
    )


def claim_rate_grows_with_speed(rows: list[dict]) -> Claim:
    """(c, rate) At a fixed r_VP != 0 the magnitude of the mean stance angular velocity increases with speed."""
    curves = {r: c for r, c in curves_of(rows, "stance_omega_mean_deg_s").items() if r != 0.0 and len(c) >= 2}
    good = [r for r, c in curves.items() if increasing([abs(y) for _, y in c])]
    ratio = [c[-1][1] / c[0][1] for c in curves.values() if c[0][1] != 0]
    return Claim(
        "c2",
        "(c) |mean stance angular velocity| grows with speed at fixed VP",
        "increases with speed",
        f"ω̄(max v)/ω̄(min v) = {span(ratio, 2)}",
        len(good),
        len(curves),
    )


def claim_magnitudes(rows: list[dict]) -> Claim:
    """Maxima over the grid: excursion ~5 deg (above) / ~14 deg (below); mean rate ~38 / ~-85 deg/s (+-25 %)."""
    ok = with_gait(rows, "excursion_deg", "stance_omega_mean_deg_s")
    up = [r for r in ok if r["r_vp"] > 0]
    dn = [r for r in ok if r["r_vp"] < 0]
    got = {
        "excursion above": (max((r["excursion_deg"] for r in up), default=math.nan), 5.0),
        "excursion below": (max((r["excursion_deg"] for r in dn), default=math.nan), 14.0),
        "ω̄ above": (max((r["stance_omega_mean_deg_s"] for r in up), default=math.nan), 38.0),
        "ω̄ below": (min((r["stance_omega_mean_deg_s"] for r in dn), default=math.nan), -85.0),
    }
    have = {k: v for k, v in got.items() if math.isfinite(v[0])}
    good = [k for k, (o, p) in have.items() if near(o, p)]
    ours = "; ".join(f"{k} {fmt(o)}" for k, (o, _) in got.items())
    return Claim(
        "mag",
        "magnitudes over 4–10 m/s (largest |r_VP|), within ±25 %",
        "excursion 5° / 14°; ω̄ 38 / −85 deg/s",
        ours + " (deg, deg/s)",
        len(good),
        len(have),
        "matching: " + (", ".join(good) or "none"),
    )


def claim_duty_factor_decreases(rows: list[dict]) -> Claim:
    """The duty factor falls with speed at every r_VP."""
    curves = {r: c for r, c in curves_of(rows, "duty_factor").items() if len(c) >= 2}
    good = [r for r, c in curves.items() if increasing([-y for _, y in c])]
    return Claim(
        "df1",
        "duty factor decreases with speed",
        "decreases (Fig. 5)",
        f"{span([y for c in curves.values() for _, y in c], 3)} over the grid",
        len(good),
        len(curves),
    )


def claim_duty_factor_in_band(rows: list[dict], band: DutyFactorBand | None = None) -> Claim:
    """Per-stride duty factor inside the human band (the band file's low..high) for every condition."""
    band = band or duty_factor_band()
    ok = with_gait(rows, "duty_factor")
    inside = [r for r in ok if band.bounds(r["speed"])[0] <= r["duty_factor"] <= band.bounds(r["speed"])[1]]
    out = sorted({f"{r['r_vp']:+.1f}" for r in ok if r not in inside})
    note = "c is tuned to the band's mid line at r_VP = 0, so r_VP = 0 is in the band by construction."
    if out:
        note += f" Outside the band at some speeds: r_VP = {', '.join(out)} m."
    return Claim(
        "df2",
        "duty factor inside the human band (per stride)",
        "inside the grey band of Fig. 5",
        f"{len(inside)} of {len(ok)} conditions inside",
        len(inside),
        len(ok),
        note,
    )


def claim_touchdown_angle(rows: list[dict]) -> Claim:
    """Touch-down angle from the ground falls with speed from 78 to 71 deg (4 -> 10 m/s, +-2 deg), per r_VP."""
    curves = {r: c for r, c in curves_of(rows, "theta_td_deg").items() if len(c) >= 2}
    falls = [r for r, c in curves.items() if increasing([-y for _, y in c])]
    tr = touchdown_readings(rows)["ground"]
    match = [r for r in curves if r in tr and td_matches(*tr[r])]
    ends = [f"{a0:.1f} → {a1:.1f}" for _, a0, _, a1 in tr.values()]
    return Claim(
        "td",
        "touch-down angle (from the ground) vs speed: 78° → 71°",
        "78° → 71° (Table I), falls with speed",
        f"{span([float(e.split(' → ')[0]) for e in ends])} → {span([float(e.split(' → ')[1]) for e in ends])}°"
        f"; falls with speed for {len(falls)}/{len(curves)} radii",
        len(match) + len(falls),
        2 * len(curves),
        f"falls with speed: {len(falls)}/{len(curves)}; 78 → 71 ± {ANGLE_TOL_DEG:g}°: {len(match)}/{len(curves)}",
    )


TABLE_II = (
    ("max_compression", "Δl", 2.0),
    ("max_ldot", "max |l̇|", 6.0),
    ("spring_force_peak", "F_sp", 2.0),
    ("damper_force_peak", "F_dp", 4.0),
    ("peak_leg_force", "F_a", 26.0 / 14.0),
)


def claim_table2(rows: list[dict]) -> Claim:
    """Table II: ratios from the slowest to the fastest speed at r_VP = 0 and c(slow)/c(fast) ~ 3 (+-25 %)."""
    at0 = sorted((r for r in with_gait(rows) if r["r_vp"] == 0.0), key=lambda r: r["speed"])
    if len(at0) < 2:
        return Claim("t2", "Table II ratios (r_VP = 0)", "Δl ×2, l̇ ×6, F_sp ×2, F_dp ×4, c ×1/3", "–", 0, 0)
    a, b = at0[0], at0[-1]
    items = [(name, b[k] / a[k], paper) for k, name, paper in TABLE_II if a.get(k) and b.get(k)]
    if isinstance(a.get("c"), float) and isinstance(b.get("c"), float) and b["c"] > 0:
        items.append(("c(slow)/c(fast)", a["c"] / b["c"], 3.0))
    good = [n for n, o, p in items if near(o, p)]
    ours = "; ".join(f"{n} ×{o:.2f} (paper ×{p:.2g})" for n, o, p in items)
    return Claim(
        "t2",
        f"Table II ratios {a['speed']:g} → {b['speed']:g} m/s at r_VP = 0, within ±25 %",
        "Δl ×2, max l̇ ×6, F_sp ×2, F_dp ×4, F_a ×1.9, c(4)/c(10) ≈ 3",
        ours,
        len(good),
        len(items),
        "matching: " + (", ".join(good) or "none"),
    )
