"""Kinematics of the S.L.O.T.H. linear Delta (thesis §2.1), NumPy and numba, no MuJoCo.

With the symbols of params.py (column i at R_c u_i, carriage height q_i, platform joint at
P + r_p u_i, rod vector d_i = P - R u_i - q_i e_z, R = R_c - r_p), each chain is the
sphere constraint

    Phi_i(P, q) = |P - R u_i - q_i e_z|² - L² = 0                          (K.1)

Inverse kinematics (the platform below the carriages, d_iz < 0):

    q_i = z + sqrt(L² - (x - R u_ix)² - (y - R u_iy)²)                      (K.2)

Direct kinematics: P is the lower intersection of the three spheres of radius L about
C_i = R u_i + q_i e_z (K.1); subtracting sphere 1 from spheres 2 and 3 gives two linear
equations that give x, y as affine functions of z, and sphere 1 a quadratic in z  (K.3)

Velocities, from d/dt (K.1): d_i . P' = d_iz q_i', i.e. D P' = D_z q'  with D the matrix
of rows d_i^T and D_z = diag(d_iz):

    P' = J q',  J = D^-1 D_z                                                (K.4)

Accelerations: d_i' = P' - q_i' e_z and d_i . P'' = d_iz q_i'' - |d_i'|², so

    P'' = J q'' + J' q',  J' q' = -D^-1 [|d_i'|²]_i                          (K.5)

Singularities: D_z singular (a rod horizontal, d_iz = 0: a carriage moves the platform
no more, the inverse-kinematic singularity) or D singular (the three rods parallel to a
plane: the platform moves with the carriages locked, the direct-kinematic singularity).
``singularity_measures`` returns min |d_iz| / L and |det D| / L³; the workspace sizing of
models/sloth/README.md bounds the condition number of J (both sides in metres, so it is
dimensionless and well defined).
"""
from __future__ import annotations

import numpy as np

from haptic_sim.devices import KinematicsError  # raised where the pose is out of reach or singular
from haptic_sim.engine.jit import njit

from .params import DEFAULT, TRAVEL_MARGIN, SlothParams


def Ru(p: SlothParams) -> np.ndarray:
    """R u_i, shape (3, 3) rows (z components 0)."""
    return p.R * p.u


@njit
def ik_kernel(P, Ru, L, out):
    """(K.2) into out; returns False if a chain cannot reach P."""
    for i in range(3):
        dx, dy = P[0] - Ru[i, 0], P[1] - Ru[i, 1]
        h2 = L * L - dx * dx - dy * dy
        if h2 <= 0.0:
            return False
        out[i] = P[2] + np.sqrt(h2)
    return True


@njit
def dk_kernel(q, Ru, L, out):
    """(K.3) into out (the lower solution); returns False if the spheres do not meet."""
    # 2 (C_i - C_1) . P = |C_i|² - |C_1|², i = 2, 3: [a_i b_i] [x y]^T = e_i - c_i z
    a2, b2, c2 = 2.0 * (Ru[1, 0] - Ru[0, 0]), 2.0 * (Ru[1, 1] - Ru[0, 1]), 2.0 * (q[1] - q[0])
    a3, b3, c3 = 2.0 * (Ru[2, 0] - Ru[0, 0]), 2.0 * (Ru[2, 1] - Ru[0, 1]), 2.0 * (q[2] - q[0])
    n1 = Ru[0, 0] ** 2 + Ru[0, 1] ** 2 + q[0] ** 2
    e2 = Ru[1, 0] ** 2 + Ru[1, 1] ** 2 + q[1] ** 2 - n1
    e3 = Ru[2, 0] ** 2 + Ru[2, 1] ** 2 + q[2] ** 2 - n1
    det = a2 * b3 - a3 * b2
    # x = x0 + x1 z, y = y0 + y1 z
    x0, x1 = (e2 * b3 - e3 * b2) / det, (-c2 * b3 + c3 * b2) / det
    y0, y1 = (a2 * e3 - a3 * e2) / det, (-a2 * c3 + a3 * c2) / det
    # sphere 1: (x - X1)² + (y - Y1)² + (z - q1)² = L²
    fx, fy = x0 - Ru[0, 0], y0 - Ru[0, 1]
    A = x1 * x1 + y1 * y1 + 1.0
    B = 2.0 * (x1 * fx + y1 * fy - q[0])
    C = fx * fx + fy * fy + q[0] * q[0] - L * L
    disc = B * B - 4.0 * A * C
    if disc < 0.0:
        return False
    z = (-B - np.sqrt(disc)) / (2.0 * A)
    out[0], out[1], out[2] = x0 + x1 * z, y0 + y1 * z, z
    return True


