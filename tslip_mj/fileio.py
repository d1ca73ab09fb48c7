"""Atomic file writes: a file (or a folder) appears complete under its name, or not at all.

Each writer puts the content into a temporary sibling (unique per process and thread) and renames it into
place with `os.replace`, which is atomic on POSIX file systems. A failed write removes its temporary file.
"""

from __future__ import annotations

import ctypes
import errno
import fcntl
import json
import os
import shutil
import sys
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


_RENAME_EXCHANGE = 2  # linux/fs.h: swap two paths atomically


def _exchange(a: Path, b: Path) -> bool:
    """Swap two existing paths in one atomic step (Linux renameat2 RENAME_EXCHANGE); False where unsupported."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    at_fdcwd = -100
    if fn(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP, errno.EXDEV):
        return False  # kernel or file system without the flag: fall back
    raise OSError(err, os.strerror(err), str(b))


def replace_dir(final: Path, fill: Callable[[Path], None]) -> Path:
    """Fill a temporary sibling folder, then put it in place of `final` (which may exist) atomically.

    A new folder appears with one rename; an existing one is swapped with the new one in one atomic exchange
    (renameat2), so a reader sees the whole old folder or the whole new one, never a mix or a gap. Where the
    exchange is not supported the old folder is first renamed aside (an interrupted swap then leaves it under a
    hidden name, never half a folder).
    """
    final = Path(final)
    tmp = _tmp_sibling(final)
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    try:
        fill(tmp)
        if not final.exists():
            os.replace(tmp, final)
            return final
        if _exchange(tmp, final):
            shutil.rmtree(tmp)  # tmp now holds the old folder
            return final
        old = _tmp_sibling(final, ".old")
        os.replace(final, old)
        os.replace(tmp, final)
        shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return final


class FolderLock:
    """An exclusive lock on a folder (`.lock` inside it, flock): one writer at a time, across processes.

    A second holder gets BlockingIOError at once (no waiting); the lock file names the holder's pid. The lock
    goes with the process: a killed holder leaves nothing that blocks the next one.
    """

    def __init__(self, folder: Path, name: str = ".lock") -> None:
        self.path = Path(folder) / name
        self._fd: int | None = None

    def holder(self) -> str:
        try:
            return self.path.read_text().strip() or "unknown"
        except OSError:
            return "unknown"

    def acquire(self) -> None:
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise
        os.ftruncate(fd, 0)
        os.write(fd, f"pid {os.getpid()}\n".encode())
        self._fd = fd

    def release(self) -> None:
        if self._fd is not None:
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> FolderLock:
        self.acquire()
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()
