"""``haptic-sim serve``: a warm process that answers ``haptic-sim run``, so that a run does
not pay the imports and the kernels' loading again (issue 14: about 2.5 s of a 3 s run).

The server imports what a run needs (pydantic and the scenario models, NumPy, MuJoCo, numba
and the loop's modules, Pillow), loads the compiled kernels by simulating the shipped
default scenario for a few milliseconds, and then listens on a UNIX socket
(:func:`socket_path`). ``haptic-sim run`` (the client, :func:`forward`) connects to it when
it is there and sends its arguments, its working directory, its environment and its
standard input, output and error (the descriptors themselves, SCM_RIGHTS); the server forks
a worker per request, which takes them as its own and runs the command as the CLI would run
it (the same code: the CLI's ``run_here``, given to :func:`serve`), its output going straight
to the client's terminal or files; the worker sends its exit code back and exits. An
interrupt of the client (Ctrl-C) is passed to the worker as SIGINT. The results are the
CLI's own: the worker is a fresh fork of the same warm state for every run (nothing a run
changes survives it), as a sweep worker runs many scenarios in one process.

pyarrow and rerun, which timeseries.parquet and run.rrd need, start threads when imported,
and a process with threads cannot be forked safely: the server keeps them out of its own
state and holds a *spare writer* instead (:class:`_Spare`, outputs.forked_writers.fork_spare),
a child that has imported them and waits; it is lent to the next request's worker, whose run
hands it the log (about 1 s of imports off the run), and the server forks the next spare once
no request runs.

A ``haptic-sim run`` typed on a terminal that finds no server starts one in the background
once it has finished (:func:`autostart`), which stops after :data:`AUTO_IDLE_S` without a
run; a lock file beside the socket keeps one server per socket (:func:`_lock`). Scripts,
pipes and tests (no terminal) start none, nor does ``HAPTIC_SIM_SERVER=off``.

The server refuses a request, and the client then runs the command itself, when it no
longer matches what the client would load: a source file of haptic_sim or a model file
changed since the server started (then the server stops too), or the environment differs
in a variable read at import (:data:`IMPORT_ENV`). No server: the client's connection
attempt is one failed ``stat``.

The socket is private: its folder is made mode 0700 and the socket 0600, and the server
refuses a folder that is another user's, open to others, or a link; the requests are pickles,
which only the user who could run the command anyway can send. The server runs in the
foreground (``haptic-sim serve``) and logs each request's exit on its stderr; Ctrl-C or
SIGTERM stops it (each worker has a session of its own: the requests running then finish),
and so do ``--idle`` seconds without a request. POSIX only (fork, UNIX sockets, descriptor
passing).
"""
from __future__ import annotations

import hashlib
import os
import pickle
import signal
import socket
import stat
import struct
import sys
import time
import traceback
from collections.abc import Callable
from pathlib import Path

from haptic_sim.paths import DATA_ROOT, MODELS_DIR

SOCKET_ENV = "HAPTIC_SIM_SERVER"
"""The socket's path, where the default (:func:`socket_path`) does not suit; ``off``: no
server is asked or started."""
OFF = "off"
AUTO_IDLE_S = 600.0
"""How long a server started by :func:`autostart` waits for a run before it stops."""
IMPORT_ENV = ("NUMBA_", "MUJOCO_", "OPENBLAS_", "OMP_", "MKL_", "PYTHON", "LD_", "RERUN_", "ARROW_")
"""Environment variables read when the libraries are imported: a request whose values
differ from the server's is run by the client itself."""
_LEN = struct.Struct("<Q")
_CODE = struct.Struct("<q")
_STALE, _PID, _EXIT = b"S", b"P", b"C"


def available() -> bool:
    return hasattr(os, "fork") and hasattr(socket, "AF_UNIX") and hasattr(socket, "send_fds")


def socket_path() -> Path:
    """$HAPTIC_SIM_SERVER, else ``<runtime dir>/haptic-sim-<uid>/<key>.sock``: the runtime dir
    is $XDG_RUNTIME_DIR or the temporary folder, the key a hash of this checkout's (or
    installation's) package folder, so that two checkouts have two servers."""
    given = os.environ.get(SOCKET_ENV)
    if given:
        return Path(given)
    base = os.environ.get("XDG_RUNTIME_DIR") or "/tmp"
    key = hashlib.sha1(str(DATA_ROOT.resolve()).encode()).hexdigest()[:16]
    return Path(base) / f"haptic-sim-{os.getuid()}" / f"{key}.sock"


