"""Parameter sweeps: a base scenario plus axes, run on all cores or a Dask cluster, one
tidy table back (``DIR/results.parquet``), resumable.

A sweep file (YAML)::

    name: example
    base: ../default.yaml            # a scenario file (relative to this file, else to the
                                     # repository root) or an inline scenario mapping
    set: {duration: 0.5}             # fixed overrides, the same dotted paths as --set
    axes:
      grid:                          # full factorial, in this order
        controller.Kp: [1.0, 3.0]    #   a list of values (any YAML value) ...
        environment.K: {range: {start: 100, stop: 400, num: 4}}   # ... or a range
      zip:                           # each group: equal-length lists varied together
        - {rates.Tc: [0.001, 0.002], rates.dt: [0.0005, 0.001]}
      sample:                        # random or Latin-hypercube points
        method: lhs                  #   lhs (scipy.stats.qmc.LatinHypercube) or random
        n: 8
        seed: 1
        bounds: {controller.Ki: [50, 150], operator.R_T: {low: 5, high: 50, log: true}}

The runs are the Cartesian product of every grid axis, every zip group (one dimension
each) and the sample set (one dimension of ``n`` points).  ``set`` may also be a list of
"path=value" strings, as on the command line.  ``set`` and the axes apply to the base
with its defaults filled in (``controller.Kp`` is a path even when the base file has no
controller section); an axis value may be a whole mapping (``environment: [{type:
spring, K: 100}, {type: damper, B: 5}]``).  Every run's scenario is validated before
anything runs.  A run's id is the first 16 hex digits of the SHA-256 of
its fully resolved scenario (``Scenario.resolved_dict()``, canonical JSON), so the same
scenario has the same id in every sweep, and two points that resolve to the same
scenario are one run.

Layout of the output folder ``DIR``:

- ``rows/<run_id>.json``: one file per finished run, written atomically (temporary file
  + ``os.replace``) when its result comes back; never rewritten, except a failed or
  diverged run's under ``retry_failed``;
- ``results.parquet``: the table, rebuilt atomically from the row files at the start, every
  ``snapshot_every_s`` while running, and at the end (``sweep-summary`` rebuilds it too);
- ``sweep.json``: the plan (swept paths, run order, where it came from);
- ``runs/<run_id>/``: per-run artefacts when asked for (``artifacts=True``).

An interrupted sweep (Ctrl-C, kill -9 of this process, a crashed worker) keeps every row
file written; running it again runs only the run ids without one.

The package: ``spec`` (the file's schema, SweepError), ``plan`` (expansion, validation, run
ids), ``store`` (row files, the table, the lock), ``backends`` (process pool, Dask) and
``run`` (run_sweep). Its public names are importable from here.
"""
from haptic_sim.batch.sweep.backends import DASK_LOCAL_CONFIG, DaskBackend, ProcessPoolBackend, default_workers
from haptic_sim.batch.sweep.plan import PlannedRun, SweepPlan, expand_axes, load_sweep, plan_sweep, run_id_of
from haptic_sim.batch.sweep.run import SweepOutcome, run_sweep, run_sweeps
from haptic_sim.batch.sweep.spec import (ID_COLUMN, RESERVED_COLUMNS, STATUS_COLUMNS, TIMING_COLUMNS, Axes, Bounds,
                                         GridAxis, RangeSpec, SampleSpec, SweepError, SweepSpec, sweep_json_schema)
from haptic_sim.batch.sweep.store import (LOCK_FILE, PLAN_FILE, ROWS_DIR, RUNS_DIR, TABLE_FILE, load_results, read_plan,
                                          read_rows, rows_to_frame, write_table)

__all__ = [
    "DASK_LOCAL_CONFIG", "DaskBackend", "ProcessPoolBackend", "default_workers",
    "PlannedRun", "SweepPlan", "expand_axes", "load_sweep", "plan_sweep", "run_id_of",
    "SweepOutcome", "run_sweep", "run_sweeps",
    "ID_COLUMN", "RESERVED_COLUMNS", "STATUS_COLUMNS", "TIMING_COLUMNS", "Axes", "Bounds", "GridAxis", "RangeSpec",
    "SampleSpec", "SweepError", "SweepSpec", "sweep_json_schema",
    "LOCK_FILE", "PLAN_FILE", "ROWS_DIR", "RUNS_DIR", "TABLE_FILE", "load_results", "read_plan", "read_rows",
    "rows_to_frame", "write_table",
]
