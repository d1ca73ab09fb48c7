"""The stance law compiled to native MuJoCo callbacks (numba `cfunc`), its settings kept in `mjData.userdata`.

MuJoCo's `mjcb_control` / `mjcb_passive` are process-global, so the native law keeps no settings of its own:
every simulation writes its law (stance flag, VP, PID, external hip torque, spring and damper numbers,
qpos/qvel/ctrl indices) into its own `mjData.userdata` (layout in `tslip_mj.core.layout`), tagged with `MAGIC` in
slot 0. The callbacks read the tag first and leave any model with too few userdata slots, or any data without the
tag, untouched. Because the settings are part of `mjSTATE_INTEGRATION`, `mj_getState`/`mj_setState` and
`mujoco.batch` carry them per simulation.

The law itself is not written here: the kernels call `tslip_mj.core.law.stance_forces` and `damper_force` (and
through them the controllers' `vp_torque`, `pid_hip_torque`, `saturate`), the same plain functions the Python
`StanceLaw` calls, compiled by numba (`tslip_mj.core.jit`). Same operations in the same order, no fast-math, so
both paths give the same bits (checked by tests/test_native.py).

Field addresses are never hard-coded: the byte offsets of `qpos`, `qvel`, `ctrl`, `qfrc_passive` and `userdata`
inside mjData, and of `nuserdata` inside mjModel, come from the struct declarations of `mujoco.introspect`
(`tslip_mj.core.cstruct`) and are checked against the Python bindings for every bound data (`check_data`).
The kernels are compiled on first use and cached on disk (`tslip_mj.core.jit`); the cfunc wrappers, which hold the
offsets as constants, are compiled once per process.
"""

from __future__ import annotations

import ctypes
import threading
from dataclasses import dataclass

import mujoco
import numpy as np

from . import cstruct, law
from .jit import jit
from .layout import (
    MAGIC,
    S_ACT,
    S_BILINEAR,
    S_C,
    S_CALLS_CONTROL,
    S_CALLS_PASSIVE,
    S_EXT_ON,
    S_K,
    S_KD,
    S_KI,
    S_KP,
    S_L0,
    S_MAGIC,
    S_NQ,
    S_NU,
    S_NV,
    S_PID_INTEGRAL,
    S_PID_ON,
    S_QHIP,
    S_QLEG,
    S_QPITCH,
    S_QX,
    S_QZ,
    S_R_HC,
    S_R_VP,
    S_STANCE,
    S_TAU_EXT,
    S_TAU_MAX,
    S_THETA_DES,
    S_THETA_VP,
    S_VLEG,
    S_VPITCH,
    S_Z0,
    USERDATA_SIZE,
    NativeUnavailable,
)

_DATA_FIELDS = ("qpos", "qvel", "ctrl", "qfrc_passive", "userdata")

__all__ = ["NativeCallbacks", "NativeUnavailable", "Offsets", "check_data", "compiled", "native_calls"]


@dataclass(frozen=True)
class Offsets:
    """Byte offsets of the pointer fields inside mjData, and of nuserdata inside mjModel."""

    data: dict[str, int]
    model_nuserdata: int


@dataclass(frozen=True)
class NativeCallbacks:
    """The compiled callbacks; keep this object alive while MuJoCo may call them."""

    offsets: Offsets
    control: object  # numba CFunc
    passive: object

    @property
    def control_ctypes(self):
        return self.control.ctypes

    @property
    def passive_ctypes(self):
        return self.passive.ctypes


def struct_offsets() -> Offsets:
    """The offsets from `mujoco.introspect`'s declarations (`tslip_mj.core.cstruct`)."""
    try:
        data = {name: cstruct.field_offset("mjData", name) for name in _DATA_FIELDS}
        return Offsets(data, cstruct.field_offset("mjModel", "nuserdata"))
    except cstruct.LayoutError as e:
        raise NativeUnavailable(f"cannot lay out mjData/mjModel from mujoco.introspect ({e})") from None


def check_data(offsets: Offsets, model: mujoco.MjModel, data: mujoco.MjData) -> None:
    """Raise NativeUnavailable unless the offsets read this model's and data's fields correctly."""
    nud = ctypes.c_int64.from_address(model._address + offsets.model_nuserdata).value
    if nud != model.nuserdata:
        raise NativeUnavailable(f"mjModel.nuserdata read as {nud}, the bindings say {model.nuserdata}")
    if model.nuserdata < USERDATA_SIZE:
        raise NativeUnavailable(
            f"the model reserves {model.nuserdata} userdata slots, the native law needs {USERDATA_SIZE}"
        )
    for name, off in offsets.data.items():
        ptr = ctypes.c_void_p.from_address(data._address + off).value
        arr = getattr(data, name)
        if arr.size and ptr != arr.ctypes.data:
            raise NativeUnavailable(f"mjData.{name} pointer not found at the offset computed from mujoco.introspect")


# --- the kernels: read the settings from userdata, call the shared law -----------------------------------------
@jit
def forces_from_userdata(ud: np.ndarray, q: np.ndarray, v: np.ndarray) -> tuple[float, float, float, float]:
    """`law.stance_forces` with the settings a `StanceLaw` keeps in userdata: (f_spring, f_damper, tau_vp, tau_pid)."""
    return law.stance_forces(
        ud[S_K],
        ud[S_C],
        ud[S_L0],
        ud[S_R_HC],
        ud[S_BILINEAR] != 0.0,
        ud[S_TAU_MAX],
        q[int(ud[S_QX])],
        q[int(ud[S_QZ])] + ud[S_Z0],
        q[int(ud[S_QPITCH])],
        v[int(ud[S_VPITCH])],
        ud[S_L0] + q[int(ud[S_QLEG])],
        v[int(ud[S_VLEG])],
        q[int(ud[S_QPITCH])] + q[int(ud[S_QHIP])],
        ud[S_R_VP],
        ud[S_THETA_VP],
        ud[S_PID_ON] != 0.0,
        ud[S_KP],
        ud[S_KD],
        ud[S_KI],
        ud[S_PID_INTEGRAL],
        ud[S_THETA_DES],
        ud[S_EXT_ON] != 0.0,
        ud[S_TAU_EXT],
    )


