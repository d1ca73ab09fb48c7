"""Compiling the package's plain float functions with numba, and caching the result safely.

The native callbacks and the hybrid machine are plain functions compiled by numba. The plain functions they call
(the stance laws, the kinematics, the ground) are registered once here (`PLAIN_MODULES`: every function defined
in those modules becomes callable from compiled code, `register_jitable`, without a copy).

numba's disk cache checks only the source file of the function it caches, not of the functions it inlines, so
`jit` keeps the cache in a folder named after a digest of every module compiled code depends on: the modules that
compile with `jit`, and every module of the package they import, found by reading their imports (`kernel_sources`).
A change in any of them gives a new folder, never a stale kernel.

`NUMBA_DISABLE_JIT=1` in the environment runs every kernel as plain Python (the readable reference: the same
functions, uncompiled; `tslip_mj.core.capi` then reaches MuJoCo through ctypes).
"""

from __future__ import annotations

import ast
import hashlib
import importlib
import importlib.util
import inspect
import os
from pathlib import Path

# numba's OpenMP threads sleep while they wait instead of spinning: on a busy machine a spinning pool costs ms
# per parallel batch (measured in `tslip bench`). Read when the OpenMP runtime starts; a user's setting wins.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numba  # noqa: E402
from numba.extending import register_jitable  # noqa: E402

PLAIN_MODULES = (
    "tslip_mj.controllers.pid",
    "tslip_mj.controllers.raibert",
    "tslip_mj.controllers.virtual_point",
    "tslip_mj.controllers.hip_laws",
    "tslip_mj.core.kinematics",
    "tslip_mj.core.terrain",
    "tslip_mj.core.layout",
)
"""Modules of plain float functions that compiled code calls (each function registered once)."""
KERNEL_PACKAGES = ("core", "envs")
"""The sub-packages whose modules may compile with `jit` (their sources enter the cache's digest)."""


def _module_file(name: str) -> Path | None:
    """The source file of a module of this package (the installed `tslip_mj.controllers` included), or None."""
    if not (name == "tslip_mj" or name.startswith("tslip_mj.")):
        return None
    try:
        spec = importlib.util.find_spec(name)
    except (ImportError, ValueError, AttributeError):  # `from m import f`: f is a name in m, not a module
        return None
    if spec is None or spec.origin in (None, "built-in", "frozen") or not str(spec.origin).endswith(".py"):
        return None
    return Path(spec.origin).resolve()


def _imports(path: Path, module: str) -> set[str]:
    """The package modules a source file imports (absolute names; `from . import x` gives the submodule x)."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                parts = parts[: len(parts) - node.level + 1]
                base = ".".join(parts + ([node.module] if node.module else []))
            out.add(base)
            out.update(f"{base}.{a.name}" for a in node.names)
    return {m for m in out if m == "tslip_mj" or m.startswith("tslip_mj.")}


def _uses_jit(path: Path) -> bool:
    text = path.read_text()
    return "import jit" in text and "@jit" in text


def kernel_sources() -> list[Path]:
    """Every source file compiled code depends on: the modules that compile with `jit` (found in the package's
    core and in the environments' kernels: `KERNEL_PACKAGES`), the plain modules, and everything of the package
    they import, transitively (a package's `__init__` counts, its own re-exports are not followed)."""
    package = Path(__file__).resolve().parents[1]
    todo = [
        ".".join(("tslip_mj", *p.relative_to(package).with_suffix("").parts))
        for sub in KERNEL_PACKAGES
        for p in sorted((package / sub).glob("**/*.py"))
        if _uses_jit(p)
    ]
    todo += list(PLAIN_MODULES)
    seen: dict[str, Path] = {}
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        path = _module_file(name)
        if path is None:
            continue
        seen[name] = path
        if path.name != "__init__.py":  # a package's own imports are its re-exports, not what kernels call
            todo.extend(_imports(path, name) - set(seen))
    seen.pop("tslip_mj", None)  # the package top: the lazy public API, compiled code does not depend on it
    return sorted(set(seen.values()))


def _digest() -> str:
    h = hashlib.sha256(numba.__version__.encode())
    for path in kernel_sources():
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


CACHE_DIR = Path.home() / ".cache" / "tslip_mj" / "numba" / f"src-{_digest()}"


def jit(fn=None, **options):
    """numba.njit (nogil, numpy error model, cached under CACHE_DIR); usable as @jit or @jit(inline="always")."""

    def wrap(f):
        old = numba.config.CACHE_DIR
        numba.config.CACHE_DIR = str(CACHE_DIR)  # the cache locator is chosen when the dispatcher is made
        try:
            return numba.njit(cache=True, nogil=True, error_model="numpy", **options)(f)
        finally:
            numba.config.CACHE_DIR = old

    return wrap if fn is None else wrap(fn)


def _register_plain() -> None:
    for name in PLAIN_MODULES:
        module = importlib.import_module(name)
        for fn in vars(module).values():
            if inspect.isfunction(fn) and fn.__module__ == name:
                register_jitable(fn)


_register_plain()
