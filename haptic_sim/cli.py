"""``haptic-sim`` command line. Exit codes: 0 ok, 1 a check failed, 2 bad input, 3 diverged or unstable,
4 an internal error (a bug: one line, the traceback with --debug); see docs/robustness.md."""
from __future__ import annotations

import time

_STARTED = (time.time(), time.perf_counter(), time.process_time())  # for run --timings: the CLI's own imports

import argparse
import json
import os
import sys
from pathlib import Path

from .paths import DATA_ROOT, DEFAULT_MODEL, SCENARIOS_DIR

EXIT_OK, EXIT_CHECK_FAILED, EXIT_BAD_INPUT, EXIT_DIVERGED, EXIT_INTERNAL = 0, 1, 2, 3, 4
#: an error message is at most this many lines of at most this many characters
MAX_MESSAGE_LINES, MAX_LINE_CHARS = 12, 300


def _existing_file(path: str, what: str) -> Path:
    """``path`` as given, or else a shipped file of that relative path (scenarios/...,
    models/...: package data, so that they are found from any directory)."""
    p = Path(path)
    try:
        exists = p.is_file()
        if not exists and not p.is_absolute() and (DATA_ROOT / p).is_file():
            p, exists = DATA_ROOT / p, True
    except (OSError, ValueError):  # a name too long for the file system, a NUL byte
        exists = False
    if not exists:
        raise SystemExit(_bad_input(f"{what} {path[:200]!r} does not exist (give the path of an MJCF/YAML file, or "
                                    "of a shipped one such as scenarios/default.yaml)"))
    return p


def _bad_input(msg: str) -> int:
    lines = [ln if len(ln) <= MAX_LINE_CHARS else ln[:MAX_LINE_CHARS - 3] + "..." for ln in str(msg).splitlines()]
    if len(lines) > MAX_MESSAGE_LINES:
        lines = lines[:MAX_MESSAGE_LINES - 1] + [f"  ... and {len(lines) - MAX_MESSAGE_LINES + 1} more lines"]
    print("haptic-sim: error: " + "\n".join(lines), file=sys.stderr)
    return EXIT_BAD_INPUT


def cmd_check_model(args) -> int:
    from haptic_sim import mujoco_log
    from haptic_sim.devices.checks import format_table, run_model_checks, to_json

    mujoco_log.to_stderr()
    model = _existing_file(args.model, "model")
    try:
        checks = run_model_checks(model)
    except ValueError as e:  # MuJoCo cannot load it, or it is no haptic-sim model
        return _bad_input(f"model {str(model)!r}: {' '.join(str(e).split())[:300]}")
    print(to_json(checks) if args.json else format_table(checks))
    return EXIT_OK if all(c.passed for c in checks) else EXIT_CHECK_FAILED


def cmd_bench(args) -> int:
    from haptic_sim import bench

    from haptic_sim import mujoco_log

    mujoco_log.to_stderr()
    if args.repeats < 1:
        return _bad_input(f"--repeats {args.repeats}: give 1 or more")
    if args.what == "physics":
        try:
            res = bench.bench_physics(_existing_file(args.model, "model"), repeats=args.repeats)
        except ValueError as e:  # MuJoCo cannot load the model
            return _bad_input(f"--model {args.model!r}: MuJoCo cannot load it: {' '.join(str(e).split())[:200]}")
        print(json.dumps(res, indent=2) if args.json else bench.format_physics(res))
        return EXIT_OK
    if args.what == "e2e":
        if args.against is not None and not (Path(args.against) / "haptic_sim" / "cli.py").is_file():
            return _bad_input(f"--against {args.against!r}: give the root of another haptic-sim checkout")
        from haptic_sim import bench_e2e

        res = bench_e2e.bench_e2e(_existing_file(args.scenario, "scenario"), repeats=args.repeats,
                                  against=args.against)
        print(json.dumps(res, indent=2) if args.json else bench_e2e.format_e2e(res))
        return EXIT_OK
    from haptic_sim.config.scenario import full_controller_overrides

    if args.cpu is not None:
        cpus = sorted(os.sched_getaffinity(0))
        if args.cpu not in cpus:
            return _bad_input(f"--cpu {args.cpu}: this process may run on cores {cpus}")
        os.sched_setaffinity(0, {args.cpu})  # one core: no migrations between samples
    scenario = _existing_file(args.scenario, "scenario")
    overrides = [*(full_controller_overrides() if args.full_controller else ()), *(args.set or ())]
    res = bench.bench_scenario(scenario, repeats=args.repeats, overrides=overrides)
    print(json.dumps(res, indent=2) if args.json else bench.format_scenario(res))
    if args.profile:
        print(bench.profile_scenario(scenario, overrides=overrides))
    return EXIT_OK


