"""The S.L.O.T.H.'s analytic plant's integrator chosen by convergence (models/sloth/README.md,
"Analytic plant"): the pick-and-place duty (scenarios/sloth/pick_place.yaml) on ``device.backend:
analytic`` with each method of engine.analytic_plant (semi-implicit Euler, midpoint, RK4) at
1 and 2 integration steps per physics step, its headline metrics (the validation's,
batch.validation.cases) against RK4 with 8 steps per dt, and the MuJoCo plant's for
comparison. Its cost against MuJoCo's step: ``haptic-sim bench --scenario
scenarios/sloth/pick_place.yaml --set device.backend=analytic``.

    python benchmarks/sloth_analytic.py
"""
from __future__ import annotations

import argparse

from haptic_sim.batch.validation.cases import METRICS
from haptic_sim.config.scenario import load_scenario
from haptic_sim.cosim import simulate
from haptic_sim.devices.sloth import analytic as A
from haptic_sim.engine import analytic_plant as ap
from haptic_sim.outputs import metrics as metrics_mod
from haptic_sim.paths import SCENARIOS_DIR

METHODS = {"Euler": ap.EULER, "midpoint": ap.MIDPOINT, "RK4": ap.RK4}
SCENARIO = SCENARIOS_DIR / "sloth" / "pick_place.yaml"


def _values(m: dict) -> dict[str, float]:
    out = {}
    for metric in METRICS["sloth"]:
        v = m[metric.key]
        out[metric.label] = float(v[0] if isinstance(v, list) else v)  # motor 1: the most loaded
    return out


def metrics_of(backend: str, method: int = A.METHOD, n_int: int = A.N_INT) -> dict[str, float]:
    chosen = A.METHOD, A.N_INT
    A.METHOD, A.N_INT = method, n_int
    try:
        scn = load_scenario(SCENARIO, [f"device.backend={backend}"])
        return _values(metrics_mod.compute(simulate(scn), scn))
    finally:
        A.METHOD, A.N_INT = chosen


def convergence() -> None:
    ref = metrics_of("analytic", ap.RK4, 8)
    names = list(ref)
    print("| plant | method | steps per dt | " + " | ".join(names) + " | largest change |")
    print("|---|---|---|" + "---|" * (len(names) + 1))
    rows = [("analytic", label, method, n) for label, method in METHODS.items() for n in (1, 2)]
    for plant, label, method, n_int in [*rows, ("MuJoCo", "RK4 (MJCF)", None, 1)]:
        v = metrics_of("analytic" if method is not None else "mujoco", method or A.METHOD, n_int)
        rel = [abs(v[k] - ref[k]) / abs(ref[k]) for k in names]
        print(f"| {plant} | {label} | {n_int} | " + " | ".join(f"{v[k]:.5g} ({e:.1e})" for k, e in zip(names, rel))
              + f" | {max(rel):.1e} |")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.parse_args()
    convergence()


if __name__ == "__main__":
    main()
