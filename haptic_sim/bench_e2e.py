"""``haptic-sim bench e2e``: time to result. Each command in a fresh interpreter, phase by
phase: a full run (every output), a run of an invalid file (to its exit 2) and ``haptic-sim
schema``; optionally another checkout, interleaved (ratios between the two).

Kept apart from haptic_sim.bench, whose replay kernel makes every module it imports part of
the kernels' cache stamp (engine.kernel_cache).
"""
from __future__ import annotations

import statistics
import time
from pathlib import Path

#: the commands timed by bench_e2e: a full run (four outputs), a run of an invalid file (to
#: its exit 2) and the schema
E2E_COMMANDS = ("run", "invalid file", "schema")
_INVALID = "name: invalid\nduration: -1.0\n"


def _child_times(argv: list[str], cwd: Path, pythonpath: str | None) -> tuple[float, float, int]:
    """(wall s, CPU s of the child, exit code) of one ``python -m haptic_sim.cli ...`` call."""
    import os
    import resource
    import subprocess
    import sys

    env = dict(os.environ)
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


def bench_e2e(scenario: str | Path, repeats: int = 5, against: str | Path | None = None) -> dict:
    """End-to-end time of ``haptic-sim run SCENARIO --out DIR`` (every output), of a run of an
    invalid file and of ``haptic-sim schema``, each in a fresh interpreter (the imports are
    part of the cost), after one warm-up call (the numba cache warm): process wall and CPU
    time, median and best of ``repeats``; and the phases of the run as ``run --timings``
    records them (imports, validation, plant build, simulation, metrics, each output file).

    ``against``: another checkout of haptic-sim (e.g. a git worktree of main), timed in the
    same repeats, interleaved, for the ratios between the two (its phases are not read: its
    ``--timings`` may differ)."""
    import json
    import os
    import shutil
    import tempfile

    from .paths import REPO_ROOT

    tmp = tempfile.mkdtemp(prefix="bench-e2e-")
    versions = {"this": (REPO_ROOT, os.environ.get("PYTHONPATH"))}
    if against is not None:
        versions["against"] = (Path(against).resolve(), str(Path(against).resolve()))
    scenario = Path(scenario).resolve()
    samples = {v: {c: [] for c in E2E_COMMANDS} for v in versions}
    phases: dict[str, list[tuple[float, float]]] = {}
    try:
        bad = Path(tmp) / "invalid.yaml"
        bad.write_text(_INVALID)
        argv = {"run": ["run", str(scenario), "--out", str(Path(tmp) / "out")],
                "invalid file": ["run", str(bad), "--out", str(Path(tmp) / "bad")], "schema": ["schema"]}
        for cwd, pp in versions.values():  # warm-up: the numba cache of each checkout
            _child_times(argv["run"], cwd, pp)
        timings = Path(tmp) / "timings.json"
        for _ in range(repeats):
            for command in E2E_COMMANDS:
                for v, (cwd, pp) in versions.items():  # interleaved: both see the same machine
                    extra = ["--timings", str(timings)] if command == "run" and v == "this" else []
                    t_spawn = time.time()
                    wall, cpu, rc = _child_times(argv[command] + extra, cwd, pp)
                    samples[v][command].append((wall, cpu, rc))
                    if extra:
                        rec = json.loads(timings.read_text())
                        phases.setdefault("interpreter start-up", []).append(
                            (rec["started_epoch_s"] - t_spawn, float("nan")))
                        for name, (w, c) in rec["phases"].items():
                            phases.setdefault(name, []).append((w, c))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

    def stats(xs):
        return {"median": statistics.median(xs), "best": min(xs)}

    out = {"scenario": str(scenario), "repeats": repeats, "commands": {}, "phases": {}}
    for v in versions:
        out["commands"][v] = {c: {"wall_s": stats([s[0] for s in samples[v][c]]),
                                  "cpu_s": stats([s[1] for s in samples[v][c]]),
                                  "exit_codes": sorted({s[2] for s in samples[v][c]})} for c in E2E_COMMANDS}
    for name, xs in phases.items():
        out["phases"][name] = {"wall_s": stats([x[0] for x in xs]), "cpu_s": stats([x[1] for x in xs])}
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
    lines.append(f"phases of '{res['scenario']}', this checkout (run --timings; median, best)")
    lines.append(f"{'phase':<38}{'wall s':>16}{'CPU s':>16}")
    for name, r in res["phases"].items():
        cpu = "" if r["cpu_s"]["median"] != r["cpu_s"]["median"] else fmt(r["cpu_s"])
        lines.append(f"{name:<38}{fmt(r['wall_s']):>16}{cpu:>16}")
    return "\n".join(lines)
