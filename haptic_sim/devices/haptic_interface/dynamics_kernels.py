"""Compiled kernels of the dynamics of ch. 5 (numba): the lower mechanism's and the Delta's
rates, H(q), C(q, q_dot) q_dot, G(q), J and dJ/dt q_dot in one call (eq. 5.19-5.29), the
inverse dynamics and its split into the inertial and the other motor torques. dynamics.py
wraps them; the impedance controller's compiled sample calls them. The parameters are the
constants vector of :mod:`.kernels`; failure is a status code, as there.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from haptic_sim.engine.jit import dot, njit, stack_empty

from .kernels import (A, B, CPHI, EC, I_ARM, I_M, J_ING, J_MOT, K, K_A, K_V, M, M_P, M_Z, N, OK, PHASE0, ROD_OPEN,
                      SINGULAR, SPHI, TAU_12, TAU_34, TAU_56, gravity_torques_trig, inv3, motor_torques)


@njit
def lower_rates(theta_m, c):
    """(status, s, ds, bg, dbg): s = dp_z'/dtheta_m and bg = d beta/dtheta_m with their
    theta_m-derivatives, from Gamma_4 (5.4): p_z' = d - m cos theta_m + h,
    h = sqrt(n^2 - u^2), u = (l - r) - m sin theta_m = n cos beta (3.40)."""
    sm, cm = math.sin(theta_m), math.cos(theta_m)
    u = c[K] - c[M] * sm
    h2 = c[N] * c[N] - u * u
    if h2 <= 0.0:
        return ROD_OPEN, math.nan, math.nan, math.nan, math.nan
    h = math.sqrt(h2)
    mc = c[M] * cm
    hp = u * mc / h  # dh/dtheta_m
    s = c[M] * sm + hp  # = J_base of eq. 4.25
    hpp = (-mc * mc - u * c[M] * sm) / h - hp * hp / h
    bg = mc / h  # eq. 3.42, n sin beta = h
    return OK, s, mc + hpp, bg, (-c[M] * sm * h - mc * hp) / h2


@njit
def delta_rates(qd, cq, sq, px, py, pz, c, Jd, acc):
    """J_delta (3x3) into Jd and dJ_delta/dt theta_dot into acc (3) (eq. 4.16-4.18 and the
    second derivative of the closure |p - e_i - a_i| = b, eq. 3.17), cq and sq the cosines
    and sines of the arm angles:
    J_x p_ddot = J_q theta_ddot + w, w_i = j_i . a_i'' theta_dot_i^2 - |p_dot - a_i' theta_dot_i|^2 / b.
    Returns a status code."""
    a, b, ec = c[A], c[B], c[EC]
    rows = stack_empty(9)
    tang = stack_empty(9)
    sec = stack_empty(9)
    jq = stack_empty(3)
    for i in range(3):
        cf, sf = c[CPHI + i], c[SPHI + i]
        ct, st = cq[i], sq[i]
        rho = ec + a * ct
        rows[3 * i], rows[3 * i + 1], rows[3 * i + 2] = (px - rho * cf) / b, (py - rho * sf) / b, (pz - a * st) / b
        tang[3 * i], tang[3 * i + 1], tang[3 * i + 2] = -a * st * cf, -a * st * sf, a * ct  # a_i'
        sec[3 * i], sec[3 * i + 1], sec[3 * i + 2] = -a * ct * cf, -a * ct * sf, -a * st  # a_i''
        jq[i] = rows[3 * i] * tang[3 * i] + rows[3 * i + 1] * tang[3 * i + 1] + rows[3 * i + 2] * tang[3 * i + 2]
    inv = stack_empty(9)
    if not inv3(rows, inv):
        return SINGULAR
    for r in range(3):
        for k in range(3):
            Jd[r, k] = inv[3 * r + k] * jq[k]
    pdot = stack_empty(3)
    for r in range(3):
        pdot[r] = Jd[r, 0] * qd[0] + Jd[r, 1] * qd[1] + Jd[r, 2] * qd[2]
    w = stack_empty(3)
    for i in range(3):
        ti = qd[i]
        vx = pdot[0] - tang[3 * i] * ti
        vy = pdot[1] - tang[3 * i + 1] * ti
        vz = pdot[2] - tang[3 * i + 2] * ti
        ja = rows[3 * i] * sec[3 * i] + rows[3 * i + 1] * sec[3 * i + 1] + rows[3 * i + 2] * sec[3 * i + 2]
        w[i] = ja * ti * ti - (vx * vx + vy * vy + vz * vz) / b
    for r in range(3):
        acc[r] = inv[3 * r] * w[0] + inv[3 * r + 1] * w[1] + inv[3 * r + 2] * w[2]
    return OK


class Terms(NamedTuple):
    """The arrays :func:`dynamics_terms` fills (a record: numba takes it as one argument,
    haptic_sim.loop_state)."""

    H: np.ndarray  #: H(q) (4x4)
    cv: np.ndarray  #: C(q, q_dot) q_dot (4)
    G: np.ndarray  #: G(q) (4)
    J: np.ndarray  #: dP/dq (3x4)
    Jdot_qd: np.ndarray  #: dJ/dt q_dot (3)
    Tv: np.ndarray  #: T_v = d theta_mot/dq (4x4)
    rates: np.ndarray  #: (d^2 p_z'/dtheta_m^2, d omega_ing/dtheta_m_dot / dtheta_m, dT_v[i, 3]/dtheta_m) (3)


@njit
def arm_trig(q, c, trig):
    """cos theta_1i, sin theta_1i, cos psi_i, sin psi_i (psi_i = theta_1i - phase0, the sector
    angle of eq. 5.15) into the rows of trig (4x3), and returns sin theta_m: the sines and
    cosines :func:`dynamics_terms_trig` takes, each computed once."""
    for i in range(3):
        psi = q[i] - c[PHASE0]
        trig[0, i], trig[1, i], trig[2, i], trig[3, i] = math.cos(q[i]), math.sin(q[i]), math.cos(psi), math.sin(psi)
    return math.sin(q[3])


@njit
def dynamics_terms(q, qd, px, py, pz, payload_kg, c, out):
    """The :class:`Terms` ``out`` at (q, q_dot), p = (px, py, pz) the position of P relative
    to O' (eq. 5.6-5.25; the model is described in dynamics.py). Returns a status code."""
    trig = stack_empty((4, 3))
    sin_m = arm_trig(q, c, trig)
    return dynamics_terms_trig(q, qd, trig, sin_m, px, py, pz, payload_kg, c, out)