def cmd_run(args) -> int:
    from haptic_sim.phases import NoPhases, Phases

    ph = Phases() if args.timings else NoPhases()
    ph.add("import cli", time.perf_counter() - _STARTED[1], time.process_time() - _STARTED[2])
    with ph("import config"):
        from haptic_sim.config.scenario import ScenarioError, load_scenario
        from haptic_sim.outputs.files import prepare_out_dir, remove_if_empty, safe_name

    with ph("validation"):
        scn = load_scenario(_existing_file(args.scenario, "scenario"), args.set or ())
    out = Path(args.out) if args.out else Path("out") / safe_name(scn.name)
    created = prepare_out_dir(out, "--out" if args.out else "the output folder (--out)")
    from haptic_sim.run import run_scenario, summary

    try:
        m = run_scenario(scn, out, rrd=not args.no_rrd, spawn=args.spawn, live=args.live, report=not args.no_report,
                         phases=ph)
    except ScenarioError:  # found while building the run: nothing was simulated
        remove_if_empty(created)
        raise
    print(summary(m, out))
    if args.timings:
        Path(args.timings).write_text(json.dumps({"started_epoch_s": _STARTED[0], "phases": ph.times}, indent=1))
    return EXIT_OK if m["status"] == "ok" else EXIT_DIVERGED


def cmd_converge(args) -> int:
    from haptic_sim.batch.converge import REL_FLOOR, format_table, run_converge
    from haptic_sim.config.scenario import ScenarioError, full_controller_overrides, load_scenario

    overrides = [*(full_controller_overrides() if args.full_controller else ()), *(args.set or ())]
    try:
        scn = load_scenario(_existing_file(args.scenario, "scenario"), overrides)
        dts, runs, rows = run_converge(
            scn, progress=lambda dt, m: print(f"  dt = {dt * 1e3:g} ms: {m['status']} {m['reason']}", file=sys.stderr))
    except ScenarioError as e:
        return _bad_input(str(e))
    print(format_table(scn.name, dts, runs, rows, REL_FLOOR))
    if any(m["status"] != "ok" for m in runs):
        print(f"not converged: a run ended {', '.join(m['status'] for m in runs)}", file=sys.stderr)
        return EXIT_DIVERGED
    bad = [r.name for r in rows if not r.meets(REL_FLOOR)]
    if bad:
        print(f"not converged at dt = {dts[0]:g} s: {', '.join(bad)} move by more than {REL_FLOOR:.0%}",
              file=sys.stderr)
        return EXIT_CHECK_FAILED
    return EXIT_OK


def cmd_view(args) -> int:
    from haptic_sim.config.scenario import ScenarioError, load_scenario
    from haptic_sim.interfaces.dm_env import launch_viewer

    try:
        scn = load_scenario(_existing_file(args.scenario, "scenario"), args.set or ())
    except ScenarioError as e:
        return _bad_input(str(e))
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return _bad_input("view opens a window, and this session has no display (DISPLAY is unset): run it on a "
                          "desktop, or use 'haptic-sim run SCENARIO --live' with a viewer elsewhere")
    try:
        launch_viewer(scn)
    except RuntimeError as e:  # GLFW could not open a window
        return _bad_input(f"view: dm_control.viewer could not start: {e}")
    return EXIT_OK


