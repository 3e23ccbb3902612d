"""``haptic-sim bench e2e``: time to result (issue 14). Each command in a fresh interpreter,
phase by phase: a full run (every output), a run of an invalid file (to its exit 2) and
``haptic-sim schema``; optionally another checkout (before/after ratios) and the same
commands answered by a ``haptic-sim serve``.

Kept apart from haptic_sim.bench, whose replay kernel makes every module it imports part of
the kernels' cache stamp (engine.kernel_cache): this module imports the server's.
"""
from __future__ import annotations

import statistics
import time
from pathlib import Path

#: the commands timed by bench_e2e: a full run (four outputs), a run of an invalid file (to
#: its exit 2) and the schema
E2E_COMMANDS = ("run", "invalid file", "schema")
_INVALID = "name: invalid\nduration: -1.0\n"


def _child_times(argv: list[str], cwd: Path, pythonpath: str | None, extra_env: dict | None = None
                 ) -> tuple[float, float, int]:
    """(wall s, CPU s of the child, exit code) of one ``python -m haptic_sim.cli ...`` call
    (``extra_env`` added to its environment)."""
    import os
    import resource
    import subprocess
    import sys

    env = dict(os.environ, **(extra_env or {}))
    if pythonpath is not None:
        env["PYTHONPATH"] = pythonpath
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "haptic_sim.cli", *argv], cwd=cwd, env=env,
                       stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    return wall, cpu, p.returncode


def _start_server(socket: Path, pythonpath: str | None):
    """A ``haptic-sim serve`` of this checkout on ``socket``, listening when this returns."""
    import os
    import subprocess
    import sys

    from .server import SOCKET_ENV

    env = dict(os.environ, **{SOCKET_ENV: str(socket)})
    if pythonpath is not None:
        env["PYTHONPATH"] = pythonpath
    proc = subprocess.Popen([sys.executable, "-m", "haptic_sim.cli", "serve", "--idle", "3600"], env=env,
                            stderr=subprocess.DEVNULL)
    _await_ready(socket, proc, 300.0)
    return proc


def _await_ready(socket: Path, proc, timeout_s: float = 60.0) -> None:
    """Until the server on ``socket`` is idle with its spare writer loaded (haptic_sim.server.ready):
    each command of the benchmark starts on a quiet machine, as a user's next run after an
    edit does, not while the server loads the spare that the last run took."""
    from .server import ready

    deadline = time.monotonic() + timeout_s
    while not ready(socket):
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            raise RuntimeError("haptic-sim serve did not get ready")
        time.sleep(0.02)