@njit
def inv3(A, out):
    """out = A^-1 (3x3, cofactors); returns det A."""
    c00 = A[1, 1] * A[2, 2] - A[1, 2] * A[2, 1]
    c01 = A[1, 2] * A[2, 0] - A[1, 0] * A[2, 2]
    c02 = A[1, 0] * A[2, 1] - A[1, 1] * A[2, 0]
    det = A[0, 0] * c00 + A[0, 1] * c01 + A[0, 2] * c02
    if det == 0.0:
        return 0.0
    r = 1.0 / det
    out[0, 0] = c00 * r
    out[1, 0] = c01 * r
    out[2, 0] = c02 * r
    out[0, 1] = (A[0, 2] * A[2, 1] - A[0, 1] * A[2, 2]) * r
    out[1, 1] = (A[0, 0] * A[2, 2] - A[0, 2] * A[2, 0]) * r
    out[2, 1] = (A[0, 1] * A[2, 0] - A[0, 0] * A[2, 1]) * r
    out[0, 2] = (A[0, 1] * A[1, 2] - A[0, 2] * A[1, 1]) * r
    out[1, 2] = (A[0, 2] * A[1, 0] - A[0, 0] * A[1, 2]) * r
    out[2, 2] = (A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]) * r
    return det


@njit
def motion_kernel(q, qd, Ru, L, P, D, Dinv, J, Jdqd, Pd):
    """From the carriage heights and speeds: P (K.3), D and D^-1, J (K.4), J' q' (K.5) and
    P' = J q', into the given arrays. Returns det D (0: singular or unreachable)."""
    if not dk_kernel(q, Ru, L, P):
        return 0.0
    for i in range(3):
        D[i, 0], D[i, 1], D[i, 2] = P[0] - Ru[i, 0], P[1] - Ru[i, 1], P[2] - q[i]
    det = inv3(D, Dinv)
    if det == 0.0:
        return 0.0
    for r in range(3):
        for c in range(3):
            J[r, c] = Dinv[r, c] * D[c, 2]
    for r in range(3):
        Pd[r] = J[r, 0] * qd[0] + J[r, 1] * qd[1] + J[r, 2] * qd[2]
    for r in range(3):
        acc = 0.0
        for i in range(3):
            ddx, ddy, ddz = Pd[0], Pd[1], Pd[2] - qd[i]
            acc -= Dinv[r, i] * (ddx * ddx + ddy * ddy + ddz * ddz)
        Jdqd[r] = acc
    return det


# ----------------------------------------------------------------------------- NumPy API
def ik(P, p: SlothParams = DEFAULT) -> np.ndarray:
    """Carriage heights q [m] for the platform point P [m] (K.2)."""
    q = np.empty(3)
    if not ik_kernel(np.asarray(P, float), Ru(p), p.L, q):
        raise KinematicsError(f"P = {np.asarray(P).tolist()} is out of reach (a rod is shorter than the distance)")
    return q


def dk(q, p: SlothParams = DEFAULT) -> np.ndarray:
    """Platform point P [m] for the carriage heights q [m] (K.3, the solution below the carriages)."""
    P = np.empty(3)
    if not dk_kernel(np.asarray(q, float), Ru(p), p.L, P):
        raise KinematicsError(f"q = {np.asarray(q).tolist()}: the three chains cannot close")
    return P


def rod_vectors(P, q, p: SlothParams = DEFAULT) -> np.ndarray:
    """d_i = P - R u_i - q_i e_z (rows), each of length L at a closed pose."""
    return np.asarray(P, float)[None, :] - Ru(p) - np.outer(np.asarray(q, float), [0.0, 0.0, 1.0])


