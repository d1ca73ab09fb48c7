"""The study folder on disk: names, atomic writes, and the one condition reader (the typed results table:
`tslip_mj.study.tables`).

Layout of a study folder (every write atomic: a file or a condition folder appears complete or not at all):

    study.json                      the study's inputs (morphology, damping law, lean, numerics, grid)
    damping/v05.00.json             tuned c per speed and its r_VP = 0 orbit
    conditions/v05.00_r-0.200/      result.json (the `tslip run --json` object + provenance) and
                                    steady_step.npz (the steady step's time series)
    extras/<name>_<id>/             comparison gaits of the figures, laid out like a condition
    results.csv                     one row per condition, rebuilt from the condition folders

A `tslip run --out` folder holds one condition (result.json, steady_step.npz) and reads the same way. The
figures, the report and `tslip view` read through `SavedCondition` / `StudyData`; the runner writes through
`write_condition` and `write_table`.
"""

from __future__ import annotations

import json
import math
import zipfile
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import fileio
from ..analysis.records import save_series
from ..controllers.virtual_point import VirtualPoint
from ..core.layout import MODELS, model_variant
from ..core.params import TSLIPParams
from ..core.series import SERIES_FIELDS, series_fields
from ..core.status import Status
from .layout import (  # noqa: F401  (the folder's names, read through this module too)
    CONDITIONS_DIR,
    DAMPING_DIR,
    EXTRAS_DIR,
    MANIFEST_FILE,
    RESULT_FILE,
    SERIES_FILE,
    TABLE_FILE,
)
from .schema import describe, result_problems
from .tables import read_table


def _exact_decimal(x: float, min_decimals: int) -> tuple[str, int]:
    """(digits, decimals): `x` with at least `min_decimals` decimals and as many more as it takes to read back
    as the same float, so distinct numbers never share a name."""
    d = min_decimals
    while float(f"{x:.{d}f}") != x and d < 20:
        d += 1
    return f"{x:.{d}f}", d


def speed_label(speed: float) -> str:
    """'v05.00' for 5 m/s; more decimals where the speed has them ('v04.001')."""
    _, d = _exact_decimal(speed, 2)
    return f"v{speed:0{3 + d}.{d}f}"


def condition_id(speed: float, r_vp: float) -> str:
    """The folder name of a condition, e.g. 'v05.00_r-0.200'; unique for distinct (speed, r_vp)."""
    r_vp = r_vp + 0.0  # -0.0 is the VP at the CoM: the same condition as +0.0
    digits, _ = _exact_decimal(r_vp, 3)
    sign = "-" if r_vp < 0 else "+"
    return f"{speed_label(speed)}_r{sign}{digits.lstrip('-')}"


def damping_file(root: Path, speed: float) -> Path:
    return Path(root) / DAMPING_DIR / f"{speed_label(speed)}.json"


# --- reading a saved condition ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class SavedStep:
    """One recorded apex-to-apex step: its series (SERIES_FIELDS; from a file also the saved scalars such as
    t_td, t_to, t_end, mean_theta), its VP and touch-down angle (rad)."""

    series: dict[str, np.ndarray]
    vp: VirtualPoint
    theta_td: float

    @classmethod
    def from_result(cls, step) -> SavedStep:
        """From a `StepResult` recorded with record=True."""
        if step.series is None:
            raise ValueError("the step was not recorded (run_step(record=True))")
        return cls(step.series, step.vp, step.theta_td)

    @classmethod
    def from_npz(cls, path: Path, model: str = "monopod") -> SavedStep:
        """From a `steady_step.npz` (`tslip_mj.analysis.records.save_series`) of `model` (its legs' fields,
        `series_keys`); ValueError naming the file."""
        try:
            with np.load(path) as z:
                missing = [k for k in series_keys(model) if k not in z.files]
                if missing:
                    raise ValueError(f"{path}: not a saved steady step (missing {', '.join(missing)})")
                series = {k: np.asarray(z[k], dtype=np.float64) for k in z.files}
                vp = VirtualPoint(float(z["r_vp"]), float(z["theta_vp"]))
                theta_td = float(z["theta_td"])
        except (OSError, EOFError, zipfile.BadZipFile, KeyError) as e:
            raise ValueError(f"{path}: cannot read the saved steady step ({type(e).__name__}: {e})") from None
        return cls(series, vp, theta_td)


