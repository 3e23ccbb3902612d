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
"""
from __future__ import annotations

import ctypes
from pathlib import Path

import mujoco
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
