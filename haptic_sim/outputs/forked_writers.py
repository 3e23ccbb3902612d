"""report.png and run.rrd (and, for a served run, timeseries.parquet) written by forked child
processes, so that a single ``haptic-sim run`` uses a second core while it simulates.
POSIX only (os.fork); elsewhere the caller writes in-process.

Both children (:class:`ReportProcess`; :class:`ArrowProcess`, rerun's recording) are forked
before the simulation (one thread then: nothing but this process's own state is copied),
so that each imports its library while the parent simulates: Pillow for report.png, rerun
(about 0.9 s, which used to follow the simulation, issue 14) for run.rrd. Once the log is
finished the parent sends each a small pickled header through a pipe (the writer's
arguments; run.rrd's MjModel pickles as its MJB, 0.4 MB: the pipe is widened to 1 MB so
that the parent does not wait for the child). A log kept in the file of the run's
LogStorage (outputs.logstore: a removed file of the output folder, its descriptor inherited
at the fork) is mapped by the children and written from the pages the parent wrote, so that
the outputs cost no second copy of the log (250 MB of rows and poses on a 100 s run, issue
14 item 4); a log kept in memory (no file could be made) goes through the pipe as raw
float64 bytes, and each child holds a copy. The parent writes timeseries.parquet meanwhile
(pyarrow imported then, in parallel with the children) and waits for them at the end.

A *spare* Arrow writer (:func:`fork_spare`) is one forked ahead of any run by ``haptic-sim
serve`` (haptic_sim.server), with pyarrow and rerun imported by the time a run needs them:
the server lends it to the worker of one request (:func:`hold_spare`), whose run takes it
(:func:`take_spare`, :meth:`ArrowProcess.adopt`) for both Arrow files, timeseries.parquet
then run.rrd, instead of forking a child that would import rerun again and importing
pyarrow itself. It is the server's child, not the worker's, so it talks over a UNIX socket:
the worker sends it the log file's descriptor and its own standard output and error
(SCM_RIGHTS), its working directory and environment, then the same header and log as
through a pipe; the spare answers its exit code and the CPU time of its job.

The Arrow writer keeps pandas out (:class:`_NoPandas`): pyarrow, under rerun, asks whether each
small input is a pandas object, and that question imports pandas (0.3-0.4 s) when it is
installed; without it pyarrow takes its documented pandas-less path.

Each child writes its files atomically (outputs.files) and exits 0, or prints its traceback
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
import socket
import struct
import sys
import threading
import time
import traceback

import numpy as np

from haptic_sim.outputs.logstore import LogStorage
from haptic_sim.outputs.runlog import RunLog

_LEN = struct.Struct("<Q")
_READY, _JOB, _END = b"R", b"J", b"E"
"""A spare's bytes: ready (its libraries imported), a job follows (with its descriptors), and
its end (followed by :data:`_RESULT`)."""
_RESULT = struct.Struct("<bd")  # a spare's exit code and the CPU time [s] its job took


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


def _framed(obj) -> bytes:
    """``obj`` pickled, after its length (:data:`_LEN`): what :func:`_read_pickle` reads."""
    body = pickle.dumps(obj)
    return _LEN.pack(len(body)) + body


def _read_pickle(fd: int):
    """A length-prefixed pickle (:data:`_LEN`, then the bytes) read from ``fd``; None at its end."""
    head = bytearray(_LEN.size)
    if not _read_exactly(fd, memoryview(head)):
        return None
    body = bytearray(_LEN.unpack(head)[0])
    if not _read_exactly(fd, memoryview(body)):
        return None
    return pickle.loads(body)


def _receive(fd: int, storage: LogStorage | None) -> tuple[dict, RunLog] | None:
    """The header and the log :meth:`_EarlyChild.send` sent: the log's arrays mapped where the
    parent wrote them (its file), or read from the pipe; None when the parent closed the pipe
    before sending (nothing to write) or stopped while sending."""
    meta = _read_pickle(fd)
    if meta is None:
        return None
    header, columns, n, n_bodies, body_names, layout = meta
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


def _arrow_imports(parquet: bool) -> None:
    """rerun (which imports pyarrow) and this package's recording; pyarrow.parquet too for a
    writer of the parquet table (``parquet``: a spare)."""
    sys.meta_path.insert(0, _NoPandas())
    if parquet:
        import pyarrow.parquet  # noqa: F401
    import rerun as rr

    from haptic_sim.outputs import recording  # noqa: F401

    rr.set_strict_mode(True)  # a rerun warning fails the file instead of thinning it


def _arrow_write(header: dict, log: RunLog) -> None:
    """timeseries.parquet where ``header["parquet"]`` gives its path, then run.rrd where
    ``header["rrd"]`` gives write_rrd's arguments."""
    if header.get("parquet") is not None:
        log.write_parquet(header["parquet"])
    rrd = header.get("rrd")
    if rrd is not None:
        from haptic_sim.outputs.recording import write_rrd

        write_rrd(rrd.pop("path"), rrd.pop("model"), log, **rrd)


