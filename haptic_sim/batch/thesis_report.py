"""``haptic-sim report``: runs the thesis scenarios of §8.3 with the full controller and its
ablations, and writes a results page.

The full controller is eq. 8.2, tau_m = tau_f + tau_d + tau_oss + tau_n (Fig. 8.4-8.5); each
ablation switches one of tau_d, tau_oss, tau_n off, and the baseline keeps only tau_f with
gravity compensation and the theta_m PD. The runs go through the sweep machinery
(``haptic_sim.batch.sweep``: one zipped axis per scenario, a process pool on every core, rows
resumable under RUNS_DIR). The page (default ``docs/results.md``) has the full
controller's table (force errors per axis, CRMS/CMAX per motor against the nominal/peak
torques of Fig. 2.10, WMAX against the rated speeds, ICT) next to the thesis' own
statements, a reading of it computed from the runs, the ablation table, the in-loop
comparison of tau_n from methods 7, 8 and 9 at rates.dt and at half of it
(batch/redundancy/in_loop.py), and the full controller's report figure per scenario. Speed is not here: the runs share the cores,
``haptic-sim bench`` measures it.
"""
from __future__ import annotations

import datetime
import shutil
from pathlib import Path

import yaml

from haptic_sim.outputs.files import write_text_atomic
from haptic_sim.paths import REPO_ROOT, SCENARIOS_DIR
from haptic_sim.config.controller import CONTROLLER_BLOCKS
from haptic_sim.config.scenario import ScenarioError, apply_overrides
from haptic_sim.controllers.terms import ADDED_TERMS, NAMES as TERM_NAMES

THESIS_SAYS = {
    "spring_traj1": "Fig. 8.30/8.32: error smaller than on trajectory 2",
    "spring_traj2": "Fig. 8.31/8.33: the largest error of ch. 8, about 2 N (5 % of 40 N)",
    "damper_traj4": "Fig. 8.34/8.35: small error, growing in x, y with the spiral radius",
    "obstacle_traj3_v005": "Fig. 8.36/8.37: forces up to 40 N",
    "obstacle_traj3_v010": "Fig. 8.38/8.39: error grows with the approach speed",
    "transparency": "Fig. 8.40: measured force close to zero with F_d = 0",
}

_ADDED = tuple(t.name for t in ADDED_TERMS)
#: configuration name -> the terms beyond tau_f it switches on: all (full), all but one, none (baseline)
CONFIGS = {"full": _ADDED, **{f"without {n}": tuple(m for m in _ADDED if m != n) for n in _ADDED}, "baseline": ()}

#: the scenarios made for one block (name, file under scenarios/, the block, what it is for): each runs
#: with the full controller and without that block
BLOCK_CASES = (
    ("transparency_pin_friction", "blocks/transparency_pin_friction.yaml", "tau_oss",
     "lower the force felt where there is friction to remove"),
    ("method9_ict", "method9_ict.yaml", "tau_n", "raise the ICT with the end-effector held (§4.8, G1 = 0)"),
    ("method9_torque", "method9_torque.yaml", "tau_n", "lower the torques with the end-effector held (§4.8, G1 = 1)"),
)
#: stability margin: bisection of tau_d's alpha between the default and 1 (steps, and what counts as stable)
MARGIN_STEPS = 5
MARGIN_MAX_ERROR_N = 5.0

DEFAULT_OUT = REPO_ROOT / "docs" / "results.md"
DEFAULT_RUNS = REPO_ROOT / "out" / "results"


def _fmt(x, nd=3):
    return "–" if x is None else f"{x:.{nd}f}"


def _sweep_spec(path: Path, overrides, configs) -> dict:
    """The sweep of one thesis scenario: its file with the overrides, one run per configuration."""
    data = yaml.safe_load(path.read_text())
    base = apply_overrides(data, overrides) if overrides else data
    zipped = {p: [b in CONFIGS[c] for c in configs] for b, p in CONTROLLER_BLOCKS.items()}
    return {"name": path.stem, "base": base, "axes": {"zip": [zipped]}}


def _config_of(values: dict) -> str:
    on = tuple(b for b, p in CONTROLLER_BLOCKS.items() if values.get(p))
    return next(c for c, blocks in CONFIGS.items() if blocks == on)


#: the sweeps of a thesis scenario (folder, configurations, with files): the full controller with
#: its files (the page shows its report.png), the ablations and the baseline without
THESIS_GROUPS = (("full", ["full"], True), ("ablations", [c for c in CONFIGS if c != "full"], False))


