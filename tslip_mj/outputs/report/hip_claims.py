"""The paper's claims about the hip and the leg: hip work and its sign, where the hip energy peaks, leg
loading, peak hip torque, and the human comparison of the flexion phase. Each evaluator is a pure function of
the rows."""

from __future__ import annotations

import math

from .claim import Claim
from .rows import above_below_pairs, curves_of, increasing, span, speed_list, with_gait

DEEP_VP = -0.3  # m: the paper's "VP more than ~30 cm below the CoM" (hip torque changes sign)
DIP_FRAC = 0.02  # a hip-energy dip counts if deeper than 2 % of the step's positive hip work


def claim_hip_work(rows: list[dict]) -> Claim:
    """Net hip work > 0 everywhere, larger above than below at equal |r_VP|, and rising with r_VP per speed."""
    ok = with_gait(rows, "hip_work_net")
    pos = [r for r in ok if r["hip_work_net"] > 0]
    pairs = above_below_pairs(rows, "hip_work_net")
    above = [1 for a, b in pairs if a["hip_work_net"] > b["hip_work_net"]]
    curves = {v: c for v, c in curves_of(rows, "hip_work_net", over="r_vp").items() if len(c) >= 2}
    mono = [v for v, c in curves.items() if increasing([y for _, y in c])]
    return Claim(
        "hw",
        "net hip work positive, larger above than below (and rising with r_VP)",
        "net > 0; above > below; VP_A: more with radius, VP_B: less",
        f"net {span([r['hip_work_net'] for r in ok])} J; > 0: {len(pos)}/{len(ok)}; above > below: "
        f"{len(above)}/{len(pairs)}; rising with r_VP: {len(mono)}/{len(curves)} speeds",
        len(pos) + len(above) + len(mono),
        len(ok) + len(pairs) + len(curves),
    )


def _has_dip(r: dict) -> bool:
    """The cumulative hip work goes below zero (deeper than DIP_FRAC of the positive work) before mid-stance."""
    depth = DIP_FRAC * max(r.get("hip_work_pos") or 0.0, 1e-9)
    return r["hip_cum_min_J"] < -depth and r["hip_cum_min_phase_pct"] < r["ms_phase_pct"]


def claim_hip_sign_change(rows: list[dict]) -> Claim:
    """For a VP more than ~0.3 m below the CoM the hip first removes energy (a negative minimum of the
    cumulative hip work before mid-stance), and only then; for smaller |r_VP| or a VP above it does not."""
    ok = with_gait(rows, "hip_cum_min_J", "hip_cum_min_phase_pct", "ms_phase_pct")
    good = [r for r in ok if _has_dip(r) == (r["r_vp"] < DEEP_VP)]
    deep = [r for r in ok if r["r_vp"] < DEEP_VP]
    wrong = sorted({f"{r['r_vp']:+.1f}" for r in ok if r not in good})
    dips = [r["hip_cum_min_J"] for r in ok if _has_dip(r) and r["r_vp"] >= DEEP_VP]
    note = (
        f"deep VP (r_VP < {DEEP_VP:g} m) dipping: {sum(_has_dip(r) for r in deep)}/{len(deep)}; "
        f"others without a dip: {sum(not _has_dip(r) for r in ok if r['r_vp'] >= DEEP_VP)}/{len(ok) - len(deep)}."
    )
    if wrong:
        note += f" Disagreeing radii: {', '.join(wrong)} m" + (
            f" (a shallow dip of {span(dips)} J before mid-stance)." if dips else "."
        )
    mins = [r["hip_cum_min_J"] for r in deep]
    return Claim(
        "hs",
        "hip torque changes sign for a VP far below the CoM (hip removes, then injects energy)",
        "r_VP < −0.3 m: dip before mid-stance; smaller |r_VP|: none",
        f"min cumulative hip work at r_VP < {DEEP_VP:g} m: {span(mins)} J",
        len(good),
        len(ok),
        note,
    )


def claim_hip_above_inject_first(rows: list[dict]) -> Claim:
    """For a VP above the CoM the hip injects energy first and removes some after mid-stance (peak after MS)."""
    ok = [r for r in with_gait(rows, "hip_cum_max_phase_pct", "ms_phase_pct", "hip_cum_min_J") if r["r_vp"] > 0]
    good = [r for r in ok if r["hip_cum_max_phase_pct"] > r["ms_phase_pct"] and not _has_dip(r)]
    return Claim(
        "ha",
        "VP above: hip injects first, removes after mid-stance",
        "switch after MS",
        f"hip energy peak at {span([r['hip_cum_max_phase_pct'] for r in ok])} % of stance "
        f"(MS {span([r['ms_phase_pct'] for r in ok])} %)",
        len(good),
        len(ok),
    )


def claim_energy_extremum_nears_ms(rows: list[dict]) -> Claim:
    """The hip-energy extremum (max above, min below) moves towards mid-stance as |r_VP| grows, per speed/side."""
    keys = ("hip_cum_max_phase_pct", "hip_cum_min_phase_pct", "ms_phase_pct", "hip_cum_min_J")
    groups: dict[tuple[float, float], list[tuple[float, float]]] = {}
    for r in with_gait(rows, *keys):
        if r["r_vp"] == 0.0:
            continue
        ext = r["hip_cum_max_phase_pct"] if r["r_vp"] > 0 or not _has_dip(r) else r["hip_cum_min_phase_pct"]
        groups.setdefault((r["speed"], math.copysign(1.0, r["r_vp"])), []).append(
            (abs(r["r_vp"]), abs(ext - r["ms_phase_pct"]))
        )
    curves = {k: sorted(v) for k, v in groups.items() if len(v) >= 2}
    good = [k for k, c in curves.items() if increasing([-d for _, d in c])]
    return Claim(
        "hx",
        "hip-energy extremum nears mid-stance as |r_VP| grows",
        "gets closer to MS with r_VP",
        f"distance to MS falls with |r_VP| for {len(good)}/{len(curves)} (speed, side) curves",
        len(good),
        len(curves),
    )


