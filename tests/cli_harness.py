"""Run the ``haptic-sim`` entry point in this process, as a user would from a shell, and
judge the answer against the bad-input contract of docs/robustness.md.

``call(argv, cwd)`` returns an ``Answer``: the exit code, what was printed, the exception
that escaped ``main`` (a traceback for the user) and whether the per-case time limit
(SIGALRM) cut the call short (a hang).  ``violations(answer)`` lists what breaks the
contract: a traceback, a hang, an exit code outside {0, 1, 2, 3}, an error message that is
not one short line per fault, an exit 0 whose metrics.json holds a non-finite number.
"""
from __future__ import annotations

import contextlib
import io
import json
import os
import signal
import time
from dataclasses import dataclass, field
from pathlib import Path

from haptic_sim import cli

#: exit codes of the contract: ok, a check failed, bad input, diverged/unstable
CONTRACT_CODES = {0, 1, 2, 3}
#: metrics.json fields that are null by design where they do not apply (a device without a
#: force sensor, ICT and theta_m on the 1-DOF rig, no step time when no sample ran)
NOT_APPLICABLE = ("force_error_max_N", "force_error_rms_N", "force_measured_max_N", "force_desired_max_N",
                  "force_error_true_max_N", "force_error_true_rms_N", "force_measured_rms_N",
                  "ict_min", "ict_mean", "theta_m_range_deg", "controller_step_us", "realtime_factor")


class CaseTimeout(BaseException):
    """The per-case time limit (a BaseException: no ``except Exception`` in the code swallows it)."""


@dataclass
class Answer:
    argv: list
    rc: int | None
    out: str
    err: str
    exc: BaseException | None
    hung: bool
    elapsed_s: float
    out_dirs: list = field(default_factory=list)
    new_files: list = field(default_factory=list)  #: files the call created under cwd
    cwd: Path = Path(".")


def _alarm(signum, frame):
    raise CaseTimeout


_compiled = False


def _compile_kernels() -> None:
    """Once per process, outside any case's time limit: a short run of the default scenario,
    so that numba compiles the loop's kernels (or loads them from its cache) here. On a
    machine's first run the compilation takes about a minute (65 s on a slowed 2-core
    machine): the limit is there to find a case that hangs, not to time numba."""
    global _compiled
    if not _compiled:
        from haptic_sim.config.scenario import load_scenario
        from haptic_sim.cosim import simulate
        from haptic_sim.paths import SCENARIOS_DIR

        simulate(load_scenario(SCENARIOS_DIR / "default.yaml", ["duration=0.01"]))
        _compiled = True


def call(argv, cwd, time_limit_s: float = 30.0, out_dirs=()) -> Answer:
    """``haptic-sim ARGV`` run in-process in folder ``cwd``, cut off after ``time_limit_s``
    (numba's kernels compiled before, :func:`_compile_kernels`)."""
    _compile_kernels()
    out, err = io.StringIO(), io.StringIO()
    rc, exc, hung = None, None, False
    old_cwd = os.getcwd()
    old_handler = signal.signal(signal.SIGALRM, _alarm)
    before = _files(cwd)
    t0 = time.perf_counter()
    try:
        os.chdir(cwd)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            signal.setitimer(signal.ITIMER_REAL, time_limit_s)
            try:
                rc = cli.main([str(a) for a in argv])
            except SystemExit as e:
                rc = e.code if isinstance(e.code, int) else (0 if e.code is None else 2)
            finally:
                signal.setitimer(signal.ITIMER_REAL, 0)
    except CaseTimeout:
        hung = True
    except Exception as e:  # what a user would see as a traceback
        exc = e
    finally:
        signal.signal(signal.SIGALRM, old_handler)
        os.chdir(old_cwd)
    return Answer(list(argv), rc, out.getvalue(), err.getvalue(), exc, hung, time.perf_counter() - t0,
                  [Path(cwd) / d for d in out_dirs], sorted(_files(cwd) - before), Path(cwd))


def _files(folder) -> set:
    return {str(p.relative_to(folder)) for p in Path(folder).rglob("*")}


def _non_finite_paths(data, prefix=""):
    if isinstance(data, dict):
        for k, v in data.items():
            yield from _non_finite_paths(v, f"{prefix}.{k}" if prefix else k)
    elif isinstance(data, list):
        for i, v in enumerate(data):
            yield from _non_finite_paths(v, f"{prefix}.{i}")
    elif data is None and not prefix.split(".")[0] in NOT_APPLICABLE and prefix != "reason":
        yield prefix


def violations(a: Answer) -> list[str]:
    """What in the answer breaks the contract (empty: it keeps it)."""
    bad = []
    if a.hung:
        return [f"hung (> time limit) on {a.argv}"]
    if a.exc is not None:
        return [f"traceback {type(a.exc).__name__}: {str(a.exc)[:200]} on {a.argv}"]
    if "Traceback (most recent call last)" in a.err:
        bad.append("a traceback was printed")
    if a.rc not in CONTRACT_CODES:
        bad.append(f"exit {a.rc} outside the contract {sorted(CONTRACT_CODES)}")
    if any(Path(f).name == "MUJOCO_LOG.TXT" and not any((a.cwd / f).is_relative_to(d) for d in a.out_dirs)
           for f in a.new_files):
        bad.append("MUJOCO_LOG.TXT written outside the output folder")
    if a.rc == 2:
        if a.new_files:
            bad.append(f"exit 2 but files were written: {a.new_files[:5]}")
        if "error:" not in a.err:
            bad.append("exit 2 without an 'error:' message")
        if len(a.err) > 4000 or any(len(line) > 400 for line in a.err.splitlines()):
            bad.append(f"exit 2 with an overlong message ({len(a.err)} characters)")
    if a.rc == 0:
        for d in a.out_dirs:
            f = Path(d) / "metrics.json"
            if f.is_file():
                m = json.loads(f.read_text())
                nulls = list(_non_finite_paths(m))
                if m.get("status") != "ok" or nulls:
                    bad.append(f"exit 0 with status {m.get('status')!r} and non-finite metrics {nulls[:5]}")
    return [f"{b} on {a.argv}: {a.err[-300:]!r}" for b in bad]