def _arrow_child(fd: int, storage: LogStorage | None) -> None:
    _arrow_imports(parquet=False)  # while the parent simulates
    got = _receive(fd, storage)
    if got is not None:
        _arrow_write(*got)


def _spare_child(fd: int, storage: None) -> float:
    """A spare's life: import, say so, wait for a job (or the end of its socket), take the
    worker's descriptors, place and environment, write. Returns the job's CPU time [s]."""
    _arrow_imports(parquet=True)
    try:
        os.write(fd, _READY)
    except OSError:  # the server stopped meanwhile
        return 0.0
    sock = socket.socket(fileno=fd)
    try:
        kind, fds, _, _ = socket.recv_fds(sock, 1, 3)
    finally:
        sock.detach()  # the descriptor stays this function's
    if kind != _JOB:  # the server stopped, or the worker went without a job
        return 0.0
    cpu0 = time.process_time()
    storage_fd, out, err = fds if len(fds) == 3 else (None, *fds)
    for target, src in ((1, out), (2, err)):
        os.dup2(src, target)
        os.close(src)
    place = _read_pickle(fd)
    if place is None:
        return 0.0
    cwd, environ = place
    os.chdir(cwd)
    os.environ.clear()
    os.environ.update(environ)
    got = _receive(fd, None if storage_fd is None else LogStorage(storage_fd))
    if got is not None:
        _arrow_write(*got)
    return time.process_time() - cpu0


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


def _child_main(work, r: int, close: set[int], storage: LogStorage | None, spare: bool = False) -> None:
    """The child's life, ended by ``os._exit`` (0 written, 1 failed or stopped): ``work(r,
    storage)`` after closing the descriptors of ``close`` and the pipes of the
    children forked before it. A spare (``spare``) sends its exit code and CPU time on its
    socket ``r`` before it ends (:data:`_END`)."""
    code, cpu = 1, 0.0
    try:
        keep = {r, None if storage is None else storage.fd}
        for fd in {*close, *_EarlyChild._write_ends} - keep:
            with contextlib.suppress(OSError):  # closed already
                os.close(fd)
        _EarlyChild._write_ends = set()
        if threading.current_thread() is threading.main_thread():  # else handlers cannot be set
            # an interrupt is the parent's to handle: it kills its children (a Ctrl-C on a
            # terminal reaches the whole process group)
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            _writing[0] = True
            signal.signal(signal.SIGTERM, _stop)
        cpu = work(r, storage) or 0.0
        code = 0
    except _Stopped:  # the parent's kill(): the file's temporary was removed on the way out
        pass
    except BaseException:  # noqa: BLE001 - reported on stderr, the exit code tells the parent
        traceback.print_exc()
    finally:
        _writing[0] = False
        sys.stderr.flush()
        if spare:
            with contextlib.suppress(OSError):  # the worker gone
                os.write(r, _END + _RESULT.pack(code, cpu))
        os._exit(code)


