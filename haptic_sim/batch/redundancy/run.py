"""``haptic-sim redundancy``: the rows of the comparison (study.row) for the chosen methods and
trajectories, on the sweep machinery (batch/sweep): its process pool (``ProcessPoolBackend``:
all cores, a worker that dies gives a failed row, not a lost study) and its row store, into DIR:

- ``rows/<method>_<trajectory>.json``: one file per finished row (its ``run_id`` is the file's
  name), written atomically as it arrives; a row file already there is kept, so an interrupted
  study run again computes only what is missing; one study at a time per DIR (the sweep lock);
- ``summary.json``: the list of rows, methods then trajectories in the order asked;
- ``summary.parquet``: the same rows as a table (the four-motor indices as list columns).
"""
from __future__ import annotations

from pathlib import Path

from haptic_sim.batch.sweep.backends import ProcessPoolBackend, default_workers
from haptic_sim.batch.sweep.store import ROWS_DIR, locked, read_rows
from haptic_sim.outputs.files import atomic_output, prepare_out_dir, write_json_atomic

from .trajectories import TRAJECTORIES

SUMMARY_JSON, SUMMARY_PARQUET = "summary.json", "summary.parquet"
DEFAULT_METHODS = tuple(range(1, 10))
DEFAULT_TRAJECTORIES = ("sine_1hz", "sine_fast", "sine_fast_5hz", "hold", "helix")


def position_methods() -> tuple[int, ...]:
    """The position-level methods (4-6), the ones with a reading."""
    from haptic_sim.controllers.redundancy_methods import METHODS

    return tuple(m for m, (level, _) in METHODS.items() if level == "position")


def run_id(method: int, trajectory: str) -> str:
    return f"{method}_{trajectory}"


def study_task(task: dict) -> dict:
    """A worker's task: the row of ``task['values']`` (method, trajectory, dt_s, reading: the
    position level's, controllers/redundancy_methods.py) with its run_id."""
    from haptic_sim.controllers.redundancy_methods import PositionLevelParams

    from .study import row

    v = task["values"]
    params = PositionLevelParams(reading=v["reading"]) if v["reading"] != "B" else None
    return {"run_id": task["run_id"], **row(v["method"], v["trajectory"], v["dt_s"], params=params)}


def _as_study_row(row: dict) -> dict:
    """A row of the backend (a study row, or its row of a worker that died) as a study row."""
    if "method" in row:
        return row
    from .indices import empty_row

    v = row["values"]
    return {"run_id": row["run_id"], **empty_row(v["method"], v["trajectory"], v["dt_s"], "failed", row["reason"])}


def check_selection(methods, trajectories, reading: str = "B") -> None:
    """ValueError naming the bad method, trajectory or reading."""
    from haptic_sim.controllers.redundancy_methods import READINGS

    for m in methods:
        if m not in DEFAULT_METHODS:
            raise ValueError(f"method {m!r}: give methods among 1..9, e.g. --methods 1,7,9")
    if reading not in READINGS:
        raise ValueError(f"reading {reading!r}: give one of {', '.join(READINGS)}")
    if reading != "B" and set(methods) - set(position_methods()):
        raise ValueError(f"reading {reading!r} is the position level's: give methods among "
                         f"{', '.join(map(str, position_methods()))}")
    for t in trajectories:
        if t not in TRAJECTORIES:
            raise ValueError(f"trajectory {t!r}: give names among {', '.join(TRAJECTORIES)}")


def run_study(out: Path, methods=DEFAULT_METHODS, trajectories=DEFAULT_TRAJECTORIES, workers: int | None = None,
              dt: float = 1e-3, log=None, reading: str = "B") -> list[dict]:
    """Compute the missing rows into ``out`` and write the summaries; returns the rows.
    ``reading``: how the position-level methods (4-6, the only ones then allowed) combine q_0."""
    check_selection(methods, trajectories, reading)
    out = Path(out)
    prepare_out_dir(out)
    (out / ROWS_DIR).mkdir(exist_ok=True)
    with locked(out):
        done = read_rows(out)
        tasks = [{"run_id": run_id(m, t), "values": {"method": m, "trajectory": t, "dt_s": dt, "reading": reading}}
                 for m in methods for t in trajectories]
        todo = [task for task in tasks if task["run_id"] not in done]
        if todo:
            def on_row(row: dict) -> None:
                row = _as_study_row(row)
                write_json_atomic(out / ROWS_DIR / f"{row['run_id']}.json", row)
                done[row["run_id"]] = row
                if log:
                    log(f"method {row['method']} on {row['trajectory']}: {row['status']}")

            backend = ProcessPoolBackend(min(workers or default_workers(), len(todo)), task_fn=study_task)
            try:
                backend.run(todo, on_row)
            except KeyboardInterrupt:  # every finished row is kept
                backend.abort()
                raise
            finally:
                backend.close()
        rows = [done[task["run_id"]] for task in tasks]
        write_json_atomic(out / SUMMARY_JSON, rows)
        import pandas as pd

        with atomic_output(out / SUMMARY_PARQUET) as tmp:
            pd.DataFrame(rows).to_parquet(tmp, index=False)
    return rows
