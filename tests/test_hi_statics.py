"""Gravity torques (eq. 5.18-5.21) and the motor-torque map (5.30-5.37) against the plant."""
import mujoco
import numpy as np
import pytest

from haptic_sim.devices.haptic_interface import statics
from haptic_sim.devices.haptic_interface import transmission as tr
from haptic_sim.devices.haptic_interface.checks import random_configurations
from haptic_sim.devices.haptic_interface.plant import Indices, set_configuration
from haptic_sim.paths import DEFAULT_MODEL


@pytest.fixture(scope="module")
def plant():
    m = mujoco.MjModel.from_xml_path(str(DEFAULT_MODEL))
    return m, mujoco.MjData(m), Indices(m)


def test_gravity_torques_are_gradient_of_plant_potential(plant):
    """Q_g = dU/dq with U = sum m g z over the MJCF bodies (central differences, h = 1e-6)."""
    m, d, _ = plant

    def U(q):
        set_configuration(m, d, q)
        return m.opt.gravity[2] * -1 * float(np.sum(m.body_mass * d.xipos[:, 2]))

    h = 1e-6
    for q in random_configurations(10, seed=11):
        fd = np.array([(U(q + h * e) - U(q - h * e)) / (2 * h) for e in np.eye(4)])
        assert np.allclose(statics.gravity_torques(q), fd, rtol=1e-7, atol=1e-9)


def test_gravity_compensation_holds_the_plant(plant):
    """tau = T_v^-T Q_g holds the unfricted plant still: after 0.1 s the drift is < 1e-4 of the
    uncompensated fall (½ |q̈_0| t², which is ~0.2 rad)."""
    m, d, idx = plant
    friction = m.dof_frictionloss.copy()
    m.dof_frictionloss[:] = 0.0
    try:
        for q in random_configurations(4, seed=5):
            set_configuration(m, d, q)
            d.ctrl[:] = 0.0
            mujoco.mj_forward(m, d)
            fall = 0.5 * np.abs(d.qacc[idx.dq]).max() * 0.1**2
            d.ctrl[:] = tr.motor_torques(statics.gravity_torques(q), q)
            mujoco.mj_step(m, d, int(round(0.1 / m.opt.timestep)))
            assert np.abs(d.qpos[idx.q] - q).max() < 1e-4 * fall
    finally:
        m.dof_frictionloss[:] = friction
