"""The in-loop comparison of the redundancy methods: the six thesis scenarios of
§8.3 (scenarios/thesis/) with the full controller of eq. 8.2 (``full_controller_overrides``) and
tau_n from methods 7, 8 and 9 (``controller.internal_motion_params.method``), one row per
scenario and method: max |F_d - F_m| (per axis and its norm), CRMS per motor and the mean ICT
(outputs/metrics.py).
``dt_scale`` scales the physics step rates.dt (the controller period Tc kept), for the check
in dt. The runs go through the sweep's process pool (all cores). Its table is on
docs/redundancy.md (``haptic-sim redundancy --docs``) and docs/results.md (``haptic-sim report``).
"""
from __future__ import annotations

from haptic_sim.batch.sweep.backends import ProcessPoolBackend, default_workers
from haptic_sim.paths import SCENARIOS_DIR

METHODS = (7, 8, 9)
#: the rows' metrics (outputs/metrics.py names)
KEYS = ("force_error_max_N", "motor_torque_rms_Nm", "ict_mean")
#: a figure that moves by this much (relative) or more on halving rates.dt is not converged
STEP_TOLERANCE = 0.02


def scenarios() -> list[str]:
    return sorted(p.stem for p in (SCENARIOS_DIR / "thesis").glob("*.yaml"))


def in_loop_task(task: dict) -> dict:
    """One run: ``task['values']`` = scenario, method, dt_scale; ``task['overrides']``: --set
    overrides applied before the method's."""
    from haptic_sim.config.scenario import full_controller_overrides, load_scenario
    from haptic_sim.cosim import simulate
    from haptic_sim.outputs import metrics

    v = task["values"]
    path = SCENARIOS_DIR / "thesis" / f"{v['scenario']}.yaml"
    given = [*full_controller_overrides(), *task.get("overrides", ())]
    base = load_scenario(path, given)
    sets = [*given, f"controller.internal_motion_params.method={v['method']}",
            f"rates.dt={base.rates.dt * v['dt_scale']!r}"]
    scn = load_scenario(path, sets)
    res = simulate(scn)
    m = metrics.compute(res, scn)
    return {"run_id": task["run_id"], **v, "status": m["status"], "reason": m.get("reason") or "",
            **{k: m.get(k) for k in KEYS}}


def compare(methods=METHODS, dt_scale: float = 1.0, workers: int | None = None, names=None,
            overrides=()) -> list[dict]:
    """The rows (scenario, method, dt_scale, status, reason, KEYS), scenarios then methods."""
    tasks = [{"run_id": f"{s}_{m}", "values": {"scenario": s, "method": m, "dt_scale": dt_scale},
              "overrides": list(overrides)}
             for s in (names or scenarios()) for m in methods]
    rows = {}

    def on_row(row):
        rows[row["run_id"]] = row if "scenario" in row else {"run_id": row["run_id"], **row["values"],
                                                             "status": "failed", "reason": row["reason"]}

    backend = ProcessPoolBackend(min(workers or default_workers(), len(tasks)), task_fn=in_loop_task)
    try:
        backend.run(tasks, on_row)
    finally:
        backend.close()
    return [rows[t["run_id"]] for t in tasks]


def _relative(a, b) -> float:
    """|a - b| / |b|, the largest over a list's components; a force's by its norm."""
    if isinstance(a, (list, tuple)):
        return max(_relative(x, y) for x, y in zip(a, b))
    if isinstance(a, dict):
        a, b = a["norm"], b["norm"]
    return abs(a - b) / abs(b) if b else abs(a - b)


def step_changes(rows, finer) -> dict[tuple[str, int], dict[str, float]]:
    """{(scenario, method): {key: relative change from dt to dt/2}} of the rows ok at both steps."""
    return {(a["scenario"], a["method"]): {k: _relative(a[k], b[k]) for k in KEYS}
            for a, b in zip(rows, finer) if a["status"] == "ok" and b["status"] == "ok"}


def unconverged(changes, tolerance: float = STEP_TOLERANCE) -> list[tuple[str, float]]:
    """(what, change) of each figure that moves by ``tolerance`` or more on halving the step."""
    return [(f"in the loop, {k} of method {m} on {s}", v) for (s, m), ch in changes.items() for k, v in ch.items()
            if not v < tolerance]


def _cell(text: str, change: float, tolerance: float) -> str:
    return text + (f" (moves {change:.1%})" if not change < tolerance else "")


def table(rows, finer, tolerance: float = STEP_TOLERANCE) -> list[str]:
    """The markdown table of ``rows`` (at dt) against ``finer`` (at dt/2): per scenario and
    method, max |F_d - F_m|, CRMS per motor, mean ICT, each marked where it moves by
    ``tolerance`` or more, and the largest change."""
    changes = step_changes(rows, finer)
    out = ["| scenario | method | status | max \\|F_d - F_m\\| [N] | CRMS motors 1 / 2 / 3 / 4 [N m] | ICT mean | "
           "largest change at dt/2 |", "|---|---|---|---|---|---|---|"]
    for a, b in zip(rows, finer):
        ch = changes.get((a["scenario"], a["method"]))
        if ch is None:
            bad = a if a["status"] != "ok" else b
            step = "dt" if bad is a else "dt/2"
            out.append(f"| {a['scenario']} | {a['method']} | {bad['status']} at {step}: {bad['reason']} | | | | |")
            continue
        cells = {"force_error_max_N": f"{a['force_error_max_N']['norm']:.3f}",
                 "motor_torque_rms_Nm": " / ".join(f"{x:.3g}" for x in a["motor_torque_rms_Nm"]),
                 "ict_mean": f"{a['ict_mean']:.3f}"}
        marked = " | ".join(_cell(cells[k], ch[k], tolerance) for k in KEYS)
        out.append(f"| {a['scenario']} | {a['method']} | ok | {marked} | {max(ch.values()):.1%} |")
    return out


def spread(rows) -> str:
    """The largest difference between the methods' force errors on one scenario, in words."""
    by = {}
    for r in rows:
        if r["status"] == "ok":
            by.setdefault(r["scenario"], []).append(r["force_error_max_N"]["norm"])
    if not by:
        return "no run finished."
    name = max(by, key=lambda k: max(by[k]) - min(by[k]))
    return (f"the largest difference between the methods' max |F_d - F_m| on one scenario is "
            f"{max(by[name]) - min(by[name]):.3f} N ({name}).")
