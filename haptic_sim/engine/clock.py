"""A monotonic clock that compiled (numba) code reads: :func:`now_ns`,
``clock_gettime(CLOCK_MONOTONIC)`` (on Linux the clock of ``time.perf_counter``), so that a
loop running in one compiled call (haptic_sim.compiled_loop) times its controller's step
as the interpreted loop does.

The C function is the C library's ``int clock_gettime(clockid_t, struct timespec*)``, called
on its address (:data:`CLOCK_GETTIME`, given to the kernel as an integer, as
haptic_sim.mujoco_c does with mj_step: numba caches such a kernel). Where the C library or
the function is not found (Windows), :data:`CLOCK_GETTIME` is 0 and nothing here may be
called: the loop then runs interpreted.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import sys

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from haptic_sim.engine.jit import njit

#: CLOCK_MONOTONIC: 1 on Linux (time.perf_counter's clock, Python's pytime.c), 6 on macOS
MONOTONIC = {"linux": 1, "darwin": 6}.get(sys.platform, -1)


def _clock_gettime_address() -> int:
    if MONOTONIC < 0:
        return 0
    try:
        return ctypes.cast(ctypes.CDLL(ctypes.util.find_library("c")).clock_gettime, ctypes.c_void_p).value or 0
    except (OSError, AttributeError, TypeError):
        return 0


#: the address of the C clock_gettime (0: not found, :func:`now_ns` may not be called)
CLOCK_GETTIME = _clock_gettime_address()


@intrinsic
def _clock_ns(typingctx, fn, clock):
    """tv_sec 1e9 + tv_nsec of fn(clock, &ts), fn the address of clock_gettime."""
    def codegen(context, builder, signature, args):
        i64 = ir.IntType(64)
        timespec = ir.LiteralStructType([i64, i64])  # {time_t tv_sec; long tv_nsec} on LP64
        ts = cgutils.alloca_once(builder, timespec)
        f = builder.inttoptr(args[0], ir.FunctionType(ir.IntType(32), [ir.IntType(32), timespec.as_pointer()])
                             .as_pointer())
        builder.call(f, [builder.trunc(args[1], ir.IntType(32)), ts])
        sec = builder.load(builder.gep(ts, [ir.Constant(ir.IntType(32), 0), ir.Constant(ir.IntType(32), 0)]))
        nsec = builder.load(builder.gep(ts, [ir.Constant(ir.IntType(32), 0), ir.Constant(ir.IntType(32), 1)]))
        return builder.add(builder.mul(sec, ir.Constant(i64, 1_000_000_000)), nsec)

    return types.int64(types.intp, types.intp), codegen


@njit
def now_ns(fn, clock):
    """The monotonic clock [ns]: fn = :data:`CLOCK_GETTIME`, clock = :data:`MONOTONIC`."""
    return _clock_ns(fn, clock)