def _off() -> bool:
    return os.environ.get(SOCKET_ENV, "").strip().lower() == OFF


def _import_env(env) -> dict:
    return {k: v for k, v in env.items() if k.startswith(IMPORT_ENV)}


# --- the client -------------------------------------------------------------------------


def forward(argv: list[str]) -> int | None:
    """Run ``haptic-sim`` with ``argv`` on the server; its exit code, or None when there is
    no server or it refuses the request (the caller then runs the command itself)."""
    if not available() or _off():
        return None
    path = socket_path()
    try:
        path.stat()
    except OSError:
        return None
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        sock.connect(str(path))
    except OSError:  # a socket left by a server that is gone
        sock.close()
        return None
    with sock:
        req = pickle.dumps({"argv": list(argv), "cwd": os.getcwd(), "env": dict(os.environ),
                            "executable": os.path.realpath(sys.executable)})
        sys.stdout.flush()
        sys.stderr.flush()
        try:
            socket.send_fds(sock, [_LEN.pack(len(req)) + req], [0, 1, 2])
        except OSError:  # a standard stream closed, the server gone meanwhile
            return None
        return _await_exit(sock)


def autostart() -> None:
    """After a ``haptic-sim run`` that ran in its own process, typed on a terminal (standard
    input and error are terminals): start a server in the background for the next runs, as
    build tools start their daemons, and say so on stderr. It stops after
    :data:`AUTO_IDLE_S` without a run; its log is beside its socket. Nothing where
    $HAPTIC_SIM_SERVER is ``off``, in a script, a pipe or a test (no terminal), or where the
    socket's folder is not private. A server already there, or starting, keeps its place:
    the new one stops at once (:func:`serve`'s lock)."""
    if not available() or _off():
        return
    try:
        if not (sys.stdin.isatty() and sys.stderr.isatty()):
            return
    except (AttributeError, ValueError):  # a stream closed or replaced
        return
    import subprocess

    from haptic_sim.config.base import InputError

    path = socket_path()
    try:
        _private_folder(path.parent)
        with open(path.with_suffix(".log"), "ab") as log:
            proc = subprocess.Popen([sys.executable, "-m", "haptic_sim.cli", "serve", "--idle", f"{AUTO_IDLE_S:g}"],
                                    stdin=subprocess.DEVNULL, stdout=log, stderr=log, start_new_session=True,
                                    env=dict(os.environ, **{SOCKET_ENV: str(path)}))
    except (InputError, OSError):
        return
    print(f"haptic-sim: started a server for the next runs in the background (pid {proc.pid}; it stops after "
          f"{AUTO_IDLE_S / 60:g} min without a run; log {path.with_suffix('.log')}; {SOCKET_ENV}={OFF}: never)",
          file=sys.stderr, flush=True)


def ready(path: Path | None = None, timeout_s: float = 1.0) -> bool:
    """Whether a server listens on ``path`` (:func:`socket_path`) with every library of a run loaded
    (its spare writer's too) and no request running: for ``haptic-sim bench e2e --served``,
    which times each served run from that state, as a user's next run after an edit finds it."""
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    sock.settimeout(timeout_s)
    try:
        sock.connect(str(socket_path() if path is None else path))
        req = pickle.dumps({"ready": True})
        sock.sendall(_LEN.pack(len(req)) + req)
        return sock.recv(1) == b"1"
    except OSError:
        return False
    finally:
        sock.close()


def _recv_exactly(sock: socket.socket, n: int) -> bytes | None:
    buf = b""
    while len(buf) < n:
        part = sock.recv(n - len(buf))
        if not part:
            return None
        buf += part
    return buf


def _await_exit(sock: socket.socket) -> int | None:
    """The worker's answer: None (refused), or its exit code; Ctrl-C meanwhile is sent to it
    as SIGINT."""
    pid = None
    while True:
        try:
            kind = _recv_exactly(sock, 1)
            if kind == _STALE:
                return None
            raw = None if kind is None else _recv_exactly(sock, _CODE.size)
            if raw is None:
                print("haptic-sim: error: the server's worker stopped without an exit code", file=sys.stderr)
                return 4
            value = _CODE.unpack(raw)[0]
            if kind == _PID:
                pid = value
                continue
            return int(value)
        except KeyboardInterrupt:
            if pid is not None:
                try:
                    os.kill(pid, signal.SIGINT)
                except OSError:
                    pass
            else:
                return 130


