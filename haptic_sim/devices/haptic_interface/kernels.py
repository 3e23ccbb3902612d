"""Compiled scalar kernels of the kinematics, transmission and statics (numba).

The one implementation of the formulas the controller evaluates at 1 kHz: the lower
mechanism (eq. 3.4-3.11), the Delta's direct kinematics (3.15-3.26), its Jacobian parts
(4.16-4.17) and J (4.18-4.28), the transmission backwards (3.30, 3.35, 3.38, 3.40) and
T_v (3.29, 3.33, 3.37, 3.42), the gravity torques (5.19-5.21). kinematics.py,
transmission.py and statics.py wrap them (NamedTuples, arrays, errors with their
values); :func:`controller_state` chains them for one controller sample in one call. The
dynamics (ch. 5) are in :mod:`.dynamics_kernels`, the redundancy's measures (ch. 4) in
:mod:`.redundancy_kernels`.

Why compiled: at this size the cost is Python's interpreter, not the arithmetic. numba
keeps the formulas in Python syntax; its cache (engine.jit) compiles once per machine.
The parameters travel as one float vector (:func:`consts`, indices below).

Kernels report failure by a status code (0 = ok) rather than raising: the wrappers
raise :class:`~.kinematics.KinematicsError` with the offending values.
"""
from __future__ import annotations

import math

from haptic_sim.engine.jit import njit, stack_empty


OK, ROD_OPEN, SPHERES_ALIGNED, SPHERES_APART, SINGULAR = 0, 1, 2, 3, 4
STATUS_TEXT = {
    ROD_OPEN: "the rod of the crank lift cannot close (theta_m beyond the lower dead point)",
    SPHERES_ALIGNED: "direct-kinematics singularity (the sphere centres are aligned)",
    SPHERES_APART: "the three spheres of eq. 3.17 do not meet (arm angles out of reach)",
    SINGULAR: "J_x is singular",
}

# indices into the constants vector
(A, B, EC, K, M, N, D, L, CPHI, SPHI, TAU_12, TAU_34, TAU_56, THETA_M0, THETA_10, BETA_0,
 G, K_A, K_V, M_P, M_Z, M_CRANK, PHASE0) = (0, 1, 2, 3, 4, 5, 6, 7, 8, 11, 14, 15, 16, 17, 18, 19,
                                            20, 21, 22, 23, 24, 25, 26)
# the inertias of ch. 5 (lumped.py)
I_ARM, I_M, J_ING, J_MOT = 27, 28, 29, 30  # J_MOT: motors 1-3
N_CONSTS = 33



@njit
def beta(theta_m, k, m, n):
    """Rod angle, eq. 3.40."""
    return math.acos((k - m * math.sin(theta_m)) / n)


# --------------------------------------------------------------------------- kinematics
@njit
def lower_dk(theta_m, c):
    """Crank lift, eq. 3.4-3.11 in the form of Gamma_4 (5.4): with s = (l - r) - m sin
    theta_m, p_z' = d - m cos theta_m + sqrt(n^2 - s^2) (the '+' root of 3.9).
    Returns (status, theta_n, beta, p_z', N_radius, N_height)."""
    s = c[K] - c[M] * math.sin(theta_m)
    if abs(s) > c[N]:
        return ROD_OPEN, math.nan, math.nan, math.nan, math.nan, math.nan
    h = math.sqrt(c[N] * c[N] - s * s)
    cm = c[M] * math.cos(theta_m)
    # theta_m + theta_n: n sin = s, n cos = -h (eq. 3.10), continuous in (pi/2, 3pi/2)
    phi_rod = math.pi - math.asin(s / c[N])
    return OK, phi_rod - theta_m, phi_rod - math.pi / 2, c[D] - cm + h, c[L] - c[M] * math.sin(theta_m), c[D] - cm


@njit
def _cross(u0, u1, u2, v0, v1, v2):
    return u1 * v2 - u2 * v1, u2 * v0 - u0 * v2, u0 * v1 - u1 * v0