def cmd_export_fmu(args) -> int:
    from haptic_sim.config.scenario import ScenarioError, load_scenario
    from haptic_sim.interfaces.fmu import export_fmu

    try:
        scn = load_scenario(_existing_file(args.scenario, "scenario"), args.set or ())
        path = export_fmu(scn, Path(args.out))
    except ScenarioError as e:
        return _bad_input(str(e))
    print(f"wrote {path} (FMI 2.0 co-simulation, step = Tc = {scn.rates.Tc:g} s; README 'FMU of the plant')")
    return EXIT_OK


def cmd_report(args) -> int:
    from haptic_sim.batch.thesis_report import DEFAULT_OUT, build_results
    from haptic_sim.config.scenario import ScenarioError

    if args.workers is not None and args.workers < 1:
        return _bad_input(f"--workers {args.workers}: give 1 or more worker processes")
    out = Path(args.out) if args.out else DEFAULT_OUT
    try:
        runs = build_results(out, Path(args.runs), args.set or (), workers=args.workers, resume=args.resume)
    except ScenarioError as e:
        return _bad_input(str(e))
    ok = True
    for name, by_config in runs.items():
        for config, row in by_config.items():
            ok &= row["status"] == "ok"
            err = row["metrics"].get("force_error_max_N.norm")
            print(f"{name:>20} {config:>16}: {row['status']}, max |F_d - F_m| = "
                  f"{'-' if err is None else f'{err:.3f}'} N")
    print(f"wrote {out}")
    return EXIT_OK if ok else EXIT_DIVERGED


def cmd_schema(args) -> int:
    if not args.fresh:  # the shipped copy: no models to build
        from haptic_sim.paths import SCENARIO_SCHEMA

        sys.stdout.write(SCENARIO_SCHEMA.read_text(encoding="utf-8"))
        return EXIT_OK
    from haptic_sim.config.scenario import scenario_json_schema

    print(json.dumps(scenario_json_schema(), indent=2))
    return EXIT_OK


def cmd_sweep(args) -> int:
    from haptic_sim.batch.sweep import SweepError, load_sweep, run_sweep

    if args.workers is not None and args.workers < 1:
        return _bad_input(f"--workers {args.workers}: give 1 or more worker processes")
    try:
        plan = load_sweep(_existing_file(args.sweep, "sweep file"))
        if args.dry_run:
            for r in plan.runs:
                print(r.run_id, ", ".join(f"{p}={v!r}" for p, v in r.values.items()))
            print(f"{len(plan.runs)} runs ({plan.points} points); nothing was run (--dry-run)")
            return EXIT_OK
        if args.out is None:
            return _bad_input("--out DIR is required (the folder of the table and the row files)")
        import signal

        def _terminate(signum, frame):  # kill PID: stop like Ctrl-C, keeping every finished row
            raise KeyboardInterrupt

        signal.signal(signal.SIGTERM, _terminate)
        res = run_sweep(plan, Path(args.out), workers=args.workers, scheduler=args.scheduler,
                        local_cluster=args.local_cluster, retry_failed=args.retry_failed,
                        artifacts=args.artifacts, rrd=args.rrd)
    except SweepError as e:
        return _bad_input(str(e))
    counts = ", ".join(f"{n} {s}" for s, n in sorted(res.counts.items())) or "no rows"
    print(f"sweep {plan.name}: {sum(res.counts.values())}/{res.total} runs in the table ({counts}); "
          f"{res.ran} ran now, {res.already} were done before; {res.elapsed_s:.1f} s; table {res.table}")
    if res.interrupted:
        print("interrupted: run the same command again to run what is missing", file=sys.stderr)
        return 130
    return EXIT_OK


