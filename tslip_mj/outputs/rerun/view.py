"""`tslip view`: saved steady steps (a `tslip run --out` folder or a study's conditions) as one recording,
without simulating again."""

from __future__ import annotations

import zipfile
from collections.abc import Sequence
from pathlib import Path
from typing import TextIO

import numpy as np
import rerun as rr

from ...controllers.virtual_point import VirtualPoint
from ...core.layout import MONOPOD
from ...core.status import Status
from ...study.storage import SERIES_FILE, SavedCondition, SavedStep, load_steady, read_record, select_conditions
from .legs import model_label, model_of
from .logger import RerunLogger
from .options import DEFAULT_DECIMATION, DEFAULT_STEPS, SinkOptions
from .summary import record_markdown

STEP_SCALARS = ("r_vp", "theta_vp", "theta_td")  # what a saved step holds besides its series (records.series_arrays)


def condition_prefix(condition_id: str) -> str:
    """The entity-path prefix of one condition in a recording of several (the id escaped as one path part)."""
    return f"conditions/{rr.escape_entity_path_part(condition_id)}/"


def _saved_fields(npz: Path) -> list[str] | None:
    """The names in a saved step's file (None: no file, or not readable; storage's reader then says why)."""
    try:
        with np.load(npz) as z:
            return list(z.files)
    except (OSError, EOFError, ValueError, zipfile.BadZipFile):
        return None


def load_shown(condition_id: str, folder: Path) -> SavedCondition:
    """A saved condition with a steady step of any model (ValueError naming the folder or file otherwise).

    Storage's `load_steady` reads steps with the monopod's series fields (`SavedStep.from_npz` asks for them);
    a step with another model's fields (the biped's `l_right`, ...) is read here, its series as saved.
    """
    npz = Path(folder) / SERIES_FILE
    fields = _saved_fields(npz)
    try:
        other = fields is not None and model_of(fields) is not MONOPOD
    except ValueError:
        other = False
    if not other:
        return load_steady(condition_id, folder)
    rec = read_record(folder)
    if rec.get("status") != Status.OK:
        reason = f": {rec['reason']}" if rec.get("reason") else ""
        raise ValueError(f"{folder}: no steady step to show (status {rec.get('status')}{reason})")
    missing = [k for k in STEP_SCALARS if k not in fields]
    if missing:
        raise ValueError(f"{npz}: not a saved steady step (missing {', '.join(missing)})")
    with np.load(npz) as z:
        series = {k: np.asarray(z[k], dtype=np.float64) for k in z.files}
    step = SavedStep(series, VirtualPoint(float(series["r_vp"]), float(series["theta_vp"])), float(series["theta_td"]))
    return SavedCondition(condition_id, Path(folder), rec, step)


def view_results(
    results_dir: str | Path,
    selectors: Sequence[str] | None,
    sinks: SinkOptions,
    *,
    decimation: int = DEFAULT_DECIMATION,
    steps: int = DEFAULT_STEPS,
    recording_id: str | None = None,
    stream: TextIO | None = None,
) -> list[SavedCondition]:
    """Saved steady steps -> one recording (no simulation). Several conditions go under conditions/<id>/."""
    conds = [load_shown(cid, folder) for cid, folder in select_conditions(results_dir, selectors)]
    prefixes = [""] if len(conds) == 1 else [condition_prefix(c.condition_id) for c in conds]
    logger = RerunLogger(
        sinks,
        decimation=decimation,
        steps=steps,
        prefixes=prefixes,
        recording_id=recording_id,
        fallback_rrd=Path(results_dir) / "recording.rrd",
        stream=stream,
    )
    with logger:
        for c, prefix in zip(conds, prefixes, strict=True):
            info = record_markdown(c.record, model_label(c.series))
            logger.log_info(prefix, f"condition `{c.condition_id}`\n\n" + info)
            logger.log_steady(c.step, c.params, prefix=prefix)
    return conds
