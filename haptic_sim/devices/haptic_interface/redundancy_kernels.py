"""Compiled kernels of the redundancy (numba): the inverse condition number of J (eq. 4.34),
its value along the device's motor angles, the null vector of J, the rest torque w_1 of
eq. 4.62 and their slopes along the self-motion (eq. 4.44). redundancy.py wraps them; the
internal-motion control's compiled step calls them. The parameters are the constants
vector of :mod:`.kernels`; failure is a status code, as there.
"""
from __future__ import annotations

import math

from haptic_sim.engine.jit import njit, stack_empty

from .kernels import OK, delta_dk, gravity_torques, inv3, jacobian, lower_dk, motor_torques


@njit
def ict(J):
    """ICT = sigma_min/sigma_max of J (3x4; eq. 4.34, A.27) from the eigenvalues of the
    symmetric 3x3 J J^T in closed form (trigonometric solution of the characteristic cubic);
    redundancy.py says why sigma_min/sigma_max."""
    s00 = J[0, 0] * J[0, 0] + J[0, 1] * J[0, 1] + J[0, 2] * J[0, 2] + J[0, 3] * J[0, 3]
    s11 = J[1, 0] * J[1, 0] + J[1, 1] * J[1, 1] + J[1, 2] * J[1, 2] + J[1, 3] * J[1, 3]
    s22 = J[2, 0] * J[2, 0] + J[2, 1] * J[2, 1] + J[2, 2] * J[2, 2] + J[2, 3] * J[2, 3]
    s01 = J[0, 0] * J[1, 0] + J[0, 1] * J[1, 1] + J[0, 2] * J[1, 2] + J[0, 3] * J[1, 3]
    s02 = J[0, 0] * J[2, 0] + J[0, 1] * J[2, 1] + J[0, 2] * J[2, 2] + J[0, 3] * J[2, 3]
    s12 = J[1, 0] * J[2, 0] + J[1, 1] * J[2, 1] + J[1, 2] * J[2, 2] + J[1, 3] * J[2, 3]
    mean = (s00 + s11 + s22) / 3.0
    d0, d1, d2 = s00 - mean, s11 - mean, s22 - mean
    off = s01 * s01 + s02 * s02 + s12 * s12
    p2 = (d0 * d0 + d1 * d1 + d2 * d2 + 2.0 * off) / 6.0
    if p2 <= 1e-30 * mean * mean:
        return 1.0  # J J^T = mean I: isotropic
    pp = math.sqrt(p2)
    # det((A - mean I)/p) / 2 = cos(3 phi)
    det = d0 * (d1 * d2 - s12 * s12) - s01 * (s01 * d2 - s12 * s02) + s02 * (s01 * s12 - d1 * s02)
    r = max(-1.0, min(1.0, det / (2.0 * p2 * pp)))
    phi = math.acos(r) / 3.0
    lam_max = mean + 2.0 * pp * math.cos(phi)
    lam_min = mean + 2.0 * pp * math.cos(phi + 2.0 * math.pi / 3.0)
    return math.sqrt(max(lam_min, 0.0) / lam_max)


@njit
def ict_along(Q, c, out):
    """ICT (eq. 4.34, :func:`ict`) at each row q of Q (n x 4: theta_11, theta_12, theta_13,
    theta_m), into out (n); NaN where the kinematics fail (the direct kinematics of
    :func:`controller_state`, J of :func:`jacobian`)."""
    J = stack_empty((3, 4))
    for k in range(Q.shape[0]):
        q = Q[k]
        out[k] = math.nan
        st, theta_n, _, _, _, _ = lower_dk(q[3], c)
        if st != OK:
            continue
        st, px, py, pz = delta_dk(q[0], q[1], q[2], c)
        if st != OK or jacobian(px, py, pz, q, theta_n, c, J) != OK:
            continue
        out[k] = ict(J)


@njit
def null_vector(J, out):
    """n with J n = 0 and n_4 = 1 into out (4): J = [J_delta, J_base e_z] (eq. 4.28), so
    n_1..3 = -J_base J_delta^-1 e_z, the arm rates that keep P still while theta_m turns at
    1 rad/s. Returns False if J_delta is singular."""
    m = stack_empty(9)
    inv = stack_empty(9)
    for r in range(3):
        for k in range(3):
            m[3 * r + k] = J[r, k]
    if not inv3(m, inv):
        return False
    jb = J[2, 3]
    out[0], out[1], out[2], out[3] = -jb * inv[2], -jb * inv[5], -jb * inv[8], 1.0
    return True


@njit
def rest_torque_norm(q, J, F_ext, c):
    """w_1 of eq. 4.62 at rest (q_dot = q_ddot = 0): |T^-1 (G(q) - J^T F_ext)|, the motor torques
    that hold the interface at q against gravity (5.19-5.21) and the force F_ext on P."""
    Q = stack_empty(4)
    gravity_torques(q, J[2], 0.0, c, Q)
    for k in range(4):
        Q[k] -= J[0, k] * F_ext[0] + J[1, k] * F_ext[1] + J[2, k] * F_ext[2]
    tau = stack_empty(4)
    motor_torques(Q, q[3], c, tau)
    return math.sqrt(tau[0] * tau[0] + tau[1] * tau[1] + tau[2] * tau[2] + tau[3] * tau[3])


@njit
def self_motion_slopes(q, n, F_ext, h, c):
    """(status, n . grad w_4, n . grad w_1,rest) at q by the centred difference of eq. 4.44
    along n, (w(q + h n) - w(q - h n)) / 2h: the slopes of the ICT (4.58) and of the
    holding torque (:func:`rest_torque_norm`) along the self-motion, per rad of theta_m."""
    qs = stack_empty(4)
    J = stack_empty((3, 4))
    w4 = stack_empty(2)
    w1 = stack_empty(2)
    for side in range(2):
        d = h if side == 0 else -h
        for k in range(4):
            qs[k] = q[k] + d * n[k]
        st, theta_n, _, _, _, _ = lower_dk(qs[3], c)
        if st != OK:
            return st, math.nan, math.nan
        st, px, py, pz = delta_dk(qs[0], qs[1], qs[2], c)
        if st != OK:
            return st, math.nan, math.nan
        st = jacobian(px, py, pz, qs, theta_n, c, J)
        if st != OK:
            return st, math.nan, math.nan
        w4[side] = ict(J)
        w1[side] = rest_torque_norm(qs, J, F_ext, c)
    return OK, (w4[0] - w4[1]) / (2.0 * h), (w1[0] - w1[1]) / (2.0 * h)
