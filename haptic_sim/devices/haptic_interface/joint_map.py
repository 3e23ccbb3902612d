"""Every joint of the MJCF model as a function of q (the analytic initialiser).

NumPy and the compiled kinematics. ``joint_values(q)`` returns {joint name: value} for all hinge and slide
joints and the end-effector's free-joint pose, consistent with every equality
constraint of ``models/haptic_interface/haptic_interface.xml`` to round-off. The MJCF
generator builds the model at ``HOME_Q`` with the same functions, so the two cannot
disagree.
"""
from __future__ import annotations

import numpy as np

from . import kernels as kern
from . import transmission as tr
from .constants import consts
from .kinematics import dk
from .params import DEFAULT, HapticInterfaceParams

CRANK_JOINTS = ("theta_m", "theta_m_2", "theta_m_3")
ARM_JOINTS = ("theta_11", "theta_12", "theta_13")
MOTOR_JOINTS = ("motor_1", "motor_2", "motor_3", "motor_4")
Y = np.array([0.0, 1.0, 0.0])


def home_q(p: HapticInterfaceParams = DEFAULT) -> np.ndarray:
    """Reference pose: theta_1i = theta_10, theta_m = theta_m0 (zero of every motor)."""
    return np.array([p.theta_10] * 3 + [p.theta_m0])


