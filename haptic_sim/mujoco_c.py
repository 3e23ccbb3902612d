"""MuJoCo's C ``mj_step``, callable from compiled (numba) code: the loop's physics substeps
run in one compiled call per sample instead of one Python call per step (haptic_sim.cosim).

The function is the C library's that the ``mujoco`` bindings load (``libmujoco.so.<version>`` on Linux,
in the package folder: the same loaded library, so its warning handler, set by
haptic_sim.mujoco_log, and its warning counters are the bindings' own), ``void
mj_step(const mjModel* m, mjData* d)``, on the addresses of the bindings' structs
(``MjModel._address``, ``MjData._address``). It is the function ``mujoco.mj_step`` calls,
so a trajectory is bit-identical either way. A kernel gets the three addresses
(:func:`addresses`: the function's, the model's, the data's) as integers and calls
:func:`step`: numba caches such a kernel (a ctypes function read as a global would be
compiled in, its address differing from process to process), and a call costs no ctypes
conversion (a ctypes function passed as an argument costs a ``ctypes.cast`` per call).
A warning's Python handler runs inside the step as it does under the bindings (it takes
the GIL the kernel released).

One difference from the bindings: a fatal MuJoCo error (mju_error, e.g. its stack out of
memory) inside this call is not turned into ``mujoco.FatalError``; MuJoCo's default
handler prints it and ends the process. Warnings (bad states, full constraint buffers)
are unaffected. In mj_step such an error is its arena running out, so the loop steps
through the bindings once a run's high-water mark (``MjData.maxuse_arena``) passes half of
the arena (cosim.CoSimulation.advance); the haptic interface uses 0.3 % of it.

A loop whose samples run in one compiled call (haptic_sim.compiled_loop) also reads two
fields of mjData there: ``time`` and the pointer ``efc_pos`` (which moves in MuJoCo's arena
when the number of constraint rows changes). :func:`data_fields` finds their offsets in the struct
from the bindings themselves (a time written through them, the address of their efc_pos
array), so no header layout is assumed; :func:`time_of` and :func:`efc_pos` read them.
"""
from __future__ import annotations

import ctypes
from pathlib import Path

import mujoco
import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from haptic_sim.engine.jit import njit


def _mj_step_address() -> int:
    """The C mj_step's address in the library the bindings load (Linux's libmujoco.so.<version>,
    macOS's libmujoco.<version>.dylib, Windows' mujoco.dll in the package folder); 0 where none
    is found: the loop then steps through the bindings (cosim.CoSimulation.advance)."""
    folder, v = Path(mujoco.__file__).parent, mujoco.__version__
    for name in (f"libmujoco.so.{v}", f"libmujoco.{v}.dylib", "mujoco.dll"):
        if (folder / name).is_file():
            return ctypes.cast(ctypes.CDLL(str(folder / name)).mj_step, ctypes.c_void_p).value
    return 0


#: the address of the C mj_step (0: not found, nothing here may be called)
MJ_STEP = _mj_step_address()


def addresses(model: mujoco.MjModel, data: mujoco.MjData) -> tuple[int, int, int]:
    """(C mj_step, the bindings' mjModel, their mjData) as addresses: the arguments of :func:`step`."""
    return MJ_STEP, model._address, data._address


@intrinsic
def _call(typingctx, fn, a, b):
    """fn(a, b), fn the address of a C function ``void (void*, void*)``, a and b addresses."""
    def codegen(context, builder, signature, args):
        ptr = ir.IntType(8).as_pointer()
        f = builder.inttoptr(args[0], ir.FunctionType(ir.VoidType(), [ptr, ptr]).as_pointer())
        builder.call(f, [builder.inttoptr(args[1], ptr), builder.inttoptr(args[2], ptr)])
        return context.get_dummy_value()

    return types.void(types.intp, types.intp, types.intp), codegen


@njit
def step(mj_step, m, d):
    """One MuJoCo step, compiled: the C ``mj_step(m, d)`` on the addresses of :func:`addresses`."""
    _call(mj_step, m, d)


#: how far past the warning statistics data_fields looks for efc_pos [bytes]: the
#: diagnostics, the sizes, time and the array pointers follow them (efc_pos about 1.3 kB
#: further in MuJoCo 3-4)
_SEARCH_BYTES = 4096
#: the offsets data_fields found last (a struct's layout is the library's: the same for every
#: mjData of the process), checked on each mjData before they are used again
_FOUND: list = []
_PROBES = (1.0e-300 * np.pi, -2.0e300 / np.e)


def data_fields(data: mujoco.MjData) -> np.ndarray | None:
    """The offsets [bytes] of ``time`` and of the pointer ``efc_pos`` in the bindings' mjData
    struct (int64 array of 2), both after its warning statistics: the one word that holds
    the address of ``data.efc_pos`` (read a word at a time up to it, so nothing past the
    struct's fields is read), and before it the one double that takes two values written to
    ``data.time`` (restored after). None where either is not found exactly once (no
    constraint rows: no efc_pos to find), or where no C mj_step was found."""
    if not MJ_STEP or data.nefc == 0:
        return None
    if _FOUND and _holds(data, _FOUND[0]):
        return _FOUND[0]
    fields = _search(data)
    if fields is not None:
        _FOUND[:] = [fields]
    return fields


def _holds(data: mujoco.MjData, fields: np.ndarray) -> bool:
    """Whether ``fields`` are this mjData's: its efc_pos address at the one, a written time at the other."""
    base = data._address
    if ctypes.c_uint64.from_address(base + int(fields[1])).value != data.efc_pos.ctypes.data:
        return False
    old = data.time
    try:
        data.time = _PROBES[0]
        return ctypes.c_double.from_address(base + int(fields[0])).value == _PROBES[0]
    finally:
        data.time = old


def _search(data: mujoco.MjData) -> np.ndarray | None:
    """:func:`data_fields`, found in the struct (see there)."""
    base = data._address
    start = base + (data.warning.number.ctypes.data - base) // 8 * 8  # the fields sought are 8-byte aligned
    target = data.efc_pos.ctypes.data
    end = next((a for a in range(start, start + _SEARCH_BYTES, 8) if ctypes.c_uint64.from_address(a).value == target),
               None)
    if end is None:
        return None
    old = data.time
    try:
        found = []
        for probe in _PROBES:
            data.time = probe
            words = np.frombuffer(ctypes.string_at(start, end - start), dtype=np.float64)
            found.append(set(np.flatnonzero(words == probe).tolist()))
    finally:
        data.time = old
    time = found[0] & found[1]
    if len(time) != 1:
        return None
    return np.array([start - base + 8 * time.pop(), end - base], dtype=np.int64)


@intrinsic
def _f64_pointer(typingctx, address):
    """The address as a float64 pointer (for numba.carray)."""
    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(types.CPointer(types.float64)))

    return types.CPointer(types.float64)(types.intp), codegen


@intrinsic
def _word(typingctx, address):
    """The 64-bit word at the address (a pointer's value)."""
    def codegen(context, builder, signature, args):
        return builder.load(builder.inttoptr(args[0], ir.IntType(64).as_pointer()))

    return types.intp(types.intp), codegen


@njit
def time_of(d, fields):
    """mjData's time, d the struct's address, fields :func:`data_fields`."""
    return numba.carray(_f64_pointer(d + fields[0]), 1)[0]


@njit
def efc_pos(d, fields, n):
    """mjData's efc_pos as an array of its first n rows (n at most nefc), d and fields as :func:`time_of`."""
    return numba.carray(_f64_pointer(_word(d + fields[1])), n)
