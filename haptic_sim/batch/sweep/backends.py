"""Where the runs execute: a process pool on this machine's cores, or a Dask cluster. Each
backend runs tasks and hands every row back as it arrives; a crashed worker is a failed row."""
from __future__ import annotations

import contextlib
import os
from collections import deque
from typing import Callable

from haptic_sim.batch.worker import THREAD_ENV, failure_reason, init_worker, run_task, warm
from haptic_sim.batch.sweep.spec import SweepError

def default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:
        return max(1, os.cpu_count() or 1)


def expected_steps(task: dict) -> float:
    """The physics steps a task's run takes, duration / rates.dt of its resolved scenario
    (0 for a task without one): the estimate of its cost that :func:`longest_first` orders by."""
    scn = task.get("scenario")
    try:
        return float(scn["duration"]) / float(scn["rates"]["dt"])
    except (TypeError, KeyError, ValueError, ZeroDivisionError):
        return 0.0


def longest_first(tasks: list[dict]) -> list[dict]:
    """The tasks in the order a backend hands them out: the longest first (the classic
    longest-processing-time rule), so that the workers finish together instead of one
    running the last long run alone; ties keep their order. Every run is independent of
    the others, so the order changes when a row arrives, never what it holds."""
    return sorted(tasks, key=expected_steps, reverse=True)


def _crash_row(task: dict, why: str) -> dict:
    return {"run_id": task["run_id"], "values": task["values"], "status": "failed", "reason": why,
            "metrics": {}, "run_wall_time_s": None}


@contextlib.contextmanager
def _thread_env():
    """The worker thread limits in os.environ while worker processes start (they inherit
    it), then the parent's environment as it was."""
    saved = {k: os.environ.get(k) for k in THREAD_ENV}
    for k, v in THREAD_ENV.items():
        os.environ.setdefault(k, v)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


class ProcessPoolBackend:
    """A local pool of ``workers`` processes (concurrent.futures, "spawn" start method).

    At most ``workers`` tasks are in flight, so when a worker process dies (a crash, an
    out-of-memory kill) the suspects are few: they are rerun one at a time in a fresh pool,
    and the one that kills its worker alone becomes a failed row; the others run again.
    """

    name = "pool"

    def __init__(self, workers: int | None = None, task_fn: Callable[[dict], dict] = run_task,
                 start_method: str = "spawn"):
        self.workers = workers or default_workers()
        self.task_fn = task_fn
        self.start_method = start_method
        self._pool = None

    def describe(self) -> str:
        return f"a local pool of {self.workers} worker process{'es' if self.workers > 1 else ''}"

    def start(self):
        if self._pool is None:
            import multiprocessing as mp
            from concurrent.futures import ProcessPoolExecutor

            with _thread_env():
                self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=mp.get_context(self.start_method),
                                                 initializer=init_worker, initargs=(os.getpid(),))
        return self

    def warm_up(self):
        """Start every worker process and wait until each has done its imports."""
        self.start()
        list(self._pool.map(warm, [0.2] * self.workers))

    def _restart(self):
        self._kill()
        self.start()

    def _kill(self):
        pool, self._pool = self._pool, None
        if pool is None:
            return
        procs = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for p in procs:
            with contextlib.suppress(Exception):
                p.terminate()
        for p in procs:
            with contextlib.suppress(Exception):
                p.join(2)

    def abort(self):
        self._kill()

    def close(self):
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None

    def run(self, tasks: list[dict], on_row: Callable[[dict], None]) -> None:
        from concurrent.futures import FIRST_COMPLETED, wait
        from concurrent.futures.process import BrokenProcessPool

        self.start()
        queue, suspects = deque(longest_first(tasks)), deque()
        inflight: dict = {}

        def submit(task) -> bool:
            try:
                inflight[self._pool.submit(self.task_fn, task)] = task
                return True
            except BrokenProcessPool:  # a worker died since the last look
                return False

        alone = False  # running one suspect alone
        while queue or suspects or inflight:
            pool_broken = False
            if not inflight and suspects:
                task = suspects.popleft()
                if not submit(task):
                    suspects.appendleft(task)
                    self._restart()
                    continue
                alone = True
            elif not suspects:
                alone = False
                while queue and len(inflight) < self.workers:
                    if not submit(queue[0]):
                        pool_broken = True
                        break
                    queue.popleft()
            done = wait(inflight, return_when=FIRST_COMPLETED)[0] if inflight else set()
            broken = []
            for fut in done:
                task = inflight.pop(fut)
                try:
                    on_row(fut.result())
                except BrokenProcessPool:
                    broken.append(task)
                except Exception as exc:  # e.g. a result that cannot be pickled
                    on_row(_crash_row(task, f"the worker could not return the result: {failure_reason(exc)}"))
            if not (broken or pool_broken):
                continue
            rest, _ = wait(inflight, timeout=30)  # a broken pool fails every pending future
            for fut in list(inflight):
                task = inflight.pop(fut)
                if fut in rest and not fut.cancelled() and fut.exception() is None:
                    on_row(fut.result())
                else:
                    broken.append(task)
            if alone or len(broken) == 1:  # the culprit is known
                for task in broken:
                    on_row(_crash_row(task, "worker process died while running it (a crash, a kill or out of "
                                            "memory); rerun it alone with --workers 1 to see"))
            else:
                suspects.extend(broken)
            self._restart()


