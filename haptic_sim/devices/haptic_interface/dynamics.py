"""Analytic Lagrangian dynamics of the redundant haptic interface (thesis ch. 5).

NumPy and numba (no MuJoCo), so that a controller can run it on the real device at 1 kHz.
Joint vector q = [theta_11, theta_12, theta_13, theta_m], as in ``kinematics``.

Model (eq. 5.6-5.21): the kinetic energy K of every body of §5.1 and Fig. 5.1-5.2, with
the thesis' lumping, which is also how ``models/haptic_interface`` is built:

- everything that moves with P: m_P = m_c + 3 m_b/2 (end-effector, C-ends of the rods b);
- per chain, carried by the median base and turning with theta_1i (eq. 5.7, 5.13-5.17):
  arm (m_a at a/2, J_aa), B-ends of b (m_b/2 at a), sector 6 (m_v at v, angle
  psi_i = theta_1i - theta_1i0 - theta_v0, J_v), shaft h (m_h at A_i, J_h);
- translating with p_z' only: median base m_r and the A-ends of the rods n (m_n/2);
- turning with theta_m about M: cranks (J_mm about M), the N-ends of n (m_n/2 m^2),
  wheels 4-5 (m_ing m^2), pulley 2 (J_pul), pulleys 7-8 (J_stadio at theta_m/tau_72);
- rotors J_mot,i at omega_mot = T_v q_dot (eq. 5.11-5.12) and wheels 4-5 J_ing at
  omega_ing of eq. 5.10.

Every body's velocity is linear in q_dot, v_k = N_k(q) q_dot, with N_k from the Jacobian
J = [J_delta J_base] (eq. 4.18-4.28), the rate dp_z'/dtheta_m of Gamma_4 (5.4) and the
transmission (3.29-3.42). Then

    K = 1/2 q_dot^T H(q) q_dot,    H = sum_k N_k^T D_k N_k                 (5.6-5.17)
    d/dt dK/dq_dot - dK/dq = H q_ddot + C(q, q_dot) q_dot,  C = sum_k N_k^T D_k dN_k/dt

(D_k the body's mass or its inertia about the rotation axis). The second line is exact
because every body either translates or turns about an axis of fixed direction (y_i of
its chain): its inertial force is D_k times the absolute acceleration N_k q_ddot +
dN_k/dt q_dot, with no gyroscopic term. The velocity-dependent parts dN_k/dt q_dot are
written in closed form (the acceleration of P from the second derivative of the closure
eq. 3.17, and d^2 p_z'/dtheta_m^2, d beta_dot_gain / dtheta_m from Gamma_4); they are
what eq. 5.23-5.25 spell out term by term. H_dot - 2C is skew-symmetric.

Inverse dynamics, joint side (the result of eq. 5.26-5.29):

    Q = H q_ddot + C q_dot + G - J^T F_ext - (dp_z'/dtheta_m) f_z' e_4

G = dU/dq (eq. 5.18-5.21, ``statics.gravity_torques``), F_ext the external force on P,
f_z' an optional external vertical force on the median base (Q_hat of 5.2). The thesis'
own route (Tsai: multipliers lambda from the end-effector/base coordinates, 5.26-5.28,
then 5.29) is :func:`inverse_dynamics_multipliers`; the tests check that the two agree.

Motor side (virtual work, eq. 5.30-5.37): Q = T tau_mot with T = T_v^T, T_v =
d theta_mot / d q (``transmission.motor_jacobian``; the 5.37 typo d theta_mot2/d theta_13
is d theta_mot2/d theta_12), so tau_mot = T^-1 Q (``transmission.motor_torques``) and the
power balance tau_mot . omega_mot = Q . q_dot holds. :func:`motor_side` gives H, C q_dot and
G in motor coordinates: tau_mot = H_m omega_dot_mot + c_m + G_m - T^-1 J^T F_ext.

Choices where ch. 5 is silent or inconsistent: pulleys 7-8 turn at omega_stadio =
tau_18 omega_mot4 = theta_m_dot / tau_72 (the belt stage of eq. 3.28; the thesis' term
"J_stadio theta_m_dot^2 / tau_12" in d/dt dK_tr/dtheta_m_dot is not dimensionally a torque);
J_stadio, theta_1i0 and theta_v0 are the assumed values of ``params.py``. Not modelled, as
in the thesis: friction, and the spin of each parallelogram rod about its own axis (the
plant gives each rod J_rod_axial = 2.9e-7 kg m^2: ~1e-5 of H).

Agreement with the MuJoCo plant (``tests/test_hi_dynamics.py``): H vs the plant's
constraint-projected inertia to 1.2e-5 (8e-12 without the rods' spin); the plant driven
open loop by these torques for 0.2 s follows q(t) to 1e-5 rad (RK4; soft constraints) or
1.7e-3 rad (the shipped implicitfast at 0.5 ms, first order in dt); static holding torques
(Fig. 5.3) to round-off.

:func:`terms`, :func:`inverse_dynamics`, :func:`motor_torques` and :func:`forward_dynamics`
run the model compiled in :func:`.dynamics_kernels.dynamics_terms`; the thesis-form
:func:`inverse_dynamics_multipliers` and :func:`coriolis_matrix` are interpreted (checks;
not needed in the loop).
"""
from __future__ import annotations


