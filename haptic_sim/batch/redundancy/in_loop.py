"""The in-loop comparison of the redundancy methods: the six thesis scenarios of
§8.3 (scenarios/thesis/) with the full controller of eq. 8.2 (``full_controller_overrides``) and
tau_n from methods 7, 8 and 9 (``controller.internal_motion_params.method``), one row per
scenario and method: max |F_d - F_m| (per axis and its norm), CRMS per motor and the mean ICT
(outputs/metrics.py).
``dt_scale`` scales the physics step rates.dt (the controller period Tc kept), for the check
in dt. The runs go through the sweep's process pool (all cores)."""
from __future__ import annotations

from haptic_sim.batch.sweep.backends import ProcessPoolBackend, default_workers
from haptic_sim.paths import SCENARIOS_DIR

METHODS = (7, 8, 9)
#: the rows' metrics (outputs/metrics.py names)
KEYS = ("force_error_max_N", "motor_torque_rms_Nm", "ict_mean")


def scenarios() -> list[str]:
    return sorted(p.stem for p in (SCENARIOS_DIR / "thesis").glob("*.yaml"))


def in_loop_task(task: dict) -> dict:
    """One run: ``task['values']`` = scenario, method, dt_scale."""
    from haptic_sim.config.scenario import full_controller_overrides, load_scenario
    from haptic_sim.cosim import simulate
    from haptic_sim.outputs import metrics

    v = task["values"]
    base = load_scenario(SCENARIOS_DIR / "thesis" / f"{v['scenario']}.yaml")
    sets = [*full_controller_overrides(), f"controller.internal_motion_params.method={v['method']}",
            f"rates.dt={base.rates.dt * v['dt_scale']!r}"]
    scn = load_scenario(SCENARIOS_DIR / "thesis" / f"{v['scenario']}.yaml", sets)
    res = simulate(scn)
    m = metrics.compute(res, scn)
    return {"run_id": task["run_id"], **v, "status": m["status"], "reason": m.get("reason") or "",
            **{k: m.get(k) for k in KEYS}}


def compare(methods=METHODS, dt_scale: float = 1.0, workers: int | None = None, names=None) -> list[dict]:
    """The rows (scenario, method, dt_scale, status, reason, KEYS), scenarios then methods."""
    tasks = [{"run_id": f"{s}_{m}", "values": {"scenario": s, "method": m, "dt_scale": dt_scale}}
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