@njit
def delta_dk(t1, t2, t3, c):
    """P relative to O' from the arm angles (eq. 3.15-3.22): the intersection of the three
    spheres |p - (e_i + a_i)| = b (3.17) by trilateration (the planes 3.18 and the line
    3.20, without the divisions by m_2 of the closed form), '+' root of 3.22 (P above the
    arms). Returns (status, px, py, pz)."""
    return delta_dk_trig(math.cos(t1), math.sin(t1), math.cos(t2), math.sin(t2), math.cos(t3), math.sin(t3), c)


@njit
def delta_dk_trig(c1, s1, c2, s2, c3, s3, c):
    """:func:`delta_dk` from the cosines and sines of the arm angles (for a caller that has
    them already)."""
    a, ec = c[A], c[EC]
    r1, r2, r3 = ec + a * c1, ec + a * c2, ec + a * c3
    s10, s11, s12 = r1 * c[CPHI], r1 * c[SPHI], a * s1
    s20, s21, s22 = r2 * c[CPHI + 1], r2 * c[SPHI + 1], a * s2
    s30, s31, s32 = r3 * c[CPHI + 2], r3 * c[SPHI + 2], a * s3
    # planes: 2 (S_i - S_3) . x = |S_i|^2 - |S_3|^2   (3.18)
    n3 = s30 * s30 + s31 * s31 + s32 * s32
    a00, a01, a02 = 2 * (s10 - s30), 2 * (s11 - s31), 2 * (s12 - s32)
    a10, a11, a12 = 2 * (s20 - s30), 2 * (s21 - s31), 2 * (s22 - s32)
    rr0 = s10 * s10 + s11 * s11 + s12 * s12 - n3
    rr1 = s20 * s20 + s21 * s21 + s22 * s22 - n3
    u0, u1, u2 = _cross(a00, a01, a02, a10, a11, a12)  # direction of the line (3.20)
    uu = u0 * u0 + u1 * u1 + u2 * u2
    if uu < 1e-18:
        return SPHERES_ALIGNED, math.nan, math.nan, math.nan
    c10, c11, c12 = _cross(a10, a11, a12, u0, u1, u2)
    c20, c21, c22 = _cross(u0, u1, u2, a00, a01, a02)
    x0, x1, x2 = (rr0 * c10 + rr1 * c20) / uu, (rr0 * c11 + rr1 * c21) / uu, (rr0 * c12 + rr1 * c22) / uu
    # |x0 + t u - S_3|^2 = b^2    (3.21)
    w0, w1, w2 = x0 - s30, x1 - s31, x2 - s32
    qb = 2 * (u0 * w0 + u1 * w1 + u2 * w2)
    qc = w0 * w0 + w1 * w1 + w2 * w2 - c[B] * c[B]
    disc = qb * qb - 4 * uu * qc
    if disc < 0:
        return SPHERES_APART, math.nan, math.nan, math.nan
    sq = math.sqrt(disc)
    t = (-qb + sq) / (2 * uu) if u2 >= 0 else (-qb - sq) / (2 * uu)
    return OK, x0 + t * u0, x1 + t * u1, x2 + t * u2


@njit
def delta_parts(px, py, pz, t1, t2, t3, c, out):
    """Rows j_i of J_x and the diagonal of J_q (eq. 4.16-4.17) into out[0:9], out[9:12]:
    j_i = (C_i - B_i)/b = (p - e_i - a_i)/b (3.16), the unit vector B_i -> C_i, and
    J_q,ii = j_i . d a_i/d theta_1i (= a sin theta_2i sin theta_3i of 4.17)."""
    a, b, ec = c[A], c[B], c[EC]
    for i in range(3):
        th = t1 if i == 0 else (t2 if i == 1 else t3)
        cf, sf = c[CPHI + i], c[SPHI + i]
        ct, st = math.cos(th), math.sin(th)
        jx0 = (px - (ec + a * ct) * cf) / b
        jx1 = (py - (ec + a * ct) * sf) / b
        jx2 = (pz - a * st) / b
        out[3 * i], out[3 * i + 1], out[3 * i + 2] = jx0, jx1, jx2
        out[9 + i] = a * (-(jx0 * cf + jx1 * sf) * st + jx2 * ct)