@dataclass(frozen=True)
class SavedCondition:
    """One saved condition: its id (folder name), folder, JSON record and, with a steady gait, its step."""

    condition_id: str
    folder: Path
    record: dict[str, Any]
    step: SavedStep | None

    @property
    def series(self) -> dict[str, np.ndarray] | None:
        return self.step.series if self.step is not None else None

    @property
    def ok(self) -> bool:
        return self.record.get("status") == Status.OK and self.step is not None

    @property
    def speed(self) -> float:
        return float(self.record["params"]["speed"])

    @property
    def r_vp(self) -> float:
        return float(self.record["params"]["r_vp"])

    @property
    def params(self) -> TSLIPParams:
        p = self.record.get("params", {})
        try:
            return TSLIPParams(
                m=p["m"], J=p["J"], k=p["k"], l0=p["l0"], r_hc=p["r_hc"], c=p["c"] or 0.0, damping=p["damping"]
            )
        except KeyError as e:
            raise ValueError(f"{self.folder / RESULT_FILE}: parameter {e} missing") from None

    def why_not(self) -> str:
        """Why this condition has nothing to draw ('' if it has)."""
        if self.ok:
            return ""
        if self.record.get("status") != Status.OK:
            reason = self.record.get("reason") or "no reason given"
            return f"{self.condition_id}: {self.record.get('status')} ({reason})"
        return f"{self.condition_id}: no {SERIES_FILE}"


def read_record(folder: Path) -> dict[str, Any]:
    """A condition's result.json; ValueError naming the file when it is missing, unreadable or holds wrong types
    (a study's condition is checked as one, a `tslip run --out` record as that)."""
    path = Path(folder) / RESULT_FILE
    rec = read_json(path)
    if rec is None:
        raise ValueError(f"{path}: no such file")
    found = result_problems(rec, in_study="inputs_hash" in rec)
    if found:
        raise UnreadableFile(f"{path}: {describe(found)}")
    return rec


def load_condition(folder: Path) -> SavedCondition | None:
    """A condition folder (result.json + optional steady_step.npz), or None if it has no result.json."""
    folder = Path(folder)
    if not (folder / RESULT_FILE).exists():
        return None
    rec = read_record(folder)
    npz = folder / SERIES_FILE
    model = rec.get("model", "monopod")
    if model not in MODELS:
        raise UnreadableFile(f"{folder / RESULT_FILE}: model = {model!r} is not a model of this package")
    step = SavedStep.from_npz(npz, model) if npz.exists() else None
    return SavedCondition(rec.get("condition_id", folder.resolve().name), folder, rec, step)


class UnreadableFile(ValueError):
    """A file of the study folder exists but cannot be read (truncated, empty, not what this package wrote)."""


