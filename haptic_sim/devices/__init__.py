"""Devices known to haptic-sim.

Each device is a package here with its parameters, its analytic (NumPy-only) model, its
MuJoCo-side helpers, its model checks (``checks``) and what the co-simulation loop needs
from it (``simulated``, see :mod:`haptic_sim.devices.simulated`). Adding a device means
adding a package, a name in :data:`DEVICES` and a ``device.type`` in the scenario.
"""
from __future__ import annotations

import importlib
from types import ModuleType

DEVICES = ("haptic_interface", "one_dof", "sloth")


class KinematicsError(ValueError):
    """A configuration that a device's mechanism cannot assemble (no real solution), or one
    where its kinematics are singular. The co-simulation loop reports a controller that
    raises it (its estimate left the workspace) as a diverged run; any other exception of a
    controller is a bug and propagates."""


def device_module(name: str) -> ModuleType:
    if name not in DEVICES:
        raise ValueError(f"unknown device {name!r}; known devices: {', '.join(DEVICES)}")
    pkg = importlib.import_module(f"{__name__}.{name}")
    importlib.import_module(f"{__name__}.{name}.checks")
    return pkg


def simulated_device(scn):
    """The scenario's device in the co-simulation loop (a SimulatedDevice); a device without
    an analytic plant refuses ``device.backend: analytic`` (DeviceModelError)."""
    pl = importlib.import_module(f"{__name__}.{scn.device.type}.simulated").build(scn)
    if getattr(scn.device, "backend", "mujoco") == "analytic" and pl.analytic is None:
        from .simulated import DeviceModelError
        raise DeviceModelError(f"device.backend: the {scn.device.type} device has no analytic plant; "
                               "set device.backend: mujoco")
    return pl
