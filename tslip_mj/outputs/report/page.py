"""The study's results as a page of the repository's documentation (docs/results.md), made from a study folder.

`tslip report DIR --page docs/results.md` writes it: where the data came from, the claims, every condition's key
numbers, the readings of the excursion and of the stability, and, after `tslip study --robust`, the robustness
tables. Every number is taken from the folder's tables; the page is never typed by hand (tests/test_docs.py
recomputes a sample of its rows with the installed code).
"""

from __future__ import annotations

from pathlib import Path

from ...study.spec import source_digest
from ...study.storage import MANIFEST_FILE, StudyData, read_json
from ..figures.robust_figures import robustness_rows
from .claim import Claim, verdict_counts
from .controller import controller_commits, controller_rows, controller_section
from .render import claims_table, excursion_section, locally_stable, md_table, stability_section
from .robustness import robustness_section
from .rows import fmt, with_gait

CONDITION_COLUMNS = (
    ("speed (m/s)", "speed", 0),
    ("r_VP (m)", "r_vp", 1),
    ("excursion (deg)", "excursion_deg", 2),
    ("mean stance rate (deg/s)", "stance_omega_mean_deg_s", 1),
    ("duty factor", "duty_factor", 3),
    ("touch-down angle (deg)", "theta_td_deg", 2),
    ("net hip work (J)", "hip_work_net", 2),
    ("peak hip torque (N m)", "peak_hip_torque", 1),
    ("largest |Floquet multiplier|", "floquet_abs_max", 4),
)


def condition_rows(rows: list[dict]) -> list[list[str]]:
    """Every condition's key numbers, one row each (a gait's status is 'ok'; otherwise the status, no numbers)."""
    out = []
    for r in sorted(rows, key=lambda r: (r["speed"], r["r_vp"])):
        ok = r.get("status") == "ok"
        cells = [
            f"{r[key]:.{nd}f}" if key in ("speed", "r_vp") else (fmt(r.get(key), nd) if ok else "–")
            for _, key, nd in CONDITION_COLUMNS
        ]
        fl = r.get("floquet_abs_max")
        if not ok or fl is None:
            stable = "–"
        elif fl < 1.0:
            stable = f"yes, by {1.0 - fl:.1e} (marginal)" if 1.0 - fl < MARGINAL else "yes"
        else:
            stable = "no"
        out.append(cells[:2] + [str(r.get("status")), stable] + cells[2:])
    return out


MARGINAL = 1e-9  # a largest |Floquet multiplier| this close below 1 is a neutral mode, stable only as computed


def marginal_text(rows: list[dict]) -> str:
    """'; 1 of them below 1 by less than 1e-09, a neutral mode: v04.00_r+0.000', or ''."""
    stable, _ = locally_stable(rows)
    thin = [r["condition_id"] for r in stable if 1.0 - r["floquet_abs_max"] < MARGINAL]
    if not thin:
        return ""
    return f"; {len(thin)} of them below 1 by less than {MARGINAL:g}, a neutral mode: {', '.join(thin)}"


def condition_table(rows: list[dict]) -> list[str]:
    header = [c for c, _, _ in CONDITION_COLUMNS]
    return md_table(header[:2] + ["status", "locally stable"] + header[2:], condition_rows(rows))


def results_page(study: StudyData, rows: list[dict], claims: list[Claim], command: str) -> str:
    """The page (Markdown): provenance, claims, per-condition numbers, readings, robustness."""
    prov = next(iter(with_gait(rows)), rows[0])
    manifest = read_json(study.root / MANIFEST_FILE) or {}
    digest = (manifest.get("inputs") or {}).get("code_digest", "unknown")
    now = "" if digest == source_digest() else f" (the code making this page has sources {source_digest()})"
    stable, _ = locally_stable(rows)
    n = verdict_counts(claims)
    robust = robustness_rows(study)
    blocks = [
        [
            "# Results of the paper's study",
            "",
            "<!-- Generated from a study folder; do not edit by hand: remake it with the command below. -->",
            "",
            f"Made by `{command}` from a study folder that `tslip study{' --robust' if robust is not None else ''}` "
            f"computed: tslip-mj {prov.get('package_version')} (sources {digest}){now}, MuJoCo "
            f"{prov.get('mujoco_version')}, timestep {prov.get('timestep')} s, {prov.get('integrator')}. "
            "`tests/test_docs.py` recomputes a sample of these rows with the installed code and compares them.",
            "",
            f"**{len(rows)} conditions**, speeds {', '.join(f'{v:g}' for v in study.speeds)} m/s × r_VP "
            f"{', '.join(f'{r:+.1f}' for r in study.radii)} m: {len(with_gait(rows))} of {len(rows)} with a "
            f"periodic gait (the orbit solver), {len(stable)} of those locally stable with the grid's gains "
            f"(largest |Floquet multiplier| < 1){marginal_text(rows)}; the designed controller of the robustness "
            "section has gains of its own. "
            f"Claims of the paper: {n['PASS']} PASS, {n['PARTLY']} PARTLY, {n['FAIL']} FAIL, {n['N/A']} N/A of "
            f"{len(claims)}.",
        ],
        claims_table(claims),
        ["## Every condition", ""] + condition_table(rows),
        excursion_section(rows, study.speeds),
        stability_section(rows, study.speeds, study.radii),
        robustness_section(robust),
        controller_section(controller_rows(study.root), controller_commits(study.root)),
    ]
    return "\n\n".join("\n".join(b) for b in blocks if b) + "\n"


def page_command(root: Path, page: Path) -> str:
    return f"tslip report {root} --page {page}"
