"""The plant the co-simulation loop steps, as its compiled kernels see it (haptic_sim.loop_kernels,
haptic_sim.compiled_loop): three functions of the plant's record, a NamedTuple the loop holds
in ``Loop.plant`` (haptic_sim.loop_state):

- :func:`plant_step` (one physics step of the loop's dt, on the inputs the loop wrote into
  the plant's buffers: ``ctrl``, the knob force);
- :func:`plant_time` (the plant's own time [s], behind the schedule where it reset);
- :func:`plant_gap` (the largest constraint violation [m] of the last step; NaN where the
  state is not finite).

Each is resolved by the record's type when a kernel is compiled (numba.extending.overload):
the MuJoCo record (loop_state.MuJoCo) in haptic_sim.mujoco_plant, the analytic plants'
(engine.analytic_plant.Analytic) in engine.analytic_plant. A kernel typed on one record
compiles that plant's code only, and is cached per record type like any other argument.
``struct`` is what the compiled samples read of the plant beyond its record (MuJoCo: mjData's
field offsets and the constraint rows of the gap; compiled_loop.Struct); an analytic plant
needs none of it.

Called from Python (a kernel's ``py_func``), these stubs raise: the Python side of a plant
is its object (haptic_sim.mujoco_plant.MujocoPlant, engine.analytic_plant.AnalyticPlant).
"""
from __future__ import annotations

from numba import types


def plant_step(plant):
    """One physics step of the plant of record ``plant`` (compiled code only)."""
    raise NotImplementedError("plant_step is compiled: call it from a kernel")


def plant_time(plant, struct):
    """The plant's time [s] (compiled code only)."""
    raise NotImplementedError("plant_time is compiled: call it from a kernel")


def plant_gap(plant, struct):
    """The plant's largest constraint violation [m] of the last step (compiled code only)."""
    raise NotImplementedError("plant_gap is compiled: call it from a kernel")


def is_record(typ, cls) -> bool:
    """Whether the numba type ``typ`` is that of a record of the NamedTuple class ``cls``."""
    return isinstance(typ, types.BaseNamedTuple) and typ.instance_class is cls
