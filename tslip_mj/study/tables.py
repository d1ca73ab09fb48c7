"""The study's typed tables: results.csv (one row per condition, rebuilt from the condition folders) and the
CSV reader and writer the other tables (robustness.csv, controller.csv) share: floats written exactly (by repr),
'' for no value, and every cell read back typed, a damaged file refused with its line and column named.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable
from pathlib import Path

from .. import fileio
from ..analysis.biped_metrics import BIPED_KEYS
from ..analysis.metrics import EXTRA_KEYS, METRIC_KEYS

# --- results.csv -------------------------------------------------------------------------------------------------
PARAM_COLUMNS = ("m", "J", "k", "l0", "r_hc", "c", "damping", "r_vp", "speed", "lean_deg")
PROV_COLUMNS = ("package_version", "git_commit", "mujoco_version", "timestep", "integrator")
GAIN_COLUMNS = ("k_vp", "k_xdot0", "k_xdot", "k_y")
TABLE_COLUMNS = tuple(
    dict.fromkeys(  # each name once: the metrics repeat theta_td_deg, the record's own touch-down angle
        ("condition_id", "status", "reason")
        + PARAM_COLUMNS
        + ("theta_td_deg", "theta_vp_deg", "apex_y", "apex_x_dot", "apex_theta_deg", "apex_theta_dot_deg_s")
        + ("floquet_abs_max", "floquet_open_loop_abs_max", "method", "map_evaluations", "controller_steps")
        + GAIN_COLUMNS
        + METRIC_KEYS
        + EXTRA_KEYS
        + ("trunk_theta_td_deg",)
        + PROV_COLUMNS
    )
)


BIPED_COLUMNS = ("model", "gait", "apex_y_dot") + BIPED_KEYS
"""The biped's columns, after TABLE_COLUMNS in its tables (the monopod's table is without them)."""


def table_columns(records: list[dict]) -> tuple[str, ...]:
    """The header of a table of these records: the biped's columns when any record is the biped's."""
    return TABLE_COLUMNS + (BIPED_COLUMNS if any("model" in rec for rec in records) else ())


def table_row(rec: dict) -> dict:
    """The table's row of one condition record ('' marks no value)."""
    row = {"condition_id": rec["condition_id"], "status": rec["status"], "reason": rec["reason"]}
    row.update({k: rec["params"][k] for k in PARAM_COLUMNS})
    row["theta_td_deg"], row["theta_vp_deg"] = rec["theta_td_deg"], rec["theta_vp_deg"]
    for k in ("y", "x_dot", "theta_deg", "theta_dot_deg_s"):
        row[f"apex_{k}"] = rec["apex"][k]
    row["floquet_abs_max"] = rec["floquet_abs_max"]
    row["floquet_open_loop_abs_max"] = rec.get("floquet_open_loop_abs_max")
    row["method"] = rec.get("method")
    row["map_evaluations"], row["controller_steps"] = rec.get("map_evaluations"), rec.get("controller_steps")
    gains = rec.get("gains") or {}
    for k in GAIN_COLUMNS:  # per-step gains of the stability analysis (Floquet)
        row[k] = gains.get(k)
    for k in METRIC_KEYS + EXTRA_KEYS + ("trunk_theta_td_deg",):
        if k not in row:  # theta_td_deg: the record's own, equal to the steady step's
            row[k] = rec["metrics"].get(k)
    row.update({k: rec["provenance"][k] for k in PROV_COLUMNS})
    if "model" in rec:
        row["model"], row["gait"] = rec["model"], rec["gait"]
        row["apex_y_dot"] = rec["apex"].get("y_dot")
        row.update({k: rec["metrics"].get(k) for k in BIPED_KEYS})
    return {k: ("" if v is None else v) for k, v in row.items()}


def write_table(path: Path, records: Iterable[dict]) -> Path:
    """results.csv from condition records, in the given order; floats exact (repr), '' marks no value."""
    records = list(records)
    return write_csv(Path(path), table_columns(records), (table_row(rec) for rec in records))


def write_csv(path: Path, columns: tuple[str, ...], rows: Iterable[dict]) -> Path:
    """A table (floats exact, by repr), written atomically."""

    def write(tmp: Path) -> None:
        with open(tmp, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=columns)
            w.writeheader()
            for row in rows:
                w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in row.items()})

    return fileio.write_atomic(path, write)


TEXT_COLUMNS = ("condition_id", "status", "reason", "damping", "method", "package_version", "git_commit")
TEXT_COLUMNS += ("mujoco_version", "integrator", "model", "gait")
"""The columns of results.csv that hold text; every other holds a number (or nothing)."""


def read_table(path: Path) -> list[dict]:
    """results.csv back as dicts of floats (numbers), strings, or None for empty cells.

    ValueError naming the file when it is not a complete table of this package (not text, wrong header, a
    cut-off row, a number column holding text).
    """
    rebuild = "rerun `tslip study` on its folder to rebuild it (finished conditions are reused, nothing is solved)"
    columns = TABLE_COLUMNS
    try:
        with open(path, encoding="utf-8", newline="") as f:
            header = next(csv.reader(f), [])
        if tuple(header) == TABLE_COLUMNS + BIPED_COLUMNS:
            columns = TABLE_COLUMNS + BIPED_COLUMNS
    except (OSError, UnicodeDecodeError, csv.Error):
        pass  # named by read_csv
    kinds = {c: ("text" if c in TEXT_COLUMNS else "number") for c in columns}
    return read_csv(Path(path), kinds, "a results table", rebuild)


def read_csv(path: Path, kinds: dict[str, str], what: str, rebuild: str) -> list[dict]:
    """A table this package wrote, its columns in the order of `kinds` (column -> 'number', 'text' or 'flag'):
    numbers as floats, flags as bools, '' as None. ValueError naming the file, the line and the column otherwise."""
    columns = tuple(kinds)
    out = []
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as e:
        raise ValueError(
            f"{path}: not a text file (not UTF-8: byte {e.object[e.start]:#04x} at offset {e.start}), not {what} "
            f"this package wrote; {rebuild}"
        ) from None
    except OSError as e:
        raise ValueError(f"{path}: cannot be read ({e.strerror})") from None
    with io.StringIO(text, newline="") as f:
        reader = csv.DictReader(f)
        if reader.fieldnames is None or tuple(reader.fieldnames) != columns:
            raise ValueError(f"{path}: not {what} of this version (header differs); {rebuild}")
        for i, row in enumerate(reader, start=2):
            if None in row or any(v is None for v in row.values()):
                raise ValueError(f"{path}: line {i} is cut off or has extra cells; {rebuild}")
            out.append({k: _cell(path, i, k, v, kinds[k], rebuild) for k, v in row.items()})
    return out


def _cell(path: Path, line: int, column: str, text: str, kind: str, rebuild: str):
    if text == "":
        return None
    if kind == "text":
        return text
    if kind == "flag" and text in ("True", "False"):
        return text == "True"
    if kind == "number":
        try:
            v = float(text)
        except ValueError:
            pass
        else:
            if math.isfinite(v):
                return v
    expected = {"number": "a finite number", "flag": "True or False"}[kind]
    raise ValueError(f"{path}: line {line}, column {column} = {text!r}: expected {expected}; {rebuild}")
