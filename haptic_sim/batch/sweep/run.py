"""run_sweep: plan, skip the run ids already stored, execute the rest on a backend, store
each row as it arrives, rebuild the table."""
from __future__ import annotations

import contextlib
import shutil
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from haptic_sim.outputs.files import prepare_out_dir, write_json_atomic
from haptic_sim.batch.worker import run_task
from haptic_sim.batch.sweep.backends import DaskBackend, ProcessPoolBackend, default_workers
from haptic_sim.batch.sweep.plan import SweepPlan, load_sweep
from haptic_sim.batch.sweep.store import PLAN_FILE, ROWS_DIR, RUNS_DIR, TABLE_FILE, locked, read_rows, write_table

@dataclass
class SweepOutcome:
    total: int                      #: runs in the sweep
    already: int                    #: runs that had a row before this call (kept)
    ran: int                        #: runs executed by this call
    counts: dict = field(default_factory=dict)  #: status -> rows in the table
    interrupted: bool = False
    elapsed_s: float = 0.0
    table: Path | None = None
    backend: str = ""

    @property
    def complete(self) -> bool:
        return not self.interrupted and sum(self.counts.values()) >= self.total


def _progress(total: int, enabled: bool | None):
    enabled = sys.stderr.isatty() if enabled is None else enabled
    if not enabled or total == 0:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="run", desc="sweep", dynamic_ncols=True, smoothing=0.1)


def run_sweep(sweep, out_dir, *, workers: int | None = None, scheduler: str | None = None,
              local_cluster: bool = False, retry_failed: bool = False, artifacts: bool = False, rrd: bool = False,
              backend=None, task_fn: Callable[[dict], dict] | None = None, progress: bool | None = None,
              snapshot_every_s: float = 10.0, log: Callable[[str], None] | None = None) -> SweepOutcome:
    """Run the runs of ``sweep`` (a path or a SweepPlan) that have no row in ``out_dir``.

    ``retry_failed``: also rerun the failed and diverged rows (their row files are replaced
    when the new results arrive).  ``artifacts``: write run_scenario's files under
    DIR/runs/<id>/ (``rrd``: with run.rrd).  The executor is ``backend`` if given (started
    or not; it is left open), else a Dask client of ``scheduler``, else a Dask LocalCluster
    (``local_cluster``), else a local process pool; ``workers`` defaults to the cores.
    Ctrl-C stops the workers and keeps every finished row (``interrupted`` is True).
    """
    return run_sweeps([(sweep, out_dir, artifacts)], workers=workers, scheduler=scheduler,
                      local_cluster=local_cluster, retry_failed=retry_failed, rrd=rrd, backend=backend,
                      task_fn=task_fn, progress=progress, snapshot_every_s=snapshot_every_s, log=log)[0]


@dataclass
class _Open:
    """One sweep of a batch while it runs: its plan and folder, the rows stored so far, the
    runs it still needs and its outcome."""

    plan: SweepPlan
    out_dir: Path
    plan_doc: dict
    rows: dict
    todo: list
    artifacts: bool
    outcome: SweepOutcome
    last_snapshot: float = field(default_factory=time.monotonic)

    def files_of(self, run_id: str) -> Path:
        """The folder of a run's files, DIR/runs/<id>/."""
        return (self.out_dir / RUNS_DIR / run_id).resolve()

    def store(self, row: dict, snapshot_every_s: float) -> None:
        write_json_atomic(self.out_dir / ROWS_DIR / f"{row['run_id']}.json", row, indent=1)
        self.rows[row["run_id"]] = row
        self.outcome.ran += 1
        if time.monotonic() - self.last_snapshot >= snapshot_every_s:
            write_table(self.out_dir, self.rows, self.plan_doc)
            self.last_snapshot = time.monotonic()


def _open(sweep, out_dir, artifacts: bool, retry_failed: bool, log) -> _Open:
    """The sweep's folder made ready (its folder locked by the caller): the plan written,
    the rows read, what is left to run."""
    plan = sweep if isinstance(sweep, SweepPlan) else load_sweep(sweep)
    rows_dir = out_dir / ROWS_DIR
    rows_dir.mkdir(exist_ok=True)
    for stale in rows_dir.glob(".*.tmp"):  # left by a write that was killed
        with contextlib.suppress(OSError):
            stale.unlink()
    plan_doc = {"name": plan.name, "source": plan.source.strip("'"), "paths": plan.paths,
                "order": [r.run_id for r in plan.runs], "points": plan.points}
    write_json_atomic(out_dir / PLAN_FILE, plan_doc, indent=1)
    rows = read_rows(out_dir)
    extra = set(rows) - set(plan_doc["order"])
    if extra:
        log(f"note: {len(extra)} row(s) in {out_dir} are not runs of this sweep (an earlier definition?); "
            "they stay in the table")
    todo = [r for r in plan.runs if r.run_id not in rows or (retry_failed and rows[r.run_id].get("status") != "ok")]
    write_table(out_dir, rows, plan_doc)
    return _Open(plan, out_dir, plan_doc, rows, todo, artifacts,
                 SweepOutcome(total=len(plan.runs), already=len(plan.runs) - len(todo), ran=0))