# --- the server -------------------------------------------------------------------------


def _stamps() -> dict[str, tuple[int, int]]:
    """(mtime_ns, size) of every haptic_sim source file (the package's, the controllers' and
    those this process loaded) and of every model file: what the server compares before it
    runs a request."""
    files = {os.path.join(d, f) for d, _, names in os.walk(DATA_ROOT, followlinks=True) for f in names
             if f.endswith(".py")}
    for name, mod in list(sys.modules.items()):
        f = getattr(mod, "__file__", None)
        if f and (name == "haptic_sim" or name.startswith("haptic_sim.")):
            files.add(f)
    files.update(str(p) for p in MODELS_DIR.rglob("*") if p.is_file())
    out = {}
    for f in files:
        try:
            st = os.stat(f)
            out[f] = (st.st_mtime_ns, st.st_size)
        except OSError:
            out[f] = (-1, -1)
    return out


def _preload() -> None:
    """Import what a run needs (tqdm too, for a run on a terminal) and load the loop's kernels
    (a 5 ms run of the default scenario) and the report's fonts (its figure drawn in memory);
    nothing is written.
    rerun and pyarrow start threads at import: they are the spare writer's (:class:`_Spare`)."""
    import io

    import tqdm  # noqa: F401 - the progress bar of a run on a terminal (no thread until a bar is shown)

    from haptic_sim import run  # noqa: F401 - the run's modules
    from haptic_sim.config.scenario import load_scenario
    from haptic_sim.cosim import simulate
    from haptic_sim.outputs.figures import build_figure
    from haptic_sim.paths import SCENARIOS_DIR

    res = simulate(load_scenario(SCENARIOS_DIR / "default.yaml", ["duration=0.005"]))
    build_figure(res.log).save_png(io.BytesIO())


def _threads() -> int:
    try:
        return len(os.listdir("/proc/self/task"))
    except OSError:
        import threading

        return threading.active_count()


def _private_folder(folder: Path) -> None:
    from haptic_sim.config.base import InputError

    folder.mkdir(mode=0o700, parents=True, exist_ok=True)
    st = os.lstat(folder)
    if not stat.S_ISDIR(st.st_mode) or st.st_uid != os.getuid() or st.st_mode & 0o077:
        raise InputError(f"{folder} is not a private folder of this user (mode 0700): remove it, or give "
                         f"another socket path in {SOCKET_ENV}")


def _lock(path: Path):
    """The server's lock file beside ``path``, locked (flock, released when the process ends);
    InputError if another server holds it."""
    import fcntl

    from haptic_sim.config.base import InputError

    f = open(path.with_suffix(".lock"), "w")
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        f.close()
        raise InputError(f"another server of this socket is starting or running ({path}): use it, or stop it first")
    return f


def _not_served(path: Path) -> None:
    """Remove a socket left at ``path`` by a server that is gone; refuse one that answers."""
    from haptic_sim.config.base import InputError

    probe = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        probe.connect(str(path))
    except OSError:
        try:
            path.unlink()
        except FileNotFoundError:
            pass
        return
    finally:
        probe.close()
    raise InputError(f"a server already listens on {path}: use it, or stop it first (Ctrl-C where it runs)")


_stopping = [False]
"""Set by Ctrl-C or SIGTERM: the server stops at its next turn (within a second), never in
the middle of a fork or of the spare's hand-over, as an exception raised there could."""


def _request_stop(signum, frame):
    _stopping[0] = True


