"""Sweep throughput: runs per minute of the six thesis scenarios on a
local pool of 2 workers, and the per-run overhead a sweep worker pays beyond the
simulation loop. Prints the figures; asserts nothing.

    PYTHONPATH=$PWD python benchmarks/sweep_throughput.py [--workers 2] [--repeats 3] [--set PATH=VALUE ...] [--json]

Each repeat runs the six scenarios of scenarios/thesis/ (their own durations) twice on a
started, warmed pool: without artifacts (a row per run, as a sweep) and with --artifacts
(metrics.json, timeseries.parquet, report.png per run), interleaved. Per run, from its row:
the worker's time for the whole task (``run_wall_time_s``: validation, plant and controller
build, the controller's warm-up, the loop, the derived columns, metrics, artifacts) and the
loop's own (``wall_time_s``); overhead = task - loop, given as a share of the loop. A 2 s run
of scenarios/default.yaml is timed the same way (target: overhead <= 10 % of the
simulation for a 2 s scenario). Runs per minute = runs / wall time of the batch on the pool.
On a shared machine compare figures as ratios within one sitting (medians and best runs).
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

from haptic_sim.batch.sweep import ProcessPoolBackend
from haptic_sim.config.scenario import load_scenario
from haptic_sim.paths import SCENARIOS_DIR


def tasks_of(paths, artifacts: Path | None, overrides=()) -> list[dict]:
    tasks = []
    for k, p in enumerate(paths):
        scn = load_scenario(p, overrides)
        tasks.append({"run_id": f"{k:02d}-{Path(p).stem}", "values": {}, "scenario": scn.resolved_dict(),
                      "artifacts": None if artifacts is None else str(artifacts / f"{k:02d}-{Path(p).stem}"),
                      "rrd": False})
    return tasks


def batch(backend, tasks) -> dict:
    rows = []
    t0 = time.perf_counter()
    backend.run(tasks, rows.append)
    wall = time.perf_counter() - t0
    bad = [r for r in rows if r["status"] == "failed"]
    assert not bad, bad[0].get("traceback")
    per_run = [{"run": r["run_id"], "task_s": r["run_wall_time_s"], "loop_s": r["metrics"]["wall_time_s"],
                "sim_s": r["metrics"]["sim_time_s"]} for r in rows]
    for r in per_run:
        r["overhead_s"] = r["task_s"] - r["loop_s"]
        r["overhead_over_loop"] = r["overhead_s"] / r["loop_s"]
    return {"wall_s": wall, "runs_per_min": 60.0 * len(rows) / wall, "runs": per_run}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--set", action="append", default=[], metavar="PATH=VALUE",
                    help="override applied to every run, e.g. device.backend=analytic")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)

    thesis = sorted((SCENARIOS_DIR / "thesis").glob("*.yaml"))
    samples = {"thesis": [], "thesis --artifacts": [], "default 2 s": []}
    backend = ProcessPoolBackend(args.workers)
    backend.start()
    backend.warm_up()
    try:
        with tempfile.TemporaryDirectory(prefix="sweep-throughput-") as tmp:
            for i in range(args.repeats):
                samples["thesis"].append(batch(backend, tasks_of(thesis, None, args.set)))
                samples["thesis --artifacts"].append(batch(backend, tasks_of(thesis, Path(tmp) / f"a{i}", args.set)))
                samples["default 2 s"].append(batch(backend, tasks_of([SCENARIOS_DIR / "default.yaml"] * args.workers,
                                                                      None, ["duration=2.0", *args.set])))
    finally:
        backend.close()

    def med_best(xs):
        return {"median": statistics.median(xs), "best": min(xs)}

    res = {"workers": args.workers, "repeats": args.repeats, "overrides": args.set,
           "scenarios": [p.name for p in thesis], "figures": {}}
    for label, reps in samples.items():
        runs = [r for rep in reps for r in rep["runs"]]
        res["figures"][label] = {
            "runs_per_min": {"median": statistics.median(r["runs_per_min"] for r in reps),
                             "best": max(r["runs_per_min"] for r in reps)},
            "task_s": med_best([r["task_s"] for r in runs]), "loop_s": med_best([r["loop_s"] for r in runs]),
            "overhead_s": med_best([r["overhead_s"] for r in runs]),
            "overhead_over_loop": med_best([r["overhead_over_loop"] for r in runs]),
            "sim_s_total": sum(r["sim_s"] for r in reps[0]["runs"]),
        }
    res["samples"] = samples
    if args.json:
        print(json.dumps(res, indent=2))
        return 0
    print(f"{len(thesis)} thesis scenarios on {args.workers} workers, {args.repeats} repeats (median, best)"
          + (f", with {' '.join(args.set)}" if args.set else ""))
    print(f"{'batch':<22}{'runs/min':>19}{'task s':>19}{'loop s':>19}{'overhead s':>19}{'overhead/loop':>19}")
    for label, f in res["figures"].items():
        print(f"{label:<22}" + "".join(f"{f[k]['median']:>10.3f}{f[k]['best']:>9.3f}" for k in
                                       ("runs_per_min", "task_s", "loop_s", "overhead_s", "overhead_over_loop")))
    return 0


if __name__ == "__main__":
    sys.exit(main())
