"""The report's robustness section (`tslip study --robust`): the designed controller per condition, the basin
fractions and the ground-step limits, and the comparison of a VP above, at and below the CoM, all from
robustness.csv. Every statement is counted from the rows."""

from __future__ import annotations

import math
import re
from collections import Counter
from statistics import median

from ...analysis.robust import RETURN_TOL, BasinRanges
from .rows import fmt

Block = list[str]


def _value(r: dict, key: str) -> float | None:
    v = r.get(key)
    return float(v) if isinstance(v, float) and math.isfinite(v) else None


def _grid(rows: list[dict], key: str, scale: float, nd: int, speeds: list[float], radii: list[float]) -> Block:
    at = {(round(float(r["speed"]), 6), round(float(r["r_vp"]), 6)): r for r in rows}
    header = "| speed (m/s) | " + " | ".join(f"{r:+.1f}" for r in radii) + " |"
    lines = [header, "|" + "---|" * (len(radii) + 1)]
    for v in speeds:
        cells = []
        for r in radii:
            row = at.get((round(v, 6), round(r, 6)))
            x = None if row is None else _value(row, key)
            cells.append(fmt(None if x is None else x * scale, nd))
        lines.append(f"| {v:g} | " + " | ".join(cells) + " |")
    return lines


def _compare(rows: list[dict], key: str) -> tuple[int, int, int]:
    """Matched pairs (same speed and |r_VP|) of a VP above and below: (above larger, below larger, equal)."""
    at = {(round(float(r["speed"]), 6), round(float(r["r_vp"]), 6)): r for r in rows}
    a = b = e = 0
    for (v, r), row in at.items():
        if r <= 0.0 or (v, -r) not in at:
            continue
        x, y = _value(row, key), _value(at[(v, -r)], key)
        if x is None or y is None:
            continue
        if x > y:
            a += 1
        elif y > x:
            b += 1
        else:
            e += 1
    return a, b, e


def _group_means(rows: list[dict], key: str) -> dict[str, float | None]:
    groups: dict[str, list[float]] = {"above": [], "at": [], "below": []}
    for r in rows:
        x = _value(r, key)
        if x is None:
            continue
        rv = float(r["r_vp"])
        groups["at" if abs(rv) < 1e-9 else ("above" if rv > 0 else "below")].append(x)
    return {k: (sum(v) / len(v) if v else None) for k, v in groups.items()}


def _kind(reason: str | None) -> str:
    """The kind of a failure, without its numbers ('trunk pitched to 84.6 deg (limit 80 deg)' -> 'trunk pitched
    past the limit')."""
    text = re.split(r"-?\d|[(:]", reason or "-")[0].strip()
    return {"trunk pitched to": "trunk pitched past the limit", "the foot met the face of a step": "tripped on the "
            "step's riser"}.get(text, text)  # fmt: skip


def _spectral_text(ok: list[dict]) -> str:
    rho = [float(r["floquet_abs_max"]) for r in ok if _value(r, "floquet_abs_max") is not None]
    if not rho:
        return ""
    below = sum(x < 1.0 for x in rho)
    return (
        f"The largest |Floquet multiplier| of the loop each gait runs in (its designed gains) is {min(rho):.3f} … "
        f"{max(rho):.3f}: {below} of {len(rho)} below 1 (the stability table above uses the orbit solver's grid "
        "gains instead). "
    )


