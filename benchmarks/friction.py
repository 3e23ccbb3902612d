"""Friction measurements of the haptic interface (the model README, "Friction").

1. creep: the belt element on motor 4's shaft, inside the closed mechanism (no gravity, no
   operator, no controller), a torque brought to 0.5 and 0.9 tau_s in 0.2 s and held 1 s:
   shaft slip and creep speed over the last 0.5 s, per friction model and dt;
2. breakaway: the torque on motor 4 ramped at tau_s per second: the element's peak
   friction torque before the shaft slides (> 0.1 rad/s), against tau_s;
3. transparency (scenarios/thesis/transparency.yaml): max and RMS |F_m| with each
   friction configuration, the shipped controller and with tau_oss, at dt and dt/2.

Run: python benchmarks/friction.py [creep] [breakaway] [transparency] (all by default).
"""
from __future__ import annotations

import sys

import numpy as np

from haptic_sim.config.friction import FrictionSpec
from haptic_sim.config.scenario import load_scenario
from haptic_sim.cosim import simulate
from haptic_sim.devices import simulated_device
from haptic_sim.devices.haptic_interface import friction_rig as rig
from haptic_sim.outputs.metrics import compute

F = "device.overrides.friction"
TRANSPARENCY = "scenarios/thesis/transparency.yaml"
MUJOCO_DEFAULT = [f"{F}.solreffriction=[0.02,1]", f"{F}.solimpfriction=[0.9,0.95,0.001,0.5,2]"]
BELT_MODELS = {
    "constraint (2 dt, 0.9999)": [f"{F}.belt.model=constraint"],
    "constraint, MuJoCo default": [f"{F}.belt.model=constraint", *MUJOCO_DEFAULT],
    "LuGre (zeta 0.1)": [f"{F}.belt.model=lugre"],
    "LuGre (zeta 0.02)": [f"{F}.belt.model=lugre", f"{F}.belt.lugre_damping_ratio=0.02"],
}
STAGES = ("gear_34", "gear_56", "belt")


def _stages(model, *extra):
    return [f"{F}.{s}.model={model}" for s in STAGES] + [f"{F}.{s}.{e}" for s in STAGES for e in extra]


TRANSPARENCY_CASES = {
    "pins: constant frictionloss (as today)": [],
    "pins: constant, tight solref": [f"{F}.tight_pins=true"],
    "+ journal friction at the pins": [f"{F}.pins.journal=true"],
    "stages: Stribeck constraints": _stages("constraint"),
    "stages: LuGre (zeta 0.02)": _stages("lugre", "lugre_damping_ratio=0.02"),
    "journal + Stribeck constraints": [f"{F}.pins.journal=true", *_stages("constraint")],
    "journal + LuGre (zeta 0.02)": [f"{F}.pins.journal=true", *_stages("lugre", "lugre_damping_ratio=0.02")],
}
CONTROLLERS = {"shipped": [], "with tau_oss": ["controller.disturbance_observer=true"]}
DTS = (5e-4, 2.5e-4)


def bench(overrides, dt):
    """The friction bench: the device without gravity, operator or controller."""
    return simulated_device(load_scenario(TRANSPARENCY, ["device.overrides.gravity=false", "operator=null",
                                                         f"rates.dt={dt}", *overrides]))


def creep() -> None:
    tau_s = FrictionSpec().belt.static_Nm
    print(f"creep: belt element, tau_s = {tau_s * 1e3:.1f} mN m, torque held on motor 4")
    print(f"{'model':28s} {'dt [ms]':>7} | {'slip 0.5 [rad]':>14} {'creep 0.5 [rad/s]':>17} | "
          f"{'slip 0.9 [rad]':>14} {'creep 0.9 [rad/s]':>17}")
    for name, ov in BELT_MODELS.items():
        for dt in DTS:
            h5, h9 = (rig.hold(bench(ov, dt), 3, f * tau_s) for f in (0.5, 0.9))
            print(f"{name:28s} {dt * 1e3:7.3g} | {h5.slip:14.3e} {h5.creep:17.3e} | {h9.slip:14.3e} {h9.creep:17.3e}")


def breakaway() -> None:
    tau_s = FrictionSpec().belt.static_Nm
    print(f"breakaway: belt element, ramp {tau_s * 1e3:.1f} mN m/s on motor 4, sliding = |omega| > 0.1 rad/s")
    print(f"{'model':28s} {'dt [ms]':>7} | {'peak friction / tau_s':>21} {'applied then / tau_s':>20}")
    for name, ov in BELT_MODELS.items():
        for dt in DTS:
            b = rig.breakaway(bench(ov, dt), 3, "belt", tau_s, 2 * tau_s, 0.1)
            print(f"{name:28s} {dt * 1e3:7.3g} | {b.tau / tau_s:21.4f} {b.applied / tau_s:20.4f}"
                  + ("" if b.slid else "  (did not slide)"))


def transparency() -> None:
    print("transparency: max |F_m| [N] (RMS) at dt, dt/2, change")
    for cname, cov in CONTROLLERS.items():
        for name, ov in TRANSPARENCY_CASES.items():
            cells = []
            for dt in DTS:
                scn = load_scenario(TRANSPARENCY, [*ov, *cov, f"rates.dt={dt}", "logging.rrd=false"])
                result = simulate(scn)
                m = compute(result, scn)
                cells.append((m["force_measured_max_N"]["norm"], m["force_error_rms_N"]["norm"], result.status))
            change = abs(cells[1][0] - cells[0][0]) / cells[1][0]
            print(f"{cname:13s} {name:40s} | " + " | ".join(f"{a:.3f} ({b:.3f}) {s}" for a, b, s in cells)
                  + f" | {100 * change:.2f} %", flush=True)


def main(argv) -> None:
    parts = argv or ["creep", "breakaway", "transparency"]
    for part in parts:
        {"creep": creep, "breakaway": breakaway, "transparency": transparency}[part]()
        print()


if __name__ == "__main__":
    main(sys.argv[1:])
