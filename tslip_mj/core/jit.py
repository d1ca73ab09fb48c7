"""Compiling the package's plain float functions with numba, and caching the result safely.

The native callbacks and the native machine (`native`, `capi`, `machine`) compile the same plain functions the
Python path runs (the stance law, the kinematics, the ground): `SHARED` lists them, and `register_jitable` makes
them callable from compiled code without a copy. numba's disk cache checks only the source file of the function
it caches, not of the functions it inlines, so `jit` keeps the cache in a folder named after the digest of every
source file that compiled code depends on: a change anywhere gives a new folder, never a stale kernel.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

# numba's OpenMP threads sleep while they wait instead of spinning: on a busy machine a spinning pool costs ms
# per parallel batch (measured in `tslip bench`). Read when the OpenMP runtime starts; a user's setting wins.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numba  # noqa: E402
from numba.extending import register_jitable  # noqa: E402

from ..controllers import pid, virtual_point  # noqa: E402
from . import kinematics, law, terrain  # noqa: E402

SHARED = (
    pid.saturate,
    pid.pid_hip_torque,
    pid.vp_pid_split,
    virtual_point.vp_position,
    virtual_point.vp_torque,
    law.damper_force,
    law.stance_forces,
    kinematics.hip_position,
    kinematics.foot_position,
    kinematics.pinned_leg_rates,
    terrain.ground_height,
)
for _fn in SHARED:
    register_jitable(_fn)

_HERE = Path(__file__).resolve().parent
_SOURCES = [Path(pid.__file__), Path(virtual_point.__file__)] + sorted(_HERE.glob("*.py"))


def _digest() -> str:
    h = hashlib.sha256(numba.__version__.encode())
    for path in _SOURCES:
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
