"""Scaling of `haptic-sim sweep`: a 16-run sweep of short scenarios on the local process
pool with 1 worker, on the default pool (all cores) and on a Dask LocalCluster of as many
single-threaded workers.  Prints the figures; asserts nothing.

    python benchmarks/sweep_scaling.py [--runs 16] [--duration 1.0] [--repeats 3] [--json]

Each executor is timed in two parts over interleaved repeats: "start" (worker processes
started and their imports done: spawn + MuJoCo, ~1 s; a LocalCluster also starts a
scheduler and nannies) and "runs" (the sweep itself, into a fresh folder, rows and table
written).  The figure per executor and column is the best of the repeats (the least disturbed by
other processes on a shared machine; --stat median for the median), and the share of the
CPU other processes used meanwhile is printed beside it.  The speed-up that scales with
the sweep is the run phase's; the end-to-end one (start + runs) tends to it as sweeps get
longer.  Targets: pool vs --workers 1 >= 1.8x on 2 cores; Dask LocalCluster
within 10 % of the pool.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from haptic_sim.paths import SCENARIOS_DIR  # noqa: E402
from haptic_sim.batch.sweep import DaskBackend, ProcessPoolBackend, default_workers, plan_sweep, run_sweep  # noqa: E402


def the_sweep(runs: int, duration: float) -> dict:
    """``runs`` variants of the default spring scenario (Kp x K grid when runs is a square)."""
    side = int(round(runs ** 0.5))
    if side * side == runs:
        grid = {"controller.Kp": [1.0 + 0.5 * i for i in range(side)],
                "environment.K": [150.0 + 50.0 * i for i in range(side)]}
    else:
        grid = {"controller.Kp": [1.0 + 0.25 * i for i in range(runs)]}
    return {"name": "scaling", "base": str(SCENARIOS_DIR / "default.yaml"), "set": {"duration": duration},
            "axes": {"grid": grid}}


def _busy_s() -> float | None:
    """CPU seconds the whole machine has spent busy (Linux /proc/stat), or None."""
    try:
        fields = open("/proc/stat").readline().split()[1:]
    except OSError:
        return None
    user, nice, system, idle, iowait, irq, softirq, steal = (int(x) for x in fields[:8])
    return (user + nice + system + irq + softirq + steal) / os.sysconf("SC_CLK_TCK")


def _own_s() -> float:
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def time_backend(make, plan, tmp: Path, label: str) -> dict:
    backend = make()
    t0 = time.perf_counter()
    backend.start()
    backend.warm_up()
    t1 = time.perf_counter()
    try:
        out = run_sweep(plan, tmp / f"{label}-{time.monotonic_ns()}", backend=backend, progress=False,
                        log=lambda m: None)
    finally:
        t2 = time.perf_counter()
        backend.close()
    assert out.ran == len(plan.runs) and out.counts == {"ok": len(plan.runs)}, out
    return {"start_s": t1 - t0, "runs_s": t2 - t1, "total_s": t2 - t0, "counts": out.counts}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=16)
    ap.add_argument("--duration", type=float, default=1.0, help="simulated seconds per run")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--workers", type=int, default=None, help="default: all cores")
    ap.add_argument("--stat", choices=["best", "median"], default="best",
                    help="figure per executor over the repeats (default: best, the least disturbed)")
    ap.add_argument("--no-dask", action="store_true")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)

    n = args.workers or default_workers()
    plan = plan_sweep(the_sweep(args.runs, args.duration))
    executors = {"pool, 1 worker": lambda: ProcessPoolBackend(1),
                 f"pool, {n} workers": lambda: ProcessPoolBackend(n)}
    if not args.no_dask:
        executors[f"dask LocalCluster, {n} workers"] = lambda: DaskBackend(None, n)
    samples = {k: [] for k in executors}
    busy0, own0, wall0 = _busy_s(), _own_s(), time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="sweep-scaling-") as tmp:
        for _ in range(args.repeats):
            for label, make in executors.items():  # interleaved, so drifts hit every executor alike
                samples[label].append(time_backend(make, plan, Path(tmp), label.split(",")[0].replace(" ", "_")))
    busy1, own1, wall1 = _busy_s(), _own_s(), time.perf_counter()
    others = (None if busy0 is None else
              max(0.0, (busy1 - busy0) - (own1 - own0)) / ((wall1 - wall0) * (os.cpu_count() or 1)))
    pick = statistics.median if args.stat == "median" else min
    med = {k: {f: pick(s[f] for s in v) for f in ("start_s", "runs_s", "total_s")} for k, v in samples.items()}
    one, pool = med["pool, 1 worker"], med[f"pool, {n} workers"]
    res = {"runs": len(plan.runs), "duration_s": args.duration, "workers": n, "cores": os.cpu_count(),
           "repeats": args.repeats, "stat": args.stat, "others_cpu_share": others,
           "figures": med, "samples": samples,
           "speedup_pool_vs_1_runs": one["runs_s"] / pool["runs_s"],
           "speedup_pool_vs_1_total": one["total_s"] / pool["total_s"]}
    if not args.no_dask:
        dask = med[f"dask LocalCluster, {n} workers"]
        res["dask_over_pool_runs"] = dask["runs_s"] / pool["runs_s"]
        res["dask_over_pool_total"] = dask["total_s"] / pool["total_s"]
    if args.json:
        print(json.dumps(res, indent=2))
        return 0
    print(f"{res['runs']} runs of {args.duration:g} s simulated, {n} workers on {res['cores']} cores, "
          f"{args.stat} of {args.repeats}")
    if others is not None:
        print(f"other processes used {100 * others:.0f} % of the machine's CPU meanwhile "
              "(figures are only meaningful near 0 %)")
    print(f"{'executor':<32}{'start s':>10}{'runs s':>10}{'total s':>10}{'runs/s':>10}")
    for k, m in med.items():
        print(f"{k:<32}{m['start_s']:>10.2f}{m['runs_s']:>10.2f}{m['total_s']:>10.2f}"
              f"{res['runs'] / m['runs_s']:>10.2f}")
    print(f"speed-up, pool of {n} vs 1 worker: x{res['speedup_pool_vs_1_runs']:.2f} (run phase), "
          f"x{res['speedup_pool_vs_1_total']:.2f} (end to end)   target >= x1.8")
    if not args.no_dask:
        print(f"Dask LocalCluster / pool time: {res['dask_over_pool_runs']:.3f} (run phase), "
              f"{res['dask_over_pool_total']:.3f} (end to end)   target <= 1.10")
    return 0


if __name__ == "__main__":
    sys.exit(main())