#: Dask settings of the LocalCluster.  Every task goes to a worker at once (queued there:
#: no scheduler round trip, on the same busy cores, between two runs).  The workers' own
#: housekeeping is made rare: a statistical profiler sampling the runs' Python stacks every
#: 10 ms, an event-loop tick every 20 ms, system and memory monitors every 0.5 / 0.1 s
#: take a noticeable share of the CPU from short pure-Python runs.
DASK_LOCAL_CONFIG = {"distributed.scheduler.worker-saturation": float("inf"),
                     "distributed.worker.profile.enabled": False,
                     "distributed.admin.tick.interval": "1s",
                     "distributed.admin.system-monitor.interval": "2s",
                     "distributed.admin.system-monitor.gil.enabled": False,
                     "distributed.worker.memory.monitor-interval": "1s"}


class DaskBackend:
    """Dask distributed: the scheduler at ``address`` (``dask scheduler`` plus ``dask worker
    ADDRESS`` on each machine), or a LocalCluster of ``workers`` single-threaded worker
    processes when ``address`` is None."""

    name = "dask"

    def __init__(self, address: str | None = None, workers: int | None = None,
                 task_fn: Callable[[dict], dict] = run_task):
        self.address = address
        self.workers = workers or default_workers()
        self.task_fn = task_fn
        self.client = self.cluster = None

    def describe(self) -> str:
        if self.address:
            n = len(self.client.scheduler_info().get("workers", {})) if self.client else "?"
            return f"the Dask scheduler at {self.address} ({n} workers now)"
        return f"a Dask LocalCluster of {self.workers} single-threaded worker process{'es' if self.workers > 1 else ''}"

    def start(self):
        if self.client is not None:
            return self
        try:
            import logging

            from dask.distributed import Client, LocalCluster
        except ImportError as exc:
            raise SweepError(f"Dask distributed is not installed ({exc}): pip install 'dask[distributed]'") from None
        if self.address:
            try:
                self.client = Client(self.address, timeout=10)
            except (OSError, TimeoutError) as exc:
                raise SweepError(f"--scheduler {self.address!r}: cannot reach the Dask scheduler ({exc}); start it "
                                 "with 'dask scheduler' and give the address it prints (tcp://HOST:8786)") from None
        else:
            import dask

            with _thread_env(), dask.config.set(DASK_LOCAL_CONFIG):
                self.cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1, processes=True,
                                            dashboard_address="127.0.0.1:0", silence_logs=logging.CRITICAL)
            self.client = Client(self.cluster)
        self.client.run(warm)
        return self

    def warm_up(self):
        self.start()

    def abort(self):
        self.close()

    def close(self):
        client, cluster, self.client, self.cluster = self.client, self.cluster, None, None
        with contextlib.suppress(Exception):
            if client is not None:
                client.close()
        with contextlib.suppress(Exception):
            if cluster is not None:
                cluster.close()

    def run(self, tasks: list[dict], on_row: Callable[[dict], None]) -> None:
        from dask.distributed import as_completed

        self.start()
        futures = {}
        for task in longest_first(tasks):
            futures[self.client.submit(self.task_fn, task, pure=False, key=f"haptic-sim-run-{task['run_id']}-"
                                       f"{os.urandom(4).hex()}")] = task
        for fut in as_completed(list(futures)):
            task = futures.pop(fut)
            try:
                row = fut.result()
            except Exception as exc:
                name = type(exc).__name__
                why = ("worker process died while running it (Dask KilledWorker: a crash, a kill or out of memory)"
                       if name == "KilledWorker" else f"Dask could not run it: {failure_reason(exc)}")
                row = _crash_row(task, why)
            fut.release()
            on_row(row)
