"""The 1-DOF rig's analytic plant (``device.backend: analytic``): the carriage's slide x along
the rail's axis n,

    (m_c + J_rotor / r^2) x_ddot + b x_dot = tau / r + n . F_knob + m_c (n . g)

(models/one_dof/README.md: the rotor's inertia reflected by the capstan, armature without
weight), every number read from the device's MJCF after the scenario's overrides (the
carriage's mass, the joint's armature and damping, the actuator's gear 1/r and ctrlrange,
the model's gravity), integrated by engine.analytic_plant. qpos = [x], qvel = [x_dot].
"""
from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np

from haptic_sim.engine import analytic_plant as ap
from haptic_sim.engine.jit import njit

from ..simulated import analytic_refusal, contacts_possible, poses_from_qpos

#: the integration chosen by the convergence study of models/one_dof/README.md
METHOD, N_INT = ap.RK4, 1


class OneDofDevice(NamedTuple):
    """The rig's record in an analytic plant: m = m_c + armature [kg], b [N s/m], the gear
    1/r [1/m], the axis n (3), the weight m_c (n . g) [N]."""

    m: float
    b: float
    gear: float
    axis: np.ndarray
    weight: float


@njit
def rhs(dev, x, tau, F, xdot):
    """[x_dot, x_ddot] of the module docstring's equation; always ok (0)."""
    f = dev.gear * tau[0] + dev.axis[0] * F[0] + dev.axis[1] * F[1] + dev.axis[2] * F[2] + dev.weight
    xdot[0] = x[1]
    xdot[1] = (f - dev.b * x[1]) / dev.m
    return 0


@njit
def outputs(dev, x, qpos, qvel):
    qpos[0], qvel[0] = x[0], x[1]


ap.register(OneDofDevice, rhs, outputs)


def plant(scn, model: mujoco.MjModel, data: mujoco.MjData, joint: int, carriage: int) -> ap.AnalyticPlant:
    """The scenario's analytic plant from the rig's MJCF at its keyframe (``joint`` the slide,
    ``carriage`` its body); refuses a scenario it cannot carry (contacts, MuJoCo's integrator)."""
    if scn.rates.integrator != "model":
        raise analytic_refusal(f"rates.integrator = {scn.rates.integrator!r}", "it chooses MuJoCo's integrator; the "
                               "analytic plant has its own (models/one_dof/README.md)", "remove rates.integrator")
    if contacts_possible(model):
        raise analytic_refusal(f"device.model = {scn.device.model!r}", "its geoms can make contacts, which the "
                               "slide's equation does not have", "use a model without contacts")
    dof, qadr = int(model.jnt_dofadr[joint]), int(model.jnt_qposadr[joint])
    axis = np.array(model.jnt_axis[joint], dtype=float)
    m_c = float(model.body_subtreemass[carriage])
    dev = OneDofDevice(m_c + float(model.dof_armature[dof]), float(model.dof_damping[dof]),
                       float(model.actuator_gear[0, 0]), axis, m_c * float(axis @ model.opt.gravity))
    limited = bool(model.actuator_ctrllimited[0])
    ctrl_range = model.actuator_ctrlrange[:1] if limited else np.array([[-np.inf, np.inf]])
    limits = None
    if model.jnt_limited[joint]:
        limits = (np.zeros(1, dtype=np.int64), model.jnt_range[joint, :1], model.jnt_range[joint, 1:],
                  [model.joint(joint).name])
    x0 = np.array([data.qpos[qadr], data.qvel[dof]])
    return ap.AnalyticPlant(dev, x0, scn.rates.dt, N_INT, METHOD, ctrl_range, 1, 1, limits)


def fill_poses(log, model, data, joint: int, P_column: str, axis) -> None:
    """The logged body poses from the logged knob position P = x n (``P_column`` its
    component along the axis ``axis``, 0, 1 or 2)."""
    x = log.column(P_column) / float(model.jnt_axis[joint][axis])
    qadr, qpos0 = int(model.jnt_qposadr[joint]), data.qpos.copy()

    def row(n):
        q = qpos0.copy()
        q[qadr] = x[n]
        return q

    poses_from_qpos(log, model, data, row)
