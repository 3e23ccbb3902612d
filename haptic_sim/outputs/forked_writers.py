"""report.png and run.rrd written by forked child processes, so that a single ``haptic-sim
run`` uses a second core while it simulates and writes its other outputs. POSIX only
(os.fork); elsewhere the caller writes in-process.

Both children (:class:`ReportProcess`, :class:`RrdProcess`) are forked before the simulation
(one thread then: nothing but this process's own state is copied), so that each imports its
library while the parent simulates: Pillow for report.png, and rerun (about 0.9 s, which used
to follow the simulation, issue 14). Once the log is finished the parent sends each a small pickled header
through a pipe (the writer's arguments; run.rrd's MjModel pickles as its MJB, 0.4 MB). A log
kept in the file of the run's LogStorage (outputs.logstore: a removed file of the output
folder, its descriptor inherited at the fork) is mapped by the children and written from the
pages the parent wrote, so that the outputs cost no second copy of the log (250 MB of rows
and poses on a 100 s run, issue 14 item 4); a log kept in memory (no file could be made)
goes through the pipe as raw float64 bytes, and each child holds a copy. The parent waits
for the children at the end.

The rrd child keeps pandas out (:class:`_NoPandas`): pyarrow, under rerun, asks whether each
small input is a pandas object, and that question imports pandas (0.3-0.4 s) when it is
installed; without it pyarrow takes its documented pandas-less path.

Each child writes its file atomically (outputs.files) and exits 0, or prints its traceback
and exits 1, which :meth:`_EarlyChild.wait` turns into an error of the run; a child whose
parent sends nothing (the run stopped first) writes nothing and exits 0.
"""
from __future__ import annotations

import importlib.abc
import os
import pickle
import sys
import struct
import traceback

import numpy as np

from haptic_sim.outputs.logstore import LogStorage
from haptic_sim.outputs.runlog import RunLog

_LEN = struct.Struct("<Q")


def available() -> bool:
    return hasattr(os, "fork")


def _read_exactly(fd: int, view: memoryview) -> bool:
    got = 0
    while got < len(view):
        k = os.readv(fd, [view[got:]])
        if k == 0:
            return False
        got += k
    return True


def _bytes(a: np.ndarray) -> memoryview:
    """The bytes of the contiguous array ``a`` (an empty one too: no bodies), without a copy."""
    return memoryview(a.reshape(-1).view(np.uint8))


def _receive(fd: int, storage: LogStorage | None) -> tuple[dict, RunLog] | None:
    """The header and the log :meth:`_EarlyChild.send` sent: the log's arrays mapped where the
    parent wrote them (its file), or read from the pipe; None when the parent closed the pipe
    before sending (nothing to write) or stopped while sending."""
    head = bytearray(_LEN.size)
    if not _read_exactly(fd, memoryview(head)):
        return None
    meta = bytearray(_LEN.unpack(head)[0])
    if not _read_exactly(fd, memoryview(meta)):
        return None
    header, columns, n, n_bodies, body_names, layout = pickle.loads(meta)
    log = RunLog(columns, 0, 0, body_names=body_names)
    if layout is not None:  # the parent's rows and poses, where it wrote them
        log.data, log.body_xpos, log.body_xquat = storage.log_arrays(layout, n)
    else:
        log.data, log.body_xpos, log.body_xquat = (
            np.empty((n, len(columns))), np.empty((n, n_bodies, 3)), np.empty((n, n_bodies, 4)))
        for a in (log.data, log.body_xpos, log.body_xquat):
            if not _read_exactly(fd, _bytes(a)):
                return None
    log.n_max = log.n = n
    log.n_bodies = n_bodies
    return header, log


def _report_child(fd: int, storage: LogStorage | None) -> None:
    from haptic_sim.outputs.figures import write_report  # Pillow, while the parent simulates

    got = _receive(fd, storage)
    if got is not None:
        write_report(log=got[1], **got[0])