import numpy as np

from . import dynamics_kernels as dyn_kern
from . import kernels as kern
from .constants import consts
from . import kinematics as K
from . import statics
from . import transmission as tr
from .lumped import lumped
from .params import DEFAULT, DEG, HapticInterfaceParams

__all__ = [
    "DynamicsTerms",
    "terms",
    "terms_at",
    "mass_matrix",
    "coriolis_vector",
    "coriolis_matrix",
    "gravity",
    "kinetic_energy",
    "inverse_dynamics",
    "inverse_dynamics_multipliers",
    "forward_dynamics",
    "motor_torques",
    "torque_map",
    "motor_side",
    "static_torque_curve",
]


# --------------------------------------------------------------------------- terms
_NO_FORCE = np.zeros(0)


class DynamicsTerms:
    """Everything a controller needs at one (q, q_dot), joint side (NumPy arrays):

    ``H`` (4x4) reduced inertia, ``c`` = C(q, q_dot) q_dot (4,), ``G`` (4,) gravity,
    ``J`` (3x4) dP/dq, ``Jdot_qd`` = dJ/dt q_dot (3,), ``Tv`` (4x4) d theta_mot/dq,
    ``Tv_dot_qd`` = dT_v/dt q_dot (4,); ``q``, ``qd`` as given; ``lower_rates`` (3,) =
    (d^2 p_z'/dtheta_m^2, d omega_ing/dtheta_m_dot / dtheta_m, dT_v[i, 3]/dtheta_m). The
    equation of motion is H q_ddot + c + G = Q + J^T F_ext, with Q = T_v^T tau_mot.
    """

    __slots__ = ("q", "qd", "H", "c", "G", "J", "Jdot_qd", "Tv", "Tv_dot_qd", "lower_rates")

    def __init__(self, q, qd, H, c, G, J, Jdot_qd, Tv, Tv_dot_qd, lower_rates):
        self.q, self.qd, self.H, self.c, self.G = q, qd, H, c, G
        self.J, self.Jdot_qd, self.Tv, self.Tv_dot_qd = J, Jdot_qd, Tv, Tv_dot_qd
        self.lower_rates = np.asarray(lower_rates, dtype=float)

    @classmethod
    def empty(cls) -> "DynamicsTerms":
        """Arrays of the right shapes, for :func:`terms_at` to fill."""
        return cls(np.zeros(4), np.zeros(4), np.zeros((4, 4)), np.zeros(4), np.zeros(4), np.zeros((3, 4)),
                   np.zeros(3), np.zeros((4, 4)), np.zeros(4), (0.0, 0.0, 0.0))

    def inverse_dynamics(self, qdd, F_ext=None, f_base: float = 0.0) -> np.ndarray:
        """Q = H q_ddot + C q_dot + G - J^T F_ext - (dp_z'/dtheta_m) f_z' e_4 (eq. 5.26-5.29;
        :func:`.dynamics_kernels.inverse_dynamics`)."""
        Q = np.empty(4)
        dyn_kern.inverse_dynamics(self.H, self.c, self.G, self.J, np.ascontiguousarray(qdd, dtype=float),
                                  _NO_FORCE if F_ext is None else np.ascontiguousarray(F_ext, dtype=float), Q)
        if f_base:
            Q[3] -= self.J[2, 3] * f_base
        return Q


def terms(q, qd=None, p: HapticInterfaceParams = DEFAULT, payload_kg: float = 0.0,
          pose: K.Pose | None = None) -> DynamicsTerms:
    """H(q), C(q, q_dot) q_dot, G(q) and the Jacobians at (q, q_dot) (eq. 5.6-5.25;
    compiled in :func:`.dynamics_kernels.dynamics_terms`).

    ``payload_kg`` is a point mass carried by P (it enters m_P of H, c and G alike).
    """
    q = np.asarray(q, dtype=float)
    pose = pose or K.dk(q, p)
    return terms_at(q, np.zeros(4) if qd is None else qd, pose.p_rel, p, payload_kg)


