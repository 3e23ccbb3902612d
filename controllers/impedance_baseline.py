"""Impedance controller of the haptic interface (thesis §8.1, eq. 8.2-8.3, Fig. 8.4-8.5).

tau_m = tau_f + tau_d + tau_oss + tau_n                                   (eq. 8.2)

tau_f = T^-1 J^T [PID(F_d - F_m) + F_d]     impedance PID with feedforward (eq. 8.3)
tau_d = T^-1 (H qdd + C qd + G)             inverse-dynamics feedforward (§8.1.1), or
        T^-1 Q_g(q)                         gravity compensation alone (eq. 5.19-5.21)
tau_oss                                     torque disturbance observer (§8.1.4)
tau_n = T^-1 H_hat qdd_n                    internal-motion control (§8.1.6, eq. 8.27,
                                            controllers.internal_motion), or the placeholder
        T^-1 N (K_m (theta_m,ref - theta_m) - D_m dtheta_m),  N = I - J^T (J J^T)^-1 J,
        a theta_m PD kept out of the end-effector force
i_ref = tau_m / K_t

with T^-1 = T_v^-T the virtual-work map of eq. 5.30-5.37, q from the resolvers through the
transmission (eq. 3.30-3.38 inverted), F_d from the virtual environment at the estimated P
and dP/dt. Every block is switchable and every contribution is exposed per motor as the
signals tau_f_k_Nm, tau_d_k_Nm, tau_oss_k_Nm, tau_n_k_Nm (their sum is tau_m before the
current clamp).
"""
from __future__ import annotations

import numpy as np

from haptic_sim.blocks import DiscreteLTI
from haptic_sim.devices.haptic_interface import dynamics as D
from haptic_sim.devices.haptic_interface import kinematics as K
from haptic_sim.devices.haptic_interface import statics
from haptic_sim.devices.haptic_interface import transmission as tr
from haptic_sim.devices.haptic_interface.params import DEFAULT, HapticInterfaceParams

from .base import Reading
from .internal_motion import InternalMotionControl, InternalMotionGains
from .observers import TorqueDisturbanceObserver

AXES = ("x", "y", "z")
CONTRIBUTIONS = ("tau_f", "tau_d", "tau_oss", "tau_n")
"""The terms of eq. 8.2, logged per motor as <name>_<k>_Nm."""


