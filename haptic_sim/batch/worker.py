"""What a sweep worker process runs: one task (a fully resolved scenario) in, one row out.

Kept light at import time on purpose: a "spawn" worker imports this module to unpickle
its initializer, and the thread-count variables below must be set before NumPy, SciPy
or MuJoCo load their BLAS/OpenMP runtimes, or every worker would start as many threads
as there are cores and the runs would fight for them (oversubscription).
"""
from __future__ import annotations

import os
import signal
import sys
import threading
import time
import traceback

#: one thread per worker process: the parallelism is across processes
THREAD_ENV = {v: "1" for v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                               "BLIS_NUM_THREADS", "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS")}

#: keys of metrics.json that are not metric columns (status and reason have their own)
_NOT_METRICS = ("status", "reason", "outputs", "mujoco_warnings")


def limit_threads() -> None:
    """Set the thread-count variables (only those the user has not set)."""
    for k, v in THREAD_ENV.items():
        os.environ.setdefault(k, v)


class _NoTTY:
    """stderr that says it is not a terminal, so run_scenario draws no progress bar of its
    own inside a worker (the sweep draws one for all runs)."""

    def __init__(self, stream):
        self._stream = stream

    def isatty(self):
        return False

    def __getattr__(self, name):
        return getattr(self._stream, name)


def _watch_parent(parent_pid: int, every_s: float = 0.5) -> None:
    """Exit when the sweep process is gone (e.g. kill -9): a pool worker would otherwise
    wait forever on its task queue.  Its run, if any, is lost and redone on resume."""
    def watch():
        while True:
            time.sleep(every_s)
            if os.getppid() != parent_pid:
                os._exit(1)

    threading.Thread(target=watch, name="haptic-sim-parent-watch", daemon=True).start()


def init_worker(parent_pid: int | None = None) -> None:
    """Initializer of a local pool worker: one thread, Ctrl-C left to the parent (which
    stops the workers itself), exit with the parent, heavy imports done once."""
    limit_threads()
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    except (ValueError, OSError):  # not the main thread (never the case in a pool worker)
        pass
    if sys.stderr is not None and sys.stderr.isatty():
        sys.stderr = _NoTTY(sys.stderr)
    if parent_pid is not None:
        _watch_parent(parent_pid)
    warm()


def warm(sleep_s: float = 0.0) -> int:
    """Import what a run needs (MuJoCo, the co-simulation) so the first run is not slower."""
    limit_threads()
    from haptic_sim import cosim  # noqa: F401
    from haptic_sim.outputs import metrics  # noqa: F401

    if sleep_s:
        time.sleep(sleep_s)
    return os.getpid()


def flatten(data, prefix: str = "") -> dict:
    """Nested dicts/lists to one level with dotted keys: {"a": {"z": 1}, "b": [2, 3]} ->
    {"a.z": 1, "b.0": 2, "b.1": 3} (list entries by index from 0, as in override paths)."""
    out = {}
    if isinstance(data, dict):
        items = data.items()
    elif isinstance(data, (list, tuple)):
        items = enumerate(data)
    else:
        return {prefix: data}
    for k, v in items:
        key = f"{prefix}.{k}" if prefix else str(k)
        if isinstance(v, (dict, list, tuple)):
            out.update(flatten(v, key))
        else:
            out[key] = v
    return out


def failure_reason(exc: BaseException) -> str:
    text = str(exc).strip()
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def metrics_of(scn) -> dict:
    """The metrics of one run of ``scn``, no files: a teleoperation run (two plants) by its own
    loop and metrics, any other by the co-simulation's."""
    if scn.teleop is not None:
        from haptic_sim.teleop.loop import simulate_teleop
        from haptic_sim.teleop.metrics import compute

        return compute(simulate_teleop(scn), scn)
    from haptic_sim.cosim import simulate
    from haptic_sim.outputs import metrics as metrics_mod

    return metrics_mod.compute(simulate(scn), scn)


def run_task(task: dict) -> dict:
    """Run one sweep task and return its row; never raises for a failing run.

    ``task``: {"run_id", "values", "scenario" (a resolved scenario dict), "artifacts" (None
    or the folder for DIR/runs/<id>/), "rrd" (bool)}.  The row: {"run_id", "values",
    "status" ("ok", "diverged", "unstable" or "failed"), "reason", "metrics" (flat), "run_wall_time_s"
    (the whole task), and "traceback" for a failed run}.
    """
    limit_threads()
    t0 = time.perf_counter()
    row = {"run_id": task["run_id"], "values": task["values"]}
    try:
        from pathlib import Path

        from haptic_sim.config.scenario import validate_scenario

        scn = validate_scenario(task["scenario"], f"run {task['run_id']}")
        if task.get("artifacts"):
            from haptic_sim.run import run_scenario

            m = run_scenario(scn, Path(task["artifacts"]), rrd=bool(task.get("rrd")))
        else:
            m = metrics_of(scn)
        row.update(status=m["status"], reason=m["reason"] or "",
                   metrics=flatten({k: v for k, v in m.items() if k not in _NOT_METRICS}))
    except Exception as exc:  # a failed run is a row, never the end of the sweep
        row.update(status="failed", reason=failure_reason(exc), metrics={}, traceback=traceback.format_exc())
    row["run_wall_time_s"] = time.perf_counter() - t0
    return row