@njit
def inv3(m, out):
    """Inverse of the 3x3 matrix m (9 floats, row-major) by cofactors into out[0:9] (what
    App. B writes as J_cx / det J_x); returns False if it is singular."""
    a, b, cc, d, e, f, g, h, i = m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8]
    c0, c1, c2 = e * i - f * h, cc * h - b * i, b * f - cc * e
    c3, c4, c5 = f * g - d * i, a * i - cc * g, cc * d - a * f
    c6, c7, c8 = d * h - e * g, b * g - a * h, a * e - b * d
    det = a * c0 + b * c3 + cc * c6
    if det == 0.0:
        return False
    out[0], out[1], out[2] = c0 / det, c1 / det, c2 / det
    out[3], out[4], out[5] = c3 / det, c4 / det, c5 / det
    out[6], out[7], out[8] = c6 / det, c7 / det, c8 / det
    return True


@njit
def lower_jacobian_parts(theta_m, theta_n, c):
    """J_x = n cos(theta_m + theta_n), J_q = -m n sin theta_n (eq. 4.24-4.25)."""
    return c[N] * math.cos(theta_m + theta_n), -c[M] * c[N] * math.sin(theta_n)


@njit
def jacobian(px, py, pz, q, theta_n, c, out):
    """J = [J_delta  J_base] (eq. 4.18, 4.26, 4.28) into out (3x4): J_delta = J_x^-1 J_q,
    J_base = J_q/J_x of the lower mechanism (4.25-4.26); p is P relative to O'."""
    parts = stack_empty(12)
    inv = stack_empty(9)
    delta_parts(px, py, pz, q[0], q[1], q[2], c, parts)
    if not inv3(parts, inv):
        return SINGULAR
    jx, jq = lower_jacobian_parts(q[3], theta_n, c)
    for r in range(3):
        for k in range(3):
            out[r, k] = inv[3 * r + k] * parts[9 + k]
        out[r, 3] = 0.0
    out[2, 3] = jq / jx
    return OK


@njit
def null_space_column(J, out):
    """Last column of the projector N = I - J^T (J J^T)^-1 J into out (4): the joint
    torque direction that moves theta_m without a force at P (J is 3x4, eq. 4.28, with
    J[:, 3] = (0, 0, J_base), so N e_4 = e_4 - J^T (J J^T)^-1 e_3 J_base). Returns False
    if J J^T is singular."""
    JJ = stack_empty(9)
    inv = stack_empty(9)
    for r in range(3):
        for k in range(3):
            JJ[3 * r + k] = J[r, 0] * J[k, 0] + J[r, 1] * J[k, 1] + J[r, 2] * J[k, 2] + J[r, 3] * J[k, 3]
    if not inv3(JJ, inv):
        return False
    jb = J[2, 3]
    w0, w1, w2 = inv[2] * jb, inv[5] * jb, inv[8] * jb
    for k in range(4):
        out[k] = -(J[0, k] * w0 + J[1, k] * w1 + J[2, k] * w2)
    out[3] += 1.0
    return True


# --------------------------------------------------------------------------- transmission
@njit
def joint_angles(theta_mot, c, out):
    """q from the motor angles into out (4): eq. 3.30, 3.35 and 3.38 solved backwards."""
    dm = c[TAU_12] * theta_mot[3]
    theta_m = c[THETA_M0] + dm
    off = dm * (1 - 1 / c[TAU_34])
    db = (beta(theta_m, c[K], c[M], c[N]) - c[BETA_0]) * (1 + 1 / c[TAU_56])
    for i in range(3):
        out[i] = c[THETA_10] + c[TAU_56] * (c[TAU_34] * (theta_mot[i] - off) - db)
    out[3] = theta_m