def motion(q, qd=None, p: SlothParams = DEFAULT) -> dict:
    """P, D, J (K.4), J' q' (K.5) and P' at (q, q'); raises KinematicsError where singular."""
    q = np.asarray(q, float)
    qd = np.zeros(3) if qd is None else np.asarray(qd, float)
    P, Pd, Jdqd = np.empty(3), np.empty(3), np.empty(3)
    D, Dinv, J = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    if motion_kernel(q, qd, Ru(p), p.L, P, D, Dinv, J, Jdqd, Pd) == 0.0:
        raise KinematicsError(f"q = {q.tolist()} is unreachable or singular")
    return {"P": P, "D": D, "J": J, "Jdot_qd": Jdqd, "Pd": Pd}


def jacobian(q, p: SlothParams = DEFAULT) -> np.ndarray:
    """J = dP/dq = D^-1 D_z (K.4)."""
    return motion(q, p=p)["J"]


def condition_number(q, p: SlothParams = DEFAULT) -> float:
    """2-norm condition number of J (K.4)."""
    return float(np.linalg.cond(jacobian(q, p)))


def singularity_measures(q, p: SlothParams = DEFAULT) -> tuple[float, float]:
    """(min_i |d_iz| / L, |det D| / L³): zero at the inverse- and direct-kinematic
    singularities of the module docstring."""
    P = dk(q, p)
    D = rod_vectors(P, q, p)
    return float(np.min(np.abs(D[:, 2])) / p.L), float(abs(np.linalg.det(D)) / p.L**3)


def workspace_grid(p: SlothParams = DEFAULT, n_r: int = 7, n_phi: int = 24, n_z: int = 9) -> np.ndarray:
    """Points of the useful-workspace cylinder (§2.1): the axis, rings out to its radius
    (the rim included), n_z levels from bottom to top. Shape (N, 3)."""
    pts = []
    for z in np.linspace(*p.workspace_z, n_z):
        pts.append((0.0, 0.0, z))
        for r in np.linspace(p.workspace_radius / (n_r - 1), p.workspace_radius, n_r - 1):
            for a in np.linspace(0.0, 2 * np.pi, n_phi, endpoint=False):
                pts.append((r * np.cos(a), r * np.sin(a), z))
    return np.asarray(pts)


def workspace_conditioning(p: SlothParams = DEFAULT, **grid) -> dict:
    """Over the workspace grid: the largest condition number of J, the largest rod angle
    from the vertical [deg], the carriage-height range [m] and the smallest singularity
    measures. Raises KinematicsError if a point is out of reach."""
    conds, angles, qs, s1, s2 = [], [], [], [], []
    for P in workspace_grid(p, **grid):
        q = ik(P, p)
        conds.append(condition_number(q, p))
        D = rod_vectors(P, q, p)
        angles.append(np.degrees(np.max(np.arccos(np.clip(-D[:, 2] / p.L, -1, 1)))))
        qs.append(q)
        a, b = singularity_measures(q, p)
        s1.append(a)
        s2.append(b)
    qs = np.asarray(qs)
    return {"cond_max": float(np.max(conds)), "cond_min": float(np.min(conds)),
            "rod_angle_max_deg": float(np.max(angles)), "q_range": (float(qs.min()), float(qs.max())),
            "dz_over_L_min": float(np.min(s1)), "detD_over_L3_min": float(np.min(s2))}


def home_q(p: SlothParams = DEFAULT) -> np.ndarray:
    """Carriage heights at home [m] (the zero of every motor angle): ik of ``p.home_P``."""
    return ik(np.asarray(p.home_P, float), p)


def travel_limits(p: SlothParams = DEFAULT) -> tuple[float, float]:
    """Carriage stroke [m]: the useful workspace's carriage-height range plus TRAVEL_MARGIN."""
    lo, hi = workspace_conditioning(p, n_r=4, n_phi=36, n_z=2)["q_range"]
    return lo - TRAVEL_MARGIN, hi + TRAVEL_MARGIN