@jit
def control_kernel(ud: np.ndarray, q: np.ndarray, v: np.ndarray, ctrl: np.ndarray) -> None:
    """StanceLaw.control: hip torque (VP + optional PID, or the external one; saturated) into ctrl; zero in flight."""
    act = int(ud[S_ACT])
    if ud[S_STANCE] == 0.0:
        ctrl[act] = 0.0
        return
    _, _, tau_vp, tau_pid = forces_from_userdata(ud, q, v)
    ctrl[act] = tau_vp + tau_pid


@jit
def passive_kernel(ud: np.ndarray, q: np.ndarray, v: np.ndarray, qfrc_passive: np.ndarray) -> None:
    """StanceLaw.passive: the leg damper added to qfrc_passive; nothing in flight."""
    if ud[S_STANCE] == 0.0:
        return
    vleg = int(ud[S_VLEG])
    l0 = ud[S_L0]
    qfrc_passive[vleg] += law.damper_force(l0 + q[int(ud[S_QLEG])], v[vleg], ud[S_C], l0, ud[S_BILINEAR] != 0.0)


def _build(offsets: Offsets) -> NativeCallbacks:
    """Compile the kernels and the two cfunc wrappers that find the arrays."""
    import numba
    from numba import carray, types
    from numba.extending import intrinsic

    @intrinsic
    def as_f64_ptr(typingctx, addr):
        """int64 address -> double* (numba has no cast from integer to pointer)."""
        if not isinstance(addr, types.Integer):
            return None
        sig = types.CPointer(types.float64)(addr)

        def codegen(context, builder, signature, args):
            return builder.inttoptr(args[0], context.get_value_type(signature.return_type))

        return sig, codegen

    # word (int64) indices of the fields: constants of the wrappers below
    w_qpos = offsets.data["qpos"] // 8
    w_qvel = offsets.data["qvel"] // 8
    w_ctrl = offsets.data["ctrl"] // 8
    w_qfrc_passive = offsets.data["qfrc_passive"] // 8
    w_userdata = offsets.data["userdata"] // 8
    n_words = max(offsets.data.values()) // 8 + 1
    w_nuserdata = offsets.model_nuserdata // 8
    size, magic = USERDATA_SIZE, MAGIC

    @numba.njit(inline="always")
    def field(dw, word, n):
        return carray(as_f64_ptr(dw[word]), (n,))

    @numba.njit(inline="always")
    def tagged(m, d):
        """True when this data carries the law's settings (enough userdata slots and the tag)."""
        if carray(m, (w_nuserdata + 1,), np.int64)[w_nuserdata] < size:
            return False
        return field(carray(d, (n_words,), np.int64), w_userdata, size)[S_MAGIC] == magic

    sig = types.void(types.voidptr, types.voidptr)

    @numba.cfunc(sig, nopython=True, error_model="numpy")
    def control(m, d):
        if not tagged(m, d):
            return
        dw = carray(d, (n_words,), np.int64)
        ud = field(dw, w_userdata, size)
        ud[S_CALLS_CONTROL] += 1.0
        nq, nv, nu = int(ud[S_NQ]), int(ud[S_NV]), int(ud[S_NU])
        control_kernel(ud, field(dw, w_qpos, nq), field(dw, w_qvel, nv), field(dw, w_ctrl, nu))

    @numba.cfunc(sig, nopython=True, error_model="numpy")
    def passive(m, d):
        if not tagged(m, d):
            return
        dw = carray(d, (n_words,), np.int64)
        ud = field(dw, w_userdata, size)
        ud[S_CALLS_PASSIVE] += 1.0
        nq, nv = int(ud[S_NQ]), int(ud[S_NV])
        passive_kernel(ud, field(dw, w_qpos, nq), field(dw, w_qvel, nv), field(dw, w_qfrc_passive, nv))

    return NativeCallbacks(offsets, control, passive)


_lock = threading.Lock()
_compiled: NativeCallbacks | None = None
_error: str | None = None


def compiled() -> NativeCallbacks:
    """The process's native callbacks, compiled on first call; raises NativeUnavailable (remembered)."""
    global _compiled, _error
    with _lock:
        if _compiled is None and _error is None:
            try:
                _compiled = _build(struct_offsets())
            except NativeUnavailable as e:
                _error = str(e)
            except Exception as e:  # numba errors, ctypes errors: report, fall back to the Python law
                _error = f"{type(e).__name__}: {e}"
        if _compiled is None:
            raise NativeUnavailable(_error)
        return _compiled


def unavailable_reason() -> str | None:
    """None if the native law compiles here, else why not."""
    try:
        compiled()
    except NativeUnavailable as e:
        return str(e)
    return None


def native_calls(data: mujoco.MjData) -> tuple[int, int]:
    """How often the native control and passive callbacks ran on this data (since its userdata was set)."""
    if data.userdata.size < USERDATA_SIZE or data.userdata[S_MAGIC] != MAGIC:
        return 0, 0
    return int(data.userdata[S_CALLS_CONTROL]), int(data.userdata[S_CALLS_PASSIVE])
