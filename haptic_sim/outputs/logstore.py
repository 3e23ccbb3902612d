"""Where a run's log is kept (issue 14, item 4): its sample rows and body poses, in memory or
in a file-backed shared mapping.

A long run's log is the largest thing it holds (8 (columns + 7 bodies) bytes per logged
sample, 2504 B for the default run: 250 MB for 100 s at 1 kHz). ``haptic-sim run`` keeps it
in a file of its output folder mapped MAP_SHARED (:meth:`LogStorage.in_directory`): the
kernel writes the pages back to the disk and may drop them, so the run does not need the
log's size in memory, and the processes that write report.png and run.rrd read the same
pages (the writers' children, forked before the log exists, map the file themselves:
outputs.forked_writers). The file is removed as soon as it is created: only its
descriptor and the mappings keep it, so nothing is ever left behind, not even after a crash,
and its space goes back to the file system when the last of them closes. Its size is that
of the log, reserved when the log is made (the row count is known before the run, the
columns once the controller is built): ``ftruncate`` sizes the file and ``posix_fallocate``
takes its blocks, so that a full disk is found then (the log falls back to memory) rather
than as a SIGBUS when the loop first writes a page of a hole (a file system that cannot
reserve blocks keeps the file sparse).

Where no such mapping can be made (no os.fork: no POSIX, or the file system refuses the
file, its blocks or the mapping) and for every log made without an output folder (sweeps,
tests, the dm_env and FMU interfaces), the arrays are NumPy's own, in memory.
"""
from __future__ import annotations

import contextlib
import errno
import mmap
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

#: the name the log's file has in the output folder until it is removed, a moment after
#: it is made (and in /proc/PID/maps, marked "(deleted)", as long as it is mapped)
FILE_PREFIX = ".runlog-"
_F8 = 8  # bytes of a float64
#: posix_fallocate's answers where the file system cannot reserve blocks (a C library that
#: does not emulate it): the file stays sparse, its blocks taken as the pages are written back
_NO_FALLOCATE = {errno.EOPNOTSUPP, errno.EINVAL, errno.ENOSYS}


@dataclass(frozen=True)
class FileLayout:
    """Where a log's arrays are in its file: ``data`` (n_max x n_columns), then ``body_xpos``
    (n_max x n_bodies x 3), then ``body_xquat`` (n_max x n_bodies x 4), float64, from offset 0."""

    n_max: int
    n_columns: int
    n_bodies: int

    @property
    def rows_bytes(self) -> int:
        return self.n_max * self.n_columns * _F8

    @property
    def nbytes(self) -> int:
        return self.rows_bytes + self.n_max * self.n_bodies * 7 * _F8


class LogStorage:
    """The arrays of a log (RunLog): ``LogStorage()`` in memory; ``LogStorage.in_directory(d)``
    in a file-backed shared mapping of a removed file in ``d`` where one can be made. Close it
    (:meth:`close`, or ``with``) when no more logs are to be made: the arrays already given
    keep their mapping."""

    def __init__(self, fd: int | None = None):
        self.fd = fd
        self._size = 0  # bytes of the file reserved so far (a log made again reuses them)

    @classmethod
    def in_directory(cls, directory: Path) -> LogStorage:
        """A file of ``directory``, removed at once; in memory where there is no os.fork (the
        removal of an open file, the readers forked) or the file cannot be made."""
        if not hasattr(os, "fork"):
            return cls()
        try:
            fd, path = tempfile.mkstemp(prefix=FILE_PREFIX, dir=directory)
        except OSError:
            return cls()
        try:
            os.unlink(path)
        except OSError:
            os.close(fd)
            with contextlib.suppress(OSError):
                os.unlink(path)
            return cls()
        return cls(fd)

    @property
    def file_backed(self) -> bool:
        return self.fd is not None

    def arrays(self, n_max: int, n_columns: int, n_bodies: int
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, FileLayout | None]:
        """``data`` (NaN), ``body_xpos``, ``body_xquat`` (zeros) of a log of ``n_max`` samples,
        and their FileLayout (None: in memory, where the file cannot take them)."""
        layout = FileLayout(n_max, n_columns, n_bodies)
        if self.fd is not None and layout.nbytes > 0:
            try:
                return (*self._mapped(layout), layout)
            except (OSError, ValueError):  # no room on the disk, a file system without mappings
                pass
        return (np.full((n_max, n_columns), np.nan), np.zeros((n_max, n_bodies, 3)),
                np.zeros((n_max, n_bodies, 4)), None)

    def _mapped(self, layout: FileLayout):
        reused = self._size > 0
        if layout.nbytes > self._size:  # grown, never shrunk: a mapping given before stays valid
            os.ftruncate(self.fd, layout.nbytes)
            if hasattr(os, "posix_fallocate"):
                try:
                    os.posix_fallocate(self.fd, 0, layout.nbytes)
                except OSError as exc:  # ENOSPC: no room, the log goes to memory
                    if exc.errno not in _NO_FALLOCATE:
                        raise
            self._size = layout.nbytes
        buf = mmap.mmap(self.fd, layout.nbytes, flags=mmap.MAP_SHARED, prot=mmap.PROT_READ | mmap.PROT_WRITE)
        flat = np.frombuffer(buf, dtype=np.float64)
        n, c, b = layout.n_max, layout.n_columns, layout.n_bodies
        data = flat[: n * c].reshape(n, c)
        xpos = flat[n * c: n * (c + 3 * b)].reshape(n, b, 3)
        xquat = flat[n * (c + 3 * b): n * (c + 7 * b)].reshape(n, b, 4)
        data.fill(np.nan)
        if reused:  # a new file reads as zeros; pages an earlier log wrote do not
            xpos.fill(0.0)
            xquat.fill(0.0)
        return data, xpos, xquat

    def log_arrays(self, layout: FileLayout, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``data``, ``body_xpos`` and ``body_xquat`` of the first ``n`` samples of the log laid
        out as ``layout``, mapped read-only: for a process forked before the log was made (the
        report.png and run.rrd writers, outputs.forked_writers), the same pages."""
        buf = mmap.mmap(self.fd, layout.nbytes, flags=mmap.MAP_SHARED, prot=mmap.PROT_READ)
        flat = np.frombuffer(buf, dtype=np.float64)
        m, c, b = layout.n_max, layout.n_columns, layout.n_bodies
        return (flat[: m * c].reshape(m, c)[:n], flat[m * c: m * (c + 3 * b)].reshape(m, b, 3)[:n],
                flat[m * (c + 3 * b): m * (c + 7 * b)].reshape(m, b, 4)[:n])

    def close(self) -> None:
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None

    def __enter__(self) -> LogStorage:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
