"""The claims report: each claim of the paper checked against a study's saved data, numbers side by side.

`make_report(root)` reads `root/results.csv` (and, for the claims that need a time series, the conditions'
`steady_step.npz`), evaluates every claim and writes `root/report.md` and `root/report.html`.

Every claim has one evaluator, a pure function of the table rows (dicts as `tslip_mj.study.read_table` returns
them, plus the series-derived columns of `SERIES_COLUMNS` that `augment_rows` adds). Each returns a `Claim`:
the paper's number, ours, how many conditions (or curves) agree, and the verdict PASS (all), PARTLY (some),
FAIL (none) or N/A (no data). Tolerances for "the same number" are stated with each evaluator.
"""

from __future__ import annotations

import html
import math
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...analysis.damping import DutyFactorBand, duty_factor_band
from ...study.storage import SavedCondition, StudyData
from ..figures.figures import FIGURES_DIR, stance_energy, stance_mask

REPORT_MD = "report.md"
REPORT_HTML = "report.html"
REL_TOL = 0.25  # a magnitude or ratio "matches the paper" within +-25 %
ANGLE_TOL_DEG = 2.0  # a touch-down angle matches within +-2 deg
DEEP_VP = -0.3  # m: the paper's "VP more than ~30 cm below the CoM" (hip torque changes sign)
DIP_FRAC = 0.02  # a hip-energy dip counts if deeper than 2 % of the step's positive hip work

SERIES_COLUMNS = (
    "hip_cum_min_J",  # most negative cumulative hip work over stance (J, <= 0)
    "hip_cum_min_phase_pct",  # where it is (% of stance)
    "hip_cum_max_phase_pct",  # where the cumulative hip work peaks (% of stance)
    "ms_phase_pct",  # mid-stance: max leg compression (% of stance)
    "omega_peak_stance_deg_s",  # stance angular rate of largest magnitude (deg/s, signed)
)


@dataclass(frozen=True)
class Claim:
    """One claim of the paper and what the data say."""

    key: str
    title: str
    paper: str
    ours: str
    passed: int
    total: int
    note: str = ""
    verdict: str = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "verdict", verdict(self.passed, self.total))

    @property
    def count(self) -> str:
        return f"{self.passed}/{self.total}"


def verdict(passed: int, total: int) -> str:
    if total == 0:
        return "N/A"
    if passed == total:
        return "PASS"
    return "FAIL" if passed == 0 else "PARTLY"


