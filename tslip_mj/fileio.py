"""Atomic file writes: a file (or a folder) appears complete under its name, or not at all.

Each writer puts the content into a temporary sibling (unique per process and thread) and renames it into
place with `os.replace`, which is atomic on POSIX file systems. A failed write removes its temporary file.
"""

from __future__ import annotations

import json
import os
import shutil
import threading
from collections.abc import Callable
from pathlib import Path

import numpy as np


def _tmp_sibling(path: Path, suffix: str = ".tmp") -> Path:
    return path.with_name(f".{path.name}.{os.getpid()}.{threading.get_ident()}{suffix}")


def write_atomic(path: Path, write: Callable[[Path], None], suffix: str = ".tmp") -> Path:
    """Call write(tmp) on a temporary sibling of `path`, then rename it to `path`; no temporary file is left."""
    path = Path(path)
    tmp = _tmp_sibling(path, suffix)
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def write_text(path: Path, text: str) -> Path:
    return write_atomic(path, lambda tmp: tmp.write_text(text))


def write_json(path: Path, obj: object) -> Path:
    """`obj` as indented JSON with a final newline."""
    return write_text(path, json.dumps(obj, indent=2) + "\n")


def save_npz(path: Path, arrays: dict[str, np.ndarray]) -> Path:
    """A compressed .npz of the arrays (numpy adds .npz to a name without it: the temporary name has it)."""
    return write_atomic(path, lambda tmp: np.savez_compressed(tmp, **arrays), suffix=".tmp.npz")


def replace_dir(final: Path, fill: Callable[[Path], None]) -> Path:
    """Fill a temporary sibling folder, then swap it in for `final` (which may exist).

    The old folder is moved aside with one rename and the new one renamed into place, so a reader sees the old
    or the new folder, and an interrupted swap leaves the old one under a hidden name, never half a folder.
    """
    final = Path(final)
    tmp = _tmp_sibling(final)
    old = _tmp_sibling(final, ".old")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    try:
        fill(tmp)
        if final.exists():
            os.replace(final, old)
        os.replace(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        if old.exists() and not final.exists():
            os.replace(old, final)
        raise
    shutil.rmtree(old, ignore_errors=True)
    return final
