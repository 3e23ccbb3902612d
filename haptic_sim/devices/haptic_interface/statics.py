"""Gravity torques of the haptic interface at the joints q (thesis eq. 5.18-5.21).

NumPy only. Q_g = dU/dq with U of eq. 5.18-5.21, the end-effector and median-base
coordinates eliminated through the kinematics (dp_z/dtheta_1i and dp_z'/dtheta_m are
entries of J, eq. 4.28). Holding the device still takes motor torques
tau = T_v^-T Q_g (virtual work, eq. 5.30-5.37).
"""
from __future__ import annotations

import math

import numpy as np

from . import transmission as tr
from .kinematics import Pose, dk, jacobian
from .params import DEFAULT, HapticInterfaceParams


def gravity_torques(q, p: HapticInterfaceParams = DEFAULT, pose: Pose | None = None, J=None,
                    payload_kg: float = 0.0) -> np.ndarray:
    """dU/dq [N m] for q = [theta_11, theta_12, theta_13, theta_m] (derivatives of 5.19, 5.21)."""
    q = np.asarray(q, dtype=float)
    pose = pose or dk(q, p)
    J = jacobian(q, p, pose) if J is None else J
    return np.array(gravity_torques_floats(q.tolist(), list(J[2]), p, payload_kg))


def gravity_torques_floats(q: list[float], Jz: list[float], p: HapticInterfaceParams = DEFAULT,
                           payload_kg: float = 0.0) -> list[float]:
    """:func:`gravity_torques` on floats, with Jz the z row of J (the controller's fast path)."""
    g = p.gravity
    m_ee = p.m_c + 3 * p.m_b / 2 + payload_kg  # everything that moves with P (C-ends of b)
    k_arm = g * (p.m_a / 2 + p.m_b / 2) * p.a
    k_v = g * p.m_v * p.v
    phase0 = p.theta_10 + tr.theta_v0(p)  # the sector angle of eq. 5.15 is theta_1i - phase0
    # arm, sector 6, B-ends of b; the end-effector through dp_z/dtheta_1i = J[2, i]
    out = [k_arm * math.cos(q[i]) + k_v * math.cos(q[i] - phase0) + m_ee * g * Jz[i] for i in range(3)]
    # everything carried by the median base rises with dp_z'/dtheta_m = J[2, 3]
    m_base = p.m_r + 3 * (p.m_n / 2 + p.m_h + p.m_a + p.m_v + p.m_b / 2) + m_ee
    # crank centre (m/2), wheels 4-5 and the N-end of rod n rise with m sin theta_m
    m_crank = 3 * (p.m_m / 2 + p.m_ing + p.m_n / 2)
    out.append(g * m_base * Jz[3] + g * m_crank * p.m * math.sin(q[3]))
    return out


