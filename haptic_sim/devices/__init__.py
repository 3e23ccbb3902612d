"""Devices known to haptic-sim.

Each device is a package here with its parameters, its analytic (NumPy-only) model, its
MJCF generator, its MuJoCo-side helpers (``plant``) and its model checks (``checks``).
Adding a device means adding a package and a name in :data:`DEVICES`.
"""
from __future__ import annotations

import importlib
from types import ModuleType

DEVICES = ("haptic_interface",)


def device_module(name: str) -> ModuleType:
    if name not in DEVICES:
        raise ValueError(f"unknown device {name!r}; known devices: {', '.join(DEVICES)}")
    pkg = importlib.import_module(f"{__name__}.{name}")
    importlib.import_module(f"{__name__}.{name}.checks")
    return pkg