def read_json(path: Path) -> dict | None:
    """A JSON object written by this package, or None if the file does not exist.

    Raises UnreadableFile (naming the file) when it exists but is empty, truncated or not a JSON object.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        return None
    except UnicodeDecodeError:
        raise UnreadableFile(f"{path}: not a text file (not UTF-8): not a file this package wrote") from None
    except OSError as e:
        raise UnreadableFile(f"{path}: cannot be read ({e.strerror or e})") from None
    try:
        obj = json.loads(text)
    except json.JSONDecodeError as e:
        what = "empty" if not text.strip() else f"not valid JSON ({e.msg} at line {e.lineno})"
        raise UnreadableFile(f"{path}: {what}") from None
    if not isinstance(obj, dict):
        raise UnreadableFile(f"{path}: not a JSON object")
    return obj


SERIES_KEYS = (*SERIES_FIELDS, "r_vp", "theta_vp", "theta_td")


def read_keyed(
    path: Path, key_field: str, key: str | tuple[str, ...], problem, redo: str, on_problem=None
) -> dict | None:
    """A saved result at `path` computed with `key` (its `key_field`; or any of several accepted keys), or None:
    missing, another key, unreadable, or `problem(rec)` names what is wrong with it; the last two are told to
    `on_problem` with `redo` (what follows: "the robustness test is run again")."""
    keys = (key,) if isinstance(key, str) else tuple(key)
    try:
        rec = read_json(path)
    except UnreadableFile as e:
        if on_problem is not None:
            on_problem(f"{e}: {redo}")
        return None
    if rec is None or rec.get(key_field) not in keys:
        return None
    found = problem(rec)
    if found:
        if on_problem is not None:
            on_problem(f"{path}: {found}: {redo}")
        return None
    return rec


def series_keys(model: str = "monopod") -> tuple[str, ...]:
    """The arrays of a steady_step.npz of this model: its series fields (one block per leg) and the scalars."""
    if model == "monopod":
        return SERIES_KEYS
    suffixes = tuple(leg.suffix for leg in model_variant(model).legs)
    return (*series_fields(suffixes), "r_vp", "theta_vp", "theta_td")


def series_readable(path: Path, model: str = "monopod") -> bool:
    """Whether a steady_step.npz is complete: a zip archive whose directory lists every series field of `model`.

    Reads the archive's directory only (at its end: a truncated or cut-off file has none), not the arrays, so a
    finished study is checked in a fraction of a second; `SavedStep.from_npz` reads the arrays themselves.
    """
    try:
        with zipfile.ZipFile(path) as z:
            names = set(z.namelist())
    except (OSError, zipfile.BadZipFile):
        return False
    return all(f"{k}.npy" in names for k in series_keys(model))


def read_result(
    root: Path, cid: str, inputs_hash: str | Iterable[str], folder: str = CONDITIONS_DIR, on_problem=None
) -> dict | None:
    """The record of a finished condition computed with these inputs, or None: missing, other inputs, or broken.

    A condition counts as finished only when its result.json reads and, for a steady gait, its steady_step.npz
    does too; a broken one is reported through `on_problem(message)` (naming the file) and is then recomputed.
    `inputs_hash` may be several accepted hashes.
    """
    hashes = {inputs_hash} if isinstance(inputs_hash, str) else set(inputs_hash)
    folder_p = Path(root) / folder / cid
    try:
        rec = read_json(folder_p / RESULT_FILE)
    except UnreadableFile as e:
        if on_problem is not None:
            on_problem(f"{e}: the condition is computed again")
        return None
    if rec is None or (isinstance(rec.get("inputs_hash"), str) and rec["inputs_hash"] not in hashes):
        return None  # none yet, or computed with other inputs: computed again without a word
    found = result_problems(rec)
    if found:
        if on_problem is not None:
            on_problem(f"{folder_p / RESULT_FILE}: {describe(found)}: the condition is computed again")
        return None
    model = rec.get("model", "monopod")
    if model not in MODELS:
        if on_problem is not None:
            on_problem(f"{folder_p / RESULT_FILE}: model = {model!r} is not a model of this package: computed again")
        return None
    if rec.get("status") == Status.OK and not series_readable(folder_p / SERIES_FILE, model):
        if on_problem is not None:
            on_problem(f"{folder_p / SERIES_FILE}: missing or unreadable: the condition is computed again")
        return None
    return rec


def write_condition(root: Path, cid: str, record: dict, gait=None, folder: str = CONDITIONS_DIR) -> Path:
    """result.json (+ steady_step.npz when `gait` has a steady step) as one condition folder, swapped in atomically."""

    def fill(tmp: Path) -> None:
        if gait is not None and gait.ok and gait.step is not None:
            save_series(tmp / SERIES_FILE, gait)
        fileio.write_json(tmp / RESULT_FILE, record)

    return fileio.replace_dir(Path(root) / folder / cid, fill)


# --- a study folder, read back ---------------------------------------------------------------------------------
def _close(a, b, tol: float = 1e-9) -> bool:
    return a is not None and b is not None and abs(float(a) - float(b)) < tol


class StudyData:
    """Read access to a study folder: the table rows, the grid's conditions and the comparison gaits."""

    def __init__(self, root: Path) -> None:
        root = Path(root)
        if root.is_file():
            raise ValueError(f"{root}: is a file, not a study folder")
        if not root.is_dir():
            raise ValueError(f"{root}: no such study folder")
        table = root / TABLE_FILE
        if not table.exists() and (root / RESULT_FILE).exists():
            raise ValueError(
                f"{root}: a `tslip run --out` folder (one condition), not a study folder; "
                f"show it with `tslip view {root}`"
            )
        if not table.exists():
            raise ValueError(f"{root}: not a study folder (no {TABLE_FILE}); run `tslip study --out {root}` first")
        self.root = root
        self.rows = read_table(table)
        if not self.rows:
            raise ValueError(f"{table}: the table has no rows; rerun `tslip study --out {root}` to rebuild it")
        self._cache: dict[tuple[str, str], SavedCondition | None] = {}

    @property
    def model(self) -> str:
        """The robot of the study: the table's `model` column, else study.json's, else the paper's monopod."""
        return self._input("model", "monopod")

    @property
    def gait(self) -> str:
        """The gait of the study ('run' or 'walk'): the table's `gait` column, else study.json's, else 'run'."""
        return self._input("gait", "run")

    @property
    def walking(self) -> bool:
        return self.model == "biped" and self.gait == "walk"

    def _input(self, key: str, default: str) -> str:
        found = {str(r[key]) for r in self.rows if r.get(key)}
        if len(found) > 1:
            raise ValueError(f"{self.root / TABLE_FILE}: rows of more than one {key} ({', '.join(sorted(found))})")
        if found:
            return found.pop()
        try:
            manifest = read_json(self.root / MANIFEST_FILE) or {}
        except UnreadableFile:
            manifest = {}  # the table decides; a broken study.json is named where it matters (`tslip study`)
        inputs = manifest.get("inputs")
        value = inputs.get(key) if isinstance(inputs, dict) else None
        return value if isinstance(value, str) and value else default

    @property
    def speeds(self) -> list[float]:
        return sorted({float(r["speed"]) for r in self.rows if r.get("speed") is not None})

    @property
    def radii(self) -> list[float]:
        return sorted({float(r["r_vp"]) for r in self.rows if r.get("r_vp") is not None})

    def nearest_speed(self, v: float) -> float | None:
        return min(self.speeds, key=lambda s: abs(s - v)) if self.speeds else None

    def nearest_radius(self, r: float) -> float | None:
        return min(self.radii, key=lambda s: abs(s - r)) if self.radii else None

    def row(self, speed: float, r_vp: float) -> dict | None:
        for row in self.rows:
            if _close(row.get("speed"), speed) and _close(row.get("r_vp"), r_vp):
                return row
        return None

    def condition(self, cid: str, folder: str = CONDITIONS_DIR) -> SavedCondition | None:
        key = (folder, cid)
        if key not in self._cache:
            self._cache[key] = load_condition(self.root / folder / cid)
        return self._cache[key]

    def grid_condition(self, speed: float, r_vp: float) -> SavedCondition | None:
        row = self.row(speed, r_vp)
        return None if row is None else self.condition(str(row["condition_id"]))

    def extra(self, prefix: str) -> SavedCondition | None:
        """The comparison gait in extras/ whose folder name starts with `prefix` (e.g. 'linear_')."""
        folder = self.root / EXTRAS_DIR
        if not folder.is_dir():
            return None
        names = sorted(p.name for p in folder.iterdir() if p.is_dir() and p.name.startswith(prefix))
        return self.condition(names[0], EXTRAS_DIR) if names else None