def terms_at(q, qd, p_rel, p: HapticInterfaceParams = DEFAULT, payload_kg: float = 0.0,
             out: DynamicsTerms | None = None) -> DynamicsTerms:
    """:func:`terms` given p_rel, the position of P relative to O' (what the direct
    kinematics gives with q: a controller has it already). ``out``: a DynamicsTerms from
    :meth:`DynamicsTerms.empty` whose arrays are overwritten (no allocation per sample)."""
    t = DynamicsTerms.empty() if out is None else out
    t.q[:] = q
    t.qd[:] = qd
    px, py, pz = p_rel.tolist() if isinstance(p_rel, np.ndarray) else p_rel
    st = dyn_kern.dynamics_terms(t.q, t.qd, px, py, pz, float(payload_kg), consts(p),
                                 dyn_kern.Terms(t.H, t.c, t.G, t.J, t.Jdot_qd, t.Tv, t.lower_rates))
    if st != kern.OK:
        raise K.KinematicsError(f"dynamics at q = {t.q.tolist()}: {kern.STATUS_TEXT[st]}")
    t.Tv_dot_qd[:3] = t.lower_rates[2] * t.qd[3] * t.qd[3]
    return t


def mass_matrix(q, p: HapticInterfaceParams = DEFAULT, payload_kg: float = 0.0) -> np.ndarray:
    """H(q) (4x4), K = 1/2 q_dot^T H q_dot (eq. 5.6-5.17)."""
    return terms(q, None, p, payload_kg).H


def coriolis_vector(q, qd, p: HapticInterfaceParams = DEFAULT, payload_kg: float = 0.0) -> np.ndarray:
    """C(q, q_dot) q_dot = d/dt(dK/dq_dot) - dK/dq - H q_ddot (eq. 5.22-5.25)."""
    return terms(q, qd, p, payload_kg).c


def gravity(q, p: HapticInterfaceParams = DEFAULT, payload_kg: float = 0.0) -> np.ndarray:
    """G(q) = dU/dq (eq. 5.18-5.21); the same as ``statics.gravity_torques``."""
    return statics.gravity_torques(q, p, payload_kg=payload_kg)


def kinetic_energy(q, qd, p: HapticInterfaceParams = DEFAULT, payload_kg: float = 0.0) -> float:
    """K = 1/2 q_dot^T H q_dot (eq. 5.6)."""
    qd = np.asarray(qd, dtype=float)
    return 0.5 * float(qd @ mass_matrix(q, p, payload_kg) @ qd)


def coriolis_matrix(q, qd, p: HapticInterfaceParams = DEFAULT, payload_kg: float = 0.0) -> np.ndarray:
    """C(q, q_dot) = sum_k N_k^T D_k dN_k/dt (4x4): C q_dot is :func:`coriolis_vector`
    and H_dot - 2 C is skew-symmetric (the property passivity-based controllers use)."""
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    cst = lumped(p)
    t = terms(q, qd, p, payload_kg)
    ds, dg_ing, dT_i4 = t.lower_rates
    s = t.J[2, 3]
    Jdot = K.jacobian_dot(q, qd, p)
    Jdot[2, 3] = ds * qd[3]
    C = (cst.m_P + payload_kg) * (t.J.T @ Jdot)
    g_ing = (t.Tv[0, 3] - cst.c34) / cst.inv34
    for i in range(3):
        th, thd = q[i], qd[i]
        k = cst.k_a * np.cos(th) + cst.k_v * np.cos(th - cst.phase0)
        kp = cst.k_a * np.sin(th) + cst.k_v * np.sin(th - cst.phase0)
        Jm = cst.J_mot[i]
        C[i, 3] += (k * ds + cst.J_ing * cst.inv56 * dg_ing + Jm * cst.t_ii * dT_i4) * qd[3]
        C[3, i] += -s * kp * thd
        C[3, 3] += (cst.J_ing * g_ing * dg_ing + Jm * t.Tv[i, 3] * dT_i4) * qd[3]
    C[3, 3] += cst.m_z * s * ds * qd[3]
    return C


# --------------------------------------------------------------------------- inverse dynamics
def inverse_dynamics(q, qd, qdd, F_ext=None, p: HapticInterfaceParams = DEFAULT, f_base: float = 0.0,
                     payload_kg: float = 0.0) -> np.ndarray:
    """Joint torques Q (at A_i for the arms, at M for the crank, Fig. 5.1) that move the
    interface along (q, q_dot, q_ddot) against an external force F_ext [N] on P and f_z' on
    the median base: Q = H q_ddot + C q_dot + G - J^T F_ext - (dp_z'/dtheta_m) f_z' e_4,
    the result of eq. 5.26-5.29."""
    return terms(q, qd, p, payload_kg).inverse_dynamics(qdd, F_ext, f_base)


