"""The claims checked on a biped walking study: the paper's pitch-direction rule carried to walking, the marks of
spring-mass walking (double-humped vertical GRF, double support), the trunk's excursion against the human range,
the energy bookkeeping of the undamped gait and the local stability of its orbits.

Each evaluator is a pure function of the table rows (`tslip_mj.study.tables.read_table`), counts conditions
with a gait (status ok and a value in the columns it reads) and returns a `Claim`; the grid's conditions without
a gait are named by the report, not counted here.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from ..figures.walk_data import human_excursion_band_deg
from .claim import Claim
from .rows import span, speed_list, with_gait

ENERGY_REL_TOL = 1e-3
"""Net work over a periodic step counts as zero when |net| <= ENERGY_REL_TOL * (that joint's positive work). The
walking grid's orbits close to within ~3e-5 of the positive leg work and ~3e-6 of the hip's (the sampled series and the
orbit's tolerances), so the tolerance leaves a margin of 30x and still calls a leak of 0.1 % of the work not zero."""


def claim_walk_pitch_direction(rows: list[dict]) -> Claim:
    """(a) in single support: VP above -> mean pitch rate > 0 (backward), below -> < 0 (forward)."""
    ok = [r for r in with_gait(rows, "single_stance_omega_mean_deg_s") if r["r_vp"] != 0.0]
    good = [r for r in ok if math.copysign(1.0, r["r_vp"]) * r["single_stance_omega_mean_deg_s"] > 0]
    up = [r["single_stance_omega_mean_deg_s"] for r in ok if r["r_vp"] > 0]
    dn = [r["single_stance_omega_mean_deg_s"] for r in ok if r["r_vp"] < 0]
    wrong = [r["condition_id"] for r in ok if r not in good]
    return Claim(
        "wa",
        "(a) pitch direction in single support: VP above → backward, below → forward",
        "Sec. I (a): a VP above makes the backward pitching of human walking's single stance (ω̄ > 0), below "
        "the forward one of running (ω̄ < 0)",
        f"mean single-support ω above {span(up)} deg/s, below {span(dn)} deg/s",
        len(good),
        len(ok),
        f"against the rule: {', '.join(wrong)}" if wrong else "",
    )


def claim_walk_double_hump(rows: list[dict]) -> Claim:
    """(b) the vertical GRF of a leg's stance has two humps (grf_y_peaks == 2)."""
    ok = with_gait(rows, "grf_y_peaks")
    good = [r for r in ok if r["grf_y_peaks"] == 2.0]
    other = [f"{r['condition_id']} ({r['grf_y_peaks']:g})" for r in ok if r not in good]
    counts = sorted({int(r["grf_y_peaks"]) for r in ok})
    return Claim(
        "wb",
        "(b) double-humped vertical GRF of each leg's stance",
        "spring-mass walking: two humps (Geyer et al. 2006)",
        f"humps per stance: {', '.join(str(c) for c in counts) or '–'}",
        len(good),
        len(ok),
        f"not two humps: {', '.join(other)}" if other else "",
    )


def claim_walk_double_support(rows: list[dict]) -> Claim:
    """(c) the gait has a double support: duty factor per stride > 0.5 (and a double-support time > 0)."""
    ok = with_gait(rows, "duty_factor")
    good = [r for r in ok if r["duty_factor"] > 0.5]
    ds = [1e3 * r["double_support_time"] for r in ok if isinstance(r.get("double_support_time"), float)]
    return Claim(
        "wc",
        "(c) double support: duty factor > 0.5",
        "walking: DF > 0.5",
        f"DF {span([r['duty_factor'] for r in ok], 3)}; double support {span(ds, 0)} ms per step",
        len(good),
        len(ok),
    )


def claim_walk_excursion_human(rows: list[dict]) -> Claim:
    """(d) the trunk's excursion (max θ − min θ) inside the human range, peak to peak (the paper's ±2–6°)."""
    lo, hi = human_excursion_band_deg()
    ok = with_gait(rows, "excursion_deg")
    inside = [r for r in ok if lo <= r["excursion_deg"] <= hi]
    by_radius: dict[float, list[float]] = {}
    for r in inside:
        by_radius.setdefault(r["r_vp"], []).append(r["speed"])
    per_radius = {r["r_vp"] for r in ok}
    where = "; ".join(
        f"r_VP {rv:+.1f} m at {speed_list(v)} m/s" + (" (every speed)" if len(v) == _n_at(ok, rv) else "")
        for rv, v in sorted(by_radius.items())
    )
    return Claim(
        "wd",
        "(d) trunk excursion inside the human range",
        f"humans: ±{lo / 2:g}–{hi / 2:g}° (Sec. I; an amplitude), i.e. {lo:g}–{hi:g}° peak to peak",
        f"excursion {span([r['excursion_deg'] for r in ok])}° (peak to peak); inside: {where or 'none'}",
        len(inside),
        len(ok),
        f"{len(by_radius)} of {len(per_radius)} radii reach the range at some speed. The paper gives the range for "
        "human locomotion, its sources on walking and on running, not for walking alone.",
    )


def _n_at(rows: list[dict], r_vp: float) -> int:
    return sum(r["r_vp"] == r_vp for r in rows)


def _net_zero(net: float, pos: float) -> bool:
    return abs(net) <= ENERGY_REL_TOL * abs(pos)


def claim_walk_energy(rows: list[dict]) -> Claim:
    """(e) undamped: the net hip work and the net leg work over a periodic step are zero (within the tolerance)."""
    keys = ("hip_work_net", "hip_work_pos", "leg_work_net", "leg_work_pos")
    ok = with_gait(rows, *keys)
    good = [
        r
        for r in ok
        if _net_zero(r["hip_work_net"], r["hip_work_pos"]) and _net_zero(r["leg_work_net"], r["leg_work_pos"])
    ]
    bad = [r["condition_id"] for r in ok if r not in good]

    def worst(joint: str) -> str:
        net = [abs(r[f"{joint}_work_net"]) for r in ok]
        rel = [abs(r[f"{joint}_work_net"]) / r[f"{joint}_work_pos"] for r in ok if r[f"{joint}_work_pos"] > 0]
        if not net:
            return "–"
        return f"{max(net):.1e} J" + (f" ({max(rel):.0e} of its positive work)" if rel else "")

    return Claim(
        "we",
        "(e) undamped energy bookkeeping: net hip and net leg work ≈ 0 per periodic step",
        "c = 0: no damper loses energy, so the hip's and the leg's net work over a period vanish",
        f"largest |net hip work| {worst('hip')}, |net leg work| {worst('leg')}; positive work: hip "
        f"{span([r['hip_work_pos'] for r in ok])} J, leg {span([r['leg_work_pos'] for r in ok])} J",
        len(good),
        len(ok),
        f"zero: |net| ≤ {ENERGY_REL_TOL:g} × that joint's positive work"
        + (f"; not zero: {', '.join(bad)}" if bad else ""),
    )


def claim_walk_stability(rows: list[dict]) -> Claim:
    """(f) local stability of the walking orbits under Eq. 7 at the fixed angle of attack: largest |Floquet| < 1."""
    ok = with_gait(rows, "floquet_abs_max")
    good = [r for r in ok if r["floquet_abs_max"] < 1.0]
    rho = [r["floquet_abs_max"] for r in ok]
    stable = "; ".join(f"{r['condition_id']} (below 1 by {1.0 - r['floquet_abs_max']:.1e})" for r in good)
    return Claim(
        "wf",
        "(f) locally stable walking orbits: largest |Floquet multiplier| < 1",
        "not in the paper (its running gaits settle under Eq. 7 and a Raibert law); here Eq. 7 alone, at the fixed "
        "angle of attack",
        f"largest |Floquet multiplier| {span(rho, 3)}",
        len(good),
        len(ok),
        f"{len(ok) - len(good)} of {len(ok)} orbits are locally unstable under this loop; below 1: {stable}"
        if stable
        else f"none of the {len(ok)} walking orbits is locally stable under this loop",
    )


WALK_CLAIMS: tuple[Callable[[list[dict]], Claim], ...] = (
    claim_walk_pitch_direction,
    claim_walk_double_hump,
    claim_walk_double_support,
    claim_walk_excursion_human,
    claim_walk_energy,
    claim_walk_stability,
)


def evaluate_walking_claims(rows: list[dict]) -> list[Claim]:
    return [f(rows) for f in WALK_CLAIMS]
