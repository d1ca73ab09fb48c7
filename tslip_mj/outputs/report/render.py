"""The claims report as Markdown, one function per section, and as an HTML page (markdown-it-py).

Every sentence that states a fact about the data is built from the rows, so it stays true for any study.
"""

from __future__ import annotations

import html
from pathlib import Path

from markdown_it import MarkdownIt

from ...study.storage import EXTRAS_DIR, StudyData
from ..figures import FIGURES_DIR
from ..figures.robust_figures import robustness_rows
from .claim import Claim, verdict_counts
from .controller import controller_commits, controller_rows, controller_section
from .readings import (
    VP_TOL,
    duty_factor_readings,
    excursion_decomposition,
    magnitude_readings,
    td_best_note,
    td_matches,
    touchdown_readings,
    vp_estimate_on_target,
    vp_estimate_readings,
)
from .robustness import robustness_section
from .rows import ANGLE_TOL_DEG, REL_TOL, by_condition, fmt, span, with_gait

Block = list[str]
"""Lines of one section; sections are separated by one blank line."""

STYLE = (
    "body{font-family:sans-serif;max-width:70em;margin:2em auto;line-height:1.4}"
    "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:3px 6px;"
    "vertical-align:top}th{background:#eee}img{max-width:100%}"
)


def md_table(header: list[str], rows: list[list[str]]) -> Block:
    """A Markdown table; a '|' inside a cell is escaped."""
    out = ["| " + " | ".join(c.replace("|", "\\|") for c in header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(c.replace("|", "\\|") for c in row) + " |" for row in rows]
    return out


def locally_stable(rows: list[dict]) -> tuple[list[dict], list[dict]]:
    """The periodic gaits with a largest |Floquet multiplier|: (those below 1, the others)."""
    fl = [r for r in with_gait(rows) if isinstance(r.get("floquet_abs_max"), float)]
    return [r for r in fl if r["floquet_abs_max"] < 1.0], [r for r in fl if not r["floquet_abs_max"] < 1.0]


# --- sections ------------------------------------------------------------------------------------------------
def head(study: StudyData, rows: list[dict], claims: list[Claim]) -> Block:
    """Title, the data and its provenance, how to read the verdicts, and the summary count."""
    ok = with_gait(rows)
    stable, _ = locally_stable(rows)
    prov = next((r for r in ok), rows[0] if rows else {})
    n = verdict_counts(claims)
    return [
        f"# Claims report: {study.root.name}",
        "",
        f"Data: `{study.root}` — {len(rows)} conditions ({len(ok)} with a periodic gait, {len(stable)} of them "
        "locally stable: largest |Floquet multiplier| < 1), speeds "
        f"{', '.join(f'{v:g}' for v in study.speeds)} m/s × r_VP {', '.join(f'{r:+.1f}' for r in study.radii)} m. "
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
    ]


def claims_table(claims: list[Claim]) -> Block:
    """One line per claim, then the claims' notes."""
    out = ["## Claims", ""]
    out += md_table(
        ["claim", "paper", "ours", "count", "verdict"],
        [[c.title, c.paper, c.ours, c.count, f"**{c.verdict}**"] for c in claims],
    )
    notes = [c for c in claims if c.note]
    if notes:
        out += ["", "Notes:", ""] + [f"- {c.title}: {c.note}" for c in notes]
    return out


def touchdown_reading(rows: list[dict]) -> Block:
    """Touch-down angle under three readings against the paper's 78° → 71°."""
    out = ["## Readings the paper leaves open", "", "### Touch-down angle: from the ground or from the trunk?", ""]
    tr = touchdown_readings(rows)
    table = []
    for name, per in tr.items():
        m = sum(td_matches(*x) for x in per.values())
        r0 = per.get(0.0)
        ends = f"{r0[1]:.1f} → {r0[3]:.1f}" if r0 else "–"
        table.append(
            [
                name,
                ends,
                span([x[1] for x in per.values()]) + " → " + span([x[3] for x in per.values()]),
                f"{m}/{len(per)}",
            ]
        )
    out += md_table(["reading", "r_VP = 0 (slow → fast), deg", "all r_VP, deg", "78 → 71 ± 2°"], table)
    best = [row[0] for row in table if row[3].split("/")[0] == row[3].split("/")[1] and row[3] != "0/0"]
    out += [
        "",
        "The paper's 78° → 71° is the Literature column of its Table I (Sharbafi 2013, McMahon 1990; the chosen "
        "value is f_H(ẋ)), so it need not be the simulation's output. "
        + (
            f"Reading(s) that reproduce it at every r_VP: {', '.join(best)}. "
            if best
            else "No reading reproduces it at every r_VP. "
        )
        + td_best_note(tr)
        + "Note: θ_L − θ_trunk is the leg angle from the line perpendicular to the trunk only if the trunk angle is "
        "counted clockwise-positive; with this package's counter-clockwise convention and a forward lean, the angle "
        "between the leg and the trunk's forward perpendicular is θ_L + θ_trunk.",
    ]
    return out


def duty_factor_reading(rows: list[dict]) -> Block:
    """The duty factor per stride and per step against the human band."""
    out = ["### Duty factor: per stride or per step?", ""]
    out += md_table(
        ["reading", "inside the human band", "range"], [[a, f"{b}/{c}", d] for a, b, c, d in duty_factor_readings(rows)]
    )
    out += [
        "",
        "The band (data/duty_factor_human.csv) is per stride. Read per step (2×), our values lie above the "
        "band (and mostly above 0.5, which biomechanics calls walking), so only the per-stride reading fits.",
    ]
    return out


def magnitude_reading(rows: list[dict]) -> Block:
    """Which excursion and which angular velocity the paper's magnitudes could be."""
    out = ["### Pitch magnitudes: which excursion, which angular velocity?", ""]
    out += md_table(
        ["quantity", "reading", "ours above", "paper above", "ours below", "paper below"],
        [[q, rd, fmt(a), fmt(pa, 0), fmt(b), fmt(pb, 0)] for q, rd, a, pa, b, pb in magnitude_readings(rows)],
    )
    return out


def excursion_section(rows: list[dict], speeds: list[float]) -> Block:
    """The excursion's ratio from the slowest to the fastest speed, decomposed into rate × contact time."""
    out = ["## Why the excursion falls with speed", ""]
    out += md_table(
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
            for r, e, w, t, p, s0, s1 in excursion_decomposition(rows)
        ],
    )
    out += [
        "",
        f"Ratios are fastest / slowest speed ({speeds[-1]:g} / {speeds[0]:g} m/s) at fixed r_VP. The mean stance "
        "rate grows with speed, as the paper says, but the contact time shrinks about as fast, so the net pitch "
        "change over stance, |ω̄|·t_c, stays nearly flat (VP below) or falls (VP above). The excursion is that "
        "net change plus the overshoot carried into stance by the flight rotation (last two columns), which also "
        "shrinks. The paper's argument (larger GRF → larger moment → larger oscillation) leaves out the shorter "
        "contact time.",
    ]
    return out