def run_configurations(runs_dir: Path, overrides=(), workers: int | None = None, resume: bool = False,
                       scenarios=None) -> dict[str, dict[str, dict]]:
    """{scenario: {configuration: row}} for the six thesis scenarios (rows as
    :func:`haptic_sim.batch.sweep.read_rows` gives them: status, reason, flat metrics); the
    full controller's files (report.png, metrics.json, timeseries.parquet) under
    RUNS_DIR/<scenario>/full/runs/<id>/. Every sweep (a scenario's groups of configurations,
    the block scenarios) goes to the pool in one batch (run_sweeps), so the workers stay busy.

    A row is keyed by its resolved scenario, not by the code that ran it, so earlier rows are
    removed first unless ``resume`` (continue an interrupted report of the same code).
    ``scenarios``: a subset of the scenario names (default: all six)."""
    from haptic_sim.batch.sweep import ProcessPoolBackend, SweepError, plan_sweep, read_rows, run_sweeps

    cases = [(path.stem, path.stem, path, THESIS_GROUPS) for path in sorted((SCENARIOS_DIR / "thesis").glob("*.yaml"))
             if scenarios is None or path.stem in scenarios]
    cases += [(f"block:{name}", f"block_{name}", SCENARIOS_DIR / file, (("pair", ["full", f"without {block}"], False),))
              for name, file, block, _ in BLOCK_CASES if scenarios is None or name in scenarios]
    sweeps, owners = [], []
    for out_key, key, path, groups in cases:
        if not resume:
            shutil.rmtree(runs_dir / key, ignore_errors=True)
        for folder, configs, artifacts in groups:
            try:
                plan = plan_sweep(_sweep_spec(path, list(overrides), configs), source=str(path))
            except SweepError as exc:
                raise ScenarioError(str(exc)) from None
            sweeps.append((plan, runs_dir / key / folder, artifacts))
            owners.append(out_key)
    backend = ProcessPoolBackend(workers)
    try:
        run_sweeps(sweeps, backend=backend, progress=False, log=lambda msg: None)
    finally:
        backend.close()
    out: dict[str, dict[str, dict]] = {}
    for (plan, folder, _), key in zip(sweeps, owners):
        rows = read_rows(folder)
        out.setdefault(key, {}).update({_config_of(rows[r.run_id]["values"]): rows[r.run_id] for r in plan.runs})
    return {key: {c: by_config[c] for c in CONFIGS if c in by_config} for key, by_config in out.items()}


def _margin_of(task) -> dict:
    """Bisection of tau_d's alpha on one thesis scenario with the full controller: the
    largest alpha found stable and the smallest found unstable (status not ok, or
    max |F_d - F_m| above MARGIN_MAX_ERROR_N), between the default and 1."""
    path, overrides = task
    from haptic_sim.batch.worker import limit_threads

    limit_threads()
    from haptic_sim.config.controller import full_controller_overrides
    from haptic_sim.config.scenario import load_scenario
    from haptic_sim.cosim import simulate
    from haptic_sim.outputs import metrics as metrics_mod

    def stable(alpha):
        scn = load_scenario(path, [*full_controller_overrides(), *overrides,
                                   f"controller.inverse_dynamics_inertia={alpha}"])
        m = metrics_mod.compute(simulate(scn), scn)
        return m["status"] == "ok" and m["force_error_max_N"]["norm"] <= MARGIN_MAX_ERROR_N, m["status"]

    lo = load_scenario(path, [*full_controller_overrides(), *overrides]).controller.inverse_dynamics_inertia
    hi = 1.0
    ok, status = stable(hi)
    if ok:
        return {"default": lo, "stable": hi, "unstable": None, "status": status}
    ok, status_lo = stable(lo)
    if not ok:
        return {"default": lo, "stable": None, "unstable": lo, "status": status_lo}
    for _ in range(MARGIN_STEPS):
        mid = 0.5 * (lo + hi)
        ok, st = stable(mid)
        if ok:
            lo = mid
        else:
            hi, status = mid, st
    default = load_scenario(path, [*full_controller_overrides(), *overrides]).controller.inverse_dynamics_inertia
    return {"default": default, "stable": lo, "unstable": hi, "status": status}


def stability_margins(overrides=(), workers: int | None = None, scenarios=None) -> dict[str, dict]:
    """{scenario: margin} for the thesis scenarios (see :func:`_margin_of`), one bisection per process."""
    import os
    from concurrent.futures import ProcessPoolExecutor

    paths = [p for p in sorted((SCENARIOS_DIR / "thesis").glob("*.yaml")) if scenarios is None or p.stem in scenarios]
    n = workers or os.cpu_count() or 1
    with ProcessPoolExecutor(max_workers=min(n, len(paths))) as pool:
        res = list(pool.map(_margin_of, [(str(p), tuple(overrides)) for p in paths]))
    return {p.stem: r for p, r in zip(paths, res)}