def fork_spare(close: set[int]) -> tuple[int, int]:
    """Fork a spare Arrow writer (for haptic_sim.server, which must hold no thread): it imports
    pyarrow and rerun, then waits for the job of the worker it is lent to. ``close``: the
    caller's descriptors the spare must not keep (its listening socket). Returns the spare's
    pid and the caller's end of its socket (:meth:`ArrowProcess.adopt` takes it)."""
    mine, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_STREAM)
    pid = os.fork()
    if pid == 0:
        try:
            _child_main(_spare_child, theirs.fileno(), {*close, mine.fileno()}, None, spare=True)
        finally:
            os._exit(1)
    theirs.close()
    return pid, mine.detach()


def spare_ready(fd: int) -> bool:
    """Whether the spare on the caller's socket ``fd`` has its libraries imported (it said so:
    the byte is read here, once), without waiting."""
    import select

    if not select.select([fd], [], [], 0)[0]:
        return False
    return os.read(fd, 1) == _READY


_held: list[tuple[int, int, int]] = []
"""The spare lent to this process (a worker of haptic_sim.server): (pid, socket, taken pipe)."""


def hold_spare(pid: int, fd: int, taken: int) -> None:
    """This process (a server's worker) may take the spare ``pid`` on socket ``fd``; it writes
    a byte to ``taken`` first, so that the server lends it no further (a worker that ends
    without taking it leaves it to the next)."""
    _held[:] = [(pid, fd, taken)]
    _EarlyChild._write_ends.update((fd, taken))  # never kept open by this process's own children


def take_spare(storage: LogStorage | None) -> ArrowProcess | None:
    """The spare this process holds (:func:`hold_spare`), taken: an Arrow writer with pyarrow
    and rerun loaded, for timeseries.parquet and run.rrd (this process has no pyarrow); None
    where none is held or it is gone (the run then forks its own writers)."""
    if not _held:
        return None
    pid, fd, taken = _held.pop()
    _EarlyChild._write_ends.difference_update((fd, taken))
    try:
        os.write(taken, b"T")
    finally:
        os.close(taken)
    try:
        return ArrowProcess.adopt(pid, fd, storage)
    except OSError:  # the spare is gone (killed, failed at its import)
        return None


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
        self._sock = None  # an adopted spare's socket (the pipe's write end otherwise)
        r, w = os.pipe()
        _widen(w)
        pid = os.fork()
        if pid == 0:  # the child: whatever happens, it ends here, never back in the parent's code
            try:
                _child_main(type(self)._work, r, {w}, storage)
            finally:  # reached only if a SIGTERM interrupted _child_main's own ending
                os._exit(1)
        os.close(r)
        self.pid, self._w = pid, w
        _EarlyChild._write_ends.add(w)

    def _close(self) -> None:
        """Close the pipe's write end (or end an adopted spare's sending): the child reads its
        end (the log, or nothing)."""
        if self._sock is not None:
            with contextlib.suppress(OSError):
                self._sock.shutdown(socket.SHUT_WR)
        elif self._w is not None:
            _EarlyChild._write_ends.discard(self._w)
            os.close(self._w)
            self._w = None

    def _close_socket(self) -> None:
        """An adopted spare's socket closed, once its answer is read (or it was stopped)."""
        _EarlyChild._write_ends.discard(self._sock.fileno())
        self._sock.close()

    def send(self, log: RunLog, **header) -> None:
        """``header`` (the writer's arguments, pickled) and the log: its samples' rows and
        poses (data[:n], body_xpos[:n], body_xquat[:n]) where they are not in the file of
        :attr:`storage`. The parent leaves them as they are until :meth:`wait`."""
        in_file = self.storage is not None and log.storage is self.storage and log.file_layout is not None
        layout = log.file_layout if in_file else None
        parts = [_framed((header, list(log.columns), log.n, log.n_bodies, list(log.body_names), layout))]
        if not in_file:
            parts += [_bytes(np.ascontiguousarray(a[: log.n])) for a in (log.data, log.body_xpos, log.body_xquat)]
        if self._sock is not None:
            for part in parts:
                self._sock.sendall(part)
            self._sock.shutdown(socket.SHUT_WR)
            return
        _EarlyChild._write_ends.discard(self._w)
        with os.fdopen(self._w, "wb") as f:
            self._w = None
            for part in parts:
                f.write(part)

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
        if self._sock is not None:  # the server's child: its end is the end of its socket
            try:
                self._result(KILL_AFTER_S)
            except (TimeoutError, OSError):
                with contextlib.suppress(ProcessLookupError):
                    os.kill(self.pid, signal.SIGKILL)
            self._close_socket()
            return
        deadline = time.monotonic() + KILL_AFTER_S
        while os.waitpid(self.pid, os.WNOHANG)[0] == 0:
            if time.monotonic() > deadline:
                os.kill(self.pid, signal.SIGKILL)
                os.waitpid(self.pid, 0)
                break
            time.sleep(0.005)

    def _result(self, timeout: float | None) -> tuple[int, float] | None:
        """An adopted spare's exit code and CPU time, None if it ended without them."""
        self._sock.settimeout(timeout)
        got = b""
        while True:
            part = self._sock.recv(64)
            if not part:
                break
            got += part
        got = got.lstrip(_READY)  # its readiness, where the server did not read it
        if not got.startswith(_END) or len(got) < 1 + _RESULT.size:
            return None
        return _RESULT.unpack(got[1: 1 + _RESULT.size])

    def wait(self) -> float:
        """Wait for the child; return its CPU time [s] (an adopted spare's: of its job); raise
        if it failed."""
        self._close()  # never sent: the child ends without writing
        if self._sock is not None:
            try:
                res = self._result(None)
            finally:
                self._close_socket()
            code, cpu = (1, 0.0) if res is None else res
        else:
            _, status, ru = os.wait4(self.pid, 0)
            code, cpu = os.waitstatus_to_exitcode(status), ru.ru_utime + ru.ru_stime
        if code != 0:
            raise RuntimeError(f"{self.failure} (the child process's error is above)")
        return cpu


