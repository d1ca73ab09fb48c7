"""The report's controller section (`tslip study --controller`): what reaches each gait from the documented
start, as 7x7 tables (converged in how many steps, or why not) of the designed procedure (the paper's switch rule,
the default), the same with the orbit-distance switch rule, and pure Eq. 7; every count with its denominator,
counted from controller.csv."""

from __future__ import annotations

import re
from collections import Counter

from ...study.controller_table import CONTROLLER_TABLE_FILE, PURE_EQ7_STEPS, read_controller_table, summary

Block = list[str]

TITLES = {
    "designed": "The designed procedure (phase 1 ends when the gait has settled: the paper's switch rule)",
    "designed_orbit_rule": "The designed procedure with the orbit-distance switch rule",
    "pure_eq7": f"Pure Eq. 7 (variant `paper`: one PID stage, no pitch-rate term, no other attempt; "
    f"{PURE_EQ7_STEPS} adaptation steps allowed)",
}


def controller_rows(root) -> list[dict] | None:
    """The rows of a study's controller.csv, or None when it has none."""
    from pathlib import Path

    path = Path(root) / CONTROLLER_TABLE_FILE
    return read_controller_table(path) if path.exists() else None


def controller_commits(root) -> list[str]:
    """The code versions (git commits) that computed a study's controller runs, from controller/<id>.json."""
    import json
    from pathlib import Path

    out = set()
    for path in sorted((Path(root) / "controller").glob("*.json")):
        try:
            out.add(str(json.loads(path.read_text()).get("provenance", {}).get("git_commit") or "unknown"))
        except (OSError, ValueError, AttributeError):
            out.add("unreadable")
    return sorted(out)


def _cell(r: dict, run: str) -> str:
    if run == "pure_eq7" and r["r_vp"] == 0.0:
        return f"{int(r[f'{run}_steps'])} (phase 1 only)" if r[f"{run}_reached"] else f"**no**: {r[f'{run}_status']}"
    if r[f"{run}_reached"]:
        att = r[f"{run}_attempt"]
        tail = "" if r[f"{run}_first_attempt"] else f", attempt {int(att) if att is not None else '?'}"
        return f"{int(r[f'{run}_steps'])} ({r[f'{run}_variant']}{tail})"
    return f"**no**: {r[f'{run}_status']}"


def _table(rows: list[dict], run: str) -> Block:
    speeds = sorted({float(r["speed"]) for r in rows})
    radii = sorted({float(r["r_vp"]) for r in rows})
    at = {(round(float(r["speed"]), 6), round(float(r["r_vp"]), 6)): r for r in rows}
    lines = ["| speed (m/s) | " + " | ".join(f"{x:+.1f}" for x in radii) + " |", "|" + "---|" * (len(radii) + 1)]
    for v in speeds:
        cells = [(_cell(at[k], run) if (k := (round(v, 6), round(x, 6))) in at else "-") for x in radii]
        lines.append(f"| {v:g} | " + " | ".join(cells) + " |")
    return lines


def _why_not(rows: list[dict], run: str) -> str:
    fails = [r for r in rows if not r[f"{run}_reached"] and not (run == "pure_eq7" and r["r_vp"] == 0.0)]
    if not fails:
        return ""
    kinds = Counter(_kind(r[f"{run}_reason"] or r[f"{run}_status"] or "-") for r in fails)
    return "Why not: " + "; ".join(f"{n} × {k}" for k, n in kinds.most_common()) + "."


def controller_section(rows: list[dict] | None, commits: list[str] | None = None) -> Block:
    if not rows:
        return []
    s = summary(rows)
    made = f" Computed by tslip-mj at {', '.join(commits)}." if commits else ""
    out = [
        "## What reaches each gait (tslip study --controller)",
        "",
        "Each run starts from the documented start (`control_design.start_state`: apex at the target speed, trunk at "
        "the desired lean, not rotating) and is designed for its condition: the design knows the condition's "
        "periodic orbit (Newton), the orbits of its phase-1 stages and the gains from their Jacobians. A cell gives "
        "the steps to converge onto the orbit and the variant that ran (`+startup`: the start-up limits on the "
        "touch-down angle acted; `+dw`: the pitch-rate term; `+ladder`: several PID stages), with the attempt when "
        "it was not the first; or why the run did not converge." + made,
    ]
    for run, title in TITLES.items():
        x = s[run]
        first = f", {x['first_attempt']} of them on the first attempt" if run != "pure_eq7" else ""
        where = " with a VP off the CoM (Eq. 7 has no VP angle to adapt at r_VP = 0)" if run == "pure_eq7" else ""
        out += [
            "",
            f"### {title}",
            "",
            f"Converged at {x['reached']}/{x['n']} conditions{where}{first}; median {x['steps_median']:.0f} steps."
            if x["reached"]
            else f"Converged at 0/{x['n']} conditions{where}.",
            "",
            *_table(rows, run),
        ]
        why = _why_not(rows, run)
        if why:
            out += ["", why]
    return out


def _kind(reason: str) -> str:
    """The kind of a reason, for counting alike ones together: its first part, without the numbers of the
    condition (an unstable loop's radii)."""
    return re.sub(r" \(smallest radius [^)]*\)", "", reason.split(";")[0])[:120]
