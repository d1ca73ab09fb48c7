"""What reaches each gait of a study (`tslip study --controller`): controller/<condition id>.json per condition
and controller.csv, the table the report's controller section is made from.

Per condition three runs, each from the documented start: the designed procedure with the paper's switch rule
(phase 1 ends when the gait has settled; the default), the same with the orbit-distance rule, and pure Eq. 7 (the
paper's law alone: one PID stage, no pitch-rate term, no other attempt, PURE_EQ7_STEPS adaptation steps). Each
row says whether it converged onto the orbit, in how many steps, with which variant and attempt, or why not.
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

from .. import fileio
from .storage import read_keyed
from .tables import read_csv, write_csv

CONTROLLER_DIR = "controller"
CONTROLLER_TABLE_FILE = "controller.csv"
PURE_EQ7_STEPS = 4000  # adaptation steps allowed to pure Eq. 7 (the designed runs: TwoPhaseParams' default)
RUNS = {
    "designed": {"switch_rule": "settle"},
    "designed_orbit_rule": {"switch_rule": "orbit"},
    "pure_eq7": {
        "variant": "paper",
        "ladder_mode": "best",
        "switch_rule": "settle",
        "max_steps_adapt": PURE_EQ7_STEPS,
        "passes": ("limits", "free"),  # the paper's law alone: not behind the start-up stage's VP ramp
    },
}
"""The runs of a condition: name -> keyword arguments of `run_paper_procedure`."""
RUN_FIELDS = ("status", "reached", "steps", "variant", "attempt", "first_attempt", "reason")
CONTROLLER_KINDS = {"condition_id": "text", "speed": "number", "r_vp": "number"} | {
    f"{run}_{f}": ("number" if f in ("steps", "attempt") else "flag" if f in ("reached", "first_attempt") else "text")
    for run in RUNS
    for f in RUN_FIELDS
}
CONTROLLER_COLUMNS = tuple(CONTROLLER_KINDS)


def controller_path(root: Path, cid: str) -> Path:
    return Path(root) / CONTROLLER_DIR / f"{cid}.json"


def controller_key(inputs_hash: str) -> str:
    """What a controller result depends on: the study's inputs and the runs' settings."""
    settings = {"inputs": inputs_hash, "runs": RUNS}
    return hashlib.sha256(json.dumps(settings, sort_keys=True).encode()).hexdigest()[:16]


def read_controller(root: Path, cid: str, key: str | tuple[str, ...], on_problem=None) -> dict | None:
    """The saved controller result of a condition with this key (or one of several accepted keys), or None
    (missing, other key, or broken)."""
    return read_keyed(
        controller_path(root, cid), "controller_key", key,
        lambda rec: None if all(isinstance(rec.get(run), dict) for run in RUNS) else "not a complete controller result",
        "the controller runs are done again", on_problem,
    )  # fmt: skip


def run_record(res) -> dict:
    """One run's saved form from a `ProcedureResult`."""
    g = res.gait
    proc = g.procedure or {}
    attempts = proc.get("attempts", [])
    ok_idx = next((a["index"] for a in attempts if a["status"] == "ok"), None)
    return {
        "status": str(g.status),
        "reached": bool(g.ok),
        "steps": int(g.controller_steps),
        "variant": res.variant,
        "attempt": ok_idx,
        "first_attempt": bool(proc.get("first_attempt", False)),
        "reason": g.reason,
        "orbit_error": res.orbit_error or None,
        "attempts": attempts,
        "seconds": {k: round(v, 3) for k, v in res.seconds.items()},
    }


def controller_row(rec: dict) -> dict:
    row = {"condition_id": rec["condition_id"], "speed": rec["speed"], "r_vp": rec["r_vp"]}
    for run in RUNS:
        r = rec[run]
        for f in RUN_FIELDS:
            row[f"{run}_{f}"] = r.get(f)
    return row


def write_controller_table(path: Path, records) -> Path:
    rows = []
    for rec in records:
        row = controller_row(rec)
        rows.append({k: ("" if v is None else v) for k, v in row.items()})
    return write_csv(Path(path), CONTROLLER_COLUMNS, rows)


def read_controller_table(path: Path) -> list[dict]:
    rebuild = "rerun `tslip study --controller` on its folder to rebuild it (finished runs are reused)"
    return read_csv(Path(path), CONTROLLER_KINDS, "a controller table", rebuild)


def summary(rows: list[dict]) -> dict[str, dict]:
    """Per run: conditions converged / conditions, and for pure Eq. 7 those with a VP off the CoM (where Eq. 7
    runs at all); first-attempt counts for the designed runs."""
    out = {}
    for run in RUNS:
        considered = [r for r in rows if run != "pure_eq7" or r["r_vp"] != 0.0]
        reached = [r for r in considered if r[f"{run}_reached"]]
        steps = sorted(r[f"{run}_steps"] for r in reached)
        out[run] = {
            "reached": len(reached),
            "n": len(considered),
            "first_attempt": sum(bool(r[f"{run}_first_attempt"]) for r in considered),
            "steps_median": steps[len(steps) // 2] if steps else math.nan,
        }
    return out


def controller_task(spec, speed: float, r_vp: float, c: float, root: str) -> str:
    """The runs of RUNS at one condition, written to controller/<id>.json (reused if there with the same key)."""
    from ..analysis.design import design_controller
    from ..analysis.procedure import PASSES, run_paper_procedure
    from .spec import provenance
    from .storage import condition_id

    root_p = Path(root)
    cid = condition_id(speed, r_vp)
    key = controller_key(spec.inputs_hash())
    if read_controller(root_p, cid, key) is not None:
        return cid
    params = spec.params.replace(c=c, damping=spec.damping)
    rec = {"condition_id": cid, "speed": speed, "r_vp": r_vp, "c": c, "controller_key": key}
    orbit = None
    for run, kw in RUNS.items():
        kw = dict(kw)
        passes = kw.pop("passes", PASSES)  # of the run, not of the design
        design = None
        if orbit is not None:  # the same condition's orbit: solved once
            design = design_controller(
                params,
                speed,
                r_vp,
                spec.theta_des,
                spec.config,
                kw.pop("variant", "auto"),
                orbit,
                kw.pop("ladder_mode", "auto"),
                **kw,
            )
        res = run_paper_procedure(params, speed, r_vp, spec.theta_des, spec.config, design=design, passes=passes, **kw)
        orbit = res.design.orbit if res.design is not None else None
        rec[run] = run_record(res)
    rec["provenance"] = provenance(spec.config)
    fileio.write_json(controller_path(root_p, cid), rec)
    return cid