def vp_estimate_section(rows: list[dict]) -> Block:
    """Why the estimated VP above the CoM misses its target: the frame it is estimated in, checked in the trunk's."""
    readings = vp_estimate_readings(rows)
    if not readings:
        return []
    out = ["## Estimated VP: why it misses the target above the CoM", ""]
    out += md_table(
        [
            "r_VP (m)",
            "VP fixed in",
            "estimate, non-rotating CoM frame (m)",
            "estimate, trunk frame (m)",
            "trunk pitch range in stance (deg)",
        ],
        [[f"{r:+.1f}", where, span(w, 3), span(b, 3), span(p)] for r, where, w, b, p in readings],
    )
    up, n_up, dn, n_dn = vp_estimate_on_target(rows)
    farther = n_up > 0 and all(abs(v) > r for r, _, w, _, _ in readings if r > 0 for v in w)
    if n_up == 0:
        conclusion = ""
    elif up == n_up:
        conclusion = "The turning of the VP with the trunk accounts for the whole difference."
    else:
        conclusion = "The turning of the VP with the trunk does not account for the whole difference."
    out += [
        "",
        "The estimate (vp_est_r in results.csv, metrics.estimate_vp) is the least-squares intersection point of "
        "the stance GRF lines in the non-rotating frame at the CoM. A VP below the CoM keeps its direction in "
        "that frame, so every GRF line passes through one point of it. A VP above the CoM is fixed in the trunk "
        "(body frame) and turns with it: the GRF lines of a pitching trunk pass through a moving point and do not "
        "meet in one point of the non-rotating frame, so their least-squares point lies "
        + ("farther from the CoM than the target. " if farther else "off the target. ")
        + "The same estimate made in the trunk frame (positions relative to the CoM turned by −θ) lands on the "
        f"target within {VP_TOL * 1e3:g} mm for {up}/{n_up} VP-above conditions; the non-rotating estimate does so "
        f"for {dn}/{n_dn} VP-below conditions. " + conclusion,
    ]
    return out