def _table_margins(margins: dict[str, dict]) -> list[str]:
    lines = ["| scenario | alpha (default) | largest alpha stable | smallest alpha unstable | gain margin on alpha |",
             "|---|---|---|---|---|"]
    for name, r in margins.items():
        how = f"error > {MARGIN_MAX_ERROR_N:g} N" if r["status"] == "ok" else r["status"]
        factor = "–" if r["unstable"] is None else f"{r['unstable'] / r['default']:.2f} ({how})"
        lines.append(f"| {name} | {r['default']:.3f} | {_fmt(r['stable'])} | {_fmt(r['unstable'])} | {factor} |")
    return lines


def _table_blocks(runs: dict[str, dict[str, dict]]) -> list[str]:
    lines = ["| scenario | block | what it is for | configuration | status | max \\|F_m\\| | RMS \\|F_m\\| | "
             "max \\|F_d−F_m\\| | ICT mean / min | CRMS 1–3 / 4 |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for name, _, block, purpose in BLOCK_CASES:
        for config, row in runs.get(f"block:{name}", {}).items():
            m = row["metrics"]
            crms = [m.get(f"motor_torque_rms_Nm.{k}") for k in range(4)]
            lines.append(
                f"| {name} | {block} | {purpose} | {config} | {row['status']} | "
                f"{_fmt(m.get('force_measured_max_N.norm'), 2)} | {_fmt(m.get('force_measured_rms_N.norm'), 2)} | "
                f"{_fmt(m.get('force_error_max_N.norm'), 2)} | {_fmt(m.get('ict_mean'), 3)} / "
                f"{_fmt(m.get('ict_min'), 3)} | {_fmt(max(crms[:3]) if crms[0] is not None else None)} / "
                f"{_fmt(crms[3])} |")
    return lines


def _table_full(rows: dict[str, dict]) -> list[str]:
    lines = [
        "| scenario | status | max \\|F_d−F_m\\| x / y / z / norm | RMS norm | max \\|F_d*−F_m\\| | max \\|F_m\\| | "
        "CRMS 1–3 / 4 | CMAX 1–3 / 4 | WMAX 1–3 / 4 | ICT mean / min | thesis |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, row in rows.items():
        m = row["metrics"]
        e = [m.get(f"force_error_max_N.{a}") for a in ("x", "y", "z", "norm")]
        crms = [m.get(f"motor_torque_rms_Nm.{k}") for k in range(4)]
        cmax = [m.get(f"motor_torque_max_Nm.{k}") for k in range(4)]
        wmax = [m.get(f"motor_speed_max_rpm.{k}") for k in range(4)]
        lines.append(
            f"| {name} | {row['status']} | {_fmt(e[0], 2)} / {_fmt(e[1], 2)} / {_fmt(e[2], 2)} / **{_fmt(e[3], 2)}** | "
            f"{_fmt(m.get('force_error_rms_N.norm'), 2)} | {_fmt(m.get('force_error_true_max_N.norm'), 2)} | "
            f"{_fmt(m.get('force_measured_max_N.norm'), 1)} | {_fmt(max(crms[:3]))} / {_fmt(crms[3])} | {_fmt(max(cmax[:3]))} / {_fmt(cmax[3])} | "
            f"{max(wmax[:3]):.0f} / {wmax[3]:.0f} | {_fmt(m.get('ict_mean'), 2)} / {_fmt(m.get('ict_min'), 2)} | "
            f"{THESIS_SAYS.get(name, '')} |")
    return lines


def _table_ablations(runs: dict[str, dict[str, dict]]) -> list[str]:
    lines = [
        "| scenario | configuration | status | max \\|F_d−F_m\\| | RMS \\|F_d−F_m\\| | max \\|F_m\\| | CRMS 1–3 / 4 | "
        "ICT mean / min |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, by_config in runs.items():
        for config in CONFIGS:
            row = by_config[config]
            m = row["metrics"]
            crms = [m.get(f"motor_torque_rms_Nm.{k}") for k in range(4)]
            reason = f" ({row['reason']})" if row["status"] != "ok" else ""
            lines.append(
                f"| {name} | {config} | {row['status']}{reason} | {_fmt(m.get('force_error_max_N.norm'), 2)} | "
                f"{_fmt(m.get('force_error_rms_N.norm'), 2)} | {_fmt(m.get('force_measured_max_N.norm'), 2)} | "
                f"{_fmt(max(crms[:3]) if crms[0] is not None else None)} / {_fmt(crms[3])} | "
                f"{_fmt(m.get('ict_mean'), 2)} / {_fmt(m.get('ict_min'), 2)} |")
    return lines


def _reading(full: dict[str, dict], runs: dict[str, dict[str, dict]]) -> list[str]:
    """Statements computed from the runs: the floors of ch. 8, the ratings, CRMS against the
    nominal torques, and what each block does on average."""
    def m(name, config, key):
        return runs[name][config]["metrics"].get(key)

    err = {n: r["metrics"]["force_error_max_N.norm"] for n, r in full.items()}
    worst = max(err, key=err.get)
    felt = full["transparency"]["metrics"]["force_measured_max_N.norm"] if "transparency" in full else None
    crms13 = {n: max(r["metrics"][f"motor_torque_rms_Nm.{k}"] for k in range(3)) for n, r in full.items()}
    crms4 = {n: r["metrics"]["motor_torque_rms_Nm.3"] for n, r in full.items()}
    peak_ok = all(r["metrics"][f"motor_torque_max_Nm.{k}"] <= r["metrics"][f"motor_torque_peak_Nm.{k}"]
                  and r["metrics"][f"motor_speed_max_rpm.{k}"] <= r["metrics"][f"motor_speed_rated_rpm.{k}"]
                  for r in full.values() for k in range(4))
    nominal = [next(iter(full.values()))["metrics"][f"motor_torque_nominal_Nm.{k}"] for k in (0, 3)]
    over = sorted(n for n in full if crms13[n] > nominal[0] or crms4[n] > nominal[1])
    over_text = [f"{n} (max |F_m| {full[n]['metrics']['force_measured_max_N.norm']:.0f} N)" for n in over]
    lines = [
        f"- Largest max |F_d − F_m| with the full controller: **{err[worst]:.2f} N** ({worst}); the thesis "
        "reports about 2 N (5 % of 40 N) on trajectory 2. Floor: ≤ 2 N on every scenario — "
        + ("met." if max(err.values()) <= 2.0 else "**not met**."),
        f"- Transparency (Z_d = 0): max |F_m| = **{_fmt(felt, 2)} N** (floor ≤ 2 N).",
        "- Every motor within its peak torque and rated speed (Fig. 2.10): " + ("yes." if peak_ok else "**no**."),
        f"- CRMS against the nominal torques ({nominal[0]} N·m motors 1–3, {nominal[1]} N·m motor 4): highest "
        f"{max(crms13.values()):.3f} N·m ({max(crms13, key=crms13.get)}) and {max(crms4.values()):.3f} N·m "
        f"({max(crms4, key=crms4.get)}). The design specification is 20 N continuous within the nominal torque: "
        "the spring scenarios (operator RMS force about 20 N by construction) stay below nominal"
        + (f"; above nominal: {', '.join(over_text)}, whose forces exceed the 20 N continuous specification for "
           "about a second — nominal is a thermal, continuous rating, the peak is the limit that matters there."
           if over else "."),
    ]
    for block in _ADDED:
        config = f"without {block}"
        gain = [m(n, config, "force_error_max_N.norm") - m(n, "full", "force_error_max_N.norm") for n in full]
        lines.append(f"- Switching {block} off changes max |F_d − F_m| by {min(gain):+.2f} to {max(gain):+.2f} N "
                     f"(mean {sum(gain) / len(gain):+.2f} N) over the six scenarios.")
    return lines


def _methods_section(overrides, workers: int | None, scenarios) -> list[str]:
    """The thesis scenarios with tau_n from methods 7, 8 and 9, at rates.dt and rates.dt / 2."""
    from haptic_sim.batch.redundancy import in_loop

    names = [n for n in in_loop.scenarios() if scenarios is None or n in scenarios]
    if not names:
        return []
    rows = in_loop.compare(workers=workers, names=names, overrides=overrides)
    finer = in_loop.compare(dt_scale=0.5, workers=workers, names=names, overrides=overrides)
    moved = in_loop.unconverged(in_loop.step_changes(rows, finer))
    failed = sum(r["status"] != "ok" for r in [*rows, *finer])
    verdict = (f"{len(moved)} figure(s) move by {in_loop.STEP_TOLERANCE:.0%} or more at dt/2 (marked): "
               + "; ".join(f"{what} ({v:.1%})" for what, v in moved) if moved else
               f"every figure moves by less than {in_loop.STEP_TOLERANCE:.0%} at dt/2")
    return ["## tau_n from methods 7, 8 and 9 (ch. 4)", "",
            "The full controller with the null-space acceleration tau_n of method 7 (saturated ICT gradient, "
            "eq. 4.58-4.59), method 8 (motor-torque norm with the theta_m spring-damper, eq. 4.60-4.66) or method 9 "
            "(the frequency-scheduled blend of both, eq. 4.67-4.77: the default, as in the tables above), selected "
            "by `controller.internal_motion_params.method` (batch/redundancy/in_loop.py), at the scenario's "
            "physics step rates.dt and at half of it (the controller period Tc kept). CRMS per motor against the "
            f"nominal 0.311 / 0.386 N·m. Step convergence: {verdict}"
            + (f"; {failed} run(s) did not finish." if failed else ".") + " Between the methods, "
            + in_loop.spread(rows), "", *in_loop.table(rows, finer), ""]


def build_results(out_md: Path, runs_dir: Path = DEFAULT_RUNS, overrides=(), workers: int | None = None,
                  resume: bool = False, scenarios=None, margins: bool = True,
                  methods: bool = True) -> dict[str, dict[str, dict]]:
    """Run every configuration of every thesis scenario (or of ``scenarios``), the block
    scenarios, (``margins``) the stability margins and (``methods``) the thesis scenarios with
    tau_n from methods 7, 8 and 9, and write the page; returns the rows."""
    all_runs = run_configurations(runs_dir, overrides, workers, resume, scenarios)
    runs = {n: r for n, r in all_runs.items() if not n.startswith("block:")}
    margin = stability_margins(overrides, workers, scenarios) if margins else {}
    method_lines = _methods_section(list(overrides), workers, scenarios) if methods else []
    fig_dir = out_md.parent / "results"
    fig_dir.mkdir(parents=True, exist_ok=True)
    full = {name: by_config["full"] for name, by_config in runs.items()}
    for name, row in full.items():
        shutil.copyfile(runs_dir / name / "full" / "runs" / row["run_id"] / "report.png", fig_dir / f"{name}.png")
    lines = [
        "# Results: the thesis' ch. 8 scenarios",
        "",
        f"Generated by `haptic-sim report` on {datetime.date.today().isoformat()} from the scenario files in "
        "`scenarios/thesis/`" + (f" with `{' '.join(overrides)}`" if overrides else "") + ". Forces in N, torques "
        "in N·m, speeds in rpm. CRMS / CMAX per motor are the RMS / max of the motor torque against the nominal "
        "(0.311 / 0.386 N·m) and peak (1.99 / 2.85 N·m) torques of Fig. 2.10; WMAX against 6230 / 3570 rpm; the "
        "controller step is its wall time per sample on the machine that generated the page. F_d is the "
        "controller's desired force (from its own estimates of P and V), F_d* the environment's force at the "
        "plant's true P and V.",
        "",
        f"## Full controller (eq. 8.2: {' + '.join(TERM_NAMES)})",
        "",
        *_table_full(full),
        "",
        "## Reading",
        "",
        *_reading(full, runs),
        "",
        "## Each block where it exists for",
        "",
        "Scenarios made for one block, with the full controller and without that block: tau_oss removes "
        "friction (the thesis scenarios have almost none: the model's pins are ball bearings), tau_n moves the "
        "median base in the null space when the task leaves it free (§4.8: end-effector held). Without tau_n "
        "the theta_m PD holds the base where it starts.",
        "",
        *_table_blocks(all_runs),
        "",
        *(["## Stability margin (tau_d's alpha)", "",
           "tau_d cancels alpha H qdd with qdd from the eq. 8.30 filter, a few ms late: positive acceleration "
           f"feedback. Bisection ({MARGIN_STEPS} steps between the default and 1) of the alpha at which each "
           "scenario goes unstable with the full controller (status not ok, or max |F_d − F_m| above "
           f"{MARGIN_MAX_ERROR_N:g} N); the gain margin is the smallest unstable alpha over the default.", "",
           *_table_margins(margin), ""] if margin else []),
        "## Ablations",
        "",
        "Each of tau_d (inverse-dynamics feedforward, §8.1.1), tau_oss (disturbance observer, §8.1.4) and "
        "tau_n (internal-motion control, §8.1.6) switched off in turn; `baseline` is tau_f with gravity "
        "compensation and the theta_m PD only. In transparency max |F_m| is the force the operator feels.",
        "",
        *_table_ablations(runs),
        "",
        *method_lines,
        "## Figures (full controller)",
        "",
    ]
    for name in full:
        lines += [f"### {name}", "", f"![{name}](results/{name}.png)", ""]
    write_text_atomic(out_md, "\n".join(lines) + "\n")
    return all_runs
