"""numba for the package's compiled kernels: :func:`njit`, started without its BLAS check,
and the small products the kernels use instead of BLAS (:func:`dot`, :func:`matvec`).
Its cache is invalidated by any file a kernel can depend on (engine.kernel_cache).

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
"""
from __future__ import annotations

import sys

import numba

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


def njit(fn=None, *, nogil: bool = True):
    """``numba.njit(nogil=nogil)`` with numba's on-disk cache stamped by every file the
    kernel can depend on (engine.kernel_cache.KernelCache; numba's ``cache=True`` stamps the
    kernel's own file only): compiled once per machine and version of those files (the cache
    lies beside the source), and without the GIL unless the kernel needs it (object mode)."""
    def compiled(f):
        dispatcher = numba.njit(nogil=nogil)(f)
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
