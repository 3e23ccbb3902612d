"""``haptic-sim serve`` (haptic_sim.server): a run forwarded to the warm server gives the
outputs, the output and the exit code the same run gives in its own process; a request the
server does not match is run by the client itself."""
import json
import os
import signal
import socket
import subprocess
import sys
import time

import numpy as np
import pyarrow.parquet as pq
import pytest

from haptic_sim import server

pytestmark = pytest.mark.skipif(not server.available(), reason="needs fork and UNIX sockets")

#: metrics that are wall-clock measurements, not results of the run
WALL_CLOCK = ("wall_time_s", "realtime_factor", "controller_step_us")


def _cli(args, env, cwd):
    return subprocess.run([sys.executable, "-m", "haptic_sim.cli", *args], env=env, cwd=cwd,
                          capture_output=True, text=True, timeout=300)


@pytest.fixture
def served(tmp_path):
    """A server on a socket of tmp_path: (its environment for clients, its process)."""
    env = dict(os.environ, **{server.SOCKET_ENV: str(tmp_path / "sock" / "s.sock")})
    proc = subprocess.Popen([sys.executable, "-m", "haptic_sim.cli", "serve", "--idle", "120"], env=env,
                            cwd=tmp_path, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not (tmp_path / "sock" / "s.sock").exists():
        assert proc.poll() is None, proc.stderr.read()
        assert time.monotonic() < deadline, "the server did not start listening in 120 s"
        time.sleep(0.1)
    yield env, proc
    _stop(proc)
    assert not (tmp_path / "sock" / "s.sock").exists(), "the server removes its socket"


def _stop(proc):
    """SIGTERM, as Ctrl-C (which a background job of a shell without job control ignores)."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=60)


def _default_sigint():
    signal.signal(signal.SIGINT, signal.SIG_DFL)  # whatever the test runner's shell ignores


def _drop_wall_clock(m: dict) -> dict:
    return {k: v for k, v in m.items() if k not in WALL_CLOCK}


def test_a_served_run_writes_what_its_own_process_writes(served, tmp_path):
    env, proc = served
    alone = dict(env, **{server.SOCKET_ENV: str(tmp_path / "none.sock")})
    args = ["run", "scenarios/default.yaml", "--set", "duration=0.3"]
    a = _cli([*args, "--out", str(tmp_path / "served")], env, tmp_path)
    b = _cli([*args, "--out", str(tmp_path / "alone")], alone, tmp_path)
    assert a.returncode == b.returncode == 0, a.stderr + b.stderr
    assert a.stdout.split(";")[0] == b.stdout.split(";")[0] == "default: ok"
    ma, mb = (json.loads((tmp_path / d / "metrics.json").read_text()) for d in ("served", "alone"))
    assert _drop_wall_clock(ma) == _drop_wall_clock(mb)
    ta, tb = (pq.read_table(tmp_path / d / "timeseries.parquet") for d in ("served", "alone"))
    assert ta.column_names == tb.column_names
    for c in ta.column_names:
        if c not in WALL_CLOCK:
            np.testing.assert_array_equal(ta.column(c).to_numpy(), tb.column(c).to_numpy(), err_msg=c)
    assert sorted(p.name for p in (tmp_path / "served").iterdir()) == sorted(p.name for p in (tmp_path / "alone").iterdir())
    # the request was the server's, its files written by the spare writer: the server's log says so
    _stop(proc)
    log = proc.stderr.read()
    assert "exit 0" in log and "(it took the spare writer)" in log, log


def test_bad_input_through_the_server_is_exit_2_with_the_message(served, tmp_path):
    env, _ = served
    (tmp_path / "bad.yaml").write_text("name: bad\nduration: -1.0\n")
    r = _cli(["run", "bad.yaml", "--out", str(tmp_path / "o")], env, tmp_path)
    assert r.returncode == 2
    assert r.stderr.startswith("haptic-sim: error: invalid scenario") and "duration" in r.stderr
    assert "Traceback" not in r.stderr and not (tmp_path / "o").exists()


def test_a_request_with_another_import_environment_runs_in_the_client(served, tmp_path):
    """PYTHONHASHSEED is read when the interpreter starts: a client with another value than
    the server's is refused by the worker and runs the command itself (same result)."""
    env, proc = served
    seed = "17" if env.get("PYTHONHASHSEED") != "17" else "18"
    r = _cli(["run", "scenarios/default.yaml", "--set", "duration=0.05", "--out", str(tmp_path / "o")],
             dict(env, PYTHONHASHSEED=seed), tmp_path)
    assert r.returncode == 0 and (tmp_path / "o" / "metrics.json").exists(), r.stderr
    _stop(proc)
    assert "refused" in proc.stderr.read()


def _until_ready(path, timeout_s=60.0):
    deadline = time.monotonic() + timeout_s
    while not server.ready(path):
        assert time.monotonic() < deadline, f"the server was not ready in {timeout_s} s"
        time.sleep(0.05)


def test_the_spare_writer_waits_for_a_run_that_needs_it(served, tmp_path):
    """The spare is lent to each request's worker, taken only by a run that writes files: an
    invalid file leaves it to the next request, whose run takes it; the server is ready
    again (a new spare loaded) once that run has ended."""
    from pathlib import Path

    env, proc = served
    path = Path(env[server.SOCKET_ENV])
    _until_ready(path)
    (tmp_path / "bad.yaml").write_text("name: bad\nduration: -1\n")
    assert _cli(["run", "bad.yaml"], env, tmp_path).returncode == 2
    r = _cli(["run", "scenarios/default.yaml", "--set", "duration=0.05", "--out", str(tmp_path / "o")], env, tmp_path)
    assert r.returncode == 0, r.stderr
    _until_ready(path)
    _stop(proc)
    lines = [ln for ln in proc.stderr.read().splitlines() if "request" in ln]
    assert len(lines) == 2 and "exit 2" in lines[0] and "spare" not in lines[0], lines
    assert "exit 0" in lines[1] and "(it took the spare writer)" in lines[1], lines


def test_a_spare_that_dies_idle_is_replaced(served, tmp_path):
    """A spare writer killed while it waits is collected and replaced: the server gets ready
    again, and the next run takes the new one."""
    from pathlib import Path

    env, proc = served
    path = Path(env[server.SOCKET_ENV])
    children = Path(f"/proc/{proc.pid}/task/{proc.pid}/children")
    if not children.exists():
        pytest.skip("needs /proc/PID/task/TID/children (Linux) to find the spare")
    _until_ready(path)
    (spare,) = children.read_text().split()
    os.kill(int(spare), signal.SIGKILL)
    deadline = time.monotonic() + 60
    while children.read_text().split() in ([], [spare]):
        assert time.monotonic() < deadline, "no new spare in 60 s"
        time.sleep(0.05)
    _until_ready(path)
    r = _cli(["run", "scenarios/default.yaml", "--set", "duration=0.05", "--out", str(tmp_path / "o")], env, tmp_path)
    assert r.returncode == 0, r.stderr
    _stop(proc)
    assert "(it took the spare writer)" in proc.stderr.read()


def test_the_stamps_see_an_edited_model(tmp_path, monkeypatch):
    """What makes a server stale: a model file changed (its size or modification time)."""
    (tmp_path / "m.xml").write_text("<mujoco/>")
    monkeypatch.setattr(server, "MODELS_DIR", tmp_path)
    before = server._stamps()
    assert str(tmp_path / "m.xml") in before
    (tmp_path / "m.xml").write_text("<mujoco model='edited'/>")
    assert server._stamps() != before


def test_no_server_is_no_forwarding(tmp_path, monkeypatch):
    monkeypatch.setenv(server.SOCKET_ENV, str(tmp_path / "none.sock"))
    assert server.forward(["run", "x.yaml"]) is None
    (tmp_path / "none.sock").write_text("")  # a file left where no server listens
    assert server.forward(["run", "x.yaml"]) is None


def test_ctrl_c_of_the_client_interrupts_the_served_run(served, tmp_path):
    """SIGINT to the client reaches the worker: the run stops as an interrupted run in its
    own process does (exit 130, "interrupted"), and the server goes on serving."""
    env, _ = served
    client = subprocess.Popen([sys.executable, "-m", "haptic_sim.cli", "run", "scenarios/default.yaml", "--set",
                               "duration=60", "--out", str(tmp_path / "long")], env=env, cwd=tmp_path,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              preexec_fn=_default_sigint)
    time.sleep(3.0)  # the worker is simulating by now (a 60 s run takes about 6 s)
    client.send_signal(signal.SIGINT)
    out, err = client.communicate(timeout=120)
    assert client.returncode == 130, err
    assert "interrupted" in err
    r = _cli(["run", "scenarios/default.yaml", "--set", "duration=0.05", "--out", str(tmp_path / "next")], env,
             tmp_path)
    assert r.returncode == 0, r.stderr


def test_a_second_server_is_refused_and_a_dead_ones_socket_replaced(tmp_path):
    from haptic_sim.config.base import InputError

    path = tmp_path / "s.sock"
    live = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    live.bind(str(path))
    live.listen(1)
    with pytest.raises(InputError, match="a server already listens on"):
        server._not_served(path)
    live.close()  # gone: its socket file stays behind
    assert path.exists()
    server._not_served(path)
    assert not path.exists()


def test_the_socket_folder_must_be_private(tmp_path):
    from haptic_sim.config.base import InputError

    folder = tmp_path / "shared"
    folder.mkdir(mode=0o755)
    folder.chmod(0o755)
    with pytest.raises(InputError, match="not a private folder"):
        server._private_folder(folder)
    server._private_folder(tmp_path / "mine")
    assert (tmp_path / "mine").stat().st_mode & 0o777 == 0o700


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_a_run_typed_on_a_terminal_starts_a_server_for_the_next_run(tmp_path):
    """``haptic-sim run`` on a terminal (a pseudo-terminal here) runs in its own process when
    no server is there, then starts one in the background and says so; the next run is the
    server's; a second server of the same socket stops at once; off: none is started."""
    import pty
    import re

    sock = tmp_path / "sock" / "s.sock"
    env = dict(os.environ, **{server.SOCKET_ENV: str(sock)})
    args = [sys.executable, "-m", "haptic_sim.cli", "run", "scenarios/default.yaml", "--set", "duration=0.05"]

    def on_terminal(extra, env):
        master, slave = pty.openpty()
        try:
            p = subprocess.run([*args, *extra], stdin=slave, stdout=subprocess.PIPE, stderr=slave, env=env,
                               cwd=tmp_path, timeout=300)
        finally:
            os.close(slave)
        out = b""
        while True:
            try:
                part = os.read(master, 4096)
            except OSError:  # EIO: the terminal's other side is closed
                break
            if not part:
                break
            out += part
        os.close(master)
        return p.returncode, out.decode(errors="replace")

    code, err = on_terminal(["--out", str(tmp_path / "off")], dict(env, **{server.SOCKET_ENV: server.OFF}))
    assert code == 0 and "started a server" not in err, err
    code, err = on_terminal(["--out", str(tmp_path / "first")], env)
    assert code == 0, err
    found = re.search(r"started a server for the next runs in the background \(pid (\d+);", err)
    assert found, err
    pid = int(found.group(1))
    try:
        deadline = time.monotonic() + 120
        while not server.ready(sock):
            assert _pid_alive(pid) and time.monotonic() < deadline, "the started server did not get ready"
            time.sleep(0.1)
        second = _cli(["serve"], env, tmp_path)  # the lock: a second server of the socket stops at once
        assert second.returncode == 2 and "another server of this socket" in second.stderr, second.stderr
        code, err = on_terminal(["--out", str(tmp_path / "second")], env)
        assert code == 0 and "started a server" not in err, err
        deadline = time.monotonic() + 30  # the server logs a request once it has collected its worker
        while "exit 0" not in sock.with_suffix(".log").read_text() and time.monotonic() < deadline:
            time.sleep(0.05)
        log = sock.with_suffix(".log").read_text()
        assert "exit 0 after" in log and "(it took the spare writer)" in log, log
    finally:
        if _pid_alive(pid):  # not our child (its client's, which ended): its socket tells its end
            os.kill(pid, signal.SIGTERM)
        deadline = time.monotonic() + 60
        while sock.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
    assert not sock.exists(), "the server removes its socket when it stops"