class _Spare:
    """The server's spare Arrow writer (outputs.forked_writers.fork_spare: pyarrow and rerun
    imported ahead of the run that needs them), lent to one worker at a time; a worker that
    takes it writes a byte to :attr:`taken_w` first, so that the server, when that worker ends,
    knows whether to lend it again or to fork the next one."""

    def __init__(self, close: set[int]):
        from haptic_sim.outputs import forked_writers

        self.taken_r, self.taken_w = os.pipe()
        self.pid, self.fd = forked_writers.fork_spare({*close, self.taken_r, self.taken_w})
        self.ready = False
        self.lent_to: int | None = None  # the worker holding it

    def fds(self) -> set[int]:
        return {self.fd, self.taken_r, self.taken_w}

    def is_ready(self) -> bool:
        """Whether its libraries are imported (it said so on its socket); asked only while it
        is not lent (its socket is then the server's alone)."""
        if not self.ready and self.lent_to is None:
            from haptic_sim.outputs import forked_writers

            try:
                self.ready = forked_writers.spare_ready(self.fd)
            except OSError:
                pass
        return self.ready

    def was_taken(self) -> bool:
        os.set_blocking(self.taken_r, False)
        try:
            return bool(os.read(self.taken_r, 1))
        except BlockingIOError:
            return False

    def close(self, stop: bool) -> None:
        """Close the server's ends (the spare then reads the end of its socket and exits;
        ``stop``: SIGTERM it too, whatever it is doing)."""
        for fd in self.fds():
            os.close(fd)
        if stop:
            try:
                os.kill(self.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass


def serve(run_command: Callable[[list[str]], int], idle_s: float = 900.0) -> int:
    """Preload, listen on :func:`socket_path` and answer requests until ``idle_s`` seconds
    pass without one, or Ctrl-C or SIGTERM; each worker runs its request's arguments with
    ``run_command(argv) -> exit code`` (the CLI's ``run_here``). Returns 0."""
    from haptic_sim.config.base import InputError

    path = socket_path()
    _private_folder(path.parent)
    lock = _lock(path)  # held while this server lives: a second one (two runs starting one) stops here
    _not_served(path)
    _preload()
    if _threads() != 1:  # a fork copies only the forking thread: another one's locks would stay held
        raise InputError(f"the preloaded libraries started {_threads() - 1} thread(s), so workers cannot be forked "
                         "safely: unset OPENBLAS_NUM_THREADS / OMP_NUM_THREADS (a value above 1 starts a pool)")
    stamps, env = _stamps(), _import_env(os.environ)
    for signum in (signal.SIGINT, signal.SIGTERM):  # from now on a stop removes the socket
        signal.signal(signum, _request_stop)
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    listener.bind(str(path))
    os.chmod(path, 0o600)
    listener.listen(16)
    workers: dict[int, float] = {}  # pid -> start
    spares: set[int] = set()  # the spares forked, until collected
    spare = None
    last = time.monotonic()
    stop = False
    print(f"haptic-sim: serving on {path} (stops after {idle_s:g} s without a run)", file=sys.stderr, flush=True)
    try:
        while not stop and not _stopping[0]:
            ended, took = _reap(workers, spares), None
            if spare is not None and spare.lent_to is not None and spare.lent_to not in workers:
                if spare.was_taken():  # used by the worker that ended: it exits once written
                    took = spare.lent_to
                    spare.close(stop=False)
                    spare = None
                else:  # not taken (an invalid file, a teleoperation run): the next worker's
                    spare.lent_to = None
            _log_ended(ended, took)
            if spare is not None and spare.lent_to is None and spare.pid not in spares:  # it died idle
                spare.close(stop=False)
                spare = None
            if spare is None and not workers:  # forked while no run needs the cores
                spare = _Spare({listener.fileno()})
                spares.add(spare.pid)
            listener.settimeout(0.02 if workers else 1.0)  # a worker's end is seen at once
            try:
                conn, _ = listener.accept()
            except socket.timeout:
                if not workers and time.monotonic() - last > idle_s:
                    break
                continue
            with conn:
                got = _request(conn)
                if got is None:  # no request (a probe of _not_served)
                    continue
                req, fds = got
                try:
                    if req.get("ready"):  # haptic-sim bench e2e --served: is a run's every library loaded?
                        idle = not workers and spare is not None and spare.lent_to is None
                        conn.sendall(b"1" if idle and spare.is_ready() else b"0")
                        continue
                    last = time.monotonic()
                    if _stamps() != stamps:  # the code or a model changed: this state is stale
                        conn.sendall(_STALE)
                        print("haptic-sim: the sources changed since the server started: stopping", file=sys.stderr)
                        stop = True
                        continue
                    if (len(fds) != 3 or _import_env(req["env"]) != env
                            or req["executable"] != os.path.realpath(sys.executable)):
                        conn.sendall(_STALE)
                        print("haptic-sim serve: request refused (another interpreter or import environment): "
                              "the client runs it", file=sys.stderr, flush=True)
                        continue
                    lend = spare if spare is not None and spare.lent_to is None else None
                    pid = os.fork()
                    if pid == 0:
                        listener.close()
                        os.setsid()  # its own session: a Ctrl-C where the server runs lets the running requests finish
                        code = 4
                        try:
                            if spare is not None and lend is None:  # lent to another worker
                                for fd in spare.fds():
                                    os.close(fd)
                            code = _worker(conn, req, fds, lend, run_command)
                        except BaseException:  # noqa: BLE001 - a worker's own failure: on the client's stderr once it has it
                            traceback.print_exc()
                        finally:
                            sys.stderr.flush()
                            os._exit(code)
                    workers[pid] = time.monotonic()
                    if lend is not None:
                        lend.lent_to = pid
                finally:
                    for fd in fds:
                        os.close(fd)
    finally:
        listener.close()
        try:
            path.unlink()
        except FileNotFoundError:
            pass
        if spare is not None and spare.lent_to is None:  # an idle spare stops now
            spare.close(stop=True)
            spare = None
        ended, took = _reap(workers, set(), block=True), None  # the running requests finish
        if spare is not None:  # lent: its worker has ended, having written with it or not
            took = spare.lent_to if spare.was_taken() else None
            spare.close(stop=took is None)
        _log_ended(ended, took)
        _reap({}, spares, block=True)
        lock.close()
    return 0


def _request(conn: socket.socket) -> tuple[dict, list[int]] | None:
    """A client's request and its descriptors (those of a request for a run: its standard
    input, output and error), None if it sent none (in 10 s)."""
    conn.settimeout(10.0)
    try:
        head, fds, _, _ = socket.recv_fds(conn, _LEN.size, 3)
        if len(head) < _LEN.size:
            for fd in fds:
                os.close(fd)
            return None
        body = _recv_exactly(conn, _LEN.unpack(head[: _LEN.size])[0] - (len(head) - _LEN.size))
        return pickle.loads(head[_LEN.size:] + (body or b"")), fds
    except (OSError, pickle.UnpicklingError, EOFError):
        return None


def _reap(workers: dict[int, float], spares: set[int], block: bool = False) -> dict[int, tuple[int, float]]:
    """Collect the finished workers and spares (all of them: ``block``); return each worker
    collected: pid -> (exit code, seconds it ran)."""
    for pid in list(spares):
        try:
            if os.waitpid(pid, 0 if block else os.WNOHANG)[0]:
                spares.discard(pid)
        except ChildProcessError:
            spares.discard(pid)
    ended = {}
    for pid in list(workers):
        try:
            got, status = os.waitpid(pid, 0 if block else os.WNOHANG)
        except ChildProcessError:
            got, status = pid, 0
        if got:
            ended[pid] = (os.waitstatus_to_exitcode(status), time.monotonic() - workers.pop(pid))
    return ended


def _log_ended(ended: dict[int, tuple[int, float]], took_spare: int | None = None) -> None:
    for pid, (code, secs) in ended.items():
        print(f"haptic-sim serve: request {pid}: exit {code} after {secs:.2f} s"
              + (" (it took the spare writer)" if pid == took_spare else ""), file=sys.stderr, flush=True)


def _worker(conn: socket.socket, req: dict, fds: list[int], spare: _Spare | None,
            run_command: Callable[[list[str]], int]) -> int:
    """Take the request's descriptors and environment (and the spare writer lent, if any),
    run the command, send the exit code."""
    signal.signal(signal.SIGINT, signal.default_int_handler)  # the client's Ctrl-C, forwarded
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if spare is not None:
        from haptic_sim.outputs import forked_writers

        os.close(spare.taken_r)
        forked_writers.hold_spare(spare.pid, spare.fd, spare.taken_w)
    conn.sendall(_PID + _CODE.pack(os.getpid()))
    for target, fd in enumerate(fds):
        os.dup2(fd, target)
        os.close(fd)
    fds.clear()
    sys.stdin = open(0, closefd=False)
    sys.stdout = open(1, "w", buffering=1, encoding="utf-8", errors="backslashreplace", closefd=False)
    sys.stderr = open(2, "w", buffering=1, encoding="utf-8", errors="backslashreplace", closefd=False)
    os.chdir(req["cwd"])
    os.environ.clear()
    os.environ.update(req["env"])
    code = run_command(req["argv"])
    sys.stdout.flush()
    sys.stderr.flush()
    conn.sendall(_EXIT + _CODE.pack(code))
    return code
