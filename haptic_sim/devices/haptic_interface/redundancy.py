"""Redundancy of the haptic interface: pseudoinverses, null space and the indices that
method 9 optimises (thesis §4.3, §4.6, §8.1.6).

NumPy and numba (kernels.py), no MuJoCo. The Jacobian J (3x4, eq. 4.28) has a one-dimensional null space,
the self-motion of the median base: with J = [J_delta  J_base e_z],

    n = [-J_base J_delta^-1 e_z ; 1]    (J n = 0, normalised to n_4 = 1: a unit rate of theta_m)

so every null-space quantity is n times a scalar. The general matrix forms are here too
(eq. 4.29, 8.11, 8.13, 8.17), for checks and for anyone who needs them.

ICT (eq. 4.34 with App. A.2, A.25, A.27): the thesis writes kappa as the condition number
"of J J^T, the ratio of its largest and smallest singular values", but A.25 defines the
sigma_i as the singular values of J (sqrt of the eigenvalues of J J^T) and A.27 takes
w = kappa^-1 = sigma_min/sigma_max. The §4.8 value ICT_max = 0.92 settles it: at
P = [0, 0, 0.511] sigma_min/sigma_max of J is 0.923 at theta_m = 25 deg, the lower end of
the working range (§4.6), where gradient ascent from q = [1.18, 1.18, 1.18, 0.509]
(ICT 0.704, theta_m = 29.2 deg) stops; (sigma_min/sigma_max)^2 there would be 0.853.
"""
from __future__ import annotations

import math

import numpy as np

from . import kernels as kern
from . import redundancy_kernels as red_kern
from .constants import consts
from . import kinematics as K
from . import transmission as tr
from .params import DEFAULT, HapticInterfaceParams


# --------------------------------------------------------------------------- matrix forms
def pinv(J: np.ndarray) -> np.ndarray:
    """Moore-Penrose right pseudoinverse J^+ = J^T (J J^T)^-1 (eq. 4.29): minimises q_dot^T q_dot (8.12)."""
    J = np.asarray(J, dtype=float)
    return J.T @ np.linalg.inv(J @ J.T)


def J_H_pinv(J: np.ndarray, H: np.ndarray) -> np.ndarray:
    """Inertia-weighted pseudoinverse J_H^+ = H^-1 J^T (J H^-1 J^T)^-1 (eq. 8.13): minimises the
    kinetic energy q_dot^T H q_dot (8.15) and is dynamically consistent (App. A.5)."""
    J = np.asarray(J, dtype=float)
    HiJt = np.linalg.solve(np.asarray(H, dtype=float), J.T)
    return HiJt @ np.linalg.inv(J @ HiJt)


def null_projector(J: np.ndarray, J_pinv: np.ndarray) -> np.ndarray:
    """P = I - J^# J onto the null space of J: eq. 8.11 with J^# = J^+ (4.29), eq. 8.17 with
    J^# = J_H^+ (8.13)."""
    J = np.asarray(J, dtype=float)
    return np.eye(J.shape[1]) - np.asarray(J_pinv, dtype=float) @ J


# --------------------------------------------------------------------------- null vector
def null_vector(J_rows) -> list[float]:
    """n with J n = 0 and n_4 = 1 (J as 3x4 rows or array; :func:`.redundancy_kernels.null_vector`).

    J = [J_delta, J_base e_z] (eq. 4.28), so n_1..3 = -J_base J_delta^-1 e_z: the arm rates
    that keep P still while theta_m turns at 1 rad/s.
    """
    out = np.empty(4)
    if not red_kern.null_vector(np.asarray(J_rows, dtype=float), out):
        raise K.KinematicsError("J_delta is singular: no null vector with n_4 = 1")
    return out.tolist()


def projector_along(n, H: np.ndarray | None = None) -> np.ndarray:
    """The null-space projectors in terms of n (4x4): P = n n^T / n^T n = I - J^+ J, and with
    H given P_H = n n^T H / n^T H n = I - J_H^+ J (eq. 8.17); they agree with
    :func:`null_projector` because the null space is the line through n."""
    n = np.asarray(n, dtype=float)
    if H is None:
        return np.outer(n, n) / (n @ n)
    Hn = np.asarray(H, dtype=float) @ n
    return np.outer(n, Hn) / (n @ Hn)


