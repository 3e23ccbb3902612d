"""The commands of ``haptic-sim`` (one ``cmd_<name>(args) -> exit code`` each), the exit
codes and the bad-input message; :mod:`haptic_sim.cli` builds the parser that calls them.
Each command imports what it needs when it runs: a command that never simulates loads no
simulation library."""
from __future__ import annotations

import time

STARTED = (time.time(), time.perf_counter(), time.process_time())  # for run --timings (cli imports this first)

import json
import os
import sys
from pathlib import Path

from haptic_sim.paths import DATA_ROOT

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
        raise SystemExit(bad_input(f"{what} {path[:200]!r} does not exist (give the path of an MJCF/YAML file, or "
                                    "of a shipped one such as scenarios/default.yaml)"))
    return p


def bad_input(msg: str) -> int:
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
        return bad_input(f"model {str(model)!r}: {' '.join(str(e).split())[:300]}")
    print(to_json(checks) if args.json else format_table(checks))
    return EXIT_OK if all(c.passed for c in checks) else EXIT_CHECK_FAILED


def cmd_bench(args) -> int:
    from haptic_sim import bench

    from haptic_sim import mujoco_log

    mujoco_log.to_stderr()
    if args.repeats < 1:
        return bad_input(f"--repeats {args.repeats}: give 1 or more")
    if args.docs is not None:
        from haptic_sim import bench_page

        print(f"wrote {bench_page.write_page(Path(args.docs), repeats=args.repeats, suites=args.suites)}")
        return EXIT_OK
    if args.what == "physics":
        try:
            res = bench.bench_physics(_existing_file(args.model, "model"), repeats=args.repeats)
        except ValueError as e:  # MuJoCo cannot load the model
            return bad_input(f"--model {args.model!r}: MuJoCo cannot load it: {' '.join(str(e).split())[:200]}")
        print(json.dumps(res, indent=2) if args.json else bench.format_physics(res))
        return EXIT_OK
    if args.what == "e2e":
        if args.against is not None and not (Path(args.against) / "haptic_sim" / "paths.py").is_file():
            return bad_input(f"--against {args.against!r}: give the root of another haptic-sim checkout")
        from haptic_sim import bench_e2e

        res = bench_e2e.bench_e2e(_existing_file(args.scenario, "scenario"), repeats=args.repeats,
                                  against=args.against)
        print(json.dumps(res, indent=2) if args.json else bench_e2e.format_e2e(res))
        return EXIT_OK
    from haptic_sim.config.controller import full_controller_overrides

    if args.cpu is not None:
        cpus = sorted(os.sched_getaffinity(0))
        if args.cpu not in cpus:
            return bad_input(f"--cpu {args.cpu}: this process may run on cores {cpus}")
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
    ph.add("import cli", time.perf_counter() - STARTED[1], time.process_time() - STARTED[2])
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
        Path(args.timings).write_text(json.dumps({"started_epoch_s": STARTED[0], "phases": ph.times}, indent=1))
    return EXIT_OK if m["status"] == "ok" else EXIT_DIVERGED


def cmd_linearize(args) -> int:
    from haptic_sim.analysis import impedance_loop
    from haptic_sim.analysis.closed_loop import write_report
    from haptic_sim.analysis.linearize import format_modes, modes, plant_at, write
    from haptic_sim.analysis.operating_point import operating_point
    from haptic_sim.config.scenario import load_scenario
    from haptic_sim.outputs.files import prepare_out_dir, safe_name

    scn = load_scenario(_existing_file(args.scenario, "scenario"), args.set or ())
    plant = plant_at(op := operating_point(scn, args.at))
    out = Path(args.out) if args.out else Path("out") / safe_name(scn.name) / "linear"
    prepare_out_dir(out)
    table = modes(plant)
    print(format_modes(plant, table))
    paths = write(plant, table, out)
    loop = write_report(op, plant, out) or impedance_loop.write_report(op, plant, out)  # the sampled loop
    if loop is not None:
        print(loop[0])
        paths += [loop[1]] if loop[1] is not None else []
    print("wrote " + ", ".join(str(p) for p in paths))
    return EXIT_OK


