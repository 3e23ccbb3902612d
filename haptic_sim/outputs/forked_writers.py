"""report.png and run.rrd written by forked child processes, so that a single ``haptic-sim
run`` uses a second core while it writes its other outputs. POSIX only (os.fork); elsewhere
the caller writes in-process.

report.png (:class:`ReportProcess`): drawing is the largest phase of a short run. The parent
forks before the simulation (one thread then: nothing but this process's own state is
copied), so the child imports matplotlib and makes the figure's empty panels (most of
building it: figures.empty_figure) while the parent simulates. The parent sends a small
pickled header through a pipe once the log is finished; a log kept in the file of the run's
LogStorage (outputs.logstore: a removed file of the output folder, its descriptor inherited
at the fork) is mapped by the child and drawn from the pages the parent wrote, so that the
drawing costs no second copy of the log (60 MB of rows on a 100 s run, issue 14 item 4); a
log kept in memory (no file could be made) goes through the pipe as raw float64 bytes. The
parent waits for the child at the end.

run.rrd (:class:`RrdProcess`): the parent forks once the log is finished, and the child reads
the log and the model where they are (the log's file mapping, inherited; a log in memory and
the model copy-on-write: nothing is copied or sent, so the recording costs no second copy of
the log) while the parent writes timeseries.parquet and the JSON files. The child keeps pandas out (:class:`_NoPandas`): pyarrow, under rerun, asks
whether each small input is a pandas object, and that question imports pandas (0.3-0.4 s)
when it is installed; without it pyarrow takes its documented pandas-less path.

Each child writes its file atomically (outputs.files) and exits 0, or prints its traceback
and exits 1, which :meth:`_Child.wait` turns into an error of the run.
"""
from __future__ import annotations

import ctypes
import gc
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


def _child(fd: int, storage: LogStorage | None) -> int:
    try:
        from haptic_sim.outputs.figures import empty_figure, write_report  # matplotlib, while the parent simulates

        empty = empty_figure()  # the haptic interface's panels, meanwhile too
        head = bytearray(_LEN.size)
        if not _read_exactly(fd, memoryview(head)):
            return 0  # the parent stopped before a log existed: nothing to draw
        meta = bytearray(_LEN.unpack(head)[0])
        _read_exactly(fd, memoryview(meta))
        path, columns, n, ratings, title, layout = pickle.loads(meta)
        if layout is not None:  # the parent's rows, where it wrote them
            log = RunLog(columns, 0, 0)
            log.data, log.n_max = storage.rows(layout, n), n
        else:
            log = RunLog(columns, n, 0)
            if not _read_exactly(fd, memoryview(log.data).cast("B")):
                return 1
        log.n = n
        write_report(path, log, ratings, title=title, empty=empty)
        return 0
    except BaseException:  # noqa: BLE001 - reported on stderr, the exit code tells the parent
        traceback.print_exc()
        return 1


class ReportProcess:
    """A child process that will draw report.png: start it with ``ReportProcess(storage)``
    before the simulation (``storage``: the LogStorage the log will be made in, whose file the
    child inherits; None: the log comes through the pipe), hand it the log with :meth:`send`,
    collect it with :meth:`wait` (which raises if the child failed); :meth:`cancel` when there
    is nothing to draw."""

    def __init__(self, storage: LogStorage | None = None):
        self.storage = storage
        r, w = os.pipe()
        pid = os.fork()
        if pid == 0:  # the child
            os.close(w)
            code = _child(r, storage)
            os._exit(code)
        os.close(r)
        self.pid, self._w = pid, w

    def send(self, path, log: RunLog, ratings: dict, title: str) -> None:
        """What write_report needs, and the log's samples (data[:n], contiguous rows) where
        they are not in the file of :attr:`storage`. The parent leaves them as they are until
        :meth:`wait`."""
        in_file = self.storage is not None and log.storage is self.storage and log.file_layout is not None
        layout = log.file_layout if in_file else None
        meta = pickle.dumps((str(path), list(log.columns), log.n, ratings, title, layout))
        with os.fdopen(self._w, "wb") as f:
            self._w = None
            f.write(_LEN.pack(len(meta)))
            f.write(meta)
            if not in_file:
                f.write(memoryview(np.ascontiguousarray(log.data[: log.n])).cast("B"))

    def cancel(self) -> None:
        if self._w is not None:
            os.close(self._w)
            self._w = None
        os.waitpid(self.pid, 0)

    def wait(self) -> float:
        """Wait for the child; return its CPU time [s]; raise if it failed."""
        return _wait(self.pid, "report.png could not be drawn")


def _wait(pid: int, failure: str) -> float:
    _, status, ru = os.wait4(pid, 0)
    if os.waitstatus_to_exitcode(status) != 0:
        raise RuntimeError(f"{failure} (the child process's error is above)")
    return ru.ru_utime + ru.ru_stime


class _NoPandas(importlib.abc.MetaPathFinder):
    """Import pandas as if it were not installed (ModuleNotFoundError), in the rrd child only."""

    def find_spec(self, name, path=None, target=None):
        if name == "pandas" or name.startswith("pandas."):
            raise ModuleNotFoundError(f"No module named {name!r} (kept out of the run.rrd writer)", name=name)
        return None


def release_free_memory() -> None:
    """Give the heap's free memory back to the system before a fork: Python's collector
    (paused during the loop) collects, then glibc's ``malloc_trim(0)`` returns the free
    chunks (the temporaries of the post-run columns and the metrics); elsewhere only the
    collector. Free chunks left in the heap would be shared with the child, and copied by
    whichever process reuses them first: on a 100 s run this lowers the peak of the run's
    processes by about 40 MB, and by 60 MB on a 0.05 s one (issue 14, item 4)."""
    gc.collect()
    try:
        ctypes.CDLL(None).malloc_trim(0)
    except (OSError, AttributeError):  # not glibc
        pass


class RrdProcess:
    """``RrdProcess(path, model, log, **write_rrd_kwargs)`` forks a child that writes run.rrd
    from the finished ``log`` (recording.write_rrd; ``spawn`` is the parent's, after
    :meth:`wait`); :meth:`wait` collects it (raises if it failed). Fork it with no other
    thread running (no live stream)."""

    def __init__(self, path, model, log: RunLog, **kwargs):
        release_free_memory()
        pid = os.fork()
        if pid == 0:  # the child
            code = 1
            try:
                sys.meta_path.insert(0, _NoPandas())
                import rerun as rr

                from haptic_sim.outputs.recording import write_rrd

                rr.set_strict_mode(True)  # a rerun warning fails the file instead of thinning it
                write_rrd(path, model, log, **kwargs)
                code = 0
            except BaseException:  # noqa: BLE001 - reported on stderr, the exit code tells the parent
                traceback.print_exc()
            finally:
                sys.stderr.flush()
                os._exit(code)
        self.pid = pid

    def wait(self) -> float:
        """Wait for the child; return its CPU time [s]; raise if it failed."""
        return _wait(self.pid, "run.rrd could not be written")