def robustness_section(rows: list[dict] | None) -> Block:
    """The section, or nothing when the study has no robustness table."""
    if rows is None:
        return []
    out = ["## Robustness under the designed controller (`tslip study --robust`)", ""]
    if not rows:
        return out + ["robustness.csv has no rows."]
    speeds = sorted({float(r["speed"]) for r in rows})
    radii = sorted({float(r["r_vp"]) for r in rows})
    ok = [r for r in rows if r.get("status") == "ok"]
    variants = Counter(r.get("controller_variant") for r in ok)
    steps = [float(r["controller_steps"]) for r in ok if _value(r, "controller_steps") is not None]
    rng = BasinRanges()
    out += [
        f"The controller designed per condition (phase-1 orbits and gains from the Floquet multipliers, the "
        f"documented start; `tslip run --method controller`) reached the orbit at {len(ok)} of {len(rows)} "
        "conditions"
        + (
            f", in {median(steps):.0f} steps (median; {min(steps):.0f} … {max(steps):.0f}); variants: "
            + ", ".join(f"{k} {n}" for k, n in sorted(variants.items()))
            if steps
            else ""
        )
        + ". "
        + _spectral_text(ok)
        + (
            "Not reached: " + "; ".join(f"{r['condition_id']} ({r['reason']})" for r in rows if r not in ok) + "."
            if len(ok) < len(rows)
            else ""
        ),
        "",
        f"Basin: the running gait is kicked at an apex to a state drawn (Sobol) within ±{rng.y * 1e3:g} mm of apex "
        f"height, ±{rng.x_dot_fraction:.0%} of the speed, ±{math.degrees(rng.theta):g}° of pitch and "
        f"±{math.degrees(rng.theta_dot):g}°/s of pitch rate around the orbit's; the share that returns to the orbit "
        f"(scaled distance below {RETURN_TOL:g}) under the gait's own controller:",
        "",
    ]
    out += _grid(ok, "basin_fraction", 100.0, 0, speeds, radii)
    out += ["", "(% of the kicks that return.) Largest ground step down after which the gait returns (cm):", ""]
    out += _grid(ok, "step_down_max_m", 100.0, 1, speeds, radii)
    out += ["", "Largest step up (cm):", ""]
    out += _grid(ok, "step_up_max_m", 100.0, 1, speeds, radii)
    m_basin, m_down, m_up = (_group_means(ok, k) for k in ("basin_fraction", "step_down_max_m", "step_up_max_m"))
    pairs = {k: _compare(ok, k) for k in ("basin_fraction", "step_down_max_m", "step_up_max_m")}

    def order(means: dict[str, float | None], scale: float, unit: str, nd: int) -> str:
        known = {k: v for k, v in means.items() if v is not None}
        if not known:
            return "no data"
        best = max(known, key=known.get)
        return f"largest {best} the CoM (" + ", ".join(f"{k} {v * scale:.{nd}f}{unit}" for k, v in known.items()) + ")"

    def pair_text(name: str, key: str) -> str:
        a, b, e = pairs[key]
        n = a + b + e
        if not n:
            return f"{name}: no matched pairs"
        lead = "above" if a > b else ("below" if b > a else "neither")
        return f"{name}: the VP above is larger in {a}, below in {b}, equal in {e} of {n} matched pairs (lead: {lead})"

    out += [
        "",
        "VP above vs at vs below the CoM (means over the speeds; matched pairs compare +r_VP with −r_VP at the same "
        "speed):",
        "",
        f"- basin fraction: {order(m_basin, 100.0, ' %', 0)}; {pair_text('basin', 'basin_fraction')}.",
        f"- step down: {order(m_down, 100.0, ' cm', 1)}; {pair_text('step down', 'step_down_max_m')}.",
        f"- step up: {order(m_up, 100.0, ' cm', 1)}; {pair_text('step up', 'step_up_max_m')}.",
        "",
        "Why the step just beyond each limit did not return (conditions per reason):",
        "",
    ]
    for d in ("down", "up"):
        why = Counter(_kind(r.get(f"step_{d}_failure")) for r in ok if not r.get(f"step_{d}_capped"))
        capped = sum(bool(r.get(f"step_{d}_capped")) for r in ok)
        out.append(
            f"- step {d}: "
            + "; ".join(f"{k} ({n})" for k, n in why.most_common())
            + (f"; the search's largest step returned at {capped}" if capped else "")
        )
    out += ["", "Figure: fig11_robustness_vs_radius."]
    return out