# --------------------------------------------------------------------------- ICT
def ict_floats(J_rows) -> float:
    """ICT = sigma_min/sigma_max of J (eq. 4.34, A.27), from the eigenvalues of the symmetric
    3x3 J J^T in closed form (:func:`.redundancy_kernels.ict`); the same value as :func:`kinematics.ict`
    without an SVD (the controller calls it at 1 kHz), to 1e-9 where two singular values
    are equal (the double root of the cubic costs digits) and to round-off elsewhere."""
    return red_kern.ict(np.asarray(J_rows, dtype=float))


def ict_at(q, p: HapticInterfaceParams = DEFAULT) -> float:
    """w_4(q) = 1/cond(J(q)) (eq. 4.58, 4.77) from the analytic kinematics."""
    return ict_floats(K.jacobian_rows(K.dk(q, p), p))


def rest_torque_norm(q, J_rows, F_ext=None, p: HapticInterfaceParams = DEFAULT) -> float:
    """w_1 of eq. 4.62 at rest (q_dot = q_ddot = 0): |T^-1 (G(q) - J^T F_ext)|, the motor torques
    that hold the interface at q against gravity (5.19-5.21) and the force F_ext on P
    (:func:`.redundancy_kernels.rest_torque_norm`)."""
    F = np.zeros(3) if F_ext is None else np.asarray(F_ext, dtype=float)
    return red_kern.rest_torque_norm(np.asarray(q, dtype=float), np.asarray(J_rows, dtype=float), F, consts(p))


def self_motion_slopes(q, n, F_ext=None, p: HapticInterfaceParams = DEFAULT,
                       h: float = 1e-4) -> tuple[float, float]:
    """(n . grad w_4, n . grad w_1,rest) at q by the centred difference of eq. 4.44 along n,
    (w(q + h n) - w(q - h n)) / 2h: the derivatives of the ICT (4.58) and of the holding
    torque (:func:`rest_torque_norm`) along the self-motion, per rad of theta_m (n_4 = 1).
    They are all that the Moore-Penrose projection P grad w = n (n . grad w) / n^T n needs:
    two evaluations of the analytic kinematics instead of the eight of a full gradient
    (:func:`.redundancy_kernels.self_motion_slopes`)."""
    F = np.zeros(3) if F_ext is None else np.asarray(F_ext, dtype=float)
    st, s_ict, s_w1 = red_kern.self_motion_slopes(np.asarray(q, dtype=float), np.asarray(n, dtype=float), F, float(h),
                                                  consts(p))
    if st != kern.OK:
        raise K.KinematicsError(f"self-motion slopes at q = {list(q)}: {kern.STATUS_TEXT[st]}")
    return s_ict, s_w1


# --------------------------------------------------------------------------- motor torques
def motor_torque_norm(t, qdd, F_ext=None, p: HapticInterfaceParams = DEFAULT) -> tuple[float, np.ndarray]:
    """w_1 = sqrt(sum_i C_m,i^2) (eq. 4.62) with C_m = T^-1 Q the motor torques of the inverse
    dynamics (eq. 5.26-5.37) at the state of ``t`` (a ``dynamics.DynamicsTerms``), the joint
    accelerations ``qdd`` and the external force ``F_ext`` on P. Returns (w_1, C_m)."""
    C_m = tr.motor_torques(t.inverse_dynamics(qdd, F_ext), t.q, p)
    return float(math.sqrt(float(C_m @ C_m))), C_m


def motor_torque_norm_gradient(t, qdd, F_ext=None, p: HapticInterfaceParams = DEFAULT) -> np.ndarray:
    """grad_qdd w_1 (eq. 4.63-4.64) in closed form: C_m is affine in q_ddot with
    dC_m/dq_ddot = T^-1 H = T_v^-T H, so grad w_1 = H T_v^-1 C_m / w_1. The centred difference
    of eq. 4.64 converges to it (tests/test_redundancy.py)."""
    w1, C_m = motor_torque_norm(t, qdd, F_ext, p)
    if w1 == 0.0:
        return np.zeros(4)
    return t.H @ np.linalg.solve(t.Tv, C_m) / w1