def run_sweeps(sweeps, *, workers: int | None = None, scheduler: str | None = None, local_cluster: bool = False,
               retry_failed: bool = False, rrd: bool = False, backend=None,
               task_fn: Callable[[dict], dict] | None = None, progress: bool | None = None,
               snapshot_every_s: float = 10.0, log: Callable[[str], None] | None = None) -> list[SweepOutcome]:
    """:func:`run_sweep` for several sweeps at once, ``sweeps`` a list of (sweep, out_dir,
    artifacts): every run they still need goes to the executor in one batch, so the workers
    stay busy across the sweeps instead of waiting at the end of each for its last run. A run
    that two of them share (the same resolved scenario, so the same id) runs once and its row
    goes to both. Returns the outcomes in the order of ``sweeps``."""
    t_start = time.perf_counter()
    log = log or (lambda msg: print(msg, file=sys.stderr))
    dirs = [Path(d) for _, d, _ in sweeps]
    for d in dirs:
        prepare_out_dir(d)  # before anything runs: folders that can be created and written
    with contextlib.ExitStack() as stack:
        for d in dirs:
            stack.enter_context(locked(d))
        opened = [_open(s, d, bool(a), retry_failed, log) for (s, _, a), d in zip(sweeps, dirs)]
        wanted: dict[str, list[_Open]] = {}
        tasks: dict[str, dict] = {}
        for o in opened:
            for r in o.todo:
                wanted.setdefault(r.run_id, []).append(o)
                task = tasks.setdefault(r.run_id, {"run_id": r.run_id, "values": r.values, "scenario": r.scenario,
                                                   "rrd": rrd, "artifacts": None})
                if task["artifacts"] is None and (o.artifacts or rrd):
                    task["artifacts"] = str(o.files_of(r.run_id))
        tasks = list(tasks.values())
        try:
            if tasks:
                _execute(tasks, opened, wanted, workers, scheduler, local_cluster, backend, task_fn, progress,
                         snapshot_every_s, retry_failed, rrd, log)
        finally:
            for o in opened:
                o.outcome.table = write_table(o.out_dir, o.rows, o.plan_doc)
                o.outcome.counts = _counts(o.rows, o.plan_doc["order"])
                o.outcome.elapsed_s = time.perf_counter() - t_start
        return [o.outcome for o in opened]


def _execute(tasks, opened, wanted, workers, scheduler, local_cluster, backend, task_fn, progress,
             snapshot_every_s, retry_failed, rrd, log) -> None:
    """The batch's tasks on the executor (run_sweep's), each row stored in every sweep that
    wants it; Ctrl-C stops the workers and marks every outcome interrupted."""
    own_backend = backend is None
    if backend is None:
        fn = task_fn or run_task
        n = min(workers or default_workers(), len(tasks))  # no idle workers to start
        backend = DaskBackend(scheduler, n, fn) if scheduler or local_cluster else ProcessPoolBackend(n, fn)
    bar = None
    not_ok: dict = {}
    files = {t["run_id"]: t["artifacts"] for t in tasks}

    def on_row(row: dict) -> None:
        rid = row["run_id"]
        for o in wanted[rid]:
            o.store(row, snapshot_every_s)
            own = o.files_of(rid)
            if files[rid] is not None and (o.artifacts or rrd) and str(own) != files[rid] and Path(files[rid]).is_dir():
                shutil.copytree(files[rid], own, dirs_exist_ok=True)  # a run two sweeps share: its files in both
        if row.get("status") != "ok":
            not_ok[row.get("status", "failed")] = not_ok.get(row.get("status", "failed"), 0) + 1
        if bar is not None:
            if not_ok:
                bar.set_postfix(not_ok, refresh=False)
            bar.update(1)

    try:
        backend.start()
        desc = backend.describe()
        for o in opened:
            o.outcome.backend = desc
            log(f"sweep {o.plan.name}: {len(o.plan.runs)} runs, {o.outcome.already} done before"
                f"{', retrying the failed' if retry_failed else ''}, {len(o.todo)} to run on {desc}")
        bar = _progress(len(tasks), progress)
        backend.run(tasks, on_row)
    except KeyboardInterrupt:
        for o in opened:
            o.outcome.interrupted = True
        backend.abort()
    finally:
        if bar is not None:
            bar.close()
        if own_backend:
            backend.close()


def _counts(rows: dict, order: list[str]) -> dict:
    counts: dict = {}
    for rid in order:
        if rid in rows:
            s = rows[rid].get("status", "failed")
            counts[s] = counts.get(s, 0) + 1
    return counts