class ImpedanceBaseline:
    def __init__(self, environment, Kt, Tc: float = 1e-3, Kp: float = 1.0, Ki: float = 0.0, Kd: float = 0.0,
                 Tf: float = 1e-3, discretisation: str = "tustin", feedforward: bool = True,
                 gravity_compensation: bool = True, theta_m_ref: float = np.radians(77.5),
                 theta_m_Kp: float = 2.0, theta_m_Kd: float = 0.05, velocity_filter_hz: float = 100.0,
                 inverse_dynamics: bool = False, disturbance_observer: bool = False, dob_T_f: float = 1e-3,
                 force_control: bool = True, internal_motion: InternalMotionGains | None = None,
                 i_max=None, params: HapticInterfaceParams = DEFAULT):
        self.Tc = Tc
        self.env = environment
        self.Kt = np.asarray(Kt, dtype=float)
        self.i_max = None if i_max is None else np.asarray(i_max, dtype=float)
        self._i_min = None if i_max is None else -self.i_max
        self.p = params
        self.force_control = force_control
        self.ff = 1.0 if feedforward else 0.0
        self.gravity = gravity_compensation
        self.theta_m_ref, self.Km, self.Dm = theta_m_ref, theta_m_Kp, theta_m_Kd
        self.pid = DiscreteLTI.pid(Kp, Ki, Kd, Tf, Tc, n=3, method=discretisation)
        # dq/dt from the resolvers: the second-order filter of eq. 8.30 (r = 0.7), Tustin (8.33)
        self.deriv = DiscreteLTI.velocity_filter(velocity_filter_hz, 0.7, Tc, n=4, method="tustin")
        self.id_ff = inverse_dynamics
        self.dob = TorqueDisturbanceObserver(dob_T_f, Tc, n=4) if disturbance_observer else None
        self.im = None if internal_motion is None else InternalMotionControl(internal_motion, Tc, params)
        # d^2q/dt^2 from the same filter (s^2 F(s)), for the blocks that need the dynamics
        self.accel = (DiscreteLTI.velocity_filter(velocity_filter_hz, 0.7, Tc, n=4, method="tustin", derivative=2)
                      if self.id_ff or self.dob is not None or self.im is not None else None)
        self.signal_names = (
            *(f"F_d_{a}_N" for a in AXES),
            *(f"P_est_{a}_m" for a in AXES),
            *(f"tau_cmd_{k}_Nm" for k in range(1, 5)),
            *(f"{c}_{k}_Nm" for c in CONTRIBUTIONS for k in range(1, 5)),
            *(() if self.im is None else self.im.signal_names),
        )
        self._tau_prev = np.zeros(4)
        self._tau_oss = np.zeros(4)
        self._sig = np.zeros(len(self.signal_names))

    def reset(self, reading: Reading) -> None:
        q = tr.joint_angles(reading.theta_mot, self.p)
        self.pid.reset()
        self.deriv.reset(q)  # at rest at q: the steady state of the filter for a constant input
        if self.accel is not None:
            self.accel.reset(q)
        if self.dob is not None:
            self.dob.reset()
        if self.im is not None:
            self.im.reset()
        self._tau_prev[:] = 0.0

    def step(self, reading: Reading) -> np.ndarray:
        """One sample. The small linear algebra is done on floats: at this size NumPy's
        per-call overhead costs more than the arithmetic (the loop runs at 1 kHz)."""
        p = self.p
        q = tr.joint_angles(reading.theta_mot, p)
        qd = self.deriv.step(q).tolist()
        pose = K.dk(q, p)
        J = K.jacobian_rows(pose, p)
        v = np.array([r[0] * qd[0] + r[1] * qd[1] + r[2] * qd[2] + r[3] * qd[3] for r in J])
        F_d = self.env.desired_force(pose.P, v)
        ql = q.tolist()
        # ---- tau_f: J^T [PID(F_d - F_m) + F_d] (eq. 8.3)
        if self.force_control:
            u = (self.pid.step(F_d - reading.force) + self.ff * F_d).tolist()
            Q_f = [J[0][c] * u[0] + J[1][c] * u[1] + J[2][c] * u[2] for c in range(4)]
        else:
            Q_f = [0.0] * 4
        # ---- tau_d: inverse dynamics of the estimated motion, gravity included (§8.1.1), or gravity
        if self.accel is not None:
            dyn = D.terms(q, np.array(qd), p, pose=pose)
            qdd = self.accel.step(q)
        if self.id_ff:
            Q_d = dyn.inverse_dynamics(qdd)
        elif self.gravity:
            Q_d = statics.gravity_torques_floats(ql, J[2], p)
        else:
            Q_d = [0.0] * 4
        # ---- tau_n: internal motions
        if self.im is not None:
            Q_n = self.im.step(ql, qd, qdd, J, dyn, reading.force)
        else:
            Q_n = self._theta_m_pd(J, ql, qd)
        tau_f = tr.motor_torques(Q_f, ql, p)
        tau_d = tr.motor_torques(Q_d, ql, p)
        tau_n = tr.motor_torques(Q_n, ql, p)
        tau_oss = self._tau_oss
        if self.dob is not None:
            # tau_oss (§8.1.4): the model torque of the measured motion, with the operator's
            # force -F_m on the end-effector, against the torque held over the last sample
            Q_model = dyn.inverse_dynamics(qdd, F_ext=-reading.force)
            tau_oss[:] = self.dob.step(tr.motor_torques(Q_model, ql, p), self._tau_prev)
        tau = tau_f + tau_d + tau_oss + tau_n  # eq. 8.2
        self._tau_prev[:] = tau
        i_ref = tau / self.Kt
        if self.i_max is not None:
            np.clip(i_ref, self._i_min, self.i_max, out=i_ref)
        s = self._sig
        s[0:3] = F_d
        s[3:6] = pose.P
        np.multiply(i_ref, self.Kt, out=s[6:10])
        s[10:14] = tau_f
        s[14:18] = tau_d
        s[18:22] = tau_oss
        s[22:26] = tau_n
        if self.im is not None:
            s[26:] = self.im.signals()
        return i_ref

    def _theta_m_pd(self, J, ql, qd) -> list[float]:
        """The placeholder for tau_n: a theta_m PD through N = I - J^T (J J^T)^-1 J. Only N's last
        column is needed and J[:, 3] = (0, 0, J_base): N e_4 = e_4 - J^T (J J^T)^-1 e_3 J_base."""
        q4 = self.Km * (self.theta_m_ref - ql[3]) - self.Dm * qd[3]
        (a0, a1, a2, _), (b0, b1, b2, _), (c0, c1, c2, c3) = J
        aa, ab, ac = a0 * a0 + a1 * a1 + a2 * a2, a0 * b0 + a1 * b1 + a2 * b2, a0 * c0 + a1 * c1 + a2 * c2
        bb, bc, cc = b0 * b0 + b1 * b1 + b2 * b2, b0 * c0 + b1 * c1 + b2 * c2, c0 * c0 + c1 * c1 + c2 * c2 + c3 * c3
        inv = K.inv3_floats(((aa, ab, ac), (ab, bb, bc), (ac, bc, cc)))  # (J J^T)^-1
        jb = c3 * q4
        w = (inv[2] * jb, inv[5] * jb, inv[8] * jb)
        Q = [-(J[0][c] * w[0] + J[1][c] * w[1] + J[2][c] * w[2]) for c in range(4)]
        Q[3] += q4
        return Q

    def signals(self) -> np.ndarray:
        return self._sig