def motor_torques(q, qd, qdd, F_ext=None, p: HapticInterfaceParams = DEFAULT, f_base: float = 0.0,
                  payload_kg: float = 0.0) -> np.ndarray:
    """Motor torques tau_mot = T^-1 Q (virtual work, eq. 5.30-5.36) along (q, q_dot, q_ddot)."""
    Q = inverse_dynamics(q, qd, qdd, F_ext, p, f_base, payload_kg)
    return tr.motor_torques(Q, q, p)


def torque_map(q, p: HapticInterfaceParams = DEFAULT) -> np.ndarray:
    """T of eq. 5.37 (Q = T tau_mot), i.e. T_v^T; row 2 is d theta_mot2/d theta_12 (the
    thesis prints d theta_mot2/d theta_13, a typo)."""
    return tr.motor_jacobian(q, p).T


def forward_dynamics(q, qd, Q, F_ext=None, p: HapticInterfaceParams = DEFAULT, f_base: float = 0.0,
                     payload_kg: float = 0.0) -> np.ndarray:
    """q_ddot = H^-1 (Q + J^T F_ext + (dp_z'/dtheta_m) f_z' e_4 - C q_dot - G) (ch. 6, on the
    reduced model)."""
    t = terms(q, qd, p, payload_kg)
    rhs = np.asarray(Q, dtype=float) - t.c - t.G
    if F_ext is not None:
        rhs = rhs + t.J.T @ np.asarray(F_ext, dtype=float)
    if f_base:
        rhs[3] += t.J[2, 3] * f_base
    return np.linalg.solve(t.H, rhs)


