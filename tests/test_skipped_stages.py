"""The robot files switch off MuJoCo stages they have no use for (collision, the constraint-island
search: haptic_interface.mjcf.DISABLED, sloth.mjcf.STANDALONE_DISABLED). Skipping them must not
change the physics: with the stages on again the same torques give the same trajectory, to
the bit. The S.L.O.T.H.'s spec that larger scenes attach (the teleoperation slave adds a
probe and a block that collide) keeps them on."""
import copy

import mujoco
import numpy as np
import pytest

from haptic_sim.devices.sloth import mjcf as sloth_mjcf
from haptic_sim.paths import MODELS_DIR

SKIPPED = mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_ISLAND


def _trajectory(model: mujoco.MjModel, steps: int = 400) -> np.ndarray:
    """qpos after ``steps`` physics steps from keyframe 0 under sinusoidal motor torques."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    amplitude = 0.05 * model.actuator_ctrlrange[:, 1]
    for k in range(steps):
        data.ctrl[:] = amplitude * np.sin(2 * np.pi * 3.0 * k * model.opt.timestep + np.arange(model.nu))
        mujoco.mj_step(model, data)
    return data.qpos.copy()


@pytest.mark.parametrize("device", ["haptic_interface", "sloth"])
def test_skipped_stages_change_nothing(device):
    shipped = mujoco.MjModel.from_xml_path(str(MODELS_DIR / device / "scene.xml"))
    assert shipped.opt.disableflags & SKIPPED == SKIPPED
    on = copy.copy(shipped)
    on.opt.disableflags &= ~SKIPPED
    assert np.array_equal(_trajectory(shipped), _trajectory(on))


def test_attachable_sloth_spec_keeps_collision():
    assert not sloth_mjcf.build_spec().compile().opt.disableflags & SKIPPED
