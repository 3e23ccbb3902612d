"""numba's on-disk cache for the package's kernels, invalidated by every source file a
kernel can depend on, not only its own (:class:`KernelCache`, used by engine.jit.njit).

Why: numba keys a cached kernel on its own file's content. A kernel that calls a kernel of
another file (cosim's physics steps call engine.actuators.drive), or reads a module-level
number of another file (numba freezes globals at compile time), keeps the compiled code of
the other file's old version after that file changes: an edited current loop or controller
law would silently run its previous version, in every later run, until the cache is
deleted. Here a kernel's stamp is numba's own (its file) together with
:func:`sources_stamp`: the content of every file of the package that a kernel file imports,
directly or through other files of the package (a compiled kernel can only call code, and
read globals, that its module can reach by import). An edit of any of them recompiles the
kernels on the next run; an edit of a file no kernel file reaches (the CLI, the report,
the sweeps) does not.

A kernel found in no cache is compiled: the first such kernel of a process says so on stderr,
once (:func:`compiling_notice`), so that a first run on a machine (numba's cache empty or
stamped by other files) is not taken for a hung one.
"""
from __future__ import annotations

import hashlib
import os
import re
import sys
from functools import lru_cache
from pathlib import Path

from numba.core.caching import CompileResultCacheImpl, FunctionCache

PACKAGE = Path(__file__).resolve().parents[1]
"""The haptic_sim package folder (controllers/ is a link into it, followed)."""

COMPILE_ESTIMATE_S = 20
"""What the notice announces: the compilation of one run's kernels from an empty cache, on
one core of a current machine (numba compiles one kernel at a time), rounded up."""

_KERNEL = re.compile(r"\bnjit\b|@intrinsic")
_FROM = re.compile(r"^[ \t]*from[ \t]+(\.*)([\w.]*)[ \t]+import[ \t]+(?:\(([^)]*)\)|([^\n#;]*))", re.M)
_IMPORT = re.compile(r"^[ \t]*import[ \t]+([\w. \t,]+)", re.M)


def _module_file(root: Path, dotted: str) -> Path | None:
    """The file of package module ``dotted`` (relative to the package, "" the package itself)."""
    base = root.joinpath(*dotted.split(".")) if dotted else root
    for f in (base.with_suffix(".py"), base / "__init__.py"):
        if f.is_file():
            return f
    return None


def _imports(root: Path, path: Path, text: str) -> set[Path]:
    """The package files that ``path`` imports (absolute ``haptic_sim.…`` and relative imports;
    ``from m import a`` also names m's submodule a where there is one), at any depth of the file."""
    here = path.parent.relative_to(root).parts
    names: set[str] = set()
    for dots, module, grouped, inline in _FROM.findall(text):
        if dots:
            up = len(dots) - 1
            if up > len(here):
                continue
            parent = ".".join(here[:len(here) - up] + tuple(p for p in module.split(".") if p))
        elif module == "haptic_sim" or module.startswith("haptic_sim."):
            parent = module[len("haptic_sim."):] if module != "haptic_sim" else ""
        else:
            continue
        names.add(parent)
        for item in (grouped or inline).split(","):
            words = item.split()  # "name" or "name as alias"
            if words and words[0] != "*":
                names.add(f"{parent}.{words[0]}".strip("."))
    for group in _IMPORT.findall(text):
        for item in group.split(","):
            module = item.split()[0] if item.split() else ""
            if module == "haptic_sim" or module.startswith("haptic_sim."):
                names.add(module[len("haptic_sim."):] if module != "haptic_sim" else "")
    return {f for n in names if (f := _module_file(root, n)) is not None}


def _package_files(root: Path) -> dict[Path, bytes]:
    """Every .py file under ``root``, links followed (controllers/), with its bytes."""
    files = {}
    for folder, dirs, names in os.walk(root, followlinks=True):
        dirs[:] = [d for d in dirs if d != "__pycache__"]
        for name in names:
            if name.endswith(".py"):
                path = Path(folder, name)
                files[path] = path.read_bytes()
    return files


def kernel_sources(root: Path = PACKAGE) -> dict[Path, bytes]:
    """The package's files a kernel can depend on, with their bytes: those that compile a
    kernel (use njit or a numba intrinsic) and every package file they import, transitively."""
    files = _package_files(root)
    todo = [p for p, data in files.items() if (b"njit" in data or b"@intrinsic" in data)
            and _KERNEL.search(data.decode("utf-8"))]
    seen = set(todo)
    while todo:
        p = todo.pop()
        for q in _imports(root, p, files[p].decode("utf-8")):
            if q not in seen and q in files:
                seen.add(q)
                todo.append(q)
    return {p: files[p] for p in sorted(seen)}


@lru_cache(maxsize=None)
def sources_stamp(root: Path = PACKAGE) -> str:
    """SHA-256 of the :func:`kernel_sources` (their paths in the package and contents), once
    per process."""
    h = hashlib.sha256()
    for p, data in kernel_sources(root).items():
        h.update(p.relative_to(root).as_posix().encode() + b"\0" + data + b"\0")
    return h.hexdigest()


class _PackageStamp:
    """A numba cache locator's stamp extended with :func:`sources_stamp`."""

    def get_source_stamp(self):
        return super().get_source_stamp(), sources_stamp()


class _KernelCacheImpl(CompileResultCacheImpl):
    # numba's locators, in numba's order (NUMBA_CACHE_DIR first, then beside the source, ...),
    # each with the package's stamp
    _locator_classes = [type(f"Kernel{c.__name__}", (_PackageStamp, c), {})
                        for c in CompileResultCacheImpl._locator_classes]


class KernelCache(FunctionCache):
    """numba's cache of compiled functions, stamped with their file and :func:`sources_stamp`:
    a cached kernel is used only while none of the files it can depend on changed."""

    _impl_class = _KernelCacheImpl

    def load_overload(self, sig, target_context):
        """numba's load of a cached overload; a miss (numba compiles it next) prints the
        process's :func:`compiling_notice` first."""
        found = super().load_overload(sig, target_context)
        if found is None:
            compiling_notice()
        return found


_noticed = False


def compiling_notice() -> None:
    """One line on stderr, the first time a process compiles a kernel (none before it)."""
    global _noticed
    if not _noticed:
        _noticed = True
        print(f"compiling the simulation kernels once, about {COMPILE_ESTIMATE_S} s", file=sys.stderr, flush=True)
