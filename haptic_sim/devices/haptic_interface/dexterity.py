"""The three dexterity indices that the velocity- and position-level redundancy methods of
ch. 4 maximise, and their numerical gradients (thesis §4.4-4.5, eq. 4.42-4.48).

- ``ICT`` (methods 1, 4, 7): w = 1/cond(J) = sigma_min/sigma_max of the full 3x4 J (4.42, A.27);
- ``ICT_DELTA`` (methods 2, 5): w = 1/cond(J_delta) of the Delta's 3x3 block alone (4.47); it
  does not depend on theta_m (J_delta = J_x^-1 J_q of 4.18 sees only theta_11..13), so its
  gradient has a zero 4th component and P alone maps it onto the self-motion;
- ``KIM_KHOSLA`` (methods 3, 6): w = m (prod lambda_i)^(1/m) / sum lambda_i, lambda_i the
  eigenvalues of J J^T, m = 3 (4.48): the geometric over the arithmetic mean, written as
  3 det(J J^T)^(1/3) / trace(J J^T) (no eigenvalues needed).

The gradient is the component-wise centred difference of eq. 4.44 over the four joints,
(w(q + delta e_k) - w(q - delta e_k)) / 2 delta, each evaluation through the direct kinematics
(kernels.lower_dk, delta_dk) and J (kernels.jacobian), compiled.
"""
from __future__ import annotations

import math

import numpy as np

from haptic_sim.devices import KinematicsError
from haptic_sim.engine.jit import njit, stack_empty

from . import kernels as kern
from . import redundancy_kernels as red_kern
from .constants import consts
from .params import DEFAULT, HapticInterfaceParams

ICT, ICT_DELTA, KIM_KHOSLA = 0, 1, 2
#: the index of each name, as the methods' records name it
INDEX = {"ict": ICT, "ict_delta": ICT_DELTA, "kim_khosla": KIM_KHOSLA}


@njit
def _kim_khosla(J):
    """3 det(J J^T)^(1/3) / trace(J J^T) (eq. 4.48) of a 3x4 J."""
    G = stack_empty((3, 3))
    for r in range(3):
        for k in range(3):
            G[r, k] = J[r, 0] * J[k, 0] + J[r, 1] * J[k, 1] + J[r, 2] * J[k, 2] + J[r, 3] * J[k, 3]
    det = (G[0, 0] * (G[1, 1] * G[2, 2] - G[1, 2] * G[2, 1]) - G[0, 1] * (G[1, 0] * G[2, 2] - G[1, 2] * G[2, 0])
           + G[0, 2] * (G[1, 0] * G[2, 1] - G[1, 1] * G[2, 0]))
    tr = G[0, 0] + G[1, 1] + G[2, 2]
    return 3.0 * max(det, 0.0) ** (1.0 / 3.0) / tr


@njit
def index_value(q, kind, c):
    """(status, w) of the index ``kind`` at q (4): the direct kinematics, J (4.28) and w."""
    st, theta_n, _, _, _, _ = kern.lower_dk(q[3], c)
    if st != kern.OK:
        return st, math.nan
    st, px, py, pz = kern.delta_dk(q[0], q[1], q[2], c)
    if st != kern.OK:
        return st, math.nan
    J = stack_empty((3, 4))
    st = kern.jacobian(px, py, pz, q, theta_n, c, J)
    if st != kern.OK:
        return st, math.nan
    if kind == KIM_KHOSLA:
        return kern.OK, _kim_khosla(J)
    if kind == ICT_DELTA:
        for r in range(3):
            J[r, 3] = 0.0  # [J_delta 0] has the singular values of J_delta
    return kern.OK, red_kern.ict(J)


@njit
def index_gradient(q, kind, delta, c, out):
    """grad w at q into out (4) by the centred difference of eq. 4.44; returns a status code."""
    qs = stack_empty(4)
    for k in range(4):
        for j in range(4):
            qs[j] = q[j]
        qs[k] = q[k] + delta
        st, wp = index_value(qs, kind, c)
        if st != kern.OK:
            return st
        qs[k] = q[k] - delta
        st, wm = index_value(qs, kind, c)
        if st != kern.OK:
            return st
        out[k] = (wp - wm) / (2.0 * delta)
    return kern.OK


def value(q, kind: int, p: HapticInterfaceParams = DEFAULT) -> float:
    """The index ``kind`` (ICT, ICT_DELTA, KIM_KHOSLA) at q."""
    st, w = index_value(np.asarray(q, dtype=float), kind, consts(p))
    if st != kern.OK:
        raise KinematicsError(f"dexterity index at q = {list(q)}: {kern.STATUS_TEXT[st]}")
    return float(w)


def gradient(q, kind: int, delta: float = 1e-4, p: HapticInterfaceParams = DEFAULT) -> np.ndarray:
    """grad w (4,) by the centred difference of eq. 4.44 with step ``delta`` [rad]."""
    out = np.empty(4)
    st = index_gradient(np.asarray(q, dtype=float), kind, float(delta), consts(p), out)
    if st != kern.OK:
        raise KinematicsError(f"dexterity gradient at q = {list(q)}: {kern.STATUS_TEXT[st]}")
    return out