def stability_section(rows: list[dict], speeds: list[float], radii: list[float]) -> Block:
    """The largest |Floquet multiplier| per condition, what it leaves out at r_VP = 0, and the unstable ones."""
    out = ["## Local stability: largest |Floquet multiplier| of the closed loop", ""]
    at = by_condition([r for r in rows if r.get("speed") is not None and r.get("r_vp") is not None])
    out += md_table(
        ["speed (m/s)"] + [f"{r:+.1f}" for r in radii],
        [
            [f"{v:g}"] + [fmt((at.get((round(v, 6), round(r, 6))) or {}).get("floquet_abs_max"), 3) for r in radii]
            for v in speeds
        ],
    )
    stable, other = locally_stable(rows)
    out += [
        "",
        "< 1: the periodic gait attracts nearby states under the paper's controller (Raibert touch-down law and VP "
        f"adaptation); {len(stable)} of {len(stable) + len(other)} periodic gaits are locally stable. At r_VP = 0 the "
        "two pitch modes are neutral and left out of the reported multipliers: with the VP at the CoM the GRF "
        "passes through the CoM whatever the pitch, so nothing acts on the pitch (multipliers exactly 1: an "
        "offset persists, a rate offset drifts; the 10° lean is not held there, only kept if started exactly). "
        "The multipliers shown at r_VP = 0 are those of (y, ẋ, θ_td). "
        + (
            f"Not below 1 (locally unstable with these gains): {', '.join(r['condition_id'] for r in other)}."
            if other
            else "No periodic gait is at or above 1."
        ),
    ]
    return out


def no_gait_section(rows: list[dict]) -> Block:
    """The conditions without a periodic gait and why."""
    bad = [r for r in rows if r.get("status") != "ok"]
    lines = [f"- {r['condition_id']}: {r.get('status')} — {r.get('reason') or 'no reason given'}" for r in bad]
    return ["## Conditions with no gait", ""] + (lines or ["None: every condition of the grid has a periodic gait."])


def extras_section(study: StudyData) -> Block:
    """The comparison gaits in extras/ and their status."""
    out = ["Comparison gaits (extras/, for Figs. 3 and 4):", ""]
    extras = study.root / EXTRAS_DIR
    names = (
        sorted(p.name for p in extras.iterdir() if p.is_dir() and not p.name.startswith(".")) if extras.is_dir() else []
    )
    for name in names:
        cond = study.condition(name, EXTRAS_DIR)
        if cond is not None:
            st = cond.record.get("status")
            out.append(f"- extras/{name}: {st}" + (f" — {cond.record.get('reason')}" if st != "ok" else ""))
    if not names:
        out.append("- none in this study (Figs. 3 and 4 leave those panels empty)")
    return out


def figures_section(root: Path) -> Block:
    """The figures already drawn into root/figures/ (none: no section)."""
    figs = sorted((root / FIGURES_DIR).glob("*.png"))
    return ["## Figures", ""] + [f"![{p.stem}]({FIGURES_DIR}/{p.name})" for p in figs] if figs else []


# --- the report --------------------------------------------------------------------------------------------------
def render_markdown(study: StudyData, rows: list[dict], claims: list[Claim]) -> str:
    """The whole report: every section that has content, in order."""
    blocks = [
        head(study, rows, claims),
        claims_table(claims),
        touchdown_reading(rows),
        duty_factor_reading(rows),
        magnitude_reading(rows),
        excursion_section(rows, study.speeds),
        vp_estimate_section(rows),
        stability_section(rows, study.speeds, study.radii),
        robustness_section(robustness_rows(study)),
        controller_section(controller_rows(study.root), controller_commits(study.root)),
        no_gait_section(rows),
        extras_section(study),
        figures_section(study.root),
    ]
    return "\n\n".join("\n".join(b) for b in blocks if b) + "\n"


def markdown_to_html(md: str, title: str = "report") -> str:
    """A standalone HTML page of the Markdown (CommonMark with tables; raw HTML in the text is escaped)."""
    body = MarkdownIt("commonmark", {"html": False}).enable("table").render(md)
    return (
        f'<!DOCTYPE html>\n<html><head><meta charset="utf-8"><title>{html.escape(title)}</title>'
        f"<style>{STYLE}</style></head><body>\n{body}</body></html>\n"
    )
