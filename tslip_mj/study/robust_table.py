"""The robustness results of a study folder (`tslip study --robust`): robust/<condition id>.json, one per
condition, and robustness.csv, the table the report and Fig. 11 are made from."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from . import schema
from .storage import read_keyed
from .tables import read_csv, write_csv

ROBUST_DIR = "robust"
ROBUST_TABLE_FILE = "robustness.csv"
ROBUST_KINDS = {
    "condition_id": "text",
    "speed": "number",
    "r_vp": "number",
    "c": "number",
    "status": "text",
    "reason": "text",
    "controller_variant": "text",
    "controller_steps": "number",
    "floquet_abs_max": "number",
    "basin_fraction": "number",
    "basin_n": "number",
    "basin_steps_median": "number",
    "basin_fell": "number",
    "basin_timeout": "number",
    "step_down_max_m": "number",
    "step_down_capped": "flag",
    "step_down_failure": "text",
    "step_up_max_m": "number",
    "step_up_capped": "flag",
    "step_up_failure": "text",
}
"""The columns of robustness.csv and what each holds. No timing: the table is the same for the same results (the
seconds each test took are in its robust/<id>.json, `summary.seconds`)."""
ROBUST_COLUMNS = tuple(ROBUST_KINDS)


def robust_path(root: Path, cid: str) -> Path:
    return Path(root) / ROBUST_DIR / f"{cid}.json"


def read_robust(root: Path, cid: str, key: str, on_problem=None) -> dict | None:
    """The saved robustness result of a condition computed with this key (inputs and test settings), or None."""
    return read_keyed(
        robust_path(root, cid), "robust_key", key,
        lambda rec: schema.describe(found) if (found := schema.problems(rec, schema.ROBUST)) else None,
        "the robustness test is run again", on_problem,
    )  # fmt: skip


def robust_row(rec: dict) -> dict:
    s = rec["summary"]
    b = s.get("basin") or {}
    out = b.get("outcomes") or {}
    row = {
        "condition_id": rec["condition_id"],
        "speed": s["speed"],
        "r_vp": s["r_vp"],
        "c": rec.get("c"),
        "status": s["status"],
        "reason": s["reason"],
        "controller_variant": s.get("controller_variant"),
        "controller_steps": s.get("controller_steps"),
        "floquet_abs_max": s.get("floquet_abs_max"),
        "basin_fraction": b.get("fraction"),
        "basin_n": b.get("n"),
        "basin_steps_median": b.get("steps_median"),
        "basin_fell": out.get("fell"),
        "basin_timeout": out.get("timeout"),
        "step_down_max_m": s.get("step_down_max_m"),
        "step_down_capped": s.get("step_down_capped"),
        "step_down_failure": s.get("step_down_failure"),
        "step_up_max_m": s.get("step_up_max_m"),
        "step_up_capped": s.get("step_up_capped"),
        "step_up_failure": s.get("step_up_failure"),
    }
    return {k: ("" if v is None else v) for k, v in row.items()}


def write_robust_table(path: Path, records: Iterable[dict]) -> Path:
    """robustness.csv: one row per condition's robustness result ('' marks no value)."""
    return write_csv(Path(path), ROBUST_COLUMNS, (robust_row(rec) for rec in records))


def read_robust_table(path: Path) -> list[dict]:
    """robustness.csv back as dicts (numbers as floats, True/False as bools, '' as None); ValueError naming the
    file when it is not such a table."""
    return read_csv(Path(path), ROBUST_KINDS, "a robustness table", "rerun `tslip study --robust` to rebuild it")