class ReportProcess(_EarlyChild):
    """Draws report.png: ``send(log, path=..., ratings=..., title=...)``
    (figures.write_report's arguments)."""

    _work = staticmethod(_report_child)
    failure = "report.png could not be drawn"


class ArrowProcess(_EarlyChild):
    """Writes run.rrd, and timeseries.parquet first where asked: ``send(log, parquet=None or
    path, rrd=None or dict(path=..., model=..., **write_rrd_kwargs))`` (recording.write_rrd's
    arguments; the MjModel is pickled, as MJB; ``spawn`` is the parent's, after
    :meth:`wait`). A child forked for a run imports rerun while the run simulates (its
    parent, which imports pyarrow after the run in parallel with it, writes the parquet
    table); an adopted spare (:meth:`adopt`) has both loaded, and writes both."""

    _work = staticmethod(_arrow_child)
    failure = "run.rrd could not be written"

    def send(self, log: RunLog, parquet=None, rrd: dict | None = None) -> None:
        files = [name for name, given in (("timeseries.parquet", parquet), ("run.rrd", rrd)) if given is not None]
        self.failure = f"{', '.join(files) or 'nothing'} could not be written"
        super().send(log, parquet=parquet, rrd=rrd)

    @classmethod
    def adopt(cls, pid: int, fd: int, storage: LogStorage | None) -> ArrowProcess:
        """The spare ``pid`` (:func:`fork_spare`) on socket ``fd``, given this process's log
        file, standard output and error, working directory and environment; OSError if it
        is gone."""
        self = cls.__new__(cls)
        self.storage, self.pid, self._w = storage, pid, None
        self._sock = socket.socket(fileno=fd)
        try:
            fds = ([] if storage is None or storage.fd is None else [storage.fd]) + [1, 2]
            socket.send_fds(self._sock, [_JOB], fds)
            self._sock.sendall(_framed((os.getcwd(), dict(os.environ))))
        except OSError:
            self._sock.close()
            raise
        _EarlyChild._write_ends.add(fd)  # a child forked later must not keep it open
        return self


class _NoPandas(importlib.abc.MetaPathFinder):
    """Import pandas as if it were not installed (ModuleNotFoundError), in the rrd child only."""

    def find_spec(self, name, path=None, target=None):
        if name == "pandas" or name.startswith("pandas."):
            raise ModuleNotFoundError(f"No module named {name!r} (kept out of the run.rrd writer)", name=name)
        return None
