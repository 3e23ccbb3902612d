"""MuJoCo's C ``mj_step``, callable from compiled (numba) code: the loop's physics substeps
run in one compiled call per sample instead of one Python call per step (haptic_sim.cosim).

The function is the C library the ``mujoco`` bindings load (``libmujoco.so.<version>`` in
the package folder; the same loaded library, so its warning handler, set by
haptic_sim.mujoco_log, and its warning counters are the bindings' own), called through
ctypes as ``void mj_step(const mjModel* m, mjData* d)`` on the addresses of the bindings'
structs (``MjModel._address``, ``MjData._address``). It is the function ``mujoco.mj_step``
calls, so a trajectory is bit-identical either way. Passed to a kernel as an argument (a
first-class function), not read as a global: numba caches a kernel that takes it (a
global's address would differ from process to process).

One difference from the bindings: a fatal MuJoCo error (mju_error, e.g. its stack out of
memory) inside this call is not turned into ``mujoco.FatalError``; MuJoCo's default
handler prints it and ends the process. Warnings (bad states, full constraint buffers)
are unaffected.
"""
from __future__ import annotations

import ctypes
from pathlib import Path

import mujoco


def _library() -> ctypes.CDLL:
    folder = Path(mujoco.__file__).parent
    path = folder / f"libmujoco.so.{mujoco.__version__}"
    if not path.is_file():
        raise ImportError(f"haptic_sim.engine.mjc: no {path.name} in {folder} (the mujoco package's C library)")
    return ctypes.CDLL(str(path))


mj_step = _library().mj_step
mj_step.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
mj_step.restype = None


def addresses(model: mujoco.MjModel, data: mujoco.MjData) -> tuple[int, int]:
    """The C addresses of the bindings' mjModel and mjData, the arguments of :data:`mj_step`."""
    return model._address, data._address
