"""Cartesian impedance for the S.L.O.T.H. (the family of thesis eq. 8.2: a desired
impedance mapped through J^T, with gravity and inverse-dynamics compensation):

    F = M(q) J^-1 (P''_d - J' q') + C(q, q') q' + G(q) + b q'            (inverse dynamics)
        + J^T [K (P_d - P) + B (P'_d - P') + F_env(P, P')]               (impedance)

P, P' from the encoders through the analytic model (K.3, K.4); F_env is the scenario's
virtual environment (spring, damper, obstacle, wall) at the platform, so the slave renders
it as the master does. With ``inverse_dynamics`` off the first line is G(q) alone.
"""
from __future__ import annotations

import numpy as np

from haptic_sim import signals as S

from .slave_base import SlaveController


class CartesianImpedance(SlaveController):
    extra_signals = S.F_D.columns()

    def __init__(self, reference, K: float, B: float, inverse_dynamics: bool = True, **kw):
        super().__init__(reference, **kw)
        self.K, self.B, self.inverse_dynamics = float(K), float(B), bool(inverse_dynamics)
        self._F_env = np.zeros(3)

    def law(self) -> np.ndarray:
        t = self.t
        F_env = self.env.desired_force(t.P, t.Pd) if self.env is not None else self._F_env
        F_c = self.K * (self.P_d - t.P) + self.B * (self.V_d - t.Pd) + F_env
        self._sig[12:15] = F_env
        if self.inverse_dynamics:
            ff = t.M @ ((t.D @ (self.A_d - t.Jdot_qd)) / t.D[:, 2]) + t.h  # J^-1 = D_z^-1 D (K.4)
        else:
            ff = t.G
        return ff + t.J.T @ F_c
