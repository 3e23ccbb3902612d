"""MuJoCo side of the haptic interface: load, initialise from q, read q, residuals.

Only the simulator imports this module; controllers use ``kinematics`` and
``transmission``, which know nothing of MuJoCo.
"""
from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from .joint_map import ARM_JOINTS, MOTOR_JOINTS, joint_values, joint_values_along
from .kinematics import ik
from .params import DEFAULT, HapticInterfaceParams


def load_model(source: str | Path) -> mujoco.MjModel:
    """An MJCF file path, or MJCF text."""
    s = str(source)
    if s.lstrip().startswith("<"):
        return mujoco.MjModel.from_xml_string(s)
    return mujoco.MjModel.from_xml_path(s)


def qpos_for(model_or_xml, q, p: HapticInterfaceParams = DEFAULT) -> np.ndarray:
    """Full qpos of the model that realises q exactly (the analytic initialiser)."""
    model = model_or_xml if isinstance(model_or_xml, mujoco.MjModel) else load_model(model_or_xml)
    qpos = model.qpos0.copy()
    for name, val in joint_values(q, p).items():
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if jid < 0:
            raise KeyError(f"joint {name!r} is not in the model")
        adr = model.jnt_qposadr[jid]
        qpos[adr : adr + np.size(val)] = val
    return qpos


def qpos_along(model: mujoco.MjModel, Q, p: HapticInterfaceParams = DEFAULT) -> np.ndarray:
    """:func:`qpos_for` of every row of Q (n, 4): (n, nq), vectorised (joint_map.joint_values_along)."""
    values = joint_values_along(Q, p)
    out = np.tile(model.qpos0, (len(next(iter(values.values()))), 1))
    for name, val in values.items():
        adr = model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)]
        val = np.asarray(val)
        out[:, adr : adr + (val.shape[1] if val.ndim == 2 else 1)] = val.reshape(len(out), -1)
    return out


def set_configuration(model: mujoco.MjModel, data: mujoco.MjData, q, p: HapticInterfaceParams = DEFAULT) -> None:
    """Set every joint consistently with q, zero velocities, and run mj_forward."""
    data.qpos[:] = qpos_for(model, q, p)
    data.qvel[:] = 0.0
    data.act[:] = 0.0
    mujoco.mj_forward(model, data)


def set_configuration_from_P(model: mujoco.MjModel, data: mujoco.MjData, P, theta_m: float,
                             p: HapticInterfaceParams = DEFAULT) -> np.ndarray:
    """The initialiser from the end-effector point and the redundant coordinate (§4.1);
    returns the q it set."""
    q = ik(P, theta_m, p)
    set_configuration(model, data, q, p)
    return q


def _qadr(model: mujoco.MjModel, names) -> np.ndarray:
    return np.array([model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in names])


class Indices:
    """qpos/qvel addresses of the thesis' coordinates in one compiled model."""

    def __init__(self, model: mujoco.MjModel):
        names_q = list(ARM_JOINTS) + ["theta_m"]
        self.q = _qadr(model, names_q)
        self.dq = np.array(
            [model.jnt_dofadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in names_q]
        )
        self.motor_q = _qadr(model, MOTOR_JOINTS)
        self.motor_dq = np.array(
            [model.jnt_dofadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in MOTOR_JOINTS]
        )
        self.ee_site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "ee")
        self.ee_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "end_effector")
        self.base_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "median_base")
        # MuJoCo puts equality rows first, in definition order: the generator defines the
        # connect closures (3 rows each) before the gear couplings (1 row each)
        n_connect = int(np.sum(model.eq_type == mujoco.mjtEq.mjEQ_CONNECT))
        if not np.all(model.eq_type[:n_connect] == mujoco.mjtEq.mjEQ_CONNECT):
            raise ValueError("the model's connect equalities are not its first ones: this is not a model of "
                             "haptic_sim.devices.haptic_interface.mjcf")
        self.n_connect_rows = 3 * n_connect