def cmd_impedance(args) -> int:
    from haptic_sim.analysis.impedance import Excitation, frequencies, measure
    from haptic_sim.analysis.impedance_report import format_table, report, write
    from haptic_sim.config.scenario import ScenarioError, load_scenario
    from haptic_sim.outputs.files import prepare_out_dir, safe_name

    if args.docs is not None:
        return _impedance_docs(args)
    if args.scenario is None:
        return bad_input("impedance: give a scenario file, or --docs to write docs/impedance.md")
    scn = load_scenario(_existing_file(args.scenario, "scenario"), args.set or ())
    try:
        low, high = (float(v) for v in args.f_range.split(","))
    except ValueError:
        raise ScenarioError(f"--f-range: {args.f_range!r} is not LOW,HIGH in Hz (give e.g. 1,100)") from None
    if args.points < 1:
        raise ScenarioError(f"--points: {args.points} must be 1 or more")
    exc = Excitation(axis=args.axis, amplitude_m=args.amplitude)
    doc = report(scn, args.axis, *measure(scn, frequencies(low, high, args.points, scn.rates.Tc), exc))
    out = Path(args.out) if args.out else Path("out") / safe_name(scn.name) / "impedance"
    prepare_out_dir(out)
    print(format_table(doc))
    print("wrote " + ", ".join(str(p) for p in write(doc, out)))
    return EXIT_OK


def _impedance_docs(args) -> int:
    from haptic_sim.analysis.impedance_page import write_page
    from haptic_sim.outputs.files import prepare_out_dir

    if args.scenario is not None or args.set:
        return bad_input("impedance --docs measures the page's own cases: leave out the scenario and --set")
    docs = Path(args.docs)
    prepare_out_dir(docs, "--docs")
    print(f"wrote {write_page(docs, log=lambda msg: print(msg, file=sys.stderr))}")
    return EXIT_OK


def cmd_converge(args) -> int:
    from haptic_sim.batch.converge import REL_FLOOR, format_table, run_converge
    from haptic_sim.config.controller import full_controller_overrides
    from haptic_sim.config.scenario import ScenarioError, load_scenario

    overrides = [*(full_controller_overrides() if args.full_controller else ()), *(args.set or ())]
    try:
        scn = load_scenario(_existing_file(args.scenario, "scenario"), overrides)
        dts, runs, rows = run_converge(
            scn, progress=lambda dt, m: print(f"  dt = {dt * 1e3:g} ms: {m['status']} {m['reason']}", file=sys.stderr))
    except ScenarioError as e:
        return bad_input(str(e))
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
        return bad_input(str(e))
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return bad_input("view opens a window, and this session has no display (DISPLAY is unset): run it on a "
                          "desktop, or use 'haptic-sim run SCENARIO --live' with a viewer elsewhere")
    try:
        launch_viewer(scn)
    except RuntimeError as e:  # GLFW could not open a window
        return bad_input(f"view: dm_control.viewer could not start: {e}")
    return EXIT_OK


def cmd_export_fmu(args) -> int:
    from haptic_sim.config.scenario import ScenarioError, load_scenario
    from haptic_sim.interfaces.fmu import export_fmu

    try:
        scn = load_scenario(_existing_file(args.scenario, "scenario"), args.set or ())
        path = export_fmu(scn, Path(args.out))
    except ScenarioError as e:
        return bad_input(str(e))
    print(f"wrote {path} (FMI 2.0 co-simulation, step = Tc = {scn.rates.Tc:g} s; docs/interfaces.md)")
    return EXIT_OK


def cmd_report(args) -> int:
    from haptic_sim.batch.thesis_report import DEFAULT_OUT, build_results
    from haptic_sim.config.scenario import ScenarioError

    out = Path(args.out) if args.out else DEFAULT_OUT
    try:
        runs = build_results(out, Path(args.runs), args.set or (), workers=args.workers, resume=args.resume)
    except ScenarioError as e:
        return bad_input(str(e))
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

    try:
        plan = load_sweep(_existing_file(args.sweep, "sweep file"))
        if args.dry_run:
            for r in plan.runs:
                print(r.run_id, ", ".join(f"{p}={v!r}" for p, v in r.values.items()))
            print(f"{len(plan.runs)} runs ({plan.points} points); nothing was run (--dry-run)")
            return EXIT_OK
        if args.out is None:
            return bad_input("--out DIR is required (the folder of the table and the row files)")
        import signal

        def _terminate(signum, frame):  # kill PID: stop like Ctrl-C, keeping every finished row
            raise KeyboardInterrupt

        signal.signal(signal.SIGTERM, _terminate)
        res = run_sweep(plan, Path(args.out), workers=args.workers, scheduler=args.scheduler,
                        local_cluster=args.local_cluster, retry_failed=args.retry_failed,
                        artifacts=args.artifacts, rrd=args.rrd)
    except SweepError as e:
        return bad_input(str(e))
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
        return bad_input(str(e).strip("'\""))
    print(format_table(s.frame, s.paths, s.metrics, max_rows=args.max_rows))
    print(f"table {s.table}" + (f"; plots in {s.plots[0].parent}/ ({len(s.plots)})" if s.plots else ""))
    return EXIT_OK


