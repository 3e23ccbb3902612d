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
from haptic_sim.devices.haptic_interface import dynamics as D
from haptic_sim.devices.haptic_interface import kernels as kern
from haptic_sim.devices.haptic_interface import kinematics as K
from haptic_sim.devices.haptic_interface import transmission as tr
from haptic_sim.devices.haptic_interface.params import DEFAULT, HapticInterfaceParams

from .base import Reading
from .observers import TorqueDisturbanceObserver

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
                 inverse_dynamics: bool = False, inverse_dynamics_inertia: float = 0.5,
                 disturbance_observer: bool = False, dob_T_f: float = 1e-3, dob_balance: str = "aligned",
                 i_max=None, params: HapticInterfaceParams = DEFAULT):
        self.Tc = Tc
        self.env = environment
        self.Kt = np.asarray(Kt, dtype=float)
        self.i_max = None if i_max is None else np.asarray(i_max, dtype=float)
        self._i_min = None if i_max is None else -self.i_max
        self.p = params
        self.ff = 1.0 if feedforward else 0.0
        self.gravity = gravity_compensation
        self.theta_m_ref, self.Km, self.Dm = theta_m_ref, theta_m_Kp, theta_m_Kd
        self.pid = DiscreteLTI.pid(Kp, Ki, Kd, Tf, Tc, n=3, method=discretisation)
        # dq/dt from the resolvers: the second-order filter of eq. 8.30 (r = 0.7), Tustin (8.33)
        self.deriv = DiscreteLTI.velocity_filter(velocity_filter_hz, 0.7, Tc, n=4, method="tustin")
        self.id_ff = inverse_dynamics
        self.id_alpha = float(inverse_dynamics_inertia)
        self.dob = TorqueDisturbanceObserver(dob_T_f, Tc, n=4) if disturbance_observer else None
        # d^2q/dt^2 from the same filter (s^2 F(s)), for the blocks that need the dynamics
        self.accel = (DiscreteLTI.velocity_filter(velocity_filter_hz, 0.7, Tc, n=4, method="tustin", derivative=2)
                      if self.id_ff or self.dob is not None else None)
        if dob_balance not in ("aligned", "direct"):
            raise ValueError(f"dob_balance must be 'aligned' or 'direct', got {dob_balance!r}")
        self.dob_align = self.dob is not None and dob_balance == "aligned"
        # F(s) of eq. 8.30 itself, for the torques the aligned balance weighs against s^2 F(s) q
        self.align = (DiscreteLTI.velocity_filter(velocity_filter_hz, 0.7, Tc, n=4, method="tustin", derivative=0)
                      if self.dob_align else None)
        self._tau_prev = np.zeros(4)
        self._sig = np.zeros(len(self.signal_names))
        self._c = kern.consts(params)
        self._q, self._P, self._J, self._Qg = np.zeros(4), np.zeros(3), np.zeros((3, 4)), np.zeros(4)
        self._n4 = np.zeros(4)

    def reset(self, reading: Reading) -> None:
        # the first reading's state; this also loads the compiled kernels (a few ms the
        # first time), so that the first sample is not slower than the others
        q = self._q
        if kern.controller_state(reading.theta_mot, self._c, q, self._P, self._J, self._Qg) != kern.OK:
            raise K.KinematicsError(f"the first resolver angles {reading.theta_mot.tolist()} rad give no assembly")
        tr.motor_torques(self._Qg, q, self.p)
        kern.null_space_column(self._J, self._n4)
        if self.accel is not None:
            D.terms(q, np.zeros(4), self.p, pose=K.dk(q, self.p)).inverse_dynamics(np.zeros(4))
        q = q.copy()
        self.pid.reset()
        self.deriv.reset(q)  # at rest at q: the steady state of the filter for a constant input
        if self.accel is not None:
            self.accel.reset(q)
        if self.dob is not None:
            self.dob.reset()
        if self.align is not None:
            self.align.reset()
        self._tau_prev[:] = 0.0

    def step(self, reading: Reading) -> np.ndarray:
        """One sample. The device model is evaluated by compiled kernels (kernels.py); the
        rest is float arithmetic, cheaper than NumPy calls at this size (1 kHz loop)."""
        p = self.p
        q, P = self._q, self._P
        # q, P (eq. 3.26), J (4.28) and Q_g (5.19-5.21) from the resolvers in one compiled call
        st = kern.controller_state(reading.theta_mot, self._c, q, P, self._J, self._Qg)
        if st != kern.OK:
            raise K.KinematicsError(f"the resolver angles {reading.theta_mot.tolist()} rad give no assembly: "
                                    f"{kern.STATUS_TEXT[st]}")
        qd = self.deriv.step(q).tolist()
        J = self._J.tolist()
        v = np.array([r[0] * qd[0] + r[1] * qd[1] + r[2] * qd[2] + r[3] * qd[3] for r in J])
        F_d = self.env.desired_force(P, v)
        u = (self.pid.step(F_d - reading.force) + self.ff * F_d).tolist()
        Q = [J[0][c] * u[0] + J[1][c] * u[1] + J[2][c] * u[2] for c in range(4)]  # J^T u (eq. 8.3)
        ql = q.tolist()
        if self.accel is not None:
            dyn = D.terms(q, np.array(qd), p, pose=K.dk(q, p))
            qdd = self.accel.step(q)
        if self.id_ff:  # tau_d: inverse dynamics of the estimated motion, gravity included (§8.1.1),
            # with only the fraction alpha of the inertial part (scenario.py says why)
            Q = [a + b for a, b in zip(Q, dyn.inverse_dynamics(self.id_alpha * qdd).tolist())]
        elif self.gravity:
            Q = [a + b for a, b in zip(Q, self._Qg.tolist())]
        # theta_m PD through N = I - J^T (J J^T)^-1 J: only N's last column is needed
        q4 = self.Km * (self.theta_m_ref - ql[3]) - self.Dm * qd[3]
        if not kern.null_space_column(self._J, self._n4):
            raise K.KinematicsError(f"J J^T is singular at q = {ql}")
        Q = [a + q4 * n for a, n in zip(Q, self._n4.tolist())]
        tau = tr.motor_torques(Q, ql, p)
        if self.dob is not None:
            # tau_oss (§8.1.4, eq. 8.4-8.5): the model torque of the measured motion, with the
            # operator's force -F_m on the end-effector, against the torque held over the last
            # sample. "aligned": the inertial torque comes from qdd = s^2 F(s) q, late by the
            # filter F of eq. 8.30, so the torques it is balanced against pass through the same F
            if self.dob_align:
                tau_inert = tr.motor_torques(dyn.H @ qdd, ql, p)
                tau_rest = tr.motor_torques(dyn.inverse_dynamics(np.zeros(4), F_ext=-reading.force), ql, p)
                applied = self.align.step(self._tau_prev - tau_rest)
                tau += self.dob.step(tau_inert, applied)
            else:
                Q_model = dyn.inverse_dynamics(qdd, F_ext=-reading.force)
                tau += self.dob.step(tr.motor_torques(Q_model, ql, p), self._tau_prev)
        self._tau_prev[:] = tau
        i_ref = tau / self.Kt
        if self.i_max is not None:
            np.minimum(i_ref, self.i_max, out=i_ref)
            np.maximum(i_ref, self._i_min, out=i_ref)
        s = self._sig
        s[0:3] = F_d
        s[3:6] = P
        np.multiply(i_ref, self.Kt, out=s[6:10])
        return i_ref

    def signals(self) -> np.ndarray:
        return self._sig