def velocity_basis(model: mujoco.MjModel, data: mujoco.MjData, q, idx: "Indices",
                   p: HapticInterfaceParams = DEFAULT) -> np.ndarray:
    """V (nv x 4): the plant's joint velocities for unit rates of theta_11..13, theta_m, in
    the null space of the equality-constraint Jacobian at q (MuJoCo alone, no analytic
    model): every other joint rate follows from the closures and the gear couplings."""
    set_configuration(model, data, q, p)
    rows = np.flatnonzero(data.efc_type[: data.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY)
    if mujoco.mj_isSparse(model):
        Jc = np.zeros((data.nefc, model.nv))
        mujoco.mju_sparse2dense(Jc, data.efc_J, data.efc_J_rownnz, data.efc_J_rowadr, data.efc_J_colind)
    else:
        Jc = data.efc_J.reshape(data.nefc, model.nv)
    Jc = Jc[rows]
    free = np.setdiff1d(np.arange(model.nv), idx.dq)
    V = np.zeros((model.nv, 4))
    V[idx.dq, np.arange(4)] = 1.0
    V[free] = np.linalg.lstsq(Jc[:, free], -Jc[:, idx.dq], rcond=1e-12)[0]
    return V


def equality_violation(model: mujoco.MjModel, data: mujoco.MjData) -> tuple[float, float]:
    """(max connect gap [m], max gear/belt coupling error [rad]) from data.efc_pos.

    Valid after mj_forward or mj_step (the constraint rows are those of the last
    computed position).
    """
    rows = np.flatnonzero(data.efc_type[: data.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY)
    if rows.size == 0:
        return 0.0, 0.0
    ids = data.efc_id[rows]
    pos = np.abs(data.efc_pos[rows])
    is_connect = model.eq_type[ids] == mujoco.mjtEq.mjEQ_CONNECT
    gap = float(pos[is_connect].max()) if is_connect.any() else 0.0
    ang = float(pos[~is_connect].max()) if (~is_connect).any() else 0.0
    return gap, ang


def ee_rotation_angle(data: mujoco.MjData, ee_body: int) -> float:
    """Rotation angle of the end-effector from its initial (identity) orientation [rad]."""
    qw, *qv = data.xquat[ee_body]
    return 2.0 * float(np.arctan2(np.linalg.norm(qv), abs(qw)))


class InverseDynamics:
    """The motor torques that MuJoCo's own inverse dynamics (``mj_inverse``) gives for a joint
    motion (q, q_dot, q_ddot) of the thesis' coordinates, on a copy of the compiled MJCF with
    pin friction and damping off (the thesis' model has none, ch. 5):

    - the full qpos along the path q(s) = q + q_dot s + q_ddot s^2/2 comes from the analytic
      initialiser (``qpos_for``: every closure met exactly), and the full qvel and qacc from
      the centred differences of that qpos (``mj_differentiatePos``) at s = -h, 0, h, so both
      satisfy the closures to O(h^2) (the dependent joints' velocities and accelerations);
    - ``mj_inverse`` with the constraints disabled gives qfrc = M qacc + qfrc_bias (gravity,
      Coriolis and centripetal), the constraint forces left out because they do no virtual
      work along the closures' null space;
    - the motor torques follow by virtual work on that null space (``velocity_basis``, from
      MuJoCo's equality rows): V_mot^T C_m = V^T qfrc (eq. 5.32 from the plant's side).
    """

    def __init__(self, model_path: str | Path, p: HapticInterfaceParams = DEFAULT, h: float = 1e-4):
        self.model = load_model(model_path)
        self.model.dof_frictionloss[:] = 0.0
        self.model.dof_damping[:] = 0.0
        self.data = mujoco.MjData(self.model)
        self.idx = Indices(self.model)
        self.p, self.h = p, h

    def motor_torques(self, q, qd, qdd) -> np.ndarray:
        """C_m (4,) [N m] for the joint motion (q, q_dot, q_ddot) of theta_11..13, theta_m."""
        m, d, h = self.model, self.data, self.h
        q, qd, qdd = (np.asarray(v, dtype=float) for v in (q, qd, qdd))
        qpos = [qpos_for(m, q + qd * s + qdd * (s * s / 2), self.p) for s in (-h, 0.0, h)]
        back, fwd = np.zeros(m.nv), np.zeros(m.nv)
        mujoco.mj_differentiatePos(m, back, h, qpos[0], qpos[1])
        mujoco.mj_differentiatePos(m, fwd, h, qpos[1], qpos[2])
        V = velocity_basis(m, d, q, self.idx, self.p)
        flags = m.opt.disableflags
        m.opt.disableflags = flags | mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
        try:
            d.qpos[:], d.qvel[:], d.qacc[:] = qpos[1], (back + fwd) / 2, (fwd - back) / h
            mujoco.mj_inverse(m, d)
        finally:
            m.opt.disableflags = flags
        return np.linalg.solve(V[self.idx.motor_dq].T, V.T @ d.qfrc_inverse)
