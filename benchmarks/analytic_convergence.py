"""The analytic plant's integrator chosen by convergence (models/haptic_interface/README.md,
"Analytic plant"): a scenario on ``device.backend: analytic`` with each method (semi-implicit
Euler, midpoint, RK4) at 1, 2 and 4 integration steps per physics step (the loop's grid, the
hand's force and the current loops, unchanged), and its headline metrics (batch.converge.METRICS)
against the finest RK4 run; then the loop's own dt halved (haptic-sim converge on the backend).

    python benchmarks/analytic_convergence.py scenarios/thesis/spring_traj1.yaml --full
"""
from __future__ import annotations

import argparse
import math

from haptic_sim.batch.converge import METRICS, _metric
from haptic_sim.config.controller import full_controller_overrides
from haptic_sim.config.scenario import load_scenario
from haptic_sim.cosim import simulate
from haptic_sim.devices.haptic_interface import analytic as hi_analytic
from haptic_sim.engine import analytic_plant as ap
from haptic_sim.outputs import metrics as metrics_mod

METHODS = {"Euler": ap.EULER, "midpoint": ap.MIDPOINT, "RK4": ap.RK4}


def metrics_of(scn, method: int, n_int: int) -> list[float]:
    hi_analytic.METHOD, hi_analytic.N_INT = method, n_int
    m = metrics_mod.compute(simulate(scn), scn)
    return [_metric(m, path) for _, path, _ in METRICS]


def main() -> None:
    ap_ = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap_.add_argument("scenario")
    ap_.add_argument("--full", action="store_true", help="the full controller (every block of eq. 8.2)")
    ap_.add_argument("--set", action="append", default=[])
    a = ap_.parse_args()
    sets = ["device.backend=analytic", *(full_controller_overrides() if a.full else ()), *a.set]
    scn = load_scenario(a.scenario, sets)
    chosen = (hi_analytic.METHOD, hi_analytic.N_INT)
    ref = metrics_of(scn, ap.RK4, 8)
    names = [n for n, _, _ in METRICS]
    print(f"{scn.name} ({' '.join(sets)}), dt = {scn.rates.dt:g} s; largest relative change of a metric "
          "against RK4 with 8 steps per dt:")
    print("| method | steps per dt | " + " | ".join(names) + " | largest |")
    print("|---|---|" + "---|" * (len(names) + 1))
    for label, method in METHODS.items():
        for n_int in (1, 2, 4):
            v = metrics_of(scn, method, n_int)
            rel = [abs(x - r) / abs(r) if r else math.nan for x, r in zip(v, ref)]
            print(f"| {label} | {n_int} | " + " | ".join(f"{x:.5g} ({e:.1e})" for x, e in zip(v, rel))
                  + f" | {max(rel):.1e} |")
    hi_analytic.METHOD, hi_analytic.N_INT = chosen


if __name__ == "__main__":
    main()
