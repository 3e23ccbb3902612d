"""A sweep backend that runs each task in this process, one after the other, so that the
default suite exercises a sweep's rows, table, resume and failure rows without starting a
worker process (the process pool and Dask run under ``-m slow``)."""
from __future__ import annotations

from haptic_sim.batch.worker import run_task


class InThisProcess:
    """The backend protocol of ``run_sweep(backend=...)``: start, describe, run, abort, close."""

    def __init__(self, workers=None, task_fn=run_task):
        self.task_fn = task_fn

    def start(self) -> None:
        pass

    def describe(self) -> str:
        return "this process"

    def run(self, tasks, on_row) -> None:
        for task in tasks:
            on_row(self.task_fn(task))

    def abort(self) -> None:
        pass

    def close(self) -> None:
        pass
