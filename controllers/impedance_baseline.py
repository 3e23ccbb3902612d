"""Baseline impedance controller of the haptic interface (thesis §8.1.2, eq. 8.3).

tau_f = J^T [PID(F_d - F_m) + F_d]               (eq. 8.3, PID with filtered derivative)
Q     = tau_f + Q_g(q) + N (K_m (theta_m,ref - theta_m) - D_m dtheta_m)
tau_m = T_v^-T Q,  i_ref = tau_m / K_t           (virtual work, eq. 5.30-5.37)

with q from the resolvers through the transmission (eq. 3.30-3.38 inverted), F_d from the
virtual environment at the estimated P and dP/dt, Q_g the gravity torques (eq. 5.19-5.21)
and N = I - J^T (J J^T)^-1 J, which keeps the theta_m PD out of the end-effector force.
The full controller of eq. 8.2 (tau_d, tau_oss, tau_n) comes with its own issue.
"""
from __future__ import annotations

import numpy as np

from haptic_sim.blocks import DiscreteLTI
from haptic_sim.devices.haptic_interface import kinematics as K
from haptic_sim.devices.haptic_interface import statics
from haptic_sim.devices.haptic_interface import transmission as tr
from haptic_sim.devices.haptic_interface.params import DEFAULT, HapticInterfaceParams

from .base import Reading

AXES = ("x", "y", "z")


class ImpedanceBaseline:
    signal_names = (
        *(f"F_d_{a}_N" for a in AXES),
        *(f"P_est_{a}_m" for a in AXES),
        *(f"tau_cmd_{k}_Nm" for k in range(1, 5)),
    )

    def __init__(self, environment, Kt, Tc: float = 1e-3, Kp: float = 1.0, Ki: float = 0.0, Kd: float = 0.0,
                 Tf: float = 1e-3, discretisation: str = "tustin", feedforward: bool = True,
                 gravity_compensation: bool = True, theta_m_ref: float = np.radians(77.5),
                 theta_m_Kp: float = 2.0, theta_m_Kd: float = 0.05, velocity_filter_hz: float = 100.0,
                 i_max=None, params: HapticInterfaceParams = DEFAULT):
        self.Tc = Tc
        self.env = environment
        self.Kt = np.asarray(Kt, dtype=float)
        self.i_max = None if i_max is None else np.asarray(i_max, dtype=float)
        self.p = params
        self.ff = 1.0 if feedforward else 0.0
        self.gravity = gravity_compensation
        self.theta_m_ref, self.Km, self.Dm = theta_m_ref, theta_m_Kp, theta_m_Kd
        self.pid = DiscreteLTI.pid(Kp, Ki, Kd, Tf, Tc, n=3, method=discretisation)
        # velocity of q: derivative filtered at velocity_filter_hz, s / (tau s + 1)
        tau_v = 1.0 / (2 * np.pi * velocity_filter_hz)
        self.deriv = DiscreteLTI.from_tf([1.0, 0.0], [tau_v, 1.0], Tc, n=4, method=discretisation)
        self._sig = np.zeros(len(self.signal_names))

    def reset(self, reading: Reading) -> None:
        q = tr.joint_angles(reading.theta_mot, self.p)
        self.pid.reset()
        self.deriv.reset(q)

    def step(self, reading: Reading) -> np.ndarray:
        p = self.p
        q = tr.joint_angles(reading.theta_mot, p)
        qd = self.deriv.step(q)
        pose = K.dk(q, p)
        J = K.jacobian(q, p, pose)
        P_est, v_est = pose.P, J @ qd
        F_d = self.env.desired_force(P_est, v_est)
        u = self.pid.step(F_d - reading.force) + self.ff * F_d
        Q = J.T @ u
        if self.gravity:
            Q = Q + statics.gravity_torques(q, p, pose, J)
        # theta_m PD through N = I - J^T (J J^T)^-1 J: only its last column is needed
        q4 = self.Km * (self.theta_m_ref - q[3]) - self.Dm * qd[3]
        Q = Q - J.T @ (K.inv3(J @ J.T)[:, 2] * (J[2, 3] * q4))  # J[:, 3] = (0, 0, J_base)
        Q[3] += q4
        tau = tr.motor_torques(Q, q, p)
        i_ref = tau / self.Kt
        if self.i_max is not None:
            i_ref = np.clip(i_ref, -self.i_max, self.i_max)
        s = self._sig
        s[0:3], s[3:6], s[6:10] = F_d, P_est, i_ref * self.Kt
        return i_ref

    def signals(self) -> np.ndarray:
        return self._sig