def cmd_sweep_summary(args) -> int:
    from haptic_sim.batch.summary import format_table, summarize

    try:
        s = summarize(Path(args.dir), metrics=args.metric, plots=not args.no_plots)
    except (FileNotFoundError, KeyError) as e:
        return _bad_input(str(e).strip("'\""))
    print(format_table(s.frame, s.paths, s.metrics, max_rows=args.max_rows))
    print(f"table {s.table}" + (f"; plots in {s.plots[0].parent}/ ({len(s.plots)})" if s.plots else ""))
    return EXIT_OK


def _floats(text: str, option: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise SystemExit(_bad_input(f"{option} {text!r}: give comma-separated numbers, e.g. {option} 0,2,5")) from None


def cmd_zwidth(args) -> int:
    from haptic_sim.config.scenario import ScenarioError
    from haptic_sim.batch.zwidth.search import ZWidthError, ZWidthSpec, run_zwidth
    from haptic_sim.outputs.files import prepare_out_dir, remove_if_empty

    if args.workers is not None and args.workers < 1:
        return _bad_input(f"--workers {args.workers}: give 1 or more worker processes")
    K = _floats(args.K_range, "--K-range")
    if len(K) != 2:
        return _bad_input(f"--K-range {args.K_range!r}: give LOW,HIGH in N/m, e.g. --K-range 500,20000")
    try:
        spec = ZWidthSpec(B=tuple(_floats(args.B, "--B")), K_min=K[0], K_max=K[1], K_points=args.K_points,
                          rel_tol=args.rel_tol, window_s=args.window, axis=args.axis)
        scenario = _existing_file(args.scenario, "scenario")
        created = prepare_out_dir(Path(args.out))
        try:
            doc = run_zwidth(scenario, Path(args.out), spec, overrides=args.set or (), workers=args.workers,
                             log=lambda msg: print(msg, file=sys.stderr), rrd=args.rrd)
        except (ZWidthError, ScenarioError):
            remove_if_empty(created)
            raise
    except (ZWidthError, ScenarioError) as e:
        return _bad_input(str(e))
    for r in doc["boundary"]:
        k = "none found" if r["K_max"] is None else f"{r['K_max']:.6g} N/m [{r['K_stable']:.6g}, {r['K_unstable']:.6g}]"
        print(f"B = {r['B']:g} N s/m: K_max = {k}{' (' + r['note'] + ')' if r['note'] else ''}")
    print(f"{doc['runs']} runs in {doc['wall_time_s']:.1f} s; wrote {args.out}/zwidth.json and zwidth.png")
    return EXIT_OK


def cmd_zwidth_report(args) -> int:
    from haptic_sim.batch.zwidth.page import DEFAULT_OUT, build_zwidth_docs

    if args.workers is not None and args.workers < 1:
        return _bad_input(f"--workers {args.workers}: give 1 or more worker processes")
    out = Path(args.out) if args.out else DEFAULT_OUT
    build_zwidth_docs(out, Path(args.runs), workers=args.workers, log=lambda msg: print(msg, file=sys.stderr))
    print(f"wrote {out}")
    return EXIT_OK


def cmd_redundancy(args) -> int:
    from haptic_sim.batch.redundancy.run import check_selection, run_study

    if args.workers is not None and args.workers < 1:
        return _bad_input(f"--workers {args.workers}: give 1 or more worker processes")
    methods = _floats(args.methods, "--methods") if args.methods else list(range(1, 10))
    if not all(float(m).is_integer() for m in methods):
        return _bad_input(f"--methods {args.methods!r}: give whole method numbers among 1..9, e.g. --methods 1,7,9")
    methods = [int(m) for m in methods]
    names = [v.strip() for v in args.trajectories.split(",") if v.strip()] if args.trajectories else None
    try:
        check_selection(methods, names or ())
    except ValueError as e:
        return _bad_input(str(e))
    rows = run_study(Path(args.out), methods, *([names] if names else []), workers=args.workers,
                     log=lambda msg: print(msg, file=sys.stderr))
    print(f"{len(rows)} rows; wrote {args.out}/summary.json and summary.parquet")
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="haptic-sim", description=__doc__)
    ap.add_argument("--debug", action="store_true", help="show the traceback of an internal error")
    sub = ap.add_subparsers(dest="command", required=True)

    c = sub.add_parser("check-model", help="MJCF vs analytic model checks (validation rung 1)")
    c.add_argument("model", nargs="?", default=str(DEFAULT_MODEL))
    c.add_argument("--json", action="store_true", help="machine-readable output")
    c.set_defaults(func=cmd_check_model)

    r = sub.add_parser("run", help="run a scenario file")
    r.add_argument("scenario")
    r.add_argument("--out", help="output folder (default: out/<scenario name>)")
    r.add_argument("--set", action="append", metavar="PATH=VALUE", help="override a field, e.g. controller.Kp=5")
    r.add_argument("--spawn", action="store_true", help="after the run, open run.rrd in a spawned rerun viewer (--live: while it runs)")
    r.add_argument("--no-rrd", action="store_true", help="do not write run.rrd")
    r.add_argument("--no-report", action="store_true", help="do not draw report.png")
    r.add_argument("--timings", metavar="FILE", help="write the wall and CPU time of each phase (imports, "
                   "validation, plant build, simulation, metrics, each output file) to FILE as JSON; "
                   "haptic-sim bench e2e prints them")
    r.add_argument("--live", nargs="?", const="spawn", metavar="ADDRESS",
                   help="stream the run to a rerun viewer while it runs: a spawned one, or the viewer at ADDRESS "
                        "(e.g. rerun+http://127.0.0.1:9876/proxy)")
    r.set_defaults(func=cmd_run)

    cv = sub.add_parser("converge", help="run a scenario at dt, dt/2, dt/4 and check that halving dt moves each "
                        "headline metric < 2 %% (exit 1 if not, 3 if a run is not ok)")
    cv.add_argument("scenario")
    cv.add_argument("--full-controller", action="store_true", help="every block of eq. 8.2 on")
    cv.add_argument("--set", action="append", metavar="PATH=VALUE", help="override a field, e.g. rates.dt=2.5e-4")
    cv.set_defaults(func=cmd_converge)

    v = sub.add_parser("view", help="watch and perturb a scenario in dm_control's interactive viewer "
                       "(the scenario as a dm_env environment, its controller as the policy)")
    v.add_argument("scenario")
    v.add_argument("--set", action="append", metavar="PATH=VALUE", help="override a field, e.g. controller.Kp=5")
    v.set_defaults(func=cmd_view)

    f = sub.add_parser("export-fmu", help="the scenario's plant (device, current loops, sensors, operator) as an "
                       "FMI 2.0 co-simulation FMU, for Simulink or any FMI master")
    f.add_argument("scenario")
    f.add_argument("--out", required=True, metavar="FILE.fmu", help="the FMU to write, e.g. plant.fmu")
    f.add_argument("--set", action="append", metavar="PATH=VALUE", help="override a field, e.g. operator.K_T=800")
    f.set_defaults(func=cmd_export_fmu)

    rp = sub.add_parser("report", help="run the thesis scenarios (full controller and ablations) and write "
                        "docs/results.md")
    rp.add_argument("--out", help="results page (default docs/results.md)")
    rp.add_argument("--runs", default="out/results", help="folder for the runs (resumable sweep rows and outputs)")
    rp.add_argument("--workers", type=int, help="worker processes (default: every core)")
    rp.add_argument("--resume", action="store_true", help="keep the rows of an interrupted report (same code)")
    rp.add_argument("--set", action="append", metavar="PATH=VALUE", help="override applied to every scenario")
    rp.set_defaults(func=cmd_report)

    s = sub.add_parser("schema", help="print the JSON Schema of scenario files")
    s.add_argument("--fresh", action="store_true",
                   help="generate it from the schema's models instead of printing the shipped copy "
                        "(haptic_sim/config/scenario.schema.json, which a test keeps equal to it)")
    s.set_defaults(func=cmd_schema)

    b = sub.add_parser("bench", help="benchmarks that print their figures")
    b.add_argument("what", nargs="?", choices=["scenario", "physics", "e2e"], default="scenario",
                   help="scenario (default): realtime factor of the co-simulation vs bare mj_step; "
                        "physics: us per mj_step at dt, dt/2, dt/4; e2e: wall and CPU time of 'haptic-sim run "
                        "SCENARIO' (every output), of an invalid file and of 'haptic-sim schema' in fresh "
                        "interpreters, and the phases of the run")
    b.add_argument("--model", default=str(DEFAULT_MODEL))
    b.add_argument("--scenario", default=str(SCENARIOS_DIR / "default.yaml"))
    b.add_argument("--repeats", type=int, default=5)
    b.add_argument("--profile", action="store_true", help="also print where the time goes (cProfile)")
    b.add_argument("--cpu", type=int, metavar="N", help="pin the benchmark to core N (one core, no migrations)")
    b.add_argument("--full-controller", action="store_true",
                   help="switch every block of eq. 8.2 on (tau_d, tau_oss, tau_n), whatever the scenario says")
    b.add_argument("--set", action="append", metavar="PATH=VALUE", help="scenario override, e.g. rates.dt=2.5e-4")
    b.add_argument("--against", metavar="CHECKOUT", help="e2e: also time another haptic-sim checkout (e.g. a "
                   "git worktree of main), interleaved, and print the ratios")
    b.add_argument("--json", action="store_true")
    b.set_defaults(func=cmd_bench)
    sw = sub.add_parser("sweep", help="run a sweep file: many scenarios on all cores or a Dask cluster, "
                                      "one table back (resumable)")
    sw.add_argument("sweep", help="sweep file (YAML: base, set, axes; see scenarios/sweeps/example.yaml)")
    sw.add_argument("--out", metavar="DIR", help="output folder: results.parquet, rows/, runs/ (required)")
    sw.add_argument("--workers", type=int, metavar="N", help="worker processes (default: all cores)")
    where = sw.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="ADDRESS", help="run on the Dask scheduler at ADDRESS "
                       "(e.g. tcp://host:8786); --workers is then ignored")
    where.add_argument("--local-cluster", action="store_true", help="run on a Dask LocalCluster of --workers "
                       "processes (to try Dask)")
    sw.add_argument("--retry-failed", action="store_true", help="also rerun the failed and diverged runs")
    sw.add_argument("--artifacts", action="store_true", help="write each run's metrics.json, "
                    "timeseries.parquet and report.png under DIR/runs/<run_id>/")
    sw.add_argument("--rrd", action="store_true", help="with --artifacts, also run.rrd (implies --artifacts)")
    sw.add_argument("--dry-run", action="store_true", help="validate and list the runs, run nothing")
    sw.set_defaults(func=cmd_sweep)

    z = sub.add_parser("zwidth", help="Z-width: the stable (K, B) range of a virtual wall, boundary by bisection")
    z.add_argument("scenario", help="a scenario with a wall environment (e.g. scenarios/one_dof/wall.yaml)")
    z.add_argument("--out", required=True, metavar="DIR", help="output folder: zwidth.json, zwidth.png")
    z.add_argument("--axis", choices=["x", "y", "z"], help="wall normal (default: the scenario's environment.normal)")
    z.add_argument("--B", default="0,1,2,5", metavar="LIST", help="wall damping values, N s/m (B = 0 is always "
                   "included; default 0,1,2,5)")
    z.add_argument("--K-range", default="500,20000", metavar="LOW,HIGH", help="geometric grid of wall stiffness, "
                   "N/m (the bracket widens beyond it when needed; default 500,20000)")
    z.add_argument("--K-points", type=int, default=6, metavar="N", help="grid points in K (default 6)")
    z.add_argument("--rel-tol", type=float, default=0.005, help="bisection stops at K_unstable/K_stable - 1 <= this "
                   "(default 0.005)")
    z.add_argument("--window", type=float, metavar="S", help="length of the first and last windows of the "
                   "criterion, s (default: a sixth of the scenario's duration)")
    z.add_argument("--workers", type=int, metavar="N", help="worker processes (default: all cores; 1: in this "
                   "process)")
    z.add_argument("--set", action="append", metavar="PATH=VALUE", help="scenario override, e.g. rates.Tc=0.002")
    z.add_argument("--rrd", action="store_true", help="also write each run's recording, DIR/runs/<K,B>/run.rrd")
    z.set_defaults(func=cmd_zwidth)

    zr = sub.add_parser("zwidth-report", help="run the Z-width maps (1-DOF rig vs theory, haptic interface vs Tc "
                                              "and D/A delay) and write docs/zwidth.md")
    zr.add_argument("--out", help="page (default docs/zwidth.md; figures in docs/zwidth/)")
    zr.add_argument("--runs", default="out/zwidth", help="folder for each map's zwidth.json and zwidth.png")
    zr.add_argument("--workers", type=int, metavar="N", help="worker processes (default: all cores)")
    zr.set_defaults(func=cmd_zwidth_report)

    rd = sub.add_parser("redundancy", help="the nine redundancy methods of thesis ch. 4 on its trajectories "
                        "(offline, prescribed end-effector motion): one row of indices per method and trajectory")
    rd.add_argument("--methods", help="comma-separated methods 1..9 (default all)")
    rd.add_argument("--trajectories", help="comma-separated names: sine_1hz, sine_fast, sine_fast_5hz, hold, helix "
                    "(default all)")
    rd.add_argument("--out", default="out/redundancy", help="folder for rows/, summary.json and summary.parquet")
    rd.add_argument("--workers", type=int, metavar="N", help="worker processes (default: all cores)")
    rd.set_defaults(func=cmd_redundancy)

    ss = sub.add_parser("sweep-summary", help="print a sweep's table and plot its headline metrics")
    ss.add_argument("dir", help="the --out folder of a sweep")
    ss.add_argument("--metric", action="append", metavar="COLUMN", help="metric column to show and plot "
                    "(repeat; default: the headline metrics)")
    ss.add_argument("--max-rows", type=int, default=None, help="print at most this many rows")
    ss.add_argument("--no-plots", action="store_true", help="do not write DIR/plots/*.png")
    ss.set_defaults(func=cmd_sweep_summary)
    return ap


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    if argv is None and args.func in (cmd_run, cmd_sweep):  # the program itself, headless
        # MuJoCo's own switch: no OpenGL context class, so no GLFW loaded at its import (0.1 s
        # of every run and sweep worker; none of them renders). A value the user set is kept.
        os.environ.setdefault("MUJOCO_GL", "disable")
        # one OpenBLAS thread: the products are of 3-4 element arrays, and the pool NumPy
        # starts at its import spins on the cores the other sweep workers need
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    if argv is None and args.func is cmd_run and args.live is None:  # the program itself, not a caller
        _exit_now(_main(args))
    return _main(args)


def _exit_now(code: int) -> None:
    """End a finished ``run`` at once: every output is written, flushed and renamed into
    place (outputs.files.atomic_output, the recording flushed and disconnected), and Python's
    own finalisation of the loaded libraries (numba and LLVM, MuJoCo, rerun)
    would cost another 0.5-1 s of CPU for nothing."""
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


def _main(args) -> int:
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print("haptic-sim: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:
        from haptic_sim.config.base import InputError

        if isinstance(exc, InputError):
            return _bad_input(str(exc))
        if args.debug:
            raise
        text = " ".join(str(exc).split())
        print(f"haptic-sim: internal error: {type(exc).__name__}: {text[:300]} (a bug: run again with --debug "
              "for the traceback and report it)", file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
