"""The names of a study folder's files and folders, and the checks of a folder given as `--out` that need only
the file system (so a command makes them before it starts any work). `storage` describes the layout."""

from __future__ import annotations

from pathlib import Path

MANIFEST_FILE = "study.json"
TABLE_FILE = "results.csv"
RESULT_FILE = "result.json"
SERIES_FILE = "steady_step.npz"
CONDITIONS_DIR = "conditions"
EXTRAS_DIR = "extras"
DAMPING_DIR = "damping"


def check_out(out: Path) -> Path:
    """The study's folder as given; ValueError (naming --out) for the current folder, a file, or a run folder."""
    out = Path(out)
    if str(out) in ("", "."):
        raise ValueError(f"--out {str(out)!r}: give the study's own folder (e.g. results/study)")
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out}: is a file, not a folder")
    if out.is_dir() and (out / RESULT_FILE).exists():
        raise ValueError(f"--out {out}: a `tslip run --out` folder (one condition), not a study folder")
    return out