def bench_e2e(scenario: str | Path, repeats: int = 5, against: str | Path | None = None,
              served: bool = False) -> dict:
    """End-to-end time of ``haptic-sim run SCENARIO --out DIR`` (every output), of a run of an
    invalid file and of ``haptic-sim schema``, each in a fresh interpreter (the imports are
    part of the cost), after one warm-up call (the numba cache warm): process wall and CPU
    time, median and best of ``repeats``; and the phases of the run as ``run --timings``
    records them (imports, validation, plant build, simulation, metrics, each output file).

    ``against``: another checkout of haptic-sim (e.g. a git worktree of main), timed in the
    same repeats, interleaved, for before/after ratios (its phases are not read: it may
    predate ``--timings``). ``served``: also the same commands answered by a ``haptic-sim
    serve`` of this checkout started for the benchmark (version "served"; its CPU is the
    client's alone, the worker being the server's child; its phases apart). Every command
    then starts once the server is idle and ready (:func:`_await_ready`). A server the user
    runs is never used: "this" runs in its own process."""
    import json
    import os
    import shutil
    import signal
    import tempfile

    from .paths import REPO_ROOT

    from .server import SOCKET_ENV

    here = os.environ.get("PYTHONPATH")
    tmp = tempfile.mkdtemp(prefix="bench-e2e-")
    alone = {SOCKET_ENV: str(Path(tmp) / "no-server.sock")}
    versions = {"this": (REPO_ROOT, here, alone)}
    if served:
        versions["served"] = (REPO_ROOT, here, {SOCKET_ENV: str(Path(tmp) / "server" / "s.sock")})
    if against is not None:
        versions["against"] = (Path(against).resolve(), str(Path(against).resolve()), alone)
    scenario = Path(scenario).resolve()
    samples = {v: {c: [] for c in E2E_COMMANDS} for v in versions}
    phases: dict[str, dict[str, list[tuple[float, float]]]] = {v: {} for v in versions if v != "against"}
    sock = Path(tmp) / "server" / "s.sock"
    server = _start_server(sock, here) if served else None
    try:
        bad = Path(tmp) / "invalid.yaml"
        bad.write_text(_INVALID)
        argv = {"run": ["run", str(scenario), "--out", str(Path(tmp) / "out")],
                "invalid file": ["run", str(bad), "--out", str(Path(tmp) / "bad")], "schema": ["schema"]}
        for v, (cwd, pp, env) in versions.items():  # warm-up: the numba cache of each checkout
            _child_times(argv["run"], cwd, pp, env)
        timings = Path(tmp) / "timings.json"
        for _ in range(repeats):
            for command in E2E_COMMANDS:
                for v, (cwd, pp, env) in versions.items():  # interleaved: all see the same machine
                    extra = ["--timings", str(timings)] if command == "run" and v in phases else []
                    if server is not None:
                        _await_ready(sock, server)
                    t_spawn = time.time()
                    wall, cpu, rc = _child_times(argv[command] + extra, cwd, pp, env)
                    samples[v][command].append((wall, cpu, rc))
                    if extra:
                        rec = json.loads(timings.read_text())
                        start = "interpreter start-up" if v == "this" else "client start-up, to the worker's start"
                        phases[v].setdefault(start, []).append((rec["started_epoch_s"] - t_spawn, float("nan")))
                        for name, (w, c) in rec["phases"].items():
                            phases[v].setdefault(name, []).append((w, c))
    finally:
        if server is not None:
            server.send_signal(signal.SIGTERM)  # it removes its socket and waits for its workers (SIGINT
            # may be ignored: a background job of a shell without job control ignores it)
            server.wait()
        shutil.rmtree(tmp, ignore_errors=True)

    def stats(xs):
        return {"median": statistics.median(xs), "best": min(xs)}

    out = {"scenario": str(scenario), "repeats": repeats, "commands": {}, "phases": {v: {} for v in phases}}
    for v in versions:
        out["commands"][v] = {c: {"wall_s": stats([s[0] for s in samples[v][c]]),
                                  "cpu_s": stats([s[1] for s in samples[v][c]]),
                                  "exit_codes": sorted({s[2] for s in samples[v][c]})} for c in E2E_COMMANDS}
    for v, by_name in phases.items():
        for name, xs in by_name.items():
            out["phases"][v][name] = {"wall_s": stats([x[0] for x in xs]), "cpu_s": stats([x[1] for x in xs])}
    if against is not None:
        out["against"] = str(versions["against"][0])
        out["ratio_this_over_against"] = {
            c: {f"{k}_{s}": out["commands"]["this"][c][k][s] / out["commands"]["against"][c][k][s]
                for k in ("wall_s", "cpu_s") for s in ("median", "best")} for c in E2E_COMMANDS}
    return out


def format_e2e(res: dict) -> str:
    def fmt(st):
        return f"{st['median']:7.3f} {st['best']:7.3f}"

    lines = [f"end to end, {res['repeats']} fresh interpreters per command (median, best; CPU = the "
             f"process's user + system time)",
             f"{'command':<16}{'':<10}{'wall s':>16}{'CPU s':>16}  exit"]
    for v, by_cmd in res["commands"].items():
        for c, r in by_cmd.items():
            lines.append(f"{c:<16}{v:<10}{fmt(r['wall_s']):>16}{fmt(r['cpu_s']):>16}  {r['exit_codes']}")
    if "ratio_this_over_against" in res:
        lines.append(f"this / against ({res['against']}):")
        for c, r in res["ratio_this_over_against"].items():
            lines.append(f"  {c:<14} wall {r['wall_s_median']:.2f} (best {r['wall_s_best']:.2f}), "
                         f"CPU {r['cpu_s_median']:.2f} (best {r['cpu_s_best']:.2f})")
    for v, by_name in res["phases"].items():
        lines.append(f"phases of '{res['scenario']}', {v} (run --timings; median, best)")
        lines.append(f"{'phase':<38}{'wall s':>16}{'CPU s':>16}")
        for name, r in by_name.items():
            cpu = "" if r["cpu_s"]["median"] != r["cpu_s"]["median"] else fmt(r["cpu_s"])
            lines.append(f"{name:<38}{fmt(r['wall_s']):>16}{cpu:>16}")
    return "\n".join(lines)
