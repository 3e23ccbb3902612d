"""The S.L.O.T.H.'s analytic plant (models/sloth/README.md, "Analytic plant"): its integrator
chosen by convergence, and its cost against MuJoCo's step.

Convergence: the pick-and-place duty (scenarios/sloth/pick_place.yaml) on ``device.backend:
analytic`` with each method of engine.analytic_plant (semi-implicit Euler, midpoint, RK4) at
1 and 2 integration steps per physics step, its headline metrics (the validation's,
batch.validation.cases) against RK4 with 8 steps per dt, and the MuJoCo plant's for
comparison. Cost: the bare plant's steps (zero torque from home, compiled, one call) in µs
per simulated ms, the analytic method chosen against MuJoCo's mj_step, median and best of
the repeats.

    python benchmarks/sloth_analytic.py [--repeats 7] [--no-convergence]
"""
from __future__ import annotations

import argparse
import statistics
import time

import mujoco
import numpy as np

from haptic_sim.batch.validation.cases import METRICS
from haptic_sim.config.scenario import load_scenario
from haptic_sim.cosim import simulate
from haptic_sim.devices.sloth import analytic as A
from haptic_sim.engine import analytic_plant as ap
from haptic_sim.engine.jit import njit
from haptic_sim.engine.plant import plant_step
from haptic_sim.outputs import metrics as metrics_mod
from haptic_sim.paths import MODELS_DIR, SCENARIOS_DIR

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


@njit
def _steps(record, n):
    for _ in range(n):
        plant_step(record)


def cost(repeats: int, n: int = 4000) -> None:
    dt = 5e-4
    dev = A.device()
    pa = A.analytic_plant(dev, dt, dev.q_home)
    _steps(pa.record, 1)
    m = mujoco.MjModel.from_xml_path(str(MODELS_DIR / "sloth" / "scene.xml"))
    d = mujoco.MjData(m)
    an, mj = [], []
    for _ in range(repeats):
        pa = A.analytic_plant(dev, dt, dev.q_home)
        t0 = time.perf_counter()
        _steps(pa.record, n)
        an.append((time.perf_counter() - t0) / (n * dt * 1e3) * 1e6)
        mujoco.mj_resetDataKeyframe(m, d, 0)
        t0 = time.perf_counter()
        for _ in range(n):
            mujoco.mj_step(m, d)
        mj.append((time.perf_counter() - t0) / (n * dt * 1e3) * 1e6)
    print("| plant | µs per simulated ms, median | best |")
    print("|---|---|---|")
    print(f"| MuJoCo (mj_step, RK4, nv = {m.nv}) | {statistics.median(mj):.1f} | {min(mj):.1f} |")
    print(f"| analytic ({[k for k, v in METHODS.items() if v == A.METHOD][0]}, {A.N_INT} per dt) | "
          f"{statistics.median(an):.2f} | {min(an):.2f} |")
    print(f"MuJoCo / analytic: {statistics.median(mj) / statistics.median(an):.0f} by medians, "
          f"{min(mj) / min(an):.0f} by best runs")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=7)
    p.add_argument("--no-convergence", action="store_true")
    a = p.parse_args()
    if not a.no_convergence:
        convergence()
    cost(a.repeats)


if __name__ == "__main__":
    np.set_printoptions(precision=4)
    main()
