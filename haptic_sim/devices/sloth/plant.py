"""MuJoCo-side helpers for the S.L.O.T.H. model (models/sloth/): addresses of the contract
joints, a plant state set from the analytic model, the velocity basis of the closed
chains, the closure gap and the platform tilt."""
from __future__ import annotations

import mujoco
import numpy as np

from .kinematics import dk, home_q, rod_vectors
from .params import DEFAULT, SlothParams


def rod_angles(d: np.ndarray, u: np.ndarray, t: np.ndarray, L: float) -> tuple[float, float]:
    """Universal-joint angles (about the carriage's tangent t, then the rod frame's x) that
    point a rod along d (carriage frame x = u radial, y = t, z up; rod along its frame's
    -z): d / L = (-cos th2 sin th1, sin th2, -cos th2 cos th1) in (u, t, z)."""
    return float(np.arctan2(-(d @ u), -d[2])), float(np.arcsin(np.clip((d @ t) / L, -1.0, 1.0)))


class Indices:
    """qpos/dof addresses of the contract joints of a S.L.O.T.H. model."""

    def __init__(self, model: mujoco.MjModel):
        def jid(name):
            j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
            if j < 0:
                raise ValueError(f"not a S.L.O.T.H. model: it has no joint {name!r} (see models/sloth/README.md)")
            return j

        self.carriage = [jid(f"carriage_{k}") for k in (1, 2, 3)]
        self.motor = [jid(f"motor_{k}") for k in (1, 2, 3)]
        self.rods = [[(jid(f"rod_{k}{j}_a"), jid(f"rod_{k}{j}_b")) for j in (1, 2)] for k in (1, 2, 3)]
        self.free = jid("platform_free")
        self.platform = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "platform")
        self.site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "platform")
        self.q = np.array([model.jnt_qposadr[j] for j in self.carriage])
        self.qd = np.array([model.jnt_dofadr[j] for j in self.carriage])
        self.motor_q = np.array([model.jnt_qposadr[j] for j in self.motor])
        self.motor_dq = np.array([model.jnt_dofadr[j] for j in self.motor])
        self.P = int(model.jnt_qposadr[self.free])
        self.V = int(model.jnt_dofadr[self.free])
        self.eq_connect = np.flatnonzero(model.eq_type == mujoco.mjtEq.mjEQ_CONNECT)
        self.eq_screw = np.flatnonzero(model.eq_type == mujoco.mjtEq.mjEQ_JOINT)
        self.other_dofs = np.setdiff1d(np.arange(model.nv), self.qd)
        # equality rows come first in efc, in equality order: 3 per connect, 1 per joint coupling
        sizes = np.where(model.eq_type == mujoco.mjtEq.mjEQ_CONNECT, 3, 1)
        starts = np.concatenate(([0], np.cumsum(sizes)[:-1]))
        self.connect_rows = np.concatenate([np.arange(s, s + 3) for s in starts[self.eq_connect]])


def configuration_qpos(model, q, p: SlothParams = DEFAULT, idx: Indices | None = None,
                       q_home: np.ndarray | None = None) -> np.ndarray:
    """The MJCF's qpos at the carriage heights q through the analytic model: DK for the
    platform, the rod angles of each rod vector, the rotors at (2 pi/p)(q - q_home)."""
    idx = idx or Indices(model)
    q = np.asarray(q, float)
    P = dk(q, p)
    D = rod_vectors(P, q, p)
    qpos = model.qpos0.copy()
    qpos[idx.q] = q
    qpos[idx.motor_q] = p.screw_ratio * (q - (home_q(p) if q_home is None else q_home))
    for i in range(3):
        th1, th2 = rod_angles(D[i], p.u[i], p.t[i], p.L)
        for a, b in idx.rods[i]:
            qpos[model.jnt_qposadr[a]] = th1
            qpos[model.jnt_qposadr[b]] = th2
    qpos[idx.P:idx.P + 3] = P
    qpos[idx.P + 3:idx.P + 7] = (1.0, 0.0, 0.0, 0.0)
    return qpos


def set_configuration(model, data, q, p: SlothParams = DEFAULT, idx: Indices | None = None) -> np.ndarray:
    """qpos from the carriage heights q (:func:`configuration_qpos`), qvel = 0, mj_forward;
    returns P."""
    idx = idx or Indices(model)
    data.qpos[:] = configuration_qpos(model, q, p, idx)
    data.qvel[:] = 0.0
    mujoco.mj_forward(model, data)
    return data.qpos[idx.P:idx.P + 3].copy()


def equality_jacobian(model, data) -> np.ndarray:
    """Rows of the equality constraints (connects and screws) at the last computed position, (ne, nv)."""
    if mujoco.mj_isSparse(model):
        Jc = np.zeros((data.nefc, model.nv))
        mujoco.mju_sparse2dense(Jc, data.efc_J, data.efc_J_rownnz, data.efc_J_rowadr, data.efc_J_colind)
    else:
        Jc = data.efc_J.reshape(data.nefc, model.nv).copy()
    return Jc[np.flatnonzero(data.efc_type[: data.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY)]


def velocity_basis(model, data, idx: Indices) -> np.ndarray:
    """V (nv, 3): the joint velocities of the closed chains for unit carriage speeds,
    qvel = V q' (the other dofs solved from the equality rows J_eq V = 0)."""
    J = equality_jacobian(model, data)
    V = np.zeros((model.nv, 3))
    V[idx.qd, :] = np.eye(3)
    V[idx.other_dofs, :] = -np.linalg.solve(J[:, idx.other_dofs], J[:, idx.qd])
    return V


def connect_gap(data, idx: Indices) -> float:
    """Largest closure error of the six rod-platform connects [m] (last computed position)."""
    return float(np.max(np.abs(data.efc_pos[idx.connect_rows])))


def screw_slip(data, idx: Indices, screw_ratio: float, q_home: np.ndarray) -> float:
    """Largest violation of theta = (2 pi/p)(q - q_home), expressed at the carriage [m]."""
    return float(np.max(np.abs(data.qpos[idx.motor_q] / screw_ratio - (data.qpos[idx.q] - q_home))))


def tilt(data, idx: Indices) -> float:
    """Rotation angle of the platform from its home orientation [rad] (ideally 0)."""
    w = abs(float(data.qpos[idx.P + 3]))
    return float(2.0 * np.arccos(min(w, 1.0)))
