"""``haptic-sim redundancy``: the rows of the comparison (study.row) for the chosen methods and
trajectories, on worker processes, into DIR:

- ``rows/<method>_<trajectory>.json``: one file per finished row, written atomically; a row
  file already there is kept, so an interrupted study run again computes only what is missing;
- ``summary.json``: the list of rows, methods then trajectories in the order asked;
- ``summary.parquet``: the same rows as a table (the four-motor indices as list columns).
"""
from __future__ import annotations

import json
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from haptic_sim.batch.sweep.backends import default_workers
from haptic_sim.outputs.files import atomic_output, write_json_atomic

from .trajectories import TRAJECTORIES

ROWS_DIR, SUMMARY_JSON, SUMMARY_PARQUET = "rows", "summary.json", "summary.parquet"
DEFAULT_METHODS = tuple(range(1, 10))
DEFAULT_TRAJECTORIES = ("sine_1hz", "sine_fast", "sine_fast_5hz", "hold", "helix")


def _one(task: tuple[int, str, float]) -> dict:
    from .study import row

    method, trajectory, dt = task
    return row(method, trajectory, dt)


def _row_file(out: Path, method: int, trajectory: str) -> Path:
    return out / ROWS_DIR / f"{method}_{trajectory}.json"


def check_selection(methods, trajectories) -> None:
    """ValueError naming the bad method or trajectory."""
    for m in methods:
        if m not in DEFAULT_METHODS:
            raise ValueError(f"method {m!r}: give methods among 1..9, e.g. --methods 1,7,9")
    for t in trajectories:
        if t not in TRAJECTORIES:
            raise ValueError(f"trajectory {t!r}: give names among {', '.join(TRAJECTORIES)}")


def run_study(out: Path, methods=DEFAULT_METHODS, trajectories=DEFAULT_TRAJECTORIES, workers: int | None = None,
              dt: float = 1e-3, log=None) -> list[dict]:
    """Compute the missing rows into ``out`` and write the summaries; returns the rows."""
    check_selection(methods, trajectories)
    out = Path(out)
    (out / ROWS_DIR).mkdir(parents=True, exist_ok=True)
    tasks = [(m, t, dt) for m in methods for t in trajectories]
    todo = [task for task in tasks if not _row_file(out, task[0], task[1]).exists()]
    n = workers or default_workers()
    if todo:
        with ProcessPoolExecutor(max_workers=min(n, len(todo))) as pool:
            for task, r in zip(todo, pool.map(_one, todo)):
                write_json_atomic(_row_file(out, task[0], task[1]), r)
                if log:
                    log(f"method {task[0]} on {task[1]}: {r['status']}")
    rows = [json.loads(_row_file(out, m, t).read_text()) for m, t, _ in tasks]
    write_json_atomic(out / SUMMARY_JSON, rows)
    import pandas as pd

    with atomic_output(out / SUMMARY_PARQUET) as tmp:
        pd.DataFrame(rows).to_parquet(tmp, index=False)
    return rows