# --- choosing saved conditions (tslip view) -----------------------------------------------------------------------
def find_conditions(results_dir: str | Path) -> dict[str, Path]:
    """Condition id -> folder: a run folder (result.json) is one condition, a study has `conditions/<id>/`."""
    d = Path(results_dir)
    if not d.is_dir():
        raise ValueError(f"{d}: no such folder")
    if (d / RESULT_FILE).is_file():
        return {d.resolve().name: d}
    c = d / CONDITIONS_DIR
    if c.is_dir():
        found = {p.name: p for p in sorted(c.iterdir()) if (p / RESULT_FILE).is_file()}
        if not found:
            raise ValueError(f"{c}: no condition folders with a {RESULT_FILE}")
        return found
    raise ValueError(f"{d}: neither a run folder ({RESULT_FILE}) nor a study folder ({CONDITIONS_DIR}/)")


def _parse_speed_rvp(text: str) -> tuple[float, float] | None:
    for sep in (",", "/", ":"):
        if sep in text:
            a, _, b = text.partition(sep)
            try:
                return float(a), float(b)
            except ValueError:
                return None
    return None


def select_conditions(results_dir: str | Path, selectors: Sequence[str] | None) -> list[tuple[str, Path]]:
    """The conditions chosen by --condition: an id, SPEED,R_VP (also SPEED/R_VP), or 'all'."""
    found = find_conditions(results_dir)
    ids = list(found)
    shown = ", ".join(ids[:6]) + (", ..." if len(ids) > 6 else "")
    if not selectors:
        if len(found) == 1:
            return list(found.items())
        raise ValueError(
            f"{results_dir}: a study of {len(ids)} conditions: choose with --condition ID, SPEED,R_VP or all "
            f"(ids: {shown})"
        )
    chosen: dict[str, Path] = {}
    for sel in selectors:
        if sel == "all":
            chosen.update(found)
            continue
        if sel in found:
            chosen[sel] = found[sel]
            continue
        sv = _parse_speed_rvp(sel)
        if sv is None:
            raise ValueError(f"--condition {sel}: no condition with that id in {results_dir} (ids: {shown})")
        hits = []
        for cid, folder in found.items():
            p = read_record(folder).get("params", {})
            if math.isclose(p.get("speed", math.nan), sv[0], abs_tol=1e-9) and math.isclose(
                p.get("r_vp", math.nan), sv[1], abs_tol=1e-9
            ):
                hits.append(cid)
        if not hits:
            raise ValueError(
                f"--condition {sel}: no condition with speed {sv[0]:g} m/s and r_vp {sv[1]:g} m in {results_dir}"
            )
        for cid in hits:
            chosen[cid] = found[cid]
    return list(chosen.items())


def load_steady(condition_id: str, folder: Path) -> SavedCondition:
    """A condition that has a steady step (for `tslip view`); ValueError naming the folder otherwise."""
    cond = load_condition(folder)
    if cond is None:
        raise ValueError(f"{folder}: no {RESULT_FILE}")
    if not cond.ok:
        reason = f": {cond.record['reason']}" if cond.record.get("reason") else ""
        raise ValueError(f"{folder}: no steady step to show (status {cond.record.get('status')}{reason})")
    return SavedCondition(condition_id, cond.folder, cond.record, cond.step)