# --- rows --------------------------------------------------------------------------------------------------------
def series_columns(cond: SavedCondition) -> dict[str, float]:
    """The series-derived columns of one condition with a gait (see SERIES_COLUMNS)."""
    s = cond.series
    st = stance_mask(s)
    e = stance_energy(s)
    i_min, i_max = int(np.argmin(e["hip"])), int(np.argmax(e["hip"]))
    om = np.degrees(s["omega"][st])
    return {
        "hip_cum_min_J": float(min(e["hip"].min(), 0.0)),
        "hip_cum_min_phase_pct": float(e["phase"][i_min]),
        "hip_cum_max_phase_pct": float(e["phase"][i_max]),
        "ms_phase_pct": float(e["phase"][int(np.argmin(s["l"][st]))]),
        "omega_peak_stance_deg_s": float(om[int(np.argmax(np.abs(om)))]),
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


def _ok(rows: list[dict], *keys: str) -> list[dict]:
    """Rows with a gait and a value in every key."""
    return [r for r in rows if r.get("status") == "ok" and all(isinstance(r.get(k), float) for k in keys)]


def _at(rows: list[dict]) -> dict[tuple[float, float], dict]:
    return {(round(r["speed"], 6), round(r["r_vp"], 6)): r for r in rows}


def _pairs(rows: list[dict], *keys: str) -> list[tuple[dict, dict]]:
    """(above, below) rows at the same speed and the same |r_VP| > 0."""
    at = _at(_ok(rows, *keys))
    return [(r, at[(v, -rv)]) for (v, rv), r in sorted(at.items()) if rv > 0 and (v, -rv) in at]


def _curves(rows: list[dict], key: str, over: str = "speed") -> dict[float, list[tuple[float, float]]]:
    """Per r_VP (over='speed') or per speed (over='r_vp'): the sorted (x, value) points of one column."""
    other = "r_vp" if over == "speed" else "speed"
    out: dict[float, list[tuple[float, float]]] = {}
    for r in _ok(rows, key):
        out.setdefault(round(r[other], 6), []).append((r[over], r[key]))
    return {k: sorted(v) for k, v in sorted(out.items())}


def _increasing(values: list[float]) -> bool:
    return len(values) >= 2 and all(b > a for a, b in zip(values, values[1:], strict=False))


def _near(ours: float, paper: float, rel: float = REL_TOL) -> bool:
    return math.isfinite(ours) and abs(ours - paper) <= rel * abs(paper)


def _fmt(x: float | None, nd: int = 1) -> str:
    return "–" if x is None or not math.isfinite(x) else f"{x:.{nd}f}"


def _span(vals: list[float], nd: int = 1) -> str:
    return f"{min(vals):.{nd}f} … {max(vals):.{nd}f}" if vals else "–"


# --- the claims ----------------------------------------------------------------------------------------------------
def claim_pitch_direction(rows: list[dict]) -> Claim:
    """(a) VP above -> backward pitching in stance (mean stance rate > 0), below -> forward (< 0)."""
    ok = [r for r in _ok(rows, "stance_omega_mean_deg_s") if r["r_vp"] != 0.0]
    good = [r for r in ok if math.copysign(1.0, r["r_vp"]) * r["stance_omega_mean_deg_s"] > 0]
    up = [r["stance_omega_mean_deg_s"] for r in ok if r["r_vp"] > 0]
    dn = [r["stance_omega_mean_deg_s"] for r in ok if r["r_vp"] < 0]
    return Claim(
        "a",
        "(a) direction of pitching: VP above → backward, below → forward",
        "above: backward (ω̄ > 0); below: forward (ω̄ < 0)",
        f"mean stance ω above {_span(up)} deg/s, below {_span(dn)} deg/s",
        len(good),
        len(ok),
    )


def claim_excursion_below_larger(rows: list[dict]) -> Claim:
    """(b) At equal |r_VP| and speed, the excursion is larger for the VP below than above."""
    pairs = _pairs(rows, "excursion_deg")
    good = [1 for a, b in pairs if b["excursion_deg"] > a["excursion_deg"]]
    ratio = [b["excursion_deg"] / a["excursion_deg"] for a, b in pairs if a["excursion_deg"] > 0]
    return Claim(
        "b",
        "(b) excursion larger below than above at equal |r_VP|",
        "below > above",
        f"below/above ratio {_span(ratio, 2)}",
        len(good),
        len(pairs),
    )


def claim_excursion_grows_with_speed(rows: list[dict]) -> Claim:
    """(c, excursion) At a fixed r_VP != 0 the excursion increases with speed (strictly, over the grid)."""
    curves = {r: c for r, c in _curves(rows, "excursion_deg").items() if r != 0.0 and len(c) >= 2}
    good = [r for r, c in curves.items() if _increasing([y for _, y in c])]
    ratio = [c[-1][1] / c[0][1] for c in curves.values() if c[0][1] > 0]
    v0 = min((c[0][0] for c in curves.values()), default=math.nan)
    v1 = max((c[-1][0] for c in curves.values()), default=math.nan)
    note = ""
    if len(good) < len(curves):
        note = (
            f"Our excursion DEcreases with speed for {len(curves) - len(good)} of {len(curves)} radii "
            f"(exc({v1:g})/exc({v0:g}) = {_span(ratio, 2)}); see 'Why the excursion falls with speed'."
        )
    return Claim(
        "c1",
        "(c) excursion grows with speed at fixed VP",
        "increases with speed",
        f"exc({v1:g} m/s)/exc({v0:g} m/s) = {_span(ratio, 2)}",
        len(good),
        len(curves),
        note,
    )


def claim_rate_grows_with_speed(rows: list[dict]) -> Claim:
    """(c, rate) At a fixed r_VP != 0 the magnitude of the mean stance angular velocity increases with speed."""
    curves = {r: c for r, c in _curves(rows, "stance_omega_mean_deg_s").items() if r != 0.0 and len(c) >= 2}
    good = [r for r, c in curves.items() if _increasing([abs(y) for _, y in c])]
    ratio = [c[-1][1] / c[0][1] for c in curves.values() if c[0][1] != 0]
    return Claim(
        "c2",
        "(c) |mean stance angular velocity| grows with speed at fixed VP",
        "increases with speed",
        f"ω̄(max v)/ω̄(min v) = {_span(ratio, 2)}",
        len(good),
        len(curves),
    )


def claim_magnitudes(rows: list[dict]) -> Claim:
    """Maxima over the grid: excursion ~5 deg (above) / ~14 deg (below); mean rate ~38 / ~-85 deg/s (+-25 %)."""
    ok = _ok(rows, "excursion_deg", "stance_omega_mean_deg_s")
    up = [r for r in ok if r["r_vp"] > 0]
    dn = [r for r in ok if r["r_vp"] < 0]
    got = {
        "excursion above": (max((r["excursion_deg"] for r in up), default=math.nan), 5.0),
        "excursion below": (max((r["excursion_deg"] for r in dn), default=math.nan), 14.0),
        "ω̄ above": (max((r["stance_omega_mean_deg_s"] for r in up), default=math.nan), 38.0),
        "ω̄ below": (min((r["stance_omega_mean_deg_s"] for r in dn), default=math.nan), -85.0),
    }
    have = {k: v for k, v in got.items() if math.isfinite(v[0])}
    good = [k for k, (o, p) in have.items() if _near(o, p)]
    ours = "; ".join(f"{k} {_fmt(o)}" for k, (o, _) in got.items())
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
    curves = {r: c for r, c in _curves(rows, "duty_factor").items() if len(c) >= 2}
    good = [r for r, c in curves.items() if _increasing([-y for _, y in c])]
    return Claim(
        "df1",
        "duty factor decreases with speed",
        "decreases (Fig. 5)",
        f"{_span([y for c in curves.values() for _, y in c], 3)} over the grid",
        len(good),
        len(curves),
    )


def claim_duty_factor_in_band(rows: list[dict], band: DutyFactorBand | None = None) -> Claim:
    """Per-stride duty factor inside the human band (the band file's low..high) for every condition."""
    band = band or duty_factor_band()
    ok = _ok(rows, "duty_factor")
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
    ok = _ok(rows, "theta_td_deg", "trunk_theta_td_deg")
    for name, f in readings.items():
        per: dict[float, list[tuple[float, float]]] = {}
        for r in ok:
            per.setdefault(round(r["r_vp"], 6), []).append((r["speed"], f(r)))
        out[name] = {k: (v[0][0], v[0][1], v[-1][0], v[-1][1]) for k, v in ((k, sorted(v)) for k, v in per.items())}
    return out


def _td_best_note(tr: dict[str, dict[float, tuple[float, float, float, float]]]) -> str:
    """Which reading comes closest: the one matching the most radii, with its count and the r_VP = 0 values."""
    counts = {name: sum(_td_matches(*x) for x in per.values()) for name, per in tr.items()}
    best = max(counts, key=counts.get, default=None)
    if best is None or counts[best] == 0:
        return ""
    r0 = tr[best].get(0.0)
    at0 = f" (r_VP = 0: {r0[1]:.1f}° → {r0[3]:.1f}°)" if r0 else ""
    return f"Closest: {best}, matching {counts[best]}/{len(tr[best])} radii{at0}. "


def _td_matches(v0: float, a0: float, v1: float, a1: float) -> bool:
    """78 deg at 4 m/s -> 71 deg at 10 m/s (linear in between), within ANGLE_TOL_DEG at both ends."""
    paper = lambda v: 78.0 + (71.0 - 78.0) * (v - 4.0) / 6.0  # noqa: E731
    return abs(a0 - paper(v0)) <= ANGLE_TOL_DEG and abs(a1 - paper(v1)) <= ANGLE_TOL_DEG and v1 > v0


def claim_touchdown_angle(rows: list[dict]) -> Claim:
    """Touch-down angle from the ground falls with speed from 78 to 71 deg (4 -> 10 m/s, +-2 deg), per r_VP."""
    curves = {r: c for r, c in _curves(rows, "theta_td_deg").items() if len(c) >= 2}
    falls = [r for r, c in curves.items() if _increasing([-y for _, y in c])]
    tr = touchdown_readings(rows)["ground"]
    match = [r for r in curves if r in tr and _td_matches(*tr[r])]
    ends = [f"{a0:.1f} → {a1:.1f}" for _, a0, _, a1 in tr.values()]
    return Claim(
        "td",
        "touch-down angle (from the ground) vs speed: 78° → 71°",
        "78° → 71° (Table I), falls with speed",
        f"{_span([float(e.split(' → ')[0]) for e in ends])} → {_span([float(e.split(' → ')[1]) for e in ends])}°"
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
    at0 = sorted((r for r in _ok(rows) if r["r_vp"] == 0.0), key=lambda r: r["speed"])
    if len(at0) < 2:
        return Claim("t2", "Table II ratios (r_VP = 0)", "Δl ×2, l̇ ×6, F_sp ×2, F_dp ×4, c ×1/3", "–", 0, 0)
    a, b = at0[0], at0[-1]
    items = [(name, b[k] / a[k], paper) for k, name, paper in TABLE_II if a.get(k) and b.get(k)]
    if isinstance(a.get("c"), float) and isinstance(b.get("c"), float) and b["c"] > 0:
        items.append(("c(slow)/c(fast)", a["c"] / b["c"], 3.0))
    good = [n for n, o, p in items if _near(o, p)]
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


def claim_hip_work(rows: list[dict]) -> Claim:
    """Net hip work > 0 everywhere, larger above than below at equal |r_VP|, and rising with r_VP per speed."""
    ok = _ok(rows, "hip_work_net")
    pos = [r for r in ok if r["hip_work_net"] > 0]
    pairs = _pairs(rows, "hip_work_net")
    above = [1 for a, b in pairs if a["hip_work_net"] > b["hip_work_net"]]
    curves = {v: c for v, c in _curves(rows, "hip_work_net", over="r_vp").items() if len(c) >= 2}
    mono = [v for v, c in curves.items() if _increasing([y for _, y in c])]
    return Claim(
        "hw",
        "net hip work positive, larger above than below (and rising with r_VP)",
        "net > 0; above > below; VP_A: more with radius, VP_B: less",
        f"net {_span([r['hip_work_net'] for r in ok])} J; > 0: {len(pos)}/{len(ok)}; above > below: "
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
    ok = _ok(rows, "hip_cum_min_J", "hip_cum_min_phase_pct", "ms_phase_pct")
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
            f" (a shallow dip of {_span(dips)} J before mid-stance)." if dips else "."
        )
    mins = [r["hip_cum_min_J"] for r in deep]
    return Claim(
        "hs",
        "hip torque changes sign for a VP far below the CoM (hip removes, then injects energy)",
        "r_VP < −0.3 m: dip before mid-stance; smaller |r_VP|: none",
        f"min cumulative hip work at r_VP < {DEEP_VP:g} m: {_span(mins)} J",
        len(good),
        len(ok),
        note,
    )


def claim_hip_above_inject_first(rows: list[dict]) -> Claim:
    """For a VP above the CoM the hip injects energy first and removes some after mid-stance (peak after MS)."""
    ok = [r for r in _ok(rows, "hip_cum_max_phase_pct", "ms_phase_pct", "hip_cum_min_J") if r["r_vp"] > 0]
    good = [r for r in ok if r["hip_cum_max_phase_pct"] > r["ms_phase_pct"] and not _has_dip(r)]
    return Claim(
        "ha",
        "VP above: hip injects first, removes after mid-stance",
        "switch after MS",
        f"hip energy peak at {_span([r['hip_cum_max_phase_pct'] for r in ok])} % of stance "
        f"(MS {_span([r['ms_phase_pct'] for r in ok])} %)",
        len(good),
        len(ok),
    )


def claim_energy_extremum_nears_ms(rows: list[dict]) -> Claim:
    """The hip-energy extremum (max above, min below) moves towards mid-stance as |r_VP| grows, per speed/side."""
    keys = ("hip_cum_max_phase_pct", "hip_cum_min_phase_pct", "ms_phase_pct", "hip_cum_min_J")
    groups: dict[tuple[float, float], list[tuple[float, float]]] = {}
    for r in _ok(rows, *keys):
        if r["r_vp"] == 0.0:
            continue
        ext = r["hip_cum_max_phase_pct"] if r["r_vp"] > 0 or not _has_dip(r) else r["hip_cum_min_phase_pct"]
        groups.setdefault((r["speed"], math.copysign(1.0, r["r_vp"])), []).append(
            (abs(r["r_vp"]), abs(ext - r["ms_phase_pct"]))
        )
    curves = {k: sorted(v) for k, v in groups.items() if len(v) >= 2}
    good = [k for k, c in curves.items() if _increasing([-d for _, d in c])]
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
        for r in _ok(rows, key):
            if r["r_vp"] != 0.0:
                groups.setdefault((r["speed"], math.copysign(1.0, r["r_vp"])), []).append((abs(r["r_vp"]), abs(r[key])))
        for c in groups.values():
            if len(c) >= 2:
                total += 1
                good += _increasing([y for _, y in sorted(c)])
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
    pairs = _pairs(rows, "leg_work_pos", "peak_leg_force", "peak_hip_torque")
    lw = sum(b["leg_work_pos"] < a["leg_work_pos"] for a, b in pairs)
    lf = sum(b["peak_leg_force"] < a["peak_leg_force"] for a, b in pairs)
    ht = [(a, b) for a, b in pairs if b["peak_hip_torque"] > a["peak_hip_torque"]]
    lost = sorted({f"{a['r_vp']:.1f}" for a, b in pairs if (a, b) not in ht})
    note = f"peak hip torque not higher below at |r_VP| = {', '.join(lost)} m" if lost else ""
    return Claim(
        "ll",
        "VP below: lower leg loading, higher peak hip torque (equal |r_VP|)",
        "leg work and force lower, peak hip torque higher below",
        f"leg work lower: {lw}/{len(pairs)}; leg force lower: {lf}/{len(pairs)}; hip torque higher: "
        f"{len(ht)}/{len(pairs)}",
        lw + lf + len(ht),
        3 * len(pairs),
        note,
    )


def claim_peak_hip_torque_grows(rows: list[dict]) -> Claim:
    """Peak hip torque grows with |r_VP| below the CoM, per speed."""
    groups: dict[float, list[tuple[float, float]]] = {}
    for r in _ok(rows, "peak_hip_torque"):
        if r["r_vp"] < 0:
            groups.setdefault(r["speed"], []).append((abs(r["r_vp"]), r["peak_hip_torque"]))
    curves = {k: sorted(v) for k, v in groups.items() if len(v) >= 2}
    good = [k for k, c in curves.items() if _increasing([y for _, y in c])]
    vals = [y for c in curves.values() for _, y in c]
    return Claim(
        "ht",
        "peak hip torque grows with |r_VP| for a VP below",
        "grows with |r_VP|",
        f"{_span(vals, 0)} N m over the VP-below conditions",
        len(good),
        len(curves),
    )


def claim_flexion_phase(rows: list[dict], v_max: float = 6.0) -> Claim:
    """Human comparison (intro): max forward flexion at 30 -> 20 % of the stride, earlier with speed, for
    2.5-6 m/s. Checked for the forward-pitching gaits (VP below) at speeds <= v_max: inside [20, 30] %
    and moving earlier with speed."""
    ok = [r for r in _ok(rows, "max_flexion_phase_pct") if r["r_vp"] < 0 and r["speed"] <= v_max]
    inside = [r for r in ok if 20.0 <= r["max_flexion_phase_pct"] <= 30.0]
    curves = {k: c for k, c in _curves(ok, "max_flexion_phase_pct").items() if len(c) >= 2}
    earlier = [k for k, c in curves.items() if _increasing([-y for _, y in c])]
    above = [r["max_flexion_phase_pct"] for r in _ok(rows, "max_flexion_phase_pct") if r["r_vp"] > 0]
    return Claim(
        "fl",
        f"phase of max forward flexion (humans, ≤ {v_max:g} m/s), VP below",
        "30 % → 20 % of the stride (humans)",
        f"{_span([r['max_flexion_phase_pct'] for r in ok])} %",
        len(inside) + len(earlier),
        len(ok) + len(curves),
        f"inside 20–30 %: {len(inside)}/{len(ok)}; earlier with speed: {len(earlier)}/{len(curves)} radii. "
        f"VP above pitches backward in stance: max forward flexion at {_span(above)} % (right after TD).",
    )


CLAIMS: tuple[Callable[[list[dict]], Claim], ...] = (
    claim_pitch_direction,
    claim_excursion_below_larger,
    claim_excursion_grows_with_speed,
    claim_rate_grows_with_speed,
    claim_magnitudes,
    claim_duty_factor_decreases,
    claim_duty_factor_in_band,
    claim_touchdown_angle,
    claim_table2,
    claim_hip_work,
    claim_hip_sign_change,
    claim_hip_above_inject_first,
    claim_energy_extremum_nears_ms,
    claim_hip_work_magnitude_grows,
    claim_leg_loading,
    claim_peak_hip_torque_grows,
    claim_flexion_phase,
)


def evaluate_claims(rows: list[dict]) -> list[Claim]:
    return [f(rows) for f in CLAIMS]


# --- the readings the paper leaves open ---------------------------------------------------------------------------
def magnitude_readings(rows: list[dict]) -> list[tuple[str, str, float, float, float, float]]:
    """(quantity, reading, ours above, paper above, ours below, paper below) for the pitch magnitudes."""
    ok = _ok(rows, "excursion_deg", "stance_omega_mean_deg_s")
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
    ok = _ok(rows, "duty_factor")
    out = []
    for name, f in (("per stride, t_c/(2T)", 1.0), ("per step, t_c/T", 2.0)):
        vals = [(r["speed"], f * r["duty_factor"]) for r in ok]
        inside = sum(band.bounds(v)[0] <= d <= band.bounds(v)[1] for v, d in vals)
        out.append((name, inside, len(vals), _span([d for _, d in vals], 3)))
    return out


def excursion_decomposition(rows: list[dict]) -> list[tuple[float, float, float, float, float, float, float]]:
    """Per r_VP != 0, slowest vs fastest speed: ratios of excursion, |mean stance rate|, contact time, their
    product |ω̄|·t_c (net pitch change over stance), and the excursion beyond it at both speeds (deg)."""
    at = _at(_ok(rows, "excursion_deg", "stance_omega_mean_deg_s", "contact_time"))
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


# --- the report ----------------------------------------------------------------------------------------------------
def _md_table(header: list[str], rows: list[list[str]]) -> list[str]:
    out = ["| " + " | ".join(c.replace("|", "\\|") for c in header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(c.replace("|", "\\|") for c in row) + " |" for row in rows]
    return out


def render_markdown(study: StudyData, rows: list[dict], claims: list[Claim]) -> str:
    ok = _ok(rows)
    prov = next((r for r in ok), rows[0] if rows else {})
    speeds, radii = study.speeds, study.radii
    n = {v: sum(c.verdict == v for c in claims) for v in ("PASS", "PARTLY", "FAIL", "N/A")}
    L = [
        f"# Claims report: {study.root.name}",
        "",
        f"Data: `{study.root}` — {len(rows)} conditions ({len(ok)} with a steady gait), speeds "
        f"{', '.join(f'{v:g}' for v in speeds)} m/s × r_VP {', '.join(f'{r:+.1f}' for r in radii)} m. "
        f"Package {prov.get('package_version', '?')}, commit {prov.get('git_commit', '?')}, MuJoCo "
        f"{prov.get('mujoco_version', '?')}, timestep {prov.get('timestep', '?')} s. Remade from saved data by "
        f"`tslip report {study.root}`.",
        "",
        "Signs: angles counter-clockwise positive (backward pitch > 0); the lean is 10° forward. Verdicts: PASS = "
        "every counted item agrees, PARTLY = some, FAIL = none. Counts are conditions, pairs (equal |r_VP|) or "
        f"curves, as each line says. Numbers 'match' within ±{REL_TOL:.0%} (angles ±{ANGLE_TOL_DEG:g}°).",
        "",
        f"**Summary:** {n['PASS']} PASS, {n['PARTLY']} PARTLY, {n['FAIL']} FAIL, {n['N/A']} N/A "
        f"of {len(claims)} claims.",
        "",
        "## Claims",
        "",
    ]
    L += _md_table(
        ["claim", "paper", "ours", "count", "verdict"],
        [[c.title, c.paper, c.ours, c.count, f"**{c.verdict}**"] for c in claims],
    )
    notes = [c for c in claims if c.note]
    if notes:
        L += ["", "Notes:", ""] + [f"- {c.title}: {c.note}" for c in notes]
    L += ["", "## Readings the paper leaves open", "", "### Touch-down angle: from the ground or from the trunk?", ""]
    tr = touchdown_readings(rows)
    table = []
    for name, per in tr.items():
        m = sum(_td_matches(*x) for x in per.values())
        r0 = per.get(0.0)
        ends = f"{r0[1]:.1f} → {r0[3]:.1f}" if r0 else "–"
        table.append(
            [
                name,
                ends,
                _span([x[1] for x in per.values()]) + " → " + _span([x[3] for x in per.values()]),
                f"{m}/{len(per)}",
            ]
        )
    L += _md_table(["reading", "r_VP = 0 (slow → fast), deg", "all r_VP, deg", "78 → 71 ± 2°"], table)
    best = [row[0] for row in table if row[3].split("/")[0] == row[3].split("/")[1] and row[3] != "0/0"]
    L += [
        "",
        "The paper's 78° → 71° is the Literature column of its Table I (Sharbafi 2013, McMahon 1990; the chosen "
        "value is f_H(ẋ)), so it need not be the simulation's output. "
        + (
            f"Reading(s) that reproduce it at every r_VP: {', '.join(best)}. "
            if best
            else "No reading reproduces it at every r_VP. "
        )
        + _td_best_note(tr)
        + "Note: θ_L − θ_trunk is the leg angle from the line perpendicular to the trunk only if the trunk angle is "
        "counted clockwise-positive; with this package's counter-clockwise convention and a forward lean, the angle "
        "between the leg and the trunk's forward perpendicular is θ_L + θ_trunk.",
        "",
        "### Duty factor: per stride or per step?",
        "",
    ]
    L += _md_table(
        ["reading", "inside the human band", "range"], [[a, f"{b}/{c}", d] for a, b, c, d in duty_factor_readings(rows)]
    )
    L += [
        "",
        "The band (data/duty_factor_human.csv) is per stride. Read per step (2×), our values lie above the "
        "band (and mostly above 0.5, which biomechanics calls walking), so only the per-stride reading fits.",
        "",
        "### Pitch magnitudes: which excursion, which angular velocity?",
        "",
    ]
    L += _md_table(
        ["quantity", "reading", "ours above", "paper above", "ours below", "paper below"],
        [[q, rd, _fmt(a), _fmt(pa, 0), _fmt(b), _fmt(pb, 0)] for q, rd, a, pa, b, pb in magnitude_readings(rows)],
    )
    L += ["", "## Why the excursion falls with speed", ""]
    dec = excursion_decomposition(rows)
    L += _md_table(
        [
            "r_VP (m)",
            "excursion ratio",
            "|ω̄| ratio",
            "t_c ratio",
            "|ω̄|·t_c ratio",
            "exc − |ω̄|t_c slow (deg)",
            "… fast (deg)",
        ],
        [
            [f"{r:+.1f}", f"{e:.2f}", f"{w:.2f}", f"{t:.2f}", f"{p:.2f}", f"{s0:.2f}", f"{s1:.2f}"]
            for r, e, w, t, p, s0, s1 in dec
        ],
    )
    L += [
        "",
        f"Ratios are fastest / slowest speed ({speeds[-1]:g} / {speeds[0]:g} m/s) at fixed r_VP. The mean stance "
        "rate grows with speed, as the paper says, but the contact time shrinks about as fast, so the net pitch "
        "change over stance, |ω̄|·t_c, stays nearly flat (VP below) or falls (VP above). The excursion is that "
        "net change plus the overshoot carried into stance by the flight rotation (last two columns), which also "
        "shrinks. The paper's argument (larger GRF → larger moment → larger oscillation) leaves out the shorter "
        "contact time.",
        "",
        "## Local stability: largest |Floquet multiplier| of the closed loop",
        "",
    ]
    at = _at([r for r in rows if r.get("speed") is not None and r.get("r_vp") is not None])
    L += _md_table(
        ["speed (m/s)"] + [f"{r:+.1f}" for r in radii],
        [
            [f"{v:g}"] + [_fmt((at.get((round(v, 6), round(r, 6))) or {}).get("floquet_abs_max"), 3) for r in radii]
            for v in speeds
        ],
    )
    fl = [r for r in ok if isinstance(r.get("floquet_abs_max"), float)]
    unstable = [r["condition_id"] for r in fl if r["floquet_abs_max"] > 1.0 + 1e-3 and r["r_vp"] != 0.0]
    L += [
        "",
        "< 1: the periodic gait attracts nearby states under the paper's controller (Raibert touch-down law and VP "
        "adaptation). At r_VP = 0 a multiplier of 1 is expected: with the VP at the CoM the GRF passes through "
        "the CoM whatever the pitch, so nothing acts on the pitch (an offset persists, a rate offset drifts): "
        "the 10° lean is not held there, only kept if started exactly. "
        + (
            f"Above 1 (locally unstable with these gains): {', '.join(unstable)}."
            if unstable
            else "No condition off the CoM is above 1."
        ),
        "",
        "## Conditions with no gait",
        "",
    ]
    bad = [r for r in rows if r.get("status") != "ok"]
    L += [f"- {r['condition_id']}: {r.get('status')} — {r.get('reason') or 'no reason given'}" for r in bad] or [
        "None: every condition of the grid has a steady gait."
    ]
    L += ["", "Comparison gaits (extras/, for Figs. 3 and 4):", ""]
    extras = study.root / "extras"
    names = (
        sorted(p.name for p in extras.iterdir() if p.is_dir() and not p.name.startswith("."))
        if (extras.is_dir())
        else []
    )
    for name in names:
        cond = study.condition(name, "extras")
        if cond is not None:
            st = cond.record.get("status")
            L.append(f"- extras/{name}: {st}" + (f" — {cond.record.get('reason')}" if st != "ok" else ""))
    if not names:
        L.append("- none in this study (Figs. 3 and 4 leave those panels empty)")
    figs = sorted((study.root / FIGURES_DIR).glob("*.png"))
    if figs:
        L += ["", "## Figures", ""] + [f"![{p.stem}]({FIGURES_DIR}/{p.name})" for p in figs]
    return "\n".join(L) + "\n"


def markdown_to_html(md: str, title: str = "report") -> str:
    """The small subset of Markdown that render_markdown writes (headings, tables, lists, images, bold, code)."""

    def inline(text: str) -> str:
        t = html.escape(text, quote=False)
        t = re.sub(r"!\[([^\]]*)\]\(([^)]+)\)", r'<img alt="\1" src="\2" style="max-width:100%">', t)
        t = re.sub(r"\*\*([^*]+)\*\*", r"<b>\1</b>", t)
        return re.sub(r"`([^`]+)`", r"<code>\1</code>", t)

    out, lines, i = [], md.splitlines(), 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("#"):
            k = len(line) - len(line.lstrip("#"))
            out.append(f"<h{k}>{inline(line[k:].strip())}</h{k}>")
        elif line.startswith("|"):
            block = []
            while i < len(lines) and lines[i].startswith("|"):
                block.append(lines[i])
                i += 1
            cells = [re.split(r"(?<!\\)\|", b.strip()[1:-1]) for b in block if not b.startswith("|---")]
            out.append("<table>")
            for j, row in enumerate(cells):
                tag = "th" if j == 0 else "td"
                out.append(
                    "<tr>"
                    + "".join(f"<{tag}>{inline(c.strip().replace(chr(92) + '|', '|'))}</{tag}>" for c in row)
                    + "</tr>"
                )
            out.append("</table>")
            continue
        elif line.startswith("- "):
            out.append("<ul>")
            while i < len(lines) and lines[i].startswith("- "):
                out.append(f"<li>{inline(lines[i][2:])}</li>")
                i += 1
            out.append("</ul>")
            continue
        elif line.strip():
            out.append(f"<p>{inline(line)}</p>")
        i += 1
    style = (
        "body{font-family:sans-serif;max-width:70em;margin:2em auto;line-height:1.4}"
        "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:3px 6px;"
        "vertical-align:top}th{background:#eee}"
    )
    body = "\n".join(out)
    return (
        f'<!DOCTYPE html>\n<html><head><meta charset="utf-8"><title>{html.escape(title)}</title>'
        f"<style>{style}</style></head><body>\n{body}\n</body></html>\n"
    )


def make_report(root: Path) -> Path:
    """Evaluate every claim on the study in `root`; write root/report.md and root/report.html."""
    study = StudyData(root)
    rows = augment_rows(study)
    claims = evaluate_claims(rows)
    md = render_markdown(study, rows, claims)
    path = study.root / REPORT_MD
    tmp = path.with_name(f".{REPORT_MD}.tmp")
    tmp.write_text(md)
    tmp.replace(path)
    html_path = study.root / REPORT_HTML
    tmp = html_path.with_name(f".{REPORT_HTML}.tmp")
    tmp.write_text(markdown_to_html(md, f"Claims report: {study.root.name}"))
    tmp.replace(html_path)
    return path