def _floats(text: str, option: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise SystemExit(bad_input(f"{option} {text!r}: give comma-separated numbers, e.g. {option} 0,2,5")) from None


def cmd_zwidth(args) -> int:
    from haptic_sim.config.scenario import ScenarioError
    from haptic_sim.batch.zwidth.search import ZWidthError, ZWidthSpec, run_zwidth
    from haptic_sim.outputs.files import prepare_out_dir, remove_if_empty

    K = _floats(args.K_range, "--K-range")
    if len(K) != 2:
        return bad_input(f"--K-range {args.K_range!r}: give LOW,HIGH in N/m, e.g. --K-range 500,20000")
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
        return bad_input(str(e))
    for r in doc["boundary"]:
        k = "none found" if r["K_max"] is None else f"{r['K_max']:.6g} N/m [{r['K_stable']:.6g}, {r['K_unstable']:.6g}]"
        print(f"B = {r['B']:g} N s/m: K_max = {k}{' (' + r['note'] + ')' if r['note'] else ''}")
    print(f"{doc['runs']} runs in {doc['wall_time_s']:.1f} s; wrote {args.out}/zwidth.json and zwidth.png")
    return EXIT_OK


def cmd_zwidth_report(args) -> int:
    from haptic_sim.batch.zwidth.page import DEFAULT_OUT, build_zwidth_docs

    out = Path(args.out) if args.out else DEFAULT_OUT
    build_zwidth_docs(out, Path(args.runs), workers=args.workers, log=lambda msg: print(msg, file=sys.stderr))
    print(f"wrote {out}")
    return EXIT_OK


def cmd_redundancy(args) -> int:
    from haptic_sim.batch.redundancy.run import check_selection, run_study

    methods = _floats(args.methods, "--methods") if args.methods else list(range(1, 10))
    if not all(float(m).is_integer() for m in methods):
        return bad_input(f"--methods {args.methods!r}: give whole method numbers among 1..9, e.g. --methods 1,7,9")
    methods = [int(m) for m in methods]
    names = [v.strip() for v in args.trajectories.split(",") if v.strip()] if args.trajectories else None
    try:
        check_selection(methods, names or ())
    except ValueError as e:
        return bad_input(str(e))
    def log(msg):
        print(msg, file=sys.stderr)

    if args.docs:
        from haptic_sim.batch.redundancy.page import PAGE, STEP_TOLERANCE, write_docs

        if args.methods or args.trajectories:
            return bad_input("--docs runs every method on every trajectory: leave out --methods and --trajectories")
        moved = write_docs(Path(args.docs_dir), Path(args.out), workers=args.workers, log=log)
        for m in moved:
            grows = " and grows as 1/dt (no finite value)" if m.infinite else ""
            print(f"haptic-sim redundancy: warning: {m.what} moves by {m.change:.1%} (> {STEP_TOLERANCE:.0%}) on "
                  f"halving the step{grows}", file=sys.stderr)
        finite = sum(not m.infinite for m in moved)
        print(f"wrote {Path(args.docs_dir) / PAGE}; {finite} finite figure(s) move by more than "
              f"{STEP_TOLERANCE:.0%} on halving the step, {len(moved) - finite} grow as 1/dt")
        return EXIT_OK
    rows = run_study(Path(args.out), methods, *([names] if names else []), workers=args.workers, log=log)
    print(f"{len(rows)} rows; wrote {args.out}/summary.json and summary.parquet")
    return EXIT_OK


def cmd_validate(args) -> int:
    from haptic_sim.batch.validation import cases as C
    from haptic_sim.batch.validation.compare import AGREES, EXPLAINED
    from haptic_sim.batch.validation.page import summary, table, write_page
    from haptic_sim.batch.validation.run import cross_validate
    from haptic_sim.config.scenario import ScenarioError

    try:
        cases = C.select(args.case)
    except ValueError as e:
        return bad_input(str(e))
    sides = C.SIDES if not args.against else (C.SIDES[0], ("MuJoCo " + ", ".join(args.against),
                                                           (*C.SIDES[0][1], *args.against)))
    t0 = time.perf_counter()
    try:
        rows = cross_validate(cases, sides, args.workers, args.set or (),
                              on_row=lambda r: print(f"{r['values']['case']:>28} {r['values']['side']}: "
                                                     f"{r['status']}", file=sys.stderr))
    except ScenarioError as e:
        return bad_input(str(e))
    wall = time.perf_counter() - t0
    if args.docs:
        command = "haptic-sim validate --docs" + "".join(f" --{k} {v}" for k, vs in
                                                        (("case", args.case), ("set", args.set),
                                                         ("against", args.against)) for v in vs or ())
        print(f"wrote {write_page(Path(args.docs), rows, list(cases), command, wall, sides)} ({wall:.0f} s)")
    else:
        print("\n".join(table(rows, sides)))
    n = summary(rows)
    print(", ".join(f"{k}: {v}" for k, v in n.items()))
    return EXIT_OK if n[AGREES] + n[EXPLAINED] == len(rows) else EXIT_CHECK_FAILED