def _rrd_child(fd: int, storage: LogStorage | None) -> None:
    sys.meta_path.insert(0, _NoPandas())
    import rerun as rr  # while the parent simulates

    from haptic_sim.outputs.recording import write_rrd

    rr.set_strict_mode(True)  # a rerun warning fails the file instead of thinning it
    got = _receive(fd, storage)
    if got is not None:
        h, log = got
        write_rrd(h.pop("path"), h.pop("model"), log, **h)


class _EarlyChild:
    """A child process forked before the simulation, which imports its writer's library
    while the parent simulates: start it with ``Cls(storage)`` (``storage``: the LogStorage
    the log will be made in, whose file the child inherits; None: the log comes through the
    pipe), hand it the log with :meth:`send`, collect it with :meth:`wait` (which raises if
    the child failed); :meth:`cancel` when there is nothing to write."""

    _work = None  # the child's function: (pipe's read end, storage)
    failure = ""

    def __init__(self, storage: LogStorage | None = None):
        self.storage = storage
        r, w = os.pipe()
        pid = os.fork()
        if pid == 0:  # the child
            os.close(w)
            code = 1
            try:
                type(self)._work(r, storage)
                code = 0
            except BaseException:  # noqa: BLE001 - reported on stderr, the exit code tells the parent
                traceback.print_exc()
            finally:
                sys.stderr.flush()
                os._exit(code)
        os.close(r)
        self.pid, self._w = pid, w

    def send(self, log: RunLog, **header) -> None:
        """``header`` (the writer's arguments, pickled) and the log: its samples' rows and
        poses (data[:n], body_xpos[:n], body_xquat[:n]) where they are not in the file of
        :attr:`storage`. The parent leaves them as they are until :meth:`wait`."""
        in_file = self.storage is not None and log.storage is self.storage and log.file_layout is not None
        layout = log.file_layout if in_file else None
        meta = pickle.dumps((header, list(log.columns), log.n, log.n_bodies, list(log.body_names), layout))
        with os.fdopen(self._w, "wb") as f:
            self._w = None
            f.write(_LEN.pack(len(meta)))
            f.write(meta)
            if not in_file:
                for a in (log.data, log.body_xpos, log.body_xquat):
                    f.write(_bytes(np.ascontiguousarray(a[: log.n])))

    def cancel(self) -> None:
        if self._w is not None:
            os.close(self._w)
            self._w = None
        os.waitpid(self.pid, 0)

    def wait(self) -> float:
        """Wait for the child; return its CPU time [s]; raise if it failed."""
        if self._w is not None:  # never sent: the child ends without writing
            os.close(self._w)
            self._w = None
        _, status, ru = os.wait4(self.pid, 0)
        if os.waitstatus_to_exitcode(status) != 0:
            raise RuntimeError(f"{self.failure} (the child process's error is above)")
        return ru.ru_utime + ru.ru_stime


class ReportProcess(_EarlyChild):
    """Draws report.png: ``send(log, path=..., ratings=..., title=...)``
    (figures.write_report's arguments)."""

    _work = staticmethod(_report_child)
    failure = "report.png could not be drawn"


class RrdProcess(_EarlyChild):
    """Writes run.rrd: ``send(log, path=..., model=..., **write_rrd_kwargs)``
    (recording.write_rrd's arguments; the MjModel is pickled, as MJB; ``spawn`` is the
    parent's, after :meth:`wait`)."""

    _work = staticmethod(_rrd_child)
    failure = "run.rrd could not be written"


class _NoPandas(importlib.abc.MetaPathFinder):
    """Import pandas as if it were not installed (ModuleNotFoundError), in the rrd child only."""

    def find_spec(self, name, path=None, target=None):
        if name == "pandas" or name.startswith("pandas."):
            raise ModuleNotFoundError(f"No module named {name!r} (kept out of the run.rrd writer)", name=name)
        return None