def claim_hip_work_magnitude_grows(rows: list[dict]) -> Claim:
    """Positive and negative hip work grow in magnitude with |r_VP|, on each side of the CoM, per speed."""
    total = good = 0
    for key in ("hip_work_pos", "hip_work_neg"):
        groups: dict[tuple[float, float], list[tuple[float, float]]] = {}
        for r in with_gait(rows, key):
            if r["r_vp"] != 0.0:
                groups.setdefault((r["speed"], math.copysign(1.0, r["r_vp"])), []).append((abs(r["r_vp"]), abs(r[key])))
        for c in groups.values():
            if len(c) >= 2:
                total += 1
                good += increasing([y for _, y in sorted(c)])
    return Claim(
        "hm",
        "positive and negative hip work grow with |r_VP|",
        "increase with the radius (Fig. 10 b, e)",
        f"{good}/{total} (speed, side, sign) curves",
        good,
        total,
    )


def claim_leg_loading(rows: list[dict]) -> Claim:
    """At equal |r_VP| and speed: VP below -> less positive leg work, lower peak leg force, higher peak hip torque."""
    pairs = above_below_pairs(rows, "leg_work_pos", "peak_leg_force", "peak_hip_torque")
    lw = sum(b["leg_work_pos"] < a["leg_work_pos"] for a, b in pairs)
    lf = sum(b["peak_leg_force"] < a["peak_leg_force"] for a, b in pairs)
    ht = [(a, b) for a, b in pairs if b["peak_hip_torque"] > a["peak_hip_torque"]]
    return Claim(
        "ll",
        "VP below: lower leg loading, higher peak hip torque (equal |r_VP|)",
        "leg work and force lower, peak hip torque higher below",
        f"leg work lower: {lw}/{len(pairs)}; leg force lower: {lf}/{len(pairs)}; hip torque higher: "
        f"{len(ht)}/{len(pairs)}",
        lw + lf + len(ht),
        3 * len(pairs),
        _torque_not_higher_note(pairs),
    )


def _torque_not_higher_note(pairs: list[tuple[dict, dict]]) -> str:
    """Where the peak hip torque is not higher below than above: per |r_VP|, at which of its speeds."""
    parts = []
    for r in sorted({a["r_vp"] for a, _ in pairs}):
        higher = {a["speed"]: b["peak_hip_torque"] > a["peak_hip_torque"] for a, b in pairs if a["r_vp"] == r}
        lost = [v for v, h in higher.items() if not h]
        kept = [v for v, h in higher.items() if h]
        if not lost:
            continue
        where = (
            f"at all {len(lost)} speeds"
            if not kept
            else f"at {speed_list(lost)} m/s (higher at {speed_list(kept)} m/s)"
        )
        parts.append(f"|r_VP| = {r:.1f} m {where}")
    return "peak hip torque not higher below than above: " + "; ".join(parts) if parts else ""


def claim_peak_hip_torque_grows(rows: list[dict]) -> Claim:
    """Peak hip torque grows with |r_VP| below the CoM, per speed."""
    groups: dict[float, list[tuple[float, float]]] = {}
    for r in with_gait(rows, "peak_hip_torque"):
        if r["r_vp"] < 0:
            groups.setdefault(r["speed"], []).append((abs(r["r_vp"]), r["peak_hip_torque"]))
    curves = {k: sorted(v) for k, v in groups.items() if len(v) >= 2}
    good = [k for k, c in curves.items() if increasing([y for _, y in c])]
    vals = [y for c in curves.values() for _, y in c]
    return Claim(
        "ht",
        "peak hip torque grows with |r_VP| for a VP below",
        "grows with |r_VP|",
        f"{span(vals, 0)} N m over the VP-below conditions",
        len(good),
        len(curves),
    )


def claim_flexion_phase(rows: list[dict], v_max: float = 6.0) -> Claim:
    """Human comparison (intro): max forward flexion at 30 -> 20 % of the stride, earlier with speed, for
    2.5-6 m/s. Checked for the forward-pitching gaits (VP below) at speeds <= v_max: inside [20, 30] %
    and moving earlier with speed."""
    ok = [r for r in with_gait(rows, "max_flexion_phase_pct") if r["r_vp"] < 0 and r["speed"] <= v_max]
    inside = [r for r in ok if 20.0 <= r["max_flexion_phase_pct"] <= 30.0]
    curves = {k: c for k, c in curves_of(ok, "max_flexion_phase_pct").items() if len(c) >= 2}
    earlier = [k for k, c in curves.items() if increasing([-y for _, y in c])]
    above = [r["max_flexion_phase_pct"] for r in with_gait(rows, "max_flexion_phase_pct") if r["r_vp"] > 0]
    return Claim(
        "fl",
        f"phase of max forward flexion (humans, ≤ {v_max:g} m/s), VP below",
        "30 % → 20 % of the stride (humans)",
        f"{span([r['max_flexion_phase_pct'] for r in ok])} %",
        len(inside) + len(earlier),
        len(ok) + len(curves),
        f"inside 20–30 %: {len(inside)}/{len(ok)}; earlier with speed: {len(earlier)}/{len(curves)} radii. "
        f"VP above pitches backward in stance: max forward flexion at {span(above)} % (right after TD).",
    )
