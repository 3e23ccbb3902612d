"""The 1-DOF reference rig in the co-simulation loop (haptic_sim.devices.simulated).

One Kollmorgen 1214 (the same MotorParams and current-loop model as the haptic
interface's Delta motors, with the scenario's ``actuators.kollmorgen_1214`` overrides),
its encoder on the motor shaft (theta_mot = x / r, quantised by the loop's
:class:`haptic_sim.engine.sensors.Resolver`), no force sensor, no closed chains. The knob is
the handle on the carriage; P = x axis.
"""
from __future__ import annotations

import mujoco
import numpy as np

from haptic_sim import signals as S
from haptic_sim.engine import motors
from ..simulated import JointSignals, SimulatedDevice, bandwidth_of, load_plant, motor_with_overrides
from . import analytic as one_dof_analytic
from .params import DEFAULT


class OneDof(SimulatedDevice):
    params = DEFAULT

    def __init__(self, scn):
        ov = scn.device.overrides
        p = self.params

        def adjust(model):
            carriage = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "carriage")
            dof = model.jnt_dofadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "x")]
            if ov.carriage_mass_kg is not None:
                model.body_mass[carriage] = ov.carriage_mass_kg
            if ov.damping_Ns_per_m is not None:
                model.dof_damping[dof] = ov.damping_Ns_per_m
            if not ov.gravity:
                model.opt.gravity[:] = 0.0

        self.model, self.data = m, d = load_plant(scn, adjust)
        jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "x")
        self.knob = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "handle")
        self.motors = [motor_with_overrides(motors.KOLLMORGEN_1214, scn.actuators.kollmorgen_1214)]
        self.current_bandwidth_hz = [bandwidth_of(scn.actuators.kollmorgen_1214)]
        qadr, dadr = int(m.jnt_qposadr[jid]), int(m.jnt_dofadr[jid])
        self.joint, buffers = jid, d
        if scn.device.backend == "analytic":  # the slide's equation, its x read as MuJoCo's
            carriage = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "carriage")
            self.analytic = buffers = one_dof_analytic.plant(scn, m, d, jid, carriage)
            qadr = dadr = 0
        self.motor_joints = JointSignals(buffers, [qadr], [dadr], 1.0 / p.capstan_radius_m)  # theta_mot = x / r
        self.knob_joints = JointSignals(buffers, [qadr] * 3, [dadr] * 3, p.axis)  # P = axis x

    def finish(self, log) -> None:
        if self.analytic is not None:  # the MJCF's bodies along the analytic plant's logged x
            axis = int(np.argmax(np.abs(self.params.axis)))
            one_dof_analytic.fill_poses(log, self.model, self.data, self.joint, S.P.column("xyz"[axis]), axis)


def build(scn) -> OneDof:
    return OneDof(scn)
