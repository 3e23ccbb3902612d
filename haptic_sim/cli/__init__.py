"""``haptic-sim`` command line. Exit codes: 0 ok, 1 a check failed, 2 bad input, 3 diverged or unstable,
4 an internal error (a bug: one line, the traceback with --debug); see docs/robustness.md.
The parser is built here; the commands are in :mod:`haptic_sim.cli.commands`."""
from __future__ import annotations

# first: commands.STARTED is the clock at the CLI's start (run --timings)
from haptic_sim.cli.commands import (EXIT_INTERNAL, bad_input, cmd_bench, cmd_check_model, cmd_converge,
                                     cmd_export_fmu, cmd_impedance, cmd_linearize, cmd_redundancy, cmd_report, cmd_run, cmd_schema,
                                     cmd_sweep, cmd_sweep_summary, cmd_validate, cmd_view, cmd_zwidth,
                                     cmd_zwidth_report)

import argparse
import os
import sys

from haptic_sim.paths import DEFAULT_MODEL, REPO_ROOT, SCENARIOS_DIR


def worker_count(text: str) -> int:
    """``--workers``: a whole number of worker processes, 1 or more (argparse's type: a bad
    value is argparse's usage error, exit 2)."""
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: give a whole number of worker processes") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"{text}: give 1 or more worker processes")
    return n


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

    li = sub.add_parser("linearize", help="the plant (multibody model on its constraint manifold, current loops, "
                        "sensors) linearised at time T of the scenario: DIR/plant.mat, plant.npz, modes.json")
    li.add_argument("scenario")
    li.add_argument("--at", type=float, metavar="T", help="operating time, s (default: 0.2 s, after the start-up "
                    "transients, or the duration if shorter)")
    li.add_argument("--out", metavar="DIR", help="output folder (default: out/<scenario name>/linear)")
    li.add_argument("--set", action="append", metavar="PATH=VALUE", help="override a field, e.g. controller.Kp=5")
    li.set_defaults(func=cmd_linearize)

    im = sub.add_parser("impedance", help="the rendered impedance Z = F_op/V at the knob, measured by a stepped "
                        "sine of the hand, against Z_d and the linear loop: DIR/impedance.json, impedance.png")
    im.add_argument("scenario", nargs="?", help="scenario file (leave out with --docs)")
    im.add_argument("--axis", default="z", help="the hand's excitation axis: x, y or z (default z)")
    im.add_argument("--f-range", default="1,100", metavar="LOW,HIGH", help="frequency band, Hz (default 1,100)")
    im.add_argument("--points", type=int, default=10, help="frequencies, log-spaced (default 10)")
    im.add_argument("--amplitude", type=float, default=5e-4, help="the hand's amplitude, m (default 0.5 mm)")
    im.add_argument("--out", metavar="DIR", help="output folder (default: out/<scenario name>/impedance)")
    im.add_argument("--set", action="append", metavar="PATH=VALUE", help="override a field, e.g. environment.K=500")
    im.add_argument("--docs", nargs="?", const=str(REPO_ROOT / "docs"), metavar="DIR",
                    help="measure the thesis' spring and transparency cases (full controller, baseline, without "
                    "tau_d, without tau_oss) at dt and dt/2 and write DIR/impedance.md with its plots in "
                    "DIR/impedance/ (default docs/)")
    im.set_defaults(func=cmd_impedance)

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
    rp.add_argument("--workers", type=worker_count, help="worker processes (default: every core)")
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
    b.add_argument("--docs", nargs="?", const=str(REPO_ROOT / "docs" / "performance.md"), metavar="PAGE",
                   help="run the set of benchmarks (physics per device, the loop with the baseline and the full "
                        "controller, end to end) and write the page (default docs/performance.md)")
    b.add_argument("--suites", action="store_true", help="with --docs: also time the default and the slow test suite")
    b.set_defaults(func=cmd_bench)
    sw = sub.add_parser("sweep", help="run a sweep file: many scenarios on all cores or a Dask cluster, "
                                      "one table back (resumable)")
    sw.add_argument("sweep", help="sweep file (YAML: base, set, axes; see scenarios/sweeps/example.yaml)")
    sw.add_argument("--out", metavar="DIR", help="output folder: results.parquet, rows/, runs/ (required)")
    sw.add_argument("--workers", type=worker_count, metavar="N", help="worker processes (default: all cores)")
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
    z.add_argument("--workers", type=worker_count, metavar="N", help="worker processes (default: all cores; 1: in this "
                   "process)")
    z.add_argument("--set", action="append", metavar="PATH=VALUE", help="scenario override, e.g. rates.Tc=0.002")
    z.add_argument("--rrd", action="store_true", help="also write each run's recording, DIR/runs/<K,B>/run.rrd")
    z.set_defaults(func=cmd_zwidth)

    zr = sub.add_parser("zwidth-report", help="run the Z-width maps (1-DOF rig vs theory, haptic interface vs Tc "
                                              "and D/A delay) and write docs/zwidth.md")
    zr.add_argument("--out", help="page (default docs/zwidth.md; figures in docs/zwidth/)")
    zr.add_argument("--runs", default="out/zwidth", help="folder for each map's zwidth.json and zwidth.png")
    zr.add_argument("--workers", type=worker_count, metavar="N", help="worker processes (default: all cores)")
    zr.set_defaults(func=cmd_zwidth_report)

    rd = sub.add_parser("redundancy", help="the nine redundancy methods of thesis ch. 4 on its trajectories "
                        "(offline, prescribed end-effector motion): one row of indices per method and trajectory")
    rd.add_argument("--methods", help="comma-separated methods 1..9 (default all)")
    rd.add_argument("--trajectories", help="comma-separated names: sine_1hz, sine_fast, sine_fast_5hz, hold, helix "
                    "(default all)")
    rd.add_argument("--out", default="out/redundancy", help="folder for rows/, summary.json and summary.parquet")
    rd.add_argument("--workers", type=worker_count, metavar="N", help="worker processes (default: all cores)")
    rd.add_argument("--docs", action="store_true", help="run the study at the step and at half of it (into "
                    "--out) and write docs/redundancy.md with its charts; flags every figure that moves by more "
                    "than 2 %% on halving the step")
    rd.add_argument("--docs-dir", default=str(REPO_ROOT / "docs"), help="folder of redundancy.md (with --docs)")
    rd.set_defaults(func=cmd_redundancy)

    va = sub.add_parser("validate", help="cross-validation: each case on the MuJoCo and on the analytic plant "
                        "(device.backend), the headline metrics compared within 1 %% or their floor")
    va.add_argument("--docs", nargs="?", const=str(REPO_ROOT / "docs" / "validation.md"), metavar="PAGE",
                    help="write the page (default docs/validation.md) instead of printing the table")
    va.add_argument("--workers", type=worker_count, help="worker processes (default: every core)")
    va.add_argument("--case", action="append", metavar="NAME", help="run only this case (repeat; default: all)")
    va.add_argument("--set", action="append", metavar="PATH=VALUE", help="override applied to every run")
    va.add_argument("--against", action="append", metavar="PATH=VALUE",
                    help="compare the MuJoCo plant against itself with these overrides instead of against the "
                         "analytic plant (repeat), e.g. rates.dt=2.5e-4: the MuJoCo side's own convergence")
    va.set_defaults(func=cmd_validate)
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
            return bad_input(str(exc))
        if args.debug:
            raise
        text = " ".join(str(exc).split())
        print(f"haptic-sim: internal error: {type(exc).__name__}: {text[:300]} (a bug: run again with --debug "
              "for the traceback and report it)", file=sys.stderr)
        return EXIT_INTERNAL

