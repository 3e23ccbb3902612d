"""report.png and run.rrd written by forked child processes, so that a single ``haptic-sim
run`` uses a second core while it simulates and writes its other outputs. POSIX only
(os.fork); elsewhere the caller writes in-process.

Both children (:class:`ReportProcess`, :class:`RrdProcess`) are forked before the simulation
(one thread then: nothing but this process's own state is copied), so that each imports its
library while the parent simulates: Pillow for report.png, and rerun (about 0.9 s, which used
to follow the simulation, issue 14). Once the log is finished the parent sends each a small
pickled header through a pipe (the writer's arguments; run.rrd's MjModel pickles as its MJB,
0.4 MB: the pipe is widened to 1 MB so that the parent does not wait for the child). A log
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
and exits 1, which :meth:`_EarlyChild.wait` turns into an error of the run. A run that stops
(a failure, an interrupt) stops its children (:meth:`_EarlyChild.kill`): nothing half-made
is left. Each child closes the pipes of the children forked before it and ignores SIGINT
(the parent decides), and never returns into the parent's code.
"""
from __future__ import annotations

import contextlib
import importlib.abc
import os
import pickle
import signal
import sys
import struct
import threading
import time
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


PIPE_BYTES = 1 << 20
"""The pipe's capacity asked for (Linux's default limit, /proc/sys/fs/pipe-max-size): run.rrd's
header holds the model (0.4 MB of MJB for the haptic interface), which a 64 KB pipe would
make the parent wait for the child to finish importing rerun before it goes on."""


def _widen(fd: int) -> None:
    """Ask for a pipe of :data:`PIPE_BYTES` (Linux); elsewhere, or refused, the default stays."""
    try:
        import fcntl

        fcntl.fcntl(fd, fcntl.F_SETPIPE_SZ, PIPE_BYTES)
    except (ImportError, AttributeError, OSError):
        pass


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


KILL_AFTER_S = 5.0
"""How long :meth:`_EarlyChild.kill` gives a child to end on SIGTERM before SIGKILL."""


class _Stopped(BaseException):
    """Raised in a child by its parent's SIGTERM (:meth:`_EarlyChild.kill`)."""


_writing = [False]
"""In a child: True while it works (a SIGTERM then unwinds it, :class:`_Stopped`, so that
the file being written is removed); once it is ending, a SIGTERM ends it at once."""


def _stop(signum, frame):
    if _writing[0]:
        _writing[0] = False  # once: a second SIGTERM cannot interrupt the unwinding
        raise _Stopped
    os._exit(1)


def _child_main(self_type, r: int, w: int, storage: LogStorage | None) -> None:
    """The child's life, ended by ``os._exit`` (0 written, 1 failed or stopped)."""
    code = 1
    try:
        keep = {r, None if storage is None else storage.fd}
        for fd in {w, *_EarlyChild._write_ends} - keep:
            with contextlib.suppress(OSError):  # closed already
                os.close(fd)
        _EarlyChild._write_ends = set()
        if threading.current_thread() is threading.main_thread():  # else handlers cannot be set
            # an interrupt is the parent's to handle: it kills its children (a Ctrl-C on a
            # terminal reaches the whole process group)
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            _writing[0] = True
            signal.signal(signal.SIGTERM, _stop)
        self_type._work(r, storage)
        code = 0
    except _Stopped:  # the parent's kill(): the file's temporary was removed on the way out
        pass
    except BaseException:  # noqa: BLE001 - reported on stderr, the exit code tells the parent
        traceback.print_exc()
    finally:
        _writing[0] = False
        sys.stderr.flush()
        os._exit(code)


class _EarlyChild:
    """A child process forked before the simulation, which imports its writer's library
    while the parent simulates: start it with ``Cls(storage)`` (``storage``: the LogStorage
    the log will be made in, whose file the child inherits; None: the log comes through the
    pipe), hand it the log with :meth:`send`, collect it with :meth:`wait` (which raises if
    the child failed); :meth:`kill` when there is nothing to write or the run stopped."""

    _work = None  # the child's function: (pipe's read end, storage)
    failure = ""
    #: this process's write ends of its children's pipes: a child forked later must not keep
    #: one open (closed in it at once), or an earlier child would never see its pipe end
    #: when the parent cancels it (and the parent would wait for it for ever)
    _write_ends: set[int] = set()

    def __init__(self, storage: LogStorage | None = None):
        self.storage = storage
        r, w = os.pipe()
        _widen(w)
        pid = os.fork()
        if pid == 0:  # the child: whatever happens, it ends here, never back in the parent's code
            try:
                _child_main(type(self), r, w, storage)
            finally:  # reached only if a SIGTERM interrupted _child_main's own ending
                os._exit(1)
        os.close(r)
        self.pid, self._w = pid, w
        _EarlyChild._write_ends.add(w)

    def _close(self) -> None:
        """Close the pipe's write end: the child reads its end (the log, or nothing)."""
        if self._w is not None:
            _EarlyChild._write_ends.discard(self._w)
            os.close(self._w)
            self._w = None

    def send(self, log: RunLog, **header) -> None:
        """``header`` (the writer's arguments, pickled) and the log: its samples' rows and
        poses (data[:n], body_xpos[:n], body_xquat[:n]) where they are not in the file of
        :attr:`storage`. The parent leaves them as they are until :meth:`wait`."""
        in_file = self.storage is not None and log.storage is self.storage and log.file_layout is not None
        layout = log.file_layout if in_file else None
        meta = pickle.dumps((header, list(log.columns), log.n, log.n_bodies, list(log.body_names), layout))
        _EarlyChild._write_ends.discard(self._w)
        with os.fdopen(self._w, "wb") as f:
            self._w = None
            f.write(_LEN.pack(len(meta)))
            f.write(meta)
            if not in_file:
                for a in (log.data, log.body_xpos, log.body_xquat):
                    f.write(_bytes(np.ascontiguousarray(a[: log.n])))

    def kill(self) -> None:
        """Stop the child now, whatever it is doing (nothing to write, a failed or interrupted
        parent), and collect it: SIGTERM, on which it leaves what it is writing
        (outputs.files.atomic_output removes the temporary file) and exits; SIGKILL after
        :data:`KILL_AFTER_S` if it has not (a child stuck in a library's C code, where
        Python's handler cannot run)."""
        self._close()
        try:
            os.kill(self.pid, signal.SIGTERM)
        except ProcessLookupError:
            pass
        deadline = time.monotonic() + KILL_AFTER_S
        while os.waitpid(self.pid, os.WNOHANG)[0] == 0:
            if time.monotonic() > deadline:
                os.kill(self.pid, signal.SIGKILL)
                os.waitpid(self.pid, 0)
                break
            time.sleep(0.005)

    def wait(self) -> float:
        """Wait for the child; return its CPU time [s]; raise if it failed."""
        self._close()  # never sent: the child ends without writing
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