def rot_z(phi: float) -> np.ndarray:
    c, s = np.cos(phi), np.sin(phi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rot_axis(axis: np.ndarray, ang: float) -> np.ndarray:
    """Rodrigues rotation about a unit axis (MuJoCo's hinge convention)."""
    k = np.asarray(axis, dtype=float)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(ang) * K + (1 - np.cos(ang)) * K @ K


def rod_direction_local(q, i: int, p: HapticInterfaceParams = DEFAULT) -> np.ndarray:
    """Unit vector B_i -> C_i in the frame of arm i (j_i of eq. 4.16, rotated)."""
    pose = dk(q, p)
    phi = p.phi[i]
    Ri = rot_z(phi)
    th = pose.q[i]
    B = pose.lower.pz_base * np.array([0, 0, 1.0]) + Ri @ np.array(
        [p.r + p.a * np.cos(th), 0.0, p.a * np.sin(th)]
    )
    C = pose.P + Ri @ np.array([p.c, 0.0, 0.0])
    j = (C - B) / p.b
    # arm frame = chain frame turned by (theta_1i - theta_10) about -y_i
    R_arm = Ri @ rot_axis(-Y, th - p.theta_10)
    return R_arm.T @ j


def pin_axis_b(d0: np.ndarray) -> np.ndarray:
    """Second axis of the universal pin at B: normal to y_i and to the rod at home."""
    a = np.cross(Y, d0)
    return a / np.linalg.norm(a)


def universal_angles(d0: np.ndarray, d: np.ndarray) -> tuple[float, float]:
    """(q_a, q_b) with R(y, q_a) R(a_b, q_b) d0 = d, the pin's two hinges in order."""
    ab = pin_axis_b(d0)
    e = np.cross(ab, d0)
    # y-component is invariant under R(y, .): cos q_b d0_y + sin q_b e_y = d_y
    A, B = d0[1], e[1]
    R = np.hypot(A, B)
    psi = np.arctan2(B, A)
    qb = psi - np.arccos(np.clip(d[1] / R, -1.0, 1.0))
    cands = [qb, psi + np.arccos(np.clip(d[1] / R, -1.0, 1.0))]
    qb = min(cands, key=lambda x: abs((x + np.pi) % (2 * np.pi) - np.pi))
    u = np.cos(qb) * d0 + np.sin(qb) * e
    qa = np.arctan2(d[0], d[2]) - np.arctan2(u[0], u[2])
    qa = (qa + np.pi) % (2 * np.pi) - np.pi
    return float(qa), float(qb)


def joint_values(q, p: HapticInterfaceParams = DEFAULT) -> dict[str, float | np.ndarray]:
    """All model joints from q = [theta_11, theta_12, theta_13, theta_m]."""
    q = np.asarray(q, dtype=float)
    pose = dk(q, p)
    lo = pose.lower
    out: dict[str, float | np.ndarray] = {"base_z": lo.pz_base}
    mot = tr.motor_angles(q, p)
    ing_abs = tr.theta_ing(q, p)
    q_home = home_q(p)
    for i in range(3):
        out[ARM_JOINTS[i]] = q[i]
        out[CRANK_JOINTS[i]] = q[3]
        out[f"theta_n_{i + 1}"] = lo.theta_n
        # wheels 4-5 hinge on the crank: relative rotation = absolute - crank's
        out[f"ing_{i + 1}"] = ing_abs[i] - (q[3] - p.theta_m0)
        d0 = rod_direction_local(q_home, i, p)
        d = rod_direction_local(q, i, p)
        qa, qb = universal_angles(d0, d)
        for j in (1, 2):
            out[f"pin_{i + 1}{j}_a"] = qa
            out[f"pin_{i + 1}{j}_b"] = qb
    for k in range(4):
        out[MOTOR_JOINTS[k]] = mot[k]
    out["stage_78"] = p.tau_18 * mot[3]
    out["ee_free"] = np.concatenate([pose.P, [1.0, 0.0, 0.0, 0.0]])
    return out


def joint_values_along(Q, p: HapticInterfaceParams = DEFAULT) -> dict[str, np.ndarray]:
    """:func:`joint_values` of every row of Q (n, 4), vectorised over the rows (a run's logged
    q, whose body poses are drawn after it): the same formulas, the kinematics by the compiled
    kernels (NaN rows where they fail), the rods' directions and the pins' angles as arrays."""
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    c = consts(p)
    n = len(Q)
    P, pz_base, theta_n = np.full((n, 3), np.nan), np.full(n, np.nan), np.full(n, np.nan)
    for k in range(n):
        st, th_n, _, pzb, _, _ = kern.lower_dk(Q[k, 3], c)
        st2, px, py, pz = kern.delta_dk(Q[k, 0], Q[k, 1], Q[k, 2], c)
        if st == kern.OK and st2 == kern.OK:
            P[k], pz_base[k], theta_n[k] = (px, py, pz + pzb), pzb, th_n
    tm = Q[:, 3]
    # eq. 3.30, 3.35, 3.38 (transmission.motor_angles, theta_ing) on the rows
    db = np.arccos((p.k - p.m * np.sin(tm)) / p.n) - tr.beta_0(p)
    ing_abs = (Q[:, :3] - p.theta_10) / p.tau_56 + (db * (1 + 1 / p.tau_56))[:, None]
    dm = tm - p.theta_m0
    mot = np.empty((n, 4))
    mot[:, :3] = ing_abs / p.tau_34 + (dm * (1 - 1 / p.tau_34))[:, None]
    mot[:, 3] = dm / p.tau_12
    out: dict[str, np.ndarray] = {"base_z": pz_base}
    q_home = home_q(p)
    wrap = lambda x: (x + np.pi) % (2 * np.pi) - np.pi  # noqa: E731
    for i in range(3):
        th = Q[:, i]
        out[ARM_JOINTS[i]], out[CRANK_JOINTS[i]], out[f"theta_n_{i + 1}"] = th, tm, theta_n
        out[f"ing_{i + 1}"] = ing_abs[:, i] - dm
        # rod_direction_local on the rows: j = (C - B) / b in the chain's frame, then the arm's
        cf, sf = np.cos(p.phi[i]), np.sin(p.phi[i])
        rho = p.r + p.a * np.cos(th)
        jx = (P[:, 0] + cf * p.c - cf * rho) / p.b
        jy = (P[:, 1] + sf * p.c - sf * rho) / p.b
        jz = (P[:, 2] - pz_base - p.a * np.sin(th)) / p.b
        lx, ly = cf * jx + sf * jy, -sf * jx + cf * jy
        ang = th - p.theta_10
        d = np.stack([np.cos(ang) * lx + np.sin(ang) * jz, ly, -np.sin(ang) * lx + np.cos(ang) * jz], axis=1)
        # universal_angles on the rows
        d0 = rod_direction_local(q_home, i, p)
        ab = pin_axis_b(d0)
        e = np.cross(ab, d0)
        R, psi = np.hypot(d0[1], e[1]), np.arctan2(e[1], d0[1])
        acos = np.arccos(np.clip(d[:, 1] / R, -1.0, 1.0))
        qb = np.where(np.abs(wrap(psi - acos)) <= np.abs(wrap(psi + acos)), psi - acos, psi + acos)
        u = np.cos(qb)[:, None] * d0 + np.sin(qb)[:, None] * e
        qa = wrap(np.arctan2(d[:, 0], d[:, 2]) - np.arctan2(u[:, 0], u[:, 2]))
        for j in (1, 2):
            out[f"pin_{i + 1}{j}_a"], out[f"pin_{i + 1}{j}_b"] = qa, qb
    for k in range(4):
        out[MOTOR_JOINTS[k]] = mot[:, k]
    out["stage_78"] = p.tau_18 * mot[:, 3]
    out["ee_free"] = np.concatenate([P, np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))], axis=1)
    return out
