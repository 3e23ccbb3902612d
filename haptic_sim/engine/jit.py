"""numba for the package's compiled kernels: :func:`njit`, started without its BLAS check,
the small products the kernels use instead of BLAS (:func:`dot`, :func:`matvec`), and
:func:`stack_empty`, the kernels' scratch arrays. Its cache is invalidated by any file a
kernel can depend on (engine.kernel_cache).

Why: numba's first compilation or cache load of a process loads its NumPy support, which
asks whether a BLAS is there by importing ``scipy.linalg.cython_blas``; that import brings in
``scipy.linalg`` and SciPy's array-API layer (numpy.f2py among them), 0.35-0.4 s of every
``haptic-sim run``, sweep worker and test process, for nothing: the kernels' products are of
3- and 4-element vectors, where a loop is faster than a BLAS call. So this module loads
numba's NumPy support with that one module hidden (numba then takes its no-BLAS path, as
on a machine without SciPy), and the kernels write their products with :func:`dot` and
:func:`matvec`: each sum runs in index order, interpreted (a kernel's ``py_func``) or
compiled alike. SciPy itself stays importable: only numba's check is skipped. A process
that imported ``scipy.linalg`` before this module keeps numba's BLAS path (nothing of ours
uses it). Import this module (not numba's ``njit``) in every module that compiles a
kernel, so it runs before the first compilation.

Scratch arrays: ``np.empty`` in a kernel takes the heap (numba's allocator, about 75 ns an
array with its release on this machine, more than the arithmetic of a 3x3 inverse); a
controller sample asked for about 30. :func:`stack_empty` gives the same uninitialised
float64 array of a constant shape on the calling kernel's stack frame instead (no
allocation).
"""
from __future__ import annotations

import sys

import numba
from numba import types
from numba.core import cgutils
from numba.core.registry import CPUDispatcher
from numba.extending import intrinsic
from numba.np.arrayobj import make_array, populate_array

from haptic_sim.engine.kernel_cache import KernelCache

_BLAS_CHECK = "scipy.linalg.cython_blas"  # what numba.np.arraymath imports to find a BLAS


def _load_numpy_support_without_blas_check() -> None:
    if _BLAS_CHECK in sys.modules or "numba.np.arraymath" in sys.modules:
        return  # SciPy's BLAS is loaded already (nothing to save), or numba checked already
    sys.modules[_BLAS_CHECK] = None  # an import of it raises ImportError: numba records "no BLAS"
    try:
        import numba.np.arraymath  # noqa: F401
    finally:
        if sys.modules.get(_BLAS_CHECK, 0) is None:
            del sys.modules[_BLAS_CHECK]


_load_numpy_support_without_blas_check()


class Kernel(CPUDispatcher):
    """numba's CPU dispatcher, compiled for its callers' argument types without their
    literal values: a kernel called from another with a constant (``part(words, ENV_PAR)``,
    a stage code) gets the one signature a call from Python gets, not one compilation per
    constant. (numba's own dispatcher compiles a callee once for every literal int or bool
    it is passed; the values still reach LLVM, which folds them into the caller where it
    inlines the callee.)"""

    def get_call_template(self, args, kws):
        return super().get_call_template(tuple(types.unliteral(a) for a in args),
                                         {k: types.unliteral(v) for k, v in kws.items()})


def njit(fn=None, *, nogil: bool = True):
    """A :class:`Kernel` (``numba.njit(nogil=nogil)`` without literal specialisation) with
    numba's on-disk cache stamped by every file the kernel can depend on
    (engine.kernel_cache.KernelCache; numba's ``cache=True`` stamps the kernel's own file
    only): compiled once per machine and version of those files (the cache lies beside the
    source, or in ``NUMBA_CACHE_DIR``), and without the GIL unless the kernel needs it
    (object mode)."""
    def compiled(f):
        dispatcher = Kernel(py_func=f, locals={}, targetoptions={"nopython": True, "nogil": nogil, "boundscheck": None})
        dispatcher._cache = KernelCache(dispatcher.py_func)  # what Dispatcher.enable_caching sets
        return dispatcher

    return compiled if fn is None else compiled(fn)


@njit
def dot(a, b):
    """sum_i a_i b_i over len(a), in index order."""
    s = 0.0
    for i in range(len(a)):
        s += a[i] * b[i]
    return s


@njit
def matvec(A, x, out):
    """out = A x (A: rows x len(x)), each row's sum in index order; returns out."""
    for r in range(A.shape[0]):
        s = 0.0
        for j in range(A.shape[1]):
            s += A[r, j] * x[j]
        out[r] = s
    return out


@intrinsic
def stack_empty(typingctx, shape):
    """``np.empty(shape)`` (float64, C order) for a kernel's scratch, on the stack frame of the
    kernel that calls it: ``shape`` a constant int or tuple of ints. The array lives until
    that kernel returns, so the kernel may pass it to the kernels it calls but must not
    return it or store it in an array that outlives the call."""
    if isinstance(shape, types.IntegerLiteral):
        dims = (shape.literal_value,)
    elif isinstance(shape, types.BaseTuple) and all(isinstance(t, types.IntegerLiteral) for t in shape.types):
        dims = tuple(t.literal_value for t in shape.types)
    else:
        return None  # not a constant: numba retries with the literal type, or reports no match
    if any(d < 0 for d in dims):
        raise numba.errors.TypingError(f"stack_empty: negative dimensions {dims}")
    array = types.Array(types.float64, len(dims), "C")

    def codegen(context, builder, sig, args):
        size, strides = 1, []
        for d in reversed(dims):
            strides.insert(0, size)
            size *= d
        item = context.get_abi_sizeof(context.get_data_type(types.float64))
        # one alloca in the entry block: taken once per call of the kernel, even inside its loops
        data = cgutils.alloca_once(builder, context.get_data_type(types.float64), size=max(size, 1))
        out = make_array(array)(context, builder)
        intp = context.get_constant
        populate_array(out, data=data, shape=[intp(types.intp, d) for d in dims],
                       strides=[intp(types.intp, st * item) for st in strides], itemsize=intp(types.intp, item),
                       meminfo=None)
        return out._getvalue()

    return array(shape), codegen