@njit
def dynamics_terms_trig(q, qd, trig, sin_m, px, py, pz, payload_kg, c, out):
    """:func:`dynamics_terms` with the sines and cosines of :func:`arm_trig` (trig, sin_m)."""
    H, cv, Gv, J, acc, Tv, rates = out.H, out.cv, out.G, out.J, out.Jdot_qd, out.Tv, out.rates
    Jd = stack_empty((3, 3))
    st = delta_rates(qd, trig[0], trig[1], px, py, pz, c, Jd, acc)
    if st != OK:
        return st
    st, s, ds, bg, dbg = lower_rates(q[3], c)
    if st != OK:
        return st
    tm = qd[3]
    tm2 = tm * tm
    mP = c[M_P] + payload_kg
    # ---- everything that moves with P: m_P J^T J and m_P J^T (dJ/dt q_dot), P = p_rel + p_z' e_z
    acc[2] += ds * tm2
    for r in range(4):
        for k in range(4):
            H[r, k] = 0.0
    for r in range(3):
        for k in range(r, 3):
            H[r, k] = H[k, r] = mP * (Jd[0, r] * Jd[0, k] + Jd[1, r] * Jd[1, k] + Jd[2, r] * Jd[2, k])
        H[r, 3] = mP * Jd[2, r] * s
        cv[r] = mP * (Jd[0, r] * acc[0] + Jd[1, r] * acc[1] + Jd[2, r] * acc[2])
    # ---- transmission (3.29-3.42): omega_mot_i = t_ii th_i + T_i4 th_m, omega_ing_i = th_i/tau_56 + g th_m
    c56, c34 = 1.0 + 1.0 / c[TAU_56], 1.0 - 1.0 / c[TAU_34]
    inv34, inv56 = 1.0 / c[TAU_34], 1.0 / c[TAU_56]
    tii = inv34 * inv56
    g_ing, dg_ing = bg * c56, dbg * c56
    T_i4 = g_ing * inv34 + c34
    dT_i4 = dg_ing * inv34
    # ---- H_44 and c_4: P, the base-carried masses (p_z'), the constant crank-side inertia
    H44 = (mP + c[M_Z]) * s * s + c[I_M]
    c4 = mP * s * acc[2] + c[M_Z] * s * ds * tm2
    Jing = c[J_ING]
    I_ii = c[I_ARM] + Jing * inv56 * inv56
    for i in range(3):
        thd = qd[i]
        k = c[K_A] * trig[0, i] + c[K_V] * trig[2, i]  # sum mu rho cos(alpha), eq. 5.7, 5.16
        kp = c[K_A] * trig[1, i] + c[K_V] * trig[3, i]
        Jm = c[J_MOT + i]
        H[i, i] += I_ii + Jm * tii * tii
        h_i4 = H[i, 3] + s * k + Jing * inv56 * g_ing + Jm * tii * T_i4
        H[i, 3] = h_i4
        H[3, i] = h_i4
        H44 += Jing * g_ing * g_ing + Jm * T_i4 * T_i4
        cv[i] += (k * ds + Jing * inv56 * dg_ing + Jm * tii * dT_i4) * tm2
        c4 += -s * kp * thd * thd + (Jing * g_ing * dg_ing + Jm * T_i4 * dT_i4) * tm2
    H[3, 3] = H44
    cv[3] = c4
    for r in range(3):
        for k in range(3):
            J[r, k] = Jd[r, k]
        J[r, 3] = 0.0
    J[2, 3] = s
    gravity_torques_trig(trig[0], trig[2], sin_m, J[2], payload_kg, c, Gv)
    for r in range(4):
        for k in range(4):
            Tv[r, k] = 0.0
    for i in range(3):
        Tv[i, i] = tii
        Tv[i, 3] = T_i4
    Tv[3, 3] = 1.0 / c[TAU_12]
    rates[0], rates[1], rates[2] = ds, dg_ing, dT_i4
    return OK