def motor_side(t: DynamicsTerms) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(H_m, c_m, G_m, T^-1) in motor coordinates: with omega_mot = T_v q_dot,

        tau_mot = H_m omega_dot_mot + c_m + G_m - T^-1 J^T F_ext,
        H_m = T_v^-T H T_v^-1, c_m = T_v^-T c - H_m T_v_dot q_dot, G_m = T_v^-T G

    (T^-1 = T_v^-T maps joint torques to motor torques, eq. 5.33-5.36)."""
    Tinv = np.linalg.inv(t.Tv)
    TinvT = Tinv.T
    Hm = TinvT @ t.H @ Tinv
    cm = TinvT @ t.c - Hm @ t.Tv_dot_qd
    return Hm, cm, TinvT @ t.G, TinvT


def inverse_dynamics_multipliers(q, qd, qdd, F_ext=None, p: HapticInterfaceParams = DEFAULT,
                                 f_base: float = 0.0, payload_kg: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """(Q, lambda) by the thesis' own route (Tsai): eq. 5.26-5.29 on the eight coordinates
    x = [p_x, p_y, p_z, p_z'] (p relative to O') and q, with Gamma_1..3 (5.5), Gamma_4 (5.4).

    First group (5.26-5.28): [dGamma_k/dx_j] lambda = d/dt dL/dx_dot - dL/dx - Q_hat, with
    L = K - U written as in eq. 5.7-5.21; second group (5.29):
    Q_j = d/dt dL/dq_dot_j - dL/dq_j - sum_k lambda_k dGamma_k/dq_j. The x accelerations
    and rotor rates come from the kinematics; the inertia and gravity terms are assembled
    here body by body, independently of :func:`terms`' H, C q_dot and G, which the tests
    check against it. lambda_k [N/m] are the multipliers of Gamma_k as written in 5.4-5.5.
    """
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    qdd = np.asarray(qdd, dtype=float)
    c = lumped(p)
    g = p.gravity
    pose = K.dk(q, p)
    # kinematic rates only (J, dJ/dt q_dot, T_v and its rate); H, C and G are not used here
    t = terms(q, qd, p, payload_kg, pose)
    xdd = t.J @ qdd + t.Jdot_qd  # [p_x, p_y, p_z + p_z']_ddot
    zdd = t.J[2, 3] * qdd[3] + t.lower_rates[0] * qd[3] ** 2
    pdd = xdd - np.array([0.0, 0.0, zdd])
    mP = c.m_P + payload_kg
    th, thd, thdd = q[:3], qd[:3], qdd[:3]
    psi = th - c.phase0
    k = c.k_a * np.cos(th) + c.k_v * np.cos(psi)
    kp = c.k_a * np.sin(th) + c.k_v * np.sin(psi)
    # ---- first group, d/dt dL/dx_dot - dL/dx (eq. 5.26, derivatives of 5.7, 5.15-5.16, 5.19-5.21)
    Fx = np.empty(4)
    Fx[:3] = mP * (pdd + np.array([0.0, 0.0, zdd]))
    Fx[2] += mP * g
    Fx[3] = (mP * (pdd[2] + zdd) + c.m_z * zdd + float(np.sum(k * thdd - kp * thd**2))
             + (mP + c.m_z) * g)
    # Q_hat of 5.2: a force on P is also a generalized force on p_z' (P_z = p_z + p_z')
    if F_ext is not None:
        F_ext = np.asarray(F_ext, dtype=float)
        Fx[:3] -= F_ext
        Fx[3] -= F_ext[2]
    Fx[3] -= f_base
    # constraint gradients: dGamma_i/dp = 2 (p - e_i - a_i) = 2 b j_i, dGamma_4/dp_z' = 2 h
    jx, jq = K.delta_jacobian_parts(pose, p)
    lo = pose.lower
    h = lo.pz_base - (p.d - p.m * np.cos(q[3]))
    Hg = np.zeros((4, 4))
    Hg[:3, :3] = 2 * p.b * jx.T  # column k = dGamma_k / dx
    Hg[3, 3] = 2 * h
    lam = np.linalg.solve(Hg, Fx)  # eq. 5.28
    # ---- second group (5.29)
    Tv = t.Tv
    wdot = Tv @ qdd + t.Tv_dot_qd  # rotor accelerations, eq. 5.24-5.25
    g_ing = (Tv[0, 3] - c.c34) / c.inv34
    dg_ing = t.lower_rates[1]
    ingdot = thdd * c.inv56 + g_ing * qdd[3] + dg_ing * qd[3] ** 2  # eq. 5.23
    Lq = np.empty(4)
    Lq[:3] = (c.I_arm * thdd + k * zdd + np.asarray(c.J_mot) * c.t_ii * wdot[:3] + c.J_ing * c.inv56 * ingdot
              + g * k)
    u = p.k - p.m * np.sin(q[3])
    Lq[3] = (c.I_m * qdd[3] + float(np.sum(np.asarray(c.J_mot) * Tv[:3, 3] * wdot[:3]))
             + c.J_ing * g_ing * float(np.sum(ingdot))
             + g * 3 * (p.m_m / 2 + p.m_ing + p.m_n / 2) * p.m * np.sin(q[3]))
    Q = Lq.copy()
    Q[:3] -= lam[:3] * (-2 * p.b * np.diag(jq))  # dGamma_i/dtheta_1i = -2 b j_i . a_i'
    Q[3] -= lam[3] * (-2 * p.m * (u * np.cos(q[3]) + h * np.sin(q[3])))  # dGamma_4/dtheta_m
    return Q, lam


# --------------------------------------------------------------------------- Fig. 5.3
def static_torque_curve(theta_m=None, theta_1: float = 50 * DEG, p: HapticInterfaceParams = DEFAULT):
    """Static torques of Fig. 5.3: the Delta held at theta_1i = ``theta_1`` (50 deg), theta_m
    swept between the dead points 21.62 deg and 125.8 deg (the default grid starts 0.1 deg
    above the lower dead point, where dp_z'/dtheta_m and so Q_4 grow without bound).

    Returns (theta_m [rad], Q_4 [N m] at the crank, Q_mot4 [N m] at motor 4, tau_mot (n, 4)).
    """
    if theta_m is None:
        theta_m = np.linspace(p.theta_m_dead_low + 0.1 * DEG, 125.8 * DEG, 105)
    theta_m = np.atleast_1d(np.asarray(theta_m, dtype=float))
    Q4, taus = np.empty(theta_m.size), np.empty((theta_m.size, 4))
    for n, tm in enumerate(theta_m):
        q = np.array([theta_1] * 3 + [tm])
        G = statics.gravity_torques(q, p)
        Q4[n] = G[3]
        taus[n] = tr.motor_torques(G, q, p)
    return theta_m, Q4, taus[:, 3].copy(), taus


def _main() -> None:  # pragma: no cover - prints the table of Fig. 5.3
    tm, Q4, Qm4, _ = static_torque_curve()
    print("theta_m_deg,Q4_Nm,Q_mot4_Nm")
    for a, b, c in zip(np.degrees(tm), Q4, Qm4):
        print(f"{a:.3f},{b:.6f},{c:.6f}")


if __name__ == "__main__":  # pragma: no cover
    _main()
