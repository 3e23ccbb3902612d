"""How the soft constraints of the haptic interface trade accuracy for cost.

For each physics timestep and equality solref/solimp, runs the two 1 s tests of the
model checks (unpowered fall, rotor-PD stand) and prints the worst equality gap, the
end-effector rotation, the motor-shaft error at the joints and the µs per mj_step.
Run: python benchmarks/constraint_settings.py
"""
from __future__ import annotations

import time

import mujoco

from haptic_sim.devices.haptic_interface.checks import _simulate
from haptic_sim.devices.haptic_interface.plant import Indices
from haptic_sim.paths import DEFAULT_MODEL

SETTINGS = [
    # (dt, solref timeconst, solimp dmin, dmax)
    (5e-4, 1e-3, 0.99, 0.999),
    (5e-4, 1e-3, 0.999, 0.9999),
    (5e-4, 1e-3, 0.9999, 0.99999),
    (5e-4, 4e-3, 0.9999, 0.99999),
    (2.5e-4, 5e-4, 0.9999, 0.99999),
    (2e-4, 4e-4, 0.99, 0.999),
    (2e-4, 4e-4, 0.9999, 0.99999),
    (1e-4, 2e-4, 0.9999, 0.99999),
]


def main() -> None:
    print(f"{'dt [s]':>8} {'solref':>7} {'dmin':>7} {'dmax':>8} | {'fall gap [m]':>12} {'rot [rad]':>9} "
          f"{'mot@q [rad]':>11} | {'stand gap':>9} | {'us/step':>7}")
    for dt, tc, dmin, dmax in SETTINGS:
        model = mujoco.MjModel.from_xml_path(str(DEFAULT_MODEL))
        model.opt.timestep = dt
        model.eq_solref[:] = (tc, 1.0)
        model.eq_solimp[:, 0], model.eq_solimp[:, 1] = dmin, dmax
        data, idx = mujoco.MjData(model), Indices(model)
        _, gap, rot, mot, _, _, _ = _simulate(model, data, idx, hold=False)
        _, sgap, _, _, _, _, _ = _simulate(model, data, idx, hold=True)
        mujoco.mj_resetDataKeyframe(model, data, 0)
        n = int(round(1.0 / dt))
        t0 = time.perf_counter()
        mujoco.mj_step(model, data, n)
        us = (time.perf_counter() - t0) / n * 1e6
        print(f"{dt:>8.2g} {tc:>7.1g} {dmin:>7} {dmax:>8} | {gap:>12.2e} {rot:>9.1e} {mot:>11.1e} | {sgap:>9.1e} | {us:>7.1f}")


if __name__ == "__main__":
    main()
