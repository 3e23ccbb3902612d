"""The 1-DOF reference rig in the co-simulation loop (haptic_sim.devices.simulated).

One Kollmorgen 1214 (the same MotorParams and current-loop model as the haptic
interface's Delta motors, with the scenario's ``actuators.kollmorgen_1214`` overrides),
its encoder on the motor shaft (theta_mot = x / r, quantised by the loop's
:class:`haptic_sim.engine.sensors.Resolver`), no force sensor, no closed chains. The knob is
the handle on the carriage; P = x axis.
"""
from __future__ import annotations

import mujoco

from haptic_sim.engine import motors
from ..simulated import JointSignals, SimulatedDevice, bandwidth_of, load_plant, motor_with_overrides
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
        self.motor_joints = JointSignals(d, [qadr], [dadr], 1.0 / p.capstan_radius_m)  # capstan: theta_mot = x / r
        self.knob_joints = JointSignals(d, [qadr] * 3, [dadr] * 3, p.axis)  # P = axis x


def build(scn) -> OneDof:
    return OneDof(scn)
