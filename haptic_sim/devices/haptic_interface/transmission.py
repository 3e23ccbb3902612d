"""Belt and epicyclic stages between the four motors and q (thesis §3.3).

Motor angles are zero at the reference pose theta_m = theta_m0, theta_1i = theta_10
(eq. 3.30, 3.35; theta_ing0 = theta_mot0 = 0 as the thesis sets them).
"""
from __future__ import annotations

import math

import numpy as np

from .params import DEFAULT, HapticInterfaceParams, per_params


def beta(theta_m: float, p: HapticInterfaceParams = DEFAULT) -> float:
    """Rod angle, eq. 3.40."""
    return math.acos((p.k - p.m * math.sin(theta_m)) / p.n)


def beta_dot_gain(theta_m: float, p: HapticInterfaceParams = DEFAULT) -> float:
    """d beta / d theta_m = m cos theta_m / (n sin beta), eq. 3.42."""
    return p.m * math.cos(theta_m) / (p.n * math.sin(beta(theta_m, p)))


@per_params
def beta_0(p: HapticInterfaceParams = DEFAULT) -> float:
    """beta at theta_m0, the zero of the motor angles (eq. 3.38)."""
    return beta(p.theta_m0, p)


def theta_v0(p: HapticInterfaceParams = DEFAULT) -> float:
    """theta_v0 of eq. 5.15: the given value, or beta_0 (params.py says why)."""
    return beta_0(p) if p.theta_v0 is None else p.theta_v0


def theta_ing(q, p: HapticInterfaceParams = DEFAULT) -> np.ndarray:
    """Absolute rotation of wheels 4-5 of each chain, eq. 3.38."""
    q = np.asarray(q, dtype=float)
    db = beta(q[3], p) - beta_0(p)
    return (q[:3] - p.theta_10) / p.tau_56 + db * (1 + 1 / p.tau_56)


def motor_angles(q, p: HapticInterfaceParams = DEFAULT) -> np.ndarray:
    """theta_mot (4,) from q: eq. 3.35 for motors 1-3, eq. 3.30 for motor 4."""
    q = np.asarray(q, dtype=float)
    dm = q[3] - p.theta_m0
    out = np.empty(4)
    out[:3] = theta_ing(q, p) / p.tau_34 + dm * (1 - 1 / p.tau_34)
    out[3] = dm / p.tau_12
    return out


def joint_angles(theta_mot, p: HapticInterfaceParams = DEFAULT) -> np.ndarray:
    """q from the motor angles: eq. 3.30, 3.35 and 3.38 solved backwards."""
    t1, t2, t3, t4 = np.asarray(theta_mot, dtype=float).tolist()
    dm = p.tau_12 * t4
    theta_m = p.theta_m0 + dm
    off = dm * (1 - 1 / p.tau_34)
    db = (beta(theta_m, p) - beta_0(p)) * (1 + 1 / p.tau_56)
    k34, k56 = p.tau_34, p.tau_56
    return np.array([p.theta_10 + k56 * (k34 * (t - off) - db) for t in (t1, t2, t3)] + [theta_m])


def _tv_entries(theta_m: float, p: HapticInterfaceParams) -> tuple[float, float, float]:
    """The three distinct entries of T_v: (d theta_mot_i/d theta_1i, d theta_mot_i/d theta_m,
    d theta_mot4/d theta_m), eq. 3.29, 3.33, 3.37 with 3.42."""
    t_ii = 1 / (p.tau_56 * p.tau_34)
    t_i3 = beta_dot_gain(theta_m, p) * (1 + 1 / p.tau_56) / p.tau_34 + (1 - 1 / p.tau_34)
    return t_ii, t_i3, 1 / p.tau_12


def motor_jacobian(q, p: HapticInterfaceParams = DEFAULT) -> np.ndarray:
    """d theta_mot / d q (4x4): eq. 3.29, 3.33, 3.37 with 3.42.

    omega_mot = T_v q_dot. Its transpose maps motor torques to the joint torques Q of
    ch. 5 (virtual work, eq. 5.30-5.37): Q = T_v^T tau_mot.
    """
    t_ii, t_i3, t_44 = _tv_entries(float(q[3]), p)
    return np.array([[t_ii, 0.0, 0.0, t_i3], [0.0, t_ii, 0.0, t_i3], [0.0, 0.0, t_ii, t_i3], [0.0, 0.0, 0.0, t_44]])


def motor_torques(Q, q, p: HapticInterfaceParams = DEFAULT) -> np.ndarray:
    """Motor torques that produce the joint torques Q: T_v^T tau = Q (virtual work,
    eq. 5.30-5.37), solved in closed form since only theta_m couples the motors."""
    t_ii, t_i3, t_44 = _tv_entries(float(q[3]), p)
    q1, q2, q3, q4 = Q.tolist() if isinstance(Q, np.ndarray) else Q
    a, b, c = q1 / t_ii, q2 / t_ii, q3 / t_ii
    return np.array([a, b, c, (q4 - t_i3 * (a + b + c)) / t_44])