@njit
def beta_dot_gain(theta_m, c):
    """d beta / d theta_m = m cos theta_m / (n sin beta), eq. 3.42."""
    return c[M] * math.cos(theta_m) / (c[N] * math.sin(beta(theta_m, c[K], c[M], c[N])))


@njit
def tv_entries(theta_m, c):
    """The three distinct entries of T_v: (d theta_mot_i/d theta_1i, d theta_mot_i/d theta_m,
    d theta_mot4/d theta_m), eq. 3.29, 3.33, 3.37 with d beta/d theta_m of 3.42."""
    dbeta = beta_dot_gain(theta_m, c)
    t_ii = 1 / (c[TAU_56] * c[TAU_34])
    t_i3 = dbeta * (1 + 1 / c[TAU_56]) / c[TAU_34] + (1 - 1 / c[TAU_34])
    return t_ii, t_i3, 1 / c[TAU_12]


@njit
def motor_torques(Q, theta_m, c, out):
    """Motor torques that produce the joint torques Q into out (4): T_v^T tau = Q (virtual
    work, eq. 5.30-5.37), in closed form since only theta_m couples the motors."""
    t_ii, t_i3, t_44 = tv_entries(theta_m, c)
    a, b, cc = Q[0] / t_ii, Q[1] / t_ii, Q[2] / t_ii
    out[0], out[1], out[2] = a, b, cc
    out[3] = (Q[3] - t_i3 * (a + b + cc)) / t_44


# --------------------------------------------------------------------------- statics
@njit
def gravity_torques(q, Jz, payload_kg, c, out):
    """dU/dq of eq. 5.19-5.21 into out (4), Jz the z row of J: arm, sector 6 and B-ends of b
    turn about A_i (first moments k_a, k_v; the sector angle of 5.15 is theta_1i - phase0);
    what moves with P rises with J[2, i]; what the median base carries rises with
    dp_z'/dtheta_m = J[2, 3]; crank centres, wheels 4-5 and N-ends of n with m sin theta_m."""
    cq, cpsi = stack_empty(3), stack_empty(3)
    for i in range(3):
        cq[i], cpsi[i] = math.cos(q[i]), math.cos(q[i] - c[PHASE0])
    gravity_torques_trig(cq, cpsi, math.sin(q[3]), Jz, payload_kg, c, out)


@njit
def gravity_torques_trig(cq, cpsi, sin_m, Jz, payload_kg, c, out):
    """:func:`gravity_torques` from cos theta_1i (cq), cos(theta_1i - phase0) (cpsi) and
    sin theta_m (for a caller that has them already)."""
    g, m_P = c[G], c[M_P] + payload_kg
    for i in range(3):
        out[i] = g * (c[K_A] * cq[i] + c[K_V] * cpsi[i] + m_P * Jz[i])
    out[3] = g * ((c[M_Z] + m_P) * Jz[3] + c[M_CRANK] * c[M] * sin_m)


# --------------------------------------------------------------------------- one sample
@njit
def controller_state(theta_mot, c, q, P, p_rel, J, Qg):
    """Everything the controller needs from the resolvers at one sample: q (joint_angles),
    P (eq. 3.26: p_ztot = p_z' + p_z) and P relative to O', J (eq. 4.28) and the gravity
    torques Q_g (5.19-5.21), written into q (4), P (3), p_rel (3), J (3x4), Qg (4). Returns a
    status code."""
    joint_angles(theta_mot, c, q)
    st, theta_n, _, pz_base, _, _ = lower_dk(q[3], c)
    if st != OK:
        return st
    st, px, py, pz = delta_dk(q[0], q[1], q[2], c)
    if st != OK:
        return st
    st = jacobian(px, py, pz, q, theta_n, c, J)
    if st != OK:
        return st
    P[0], P[1], P[2] = px, py, pz + pz_base
    p_rel[0], p_rel[1], p_rel[2] = px, py, pz
    gravity_torques(q, J[2], 0.0, c, Qg)
    return OK
