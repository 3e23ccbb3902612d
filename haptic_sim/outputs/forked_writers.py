"""report.png and run.rrd written by forked child processes, so that a single ``haptic-sim
run`` uses a second core while it writes its other outputs. POSIX only (os.fork); elsewhere
the caller writes in-process.

report.png (:class:`ReportProcess`): drawing is the largest phase of a short run. The parent
forks before the simulation (one thread then: nothing but this process's own state is
copied), so the child imports matplotlib and makes the figure's empty panels (most of
building it: figures.empty_figure) while the parent simulates; the parent sends the
finished log through a pipe (a small pickled header, then the samples as raw float64
bytes, no copy) and waits for the child at the end.

run.rrd (:class:`RrdProcess`): the parent forks once the log is finished, and the child reads
the log and the model where they are (copy-on-write: nothing is copied or sent, so the
recording costs no second copy of the log) while the parent writes timeseries.parquet and the
JSON files. The child keeps pandas out (:class:`_NoPandas`): pyarrow, under rerun, asks
whether each small input is a pandas object, and that question imports pandas (0.3-0.4 s)
when it is installed; without it pyarrow takes its documented pandas-less path.

Each child writes its file atomically (outputs.files) and exits 0, or prints its traceback
and exits 1, which :meth:`_Child.wait` turns into an error of the run.
"""
from __future__ import annotations

import importlib.abc
import os
import pickle
import sys
import struct
import traceback

import numpy as np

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


def _child(fd: int) -> int:
    try:
        from haptic_sim.outputs.figures import empty_figure, write_report  # matplotlib, while the parent simulates

        empty = empty_figure()  # the haptic interface's panels, meanwhile too
        head = bytearray(_LEN.size)
        if not _read_exactly(fd, memoryview(head)):
            return 0  # the parent stopped before a log existed: nothing to draw
        meta = bytearray(_LEN.unpack(head)[0])
        _read_exactly(fd, memoryview(meta))
        path, columns, n, ratings, title = pickle.loads(meta)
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
    """A child process that will draw report.png: start it with ``ReportProcess()`` before the
    simulation, hand it the log with :meth:`send`, collect it with :meth:`wait` (which raises
    if the child failed); :meth:`cancel` when there is nothing to draw."""

    def __init__(self):
        r, w = os.pipe()
        pid = os.fork()
        if pid == 0:  # the child
            os.close(w)
            code = _child(r)
            os._exit(code)
        os.close(r)
        self.pid, self._w = pid, w

    def send(self, path, log: RunLog, ratings: dict, title: str) -> None:
        """The log's samples (data[:n], contiguous rows) and what write_report needs."""
        meta = pickle.dumps((str(path), list(log.columns), log.n, ratings, title))
        data = np.ascontiguousarray(log.data[: log.n])
        with os.fdopen(self._w, "wb") as f:
            self._w = None
            f.write(_LEN.pack(len(meta)))
            f.write(meta)
            f.write(memoryview(data).cast("B"))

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


class RrdProcess:
    """``RrdProcess(path, model, log, **write_rrd_kwargs)`` forks a child that writes run.rrd
    from the finished ``log`` (recording.write_rrd; ``spawn`` is the parent's, after
    :meth:`wait`); :meth:`wait` collects it (raises if it failed). Fork it with no other
    thread running (no live stream)."""

    def __init__(self, path, model, log: RunLog, **kwargs):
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
