"""The haptic interface in the co-simulation loop (haptic_sim.devices.simulated).

Four motors (Kollmorgen 1214 on the Delta chains, 1514 on the median base, §2.2), the
resolvers on the motor shafts, the force sensor under the knob (Fig. 2.12), the knob on
the end-effector's free joint, the closure gaps of the parallelograms as the constraint
check, and the thesis' coordinates q plus the ICT (eq. 4.34) as extra log columns.
"""
from __future__ import annotations

import mujoco
import numpy as np

from haptic_sim.devices.simulated import JointSignals, SimulatedDevice, bandwidth_of, load_plant, motor_with_overrides
from haptic_sim import signals as S
from haptic_sim.engine import motors

from . import analytic as hi_analytic
from . import friction as hi_friction
from . import redundancy_kernels as red_kern
from . import plant as hi_plant
from .constants import consts
from .params import DEFAULT as HI_PARAMS


def motor_params(scn) -> list[motors.MotorParams]:
    """Motors 1-3 are Kollmorgen 1214, motor 4 a 1514 (§2.2), with the scenario's overrides."""
    m1214 = motor_with_overrides(motors.KOLLMORGEN_1214, scn.actuators.kollmorgen_1214)
    m1514 = motor_with_overrides(motors.KOLLMORGEN_1514, scn.actuators.kollmorgen_1514)
    return [m1214, m1214, m1214, m1514]


class HapticInterface(SimulatedDevice):
    columns = (*S.THETA_1.columns(), S.THETA_M.column())
    post_columns = (S.ICT.column(),)
    force_sensor = True
    params = HI_PARAMS

    def __init__(self, scn):
        ov = scn.device.overrides

        fr = ov.friction

        def adjust(model):
            pins = [j for j in range(model.njnt) if model.joint(j).name.startswith(hi_friction.PIN_PREFIX)]
            for j in pins:
                dof = model.jnt_dofadr[j]
                if ov.frictionloss is not None:
                    model.dof_frictionloss[dof] = ov.frictionloss
                if ov.damping is not None:
                    model.dof_damping[dof] = ov.damping
                if fr.tight_pins:
                    model.dof_solref[dof] = hi_friction.solref_of(fr, scn.rates.dt)
                    model.dof_solimp[dof] = fr.solimpfriction
            if ov.payload_mass_kg:
                model.body_mass[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "end_effector")] += ov.payload_mass_kg
            if not ov.gravity:
                model.opt.gravity[:] = 0.0

        build = None
        if hi_friction.needs_spec(fr):
            def build(path):
                return hi_friction.build_model(path, fr, scn.rates.dt, scn.device.keyframe)
        self.model, self.data = m, d = load_plant(scn, adjust, build)
        update = hi_friction.FrictionUpdate(m, d, fr) if fr.active else None
        self.friction = update
        self.pre_step = None if update is None or update.empty else update
        self.idx = idx = hi_plant.Indices(m)
        self.knob = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "knob")
        jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "ee_free")
        self.ee_qadr, self.ee_dadr = int(m.jnt_qposadr[jid]), int(m.jnt_dofadr[jid])
        self.motors = motor_params(scn)
        a = scn.actuators
        self.current_bandwidth_hz = [bandwidth_of(a.kollmorgen_1214)] * 3 + [bandwidth_of(a.kollmorgen_1514)]
        if scn.device.backend == "analytic":  # the loop steps the minimal model, its buffers read as MuJoCo's
            self.analytic = pa = hi_analytic.plant(scn, m, d, idx)
            a4, a3 = np.arange(4), np.arange(3)
            self.motor_joints = JointSignals(pa, hi_analytic.MOT + a4)
            self.knob_joints = JointSignals(pa, hi_analytic.KNOB + a3)
            self.value_joints = JointSignals(pa, hi_analytic.Q + a4)
        else:
            self.motor_joints = JointSignals(d, idx.motor_q, idx.motor_dq)
            self.knob_joints = JointSignals(d, self.ee_qadr + np.arange(3), self.ee_dadr + np.arange(3))
            self.value_joints = JointSignals(d, idx.q)
            self.gap_rows = np.arange(idx.n_connect_rows)  # the parallelograms' closures
        self.values = self.value_joints.position

    def finish(self, log) -> None:
        log.data[: log.n, log.index[S.ICT.column()]] = ict_series(log)
        if self.analytic is not None:  # the MJCF's bodies along the analytic plant's logged q
            hi_analytic.fill_poses(log, self.model, self.data, self.columns)


def ict_series(log) -> np.ndarray:
    """ICT (eq. 4.34) along the plant's logged q (NaN where the kinematics fail), in one
    compiled pass (redundancy_kernels.ict_along)."""
    Q = np.stack([log.column(c) for c in HapticInterface.columns], axis=1)
    out = np.empty(len(Q))
    red_kern.ict_along(Q, consts(HI_PARAMS), out)
    return out


def build(scn) -> HapticInterface:
    return HapticInterface(scn)
