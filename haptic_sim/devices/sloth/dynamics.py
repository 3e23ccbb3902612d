"""Joint-space dynamics of the S.L.O.T.H. (NumPy and numba, no MuJoCo).

Lumping (the thesis' for the Delta rods, §5.1): each rod is two point masses m_rod/2 at
its joint ends, so the moving masses are the carriages with half their rods, m_C, and the
platform with half of the six rods, m_P (params.py); the rotating parts of each axis
(rotor, Oldham coupling, screw), J_axis about the screw, turn at theta_i = (2 pi / p) q_i
(the ideal, rigid Oldham coupling and screw). With P' = J q' (kinematics K.4):

    T = 1/2 (m_C + J_axis (2 pi/p)²) |q'|² + 1/2 m_P |P'|²,   V = g (m_C sum q_i + m_P z)

Lagrange's equations in q (the terms in dJ/dq cancel: d/dq (P') = d/dt (dP/dq)) give

    M(q) q'' + C(q, q') q' + G(q) + b q' = F + J^T F_ext                  (D.1)
    M(q) = (m_C + J_axis (2 pi/p)²) I + m_P J^T J                         (D.2)
    C(q, q') q' = m_P J^T (J' q')                                          (D.3)
    G(q) = g (m_C 1 + m_P J^T e_z)                                         (D.4)

with F the carriage forces of the screws, F = (2 pi / p) tau_m (tau_m: motor torques,
efficiency 1), b the viscous friction of an axis at the carriage and F_ext a force on the
platform. ``terms_kernel`` evaluates M, C q' + G + b q' and G for a controller at 1 kHz
(one compiled pass, preallocated arrays).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .kinematics import KinematicsError, Ru, motion_kernel
from .params import DEFAULT, SlothParams
from haptic_sim.engine.jit import njit


class Masses(NamedTuple):
    """The constants of (D.2)-(D.4) and of the kinematics, as :func:`terms_kernel` reads them
    (a record: numba takes it as one argument, haptic_sim.loop_state)."""

    Ru: np.ndarray  #: R u_i rows (3, 3) [m] (kinematics.Ru)
    L: float  #: rod length [m]
    m_C: float  #: carriage mass with half its rod [kg]
    m_rot: float  #: J_axis (2 pi/p)², the rotating parts referred to the carriage [kg]
    m_P: float  #: platform mass with half the rods [kg]
    b: float  #: viscous friction of an axis at the carriage [N s/m]
    g: float  #: gravity [m/s²]


class Buffers(NamedTuple):
    """The arrays :func:`terms_kernel` fills: the kinematics of motion_kernel (K.3-K.5) and
    M (D.2), h = C q' + G + b q' (D.3, D.4), G."""

    P: np.ndarray
    Pd: np.ndarray
    D: np.ndarray
    Dinv: np.ndarray
    J: np.ndarray
    Jdqd: np.ndarray
    M: np.ndarray
    h: np.ndarray
    G: np.ndarray


@njit
def terms_kernel(q, qd, k, out):
    """(D.2)-(D.4) at (q, q') into the :class:`Buffers` ``out`` (the kinematics of
    motion_kernel, M, h = C q' + G + b q', G), with the :class:`Masses` k. Returns det D
    (0: unreachable or singular, nothing written into M, h, G). A kernel may pass Buffers of
    its own stack scratch (engine.jit.stack_empty)."""
    det = motion_kernel(q, qd, k.Ru, k.L, out.P, out.D, out.Dinv, out.J, out.Jdqd, out.Pd)
    if det == 0.0:
        return 0.0
    J, M, G, h = out.J, out.M, out.G, out.h
    m_d = k.m_C + k.m_rot
    for r in range(3):
        for c in range(3):
            acc = 0.0
            for j in range(3):
                acc += J[j, r] * J[j, c]
            M[r, c] = k.m_P * acc + (m_d if r == c else 0.0)
    for r in range(3):
        G[r] = k.g * (k.m_C + k.m_P * J[2, r])
        h[r] = k.m_P * (J[0, r] * out.Jdqd[0] + J[1, r] * out.Jdqd[1] + J[2, r] * out.Jdqd[2]) + G[r] + k.b * qd[r]
    return det


class Terms:
    """Preallocated dynamics terms of one configuration, updated in place by :meth:`update`
    (what a 1 kHz controller evaluates): P, Pd, J, Jdot_qd (kinematics K.3-K.5), M (D.2),
    h = C q' + G + b q' (D.3, D.4) and G."""

    def __init__(self, p: SlothParams = DEFAULT):
        self.p = p
        self.masses = Masses(Ru(p), p.L, p.m_C, p.m_reflected, p.m_P, p.b_carriage, p.gravity)
        self.P, self.Pd, self.Jdot_qd = np.zeros(3), np.zeros(3), np.zeros(3)
        self.D, self.Dinv, self.J, self.M = (np.zeros((3, 3)) for _ in range(4))
        self.h, self.G = np.zeros(3), np.zeros(3)
        self.buffers = Buffers(self.P, self.Pd, self.D, self.Dinv, self.J, self.Jdot_qd, self.M, self.h, self.G)

    def update(self, q, qd) -> "Terms":
        if terms_kernel(q, qd, self.masses, self.buffers) == 0.0:
            raise KinematicsError(f"q = {np.asarray(q).tolist()} is unreachable or singular")
        return self


def terms(q, qd=None, p: SlothParams = DEFAULT) -> Terms:
    """The dynamics terms at (q, q') (fresh arrays)."""
    return Terms(p).update(np.asarray(q, float), np.zeros(3) if qd is None else np.asarray(qd, float))


def mass_matrix(q, p: SlothParams = DEFAULT) -> np.ndarray:
    """M(q) (D.2) [kg]."""
    return terms(q, p=p).M


def gravity(q, p: SlothParams = DEFAULT) -> np.ndarray:
    """G(q) (D.4) [N]."""
    return terms(q, p=p).G


def coriolis(q, qd, p: SlothParams = DEFAULT) -> np.ndarray:
    """C(q, q') q' (D.3) [N]."""
    t = terms(q, qd, p)
    return t.h - t.G - p.b_carriage * np.asarray(qd, float)


def carriage_forces(q, qd, qdd, p: SlothParams = DEFAULT, F_ext=None) -> np.ndarray:
    """F of (D.1): the screw forces that give q'' at (q, q') [N]."""
    t = terms(q, qd, p)
    F = t.M @ np.asarray(qdd, float) + t.h
    return F if F_ext is None else F - t.J.T @ np.asarray(F_ext, float)


def motor_torques(q, qd, qdd, p: SlothParams = DEFAULT, F_ext=None) -> np.ndarray:
    """tau_m = F p / (2 pi) [N·m] (ideal screw)."""
    return carriage_forces(q, qd, qdd, p, F_ext) / p.screw_ratio