@njit
def inverse_dynamics(H, cv, G, J, qdd, F_ext, out):
    """Q = H q_ddot + C q_dot + G - J^T F_ext (eq. 5.26-5.29) into out (4); F_ext empty: no
    external force. Each product's sum runs in index order (engine.jit.dot)."""
    for r in range(4):
        out[r] = dot(H[r], qdd) + cv[r] + G[r]
    if F_ext.size:
        for r in range(4):
            out[r] -= dot(J[:, r], F_ext)


@njit
def motor_side_split(theta_m, H, qdd, cv, Gv, J, F_ext, c, tau_inert, tau_rest):
    """The motor torques of the inverse dynamics (eq. 5.26-5.37) in two parts, into
    tau_inert (4) = T^-1 H q_ddot and tau_rest (4) = T^-1 (C q_dot + G - J^T F_ext)."""
    Qi = stack_empty(4)
    Qr = stack_empty(4)
    for r in range(4):
        Qi[r] = H[r, 0] * qdd[0] + H[r, 1] * qdd[1] + H[r, 2] * qdd[2] + H[r, 3] * qdd[3]
        Qr[r] = cv[r] + Gv[r] - (J[0, r] * F_ext[0] + J[1, r] * F_ext[1] + J[2, r] * F_ext[2])
    motor_torques(Qi, theta_m, c, tau_inert)
    motor_torques(Qr, theta_m, c, tau_rest)
