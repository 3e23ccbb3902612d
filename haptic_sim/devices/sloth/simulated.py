"""The S.L.O.T.H. in the co-simulation loop (haptic_sim.devices.simulated).

Three Yaskawa SGM7J-04A (the same MotorParams and current-loop model as every device,
with the scenario's ``actuators.yaskawa_sgm7j_04a`` overrides), the encoders on the motor
shafts (rotor hinges ``motor_i``, quantised by the loop's Resolver), no force sensor. The
platform is the knob: an operator trajectory, if the scenario has one, pulls it (the
virtual environments on the slave); without one the device runs on its own from the
controller's reference. Constraint check: the larger of the closure gap of the six rods
and the screw slip (seen at the carriage). With ``device.backend: analytic`` the loop steps
the joint-space model instead (analytic.py), the MJCF describing the device. Log columns: the carriage heights, the platform
tilt; after the run, the platform tracking error |P - P_ref| where the controller logs a
reference.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from haptic_sim import signals as S
from haptic_sim.engine import motors
from ..simulated import JointSignals, SimulatedDevice, bandwidth_of, load_plant, motor_with_overrides
from . import analytic as sloth_analytic
from .kinematics import home_q
from .params import DEFAULT
from .plant import Indices, screw_slip, tilt

def device_params(scn):
    """The analytic model's parameters with the scenario's lead and friction (the payload is
    the plant's only)."""
    ov = scn.device.overrides
    kw = {k: v for k, v in (("lead", ov.lead), ("b_carriage", ov.b_carriage)) if v is not None}
    motor = motor_with_overrides(motors.YASKAWA_SGM7J_04A, scn.actuators.yaskawa_sgm7j_04a)
    return replace(DEFAULT, motor=motor, **kw)


class Sloth(SimulatedDevice):
    columns = (*S.Q.columns(), S.TILT.column())
    post_columns = (S.TRACK_ERR.column(), *S.TRACK_ERR_AXES.columns())

    def __init__(self, scn):
        ov = scn.device.overrides
        self.params = p = device_params(scn)

        def adjust(model):
            idx = Indices(model)
            for e in idx.eq_screw:
                model.eq_data[e, 1] = p.screw_ratio
            for j in idx.carriage:
                model.dof_damping[model.jnt_dofadr[j]] = p.b_carriage
            model.body_mass[idx.platform] += ov.payload_mass_kg
            if not ov.gravity:
                model.opt.gravity[:] = 0.0

        self.model, self.data = m, d = load_plant(scn, adjust)
        self.idx = idx = Indices(m)
        self.knob = idx.platform
        self._ratio, self._q_home = p.screw_ratio, home_q(p)
        self.motors = [p.motor] * 3
        self.current_bandwidth_hz = [bandwidth_of(scn.actuators.yaskawa_sgm7j_04a)] * 3
        if scn.device.backend == "analytic":  # the joint-space model, its buffers read as MuJoCo's
            self.analytic = pa = sloth_analytic.plant(scn, p, m, d, idx)
            a3 = np.arange(3)
            self.motor_joints = JointSignals(pa, sloth_analytic.MOT + a3)
            self.knob_joints = JointSignals(pa, sloth_analytic.KNOB + a3)
            self.value_joints = JointSignals(pa, sloth_analytic.Q + np.arange(4))  # q and the tilt
            self.values = self.value_joints.position
            return
        self.motor_joints = JointSignals(d, idx.motor_q, idx.motor_dq)
        self.knob_joints = JointSignals(d, idx.P + np.arange(3), idx.V + np.arange(3))
        self.gap_rows = idx.connect_rows  # the six rods' closures
        q = JointSignals(d, idx.q).position
        out = np.zeros(4)

        def values():
            out[:3] = q()
            out[3] = tilt(d, idx)
            return out

        self.values = values

    def gap(self) -> float:
        """The larger of the rods' closure gap (gap_rows) and the screw slip; the analytic
        plant's (0, NaN where its state is not finite)."""
        if self.analytic is not None:
            return self.analytic.gap()
        return max(super().gap(), screw_slip(self.data, self.idx, self._ratio, self._q_home))

    def finish(self, log) -> None:
        if self.analytic is not None:  # the MJCF's bodies along the analytic plant's logged q
            sloth_analytic.fill_poses(log, self.model, self.data, self.params, self.idx)
        n = log.n
        if S.P_REF.column("x") not in log.index:
            for c in self.post_columns:
                log.data[:n, log.index[c]] = np.nan
            return
        err = np.stack([log.column(S.P.column(a)) - log.column(S.P_REF.column(a)) for a in S.AXES], axis=1)
        for i, a in enumerate(S.AXES):
            log.data[:n, log.index[S.TRACK_ERR_AXES.column(a)]] = err[:, i]
        log.data[:n, log.index[S.TRACK_ERR.column()]] = np.linalg.norm(err, axis=1)


def build(scn) -> Sloth:
    return Sloth(scn)
