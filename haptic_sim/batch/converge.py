"""``haptic-sim converge``: is a scenario's answer the continuous system's, or its step's?

The scenario runs at its physics step dt, at dt/2 and at dt/4 (Tc unchanged, so only the
plant's integration and the current loops' sampling of it change). For each headline
metric the table gives the three values, the relative changes dt -> dt/2 and
dt/2 -> dt/4, the observed order of convergence p = log2(|m1 - m2| / |m2 - m3|) (clamped
to 1..4; 1 when the differences change sign) and the Richardson-extrapolated value
m3 + (m3 - m2) / (2^p - 1). The floor (the project's standard): halving the shipped dt
moves every metric by less than ``rel_floor`` (2 %), or by less than its absolute
tolerance where the metric itself is near zero.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from haptic_sim.config.scenario import Scenario, validate_scenario

#: (name, metrics.json path, absolute tolerance): what a result of the testbed quotes
METRICS = (
    ("max ‖F_d − F_m‖ [N]", ("force_error_max_N", "norm"), 5e-3),
    ("rms ‖F_d − F_m‖ [N]", ("force_error_rms_N", "norm"), 5e-3),
    ("max ‖F_d(true P, V) − F_m‖ [N]", ("force_error_true_max_N", "norm"), 5e-3),
    ("max ‖F_m‖ [N]", ("force_measured_max_N", "norm"), 5e-3),
    ("max |τ_m| [N·m]", ("motor_torque_max_Nm", max), 1e-3),
)
#: the same for a teleoperation run (haptic_sim.teleop.metrics); a metric a run has not (no
#: contact in free motion) is left out of the table
TELEOP_METRICS = (
    ("max master–slave error, free [m]", ("position_error_free_m", "max"), 1e-5),
    ("rms master–slave error, free [m]", ("position_error_free_m", "rms"), 1e-5),
    ("max force felt, free [N]", ("felt_force_free_max_N", float), 5e-3),
    ("max contact force [N]", ("contact_force_max_N", float), 5e-3),
    ("rms force error in contact [N]", ("force_error_contact_N", "rms"), 5e-3),
)
REL_FLOOR = 0.02


@dataclass
class Row:
    name: str
    values: tuple[float, float, float]
    abs_tol: float

    @property
    def changes(self) -> tuple[float, float]:
        m1, m2, m3 = self.values
        return (abs(m2 - m1) / max(abs(m2), 1e-300), abs(m3 - m2) / max(abs(m3), 1e-300))

    @property
    def order(self) -> float:
        m1, m2, m3 = self.values
        d1, d2 = m1 - m2, m2 - m3
        if d1 == 0.0 or d2 == 0.0 or (d1 > 0) != (d2 > 0):
            return 1.0
        return min(4.0, max(1.0, math.log2(abs(d1) / abs(d2))))

    @property
    def extrapolated(self) -> float:
        _, m2, m3 = self.values
        return m3 + (m3 - m2) / (2.0 ** self.order - 1.0)

    def meets(self, rel_floor: float = REL_FLOOR) -> bool:
        m1, m2, _ = self.values
        return abs(m2 - m1) <= max(rel_floor * abs(m2), self.abs_tol)


def _metric(m: dict, path) -> float:
    key, sub = path
    v = m.get(key)
    if v is not None:
        v = sub(v) if callable(sub) else v.get(sub)
    return math.nan if v is None else float(v)


def run_converge(scn: Scenario, progress=None) -> tuple[list[float], list[dict], list[Row]]:
    """Run scn at dt, dt/2, dt/4; returns (the steps, their metrics, the table rows)."""
    from haptic_sim.batch.worker import metrics_of

    dt0 = scn.rates.dt
    dts = [dt0, dt0 / 2, dt0 / 4]
    base = scn.model_dump(mode="json")
    runs = []
    for dt in dts:
        d = dict(base, rates=dict(base["rates"], dt=dt))
        s = validate_scenario(d, f"{scn.name} at dt = {dt:g} s")
        runs.append(metrics_of(s))
        if progress is not None:
            progress(dt, runs[-1])
    table = TELEOP_METRICS if scn.teleop is not None else METRICS
    rows = [Row(name, tuple(_metric(m, path) for m in runs), tol) for name, path, tol in table]
    rows = [r for r in rows if all(math.isfinite(v) for v in r.values)]
    return dts, runs, rows


def format_table(name: str, dts, runs, rows, rel_floor: float = REL_FLOOR) -> str:
    head = (f"{name}: " + ", ".join(f"dt = {dt * 1e3:g} ms {m['status']}" for dt, m in zip(dts, runs)) + "\n"
            f"| metric | dt = {dts[0] * 1e3:g} ms | dt/2 | dt/4 | change dt -> dt/2 | change dt/2 -> dt/4 "
            f"| order | extrapolated | < {rel_floor:.0%} |\n|---|---|---|---|---|---|---|---|---|")
    lines = [head]
    for r in rows:
        c1, c2 = r.changes
        lines.append(f"| {r.name} | {r.values[0]:.4g} | {r.values[1]:.4g} | {r.values[2]:.4g} | {c1:.2%} | {c2:.2%} "
                     f"| {r.order:.1f} | {r.extrapolated:.4g} | {'yes' if r.meets(rel_floor) else 'NO'} |")
    return "\n".join(lines)
