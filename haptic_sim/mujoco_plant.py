"""MuJoCo as the plant of the co-simulation loop (``device.backend: mujoco``): the compiled
plant functions of haptic_sim.engine.plant on its record (loop_state.MuJoCo: the C
mj_step and the bindings' structs, haptic_sim.mujoco_c), and its Python side
(:class:`MujocoPlant`): the step through the bindings, the guard on MuJoCo's arena, the
device's pre-step, and what the compiled samples read of mjData.
"""
from __future__ import annotations

import mujoco
import numpy as np
from numba.extending import overload

from haptic_sim import mujoco_c
from haptic_sim.devices.simulated import contacts_possible, largest_abs
from haptic_sim.engine.plant import is_record, plant_gap, plant_step, plant_time
from haptic_sim.loop_state import MuJoCo

#: the part of MuJoCo's arena a run may have used (MjData.maxuse_arena) for its steps to run
#: compiled: the compiled step cannot turn a fatal MuJoCo error, its arena full, into
#: mujoco.FatalError (haptic_sim.mujoco_c), so past it the bindings' mj_step takes over
ARENA_COMPILED = 0.5


@overload(plant_step)
def _plant_step(plant):
    if is_record(plant, MuJoCo):
        return lambda plant: mujoco_c.step(plant.step, plant.model, plant.data)
    return None


@overload(plant_time)
def _plant_time(plant, struct):
    if is_record(plant, MuJoCo):
        return lambda plant, struct: mujoco_c.time_of(plant.data, struct.fields)
    return None


@overload(plant_gap)
def _plant_gap(plant, struct):
    if is_record(plant, MuJoCo):
        return lambda plant, struct: largest_abs(mujoco_c.efc_pos(plant.data, struct.fields, struct.n_rows),
                                                 struct.gap_rows)
    return None


class MujocoPlant:
    """A device's MuJoCo model and data as the loop's plant (devices.simulated.SimulatedDevice
    ``model``, ``data``, ``pre_step``, ``gap``): its record, MuJoCo's buffers the loop reads
    and writes (qpos, qvel, ctrl, actuator_force, the knob's row of xfrc_applied), and
    ``limits`` None (the stability monitor reads the model's joint limits)."""

    limits = None

    def __init__(self, pl):
        self.model, self.data = m, d = pl.model, pl.data
        self.pre_step, self._gap, self.gap_rows = pl.pre_step, pl.gap, pl.gap_rows
        self.record = MuJoCo(*mujoco_c.addresses(m, d))
        self.qpos, self.qvel, self.ctrl, self.actuator_force = d.qpos, d.qvel, d.ctrl, d.actuator_force
        self.arena_compiled = ARENA_COMPILED * m.narena if mujoco_c.MJ_STEP else 0  # 0: never compiled

    def knob_force(self, knob: int) -> np.ndarray:
        """The knob body's row of xfrc_applied (force part): where the hand's force goes."""
        return self.data.xfrc_applied[knob, :3]

    def time(self) -> float:
        return self.data.time

    def gap(self) -> float:
        """The device's constraint check (SimulatedDevice.gap)."""
        return self._gap()

    def step(self) -> None:
        """One physics step through the bindings (a fatal error raises mujoco.FatalError),
        after the device's pre-step."""
        if self.pre_step is not None:
            self.pre_step()
        mujoco.mj_step(self.model, self.data)

    def can_step_compiled(self) -> bool:
        """Whether the next steps may run compiled: no pre-step, the arena below ARENA_COMPILED."""
        return self.pre_step is None and self.data.maxuse_arena < self.arena_compiled

    def compiled_struct(self):
        """(mjData's field offsets, the gap's constraint rows) for the compiled samples
        (mujoco_c.data_fields), or None where they cannot step it: no C mj_step, a
        pre-step, a model that can make contacts (the arena guard is checked between
        compiled calls only, so a call must not be able to fill the arena), fields not found."""
        if not mujoco_c.MJ_STEP or self.pre_step is not None or contacts_possible(self.model):
            return None
        fields = mujoco_c.data_fields(self.data)
        return None if fields is None else (fields, self.gap_rows)
