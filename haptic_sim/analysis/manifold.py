"""MuJoCo's multibody model linearised on its constraint manifold, in minimal coordinates.

A closed-chain device (the haptic interface's parallelograms, the S.L.O.T.H.'s rods and
screws) is modelled in MuJoCo with every joint of its tree plus equality constraints that
close the chains, soft but stiff. Differentiating MuJoCo's dynamics in all nv coordinates
would bring the constraints' stiffness in as spurious fast modes. Here the configuration
is kept on the manifold h(q) = 0 (h: the equality rows' residuals ``efc_pos``):

- independent coordinates q_I: n_m = nv - rank(J_h) of the dofs, the motor shafts where
  they span the tangent space (every device here), else the dofs a pivoted QR of the
  tangent basis picks; the others, q_D, are dependent;
- a position q_I + dq_I is completed onto the manifold by Newton's method on h in q_D
  (least squares: the chains' redundant closure rows are allowed);
- a velocity v_I is completed by J_D v_D = -J_I v_I, so J_h v = 0;
- the accelerations are those of the rigid chains, from MuJoCo's mass matrix M and
  smooth forces f (``qfrc_smooth``: actuators, passive forces, gravity and bias, the
  applied body forces): qacc = W a_I + c with qvel = W v_I on the tangent space and c the
  dependent accelerations that J qacc + J' v = 0 asks for, and W^T (M qacc - f) = 0 (the
  reactions do no work on the manifold). MuJoCo's own qacc there is not used: its soft
  constraints regularise the reactions, a few per cent short of the rigid ones at the
  instant the state lies on the manifold, and its loop reaches the rigid motion only once
  the closures have deflected (by ~1e-8 m).

The mechanical state is x = (q_I, v_I): 2 n_m states. :func:`linearise` differentiates
x' = (v_I, a_I(q_I, v_I, tau, F)) and the sensed positions by central differences. The
inequality constraints (contacts, joint limits) are not part of it: the linear model is
the free plant, whatever of them is active at the operating point.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.linalg import qr

#: relative rank tolerance of the constraint Jacobian
RANK_TOL = 1e-9
#: central-difference steps: positions [rad or m], velocities [rad/s or m/s], torques [N·m], forces [N]
H_Q, H_V, H_TAU, H_F = 1e-6, 1e-5, 1e-3, 1e-3


@dataclass(frozen=True)
class Mechanics:
    """The linearised mechanics: x' = A x + B_tau tau + B_F F, sensed positions y = C x,
    with x = (q_I, v_I); ``independent`` the dofs q_I, ``coordinate_names`` their joints."""

    A: np.ndarray
    B_tau: np.ndarray
    B_F: np.ndarray
    C: np.ndarray
    independent: np.ndarray
    coordinate_names: tuple[str, ...]


class Manifold:
    """The constraint manifold of a model at an operating point (module docstring).

    ``model`` is copied, with dry friction (``dof_frictionloss``) removed: a Coulomb force
    at rest has no derivative, and the linear model is the plant without it. ``prefer_dofs``:
    the dofs to take as the independent coordinates where they can be (the motor shafts)."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, prefer_dofs):
        self.m = m = copy.copy(model)
        m.dof_frictionloss[:] = 0.0
        self.d = d = mujoco.MjData(m)
        d.qpos[:], d.qvel[:], d.ctrl[:] = data.qpos, data.qvel, data.ctrl
        d.xfrc_applied[:] = data.xfrc_applied
        mujoco.mj_fwdPosition(m, d)
        J = self.jacobian()
        if J.shape[0]:
            s = np.linalg.svd(J, compute_uv=False)
            rank = int(np.sum(s > RANK_TOL * s[0]))
        else:
            rank = 0
        n_m = m.nv - rank
        prefer = np.asarray(prefer_dofs, dtype=np.int64)
        self.independent = self._pick(J, n_m, prefer)
        self.dependent = np.setdiff1d(np.arange(m.nv), self.independent)
        self.q0 = self.project(data.qpos.copy())
        self.v0 = self.velocity(self.q0, data.qvel[self.independent])

    def jacobian(self) -> np.ndarray:
        """The equality rows' Jacobian at d's last computed position (ne, nv)."""
        m, d = self.m, self.d
        if mujoco.mj_isSparse(m):
            J = np.zeros((d.nefc, m.nv))
            mujoco.mju_sparse2dense(J, d.efc_J, d.efc_J_rownnz, d.efc_J_rowadr, d.efc_J_colind)
        else:
            J = d.efc_J[: d.nefc * m.nv].reshape(d.nefc, m.nv)
        return J[: d.ne].copy()

    def _pick(self, J, n_m, prefer):
        """n_m independent dofs: ``prefer`` where it spans the tangent space, else QR's choice."""
        if J.shape[0] == 0:
            return np.arange(self.m.nv)
        Vt = np.linalg.svd(J)[2]
        N = Vt[self.m.nv - n_m:].T  # the tangent space's basis
        if len(prefer) == n_m:
            sv = np.linalg.svd(N[prefer], compute_uv=False)
            if sv[-1] > 1e-6 * sv[0]:
                return np.sort(prefer)
        _, _, piv = qr(N.T, pivoting=True)
        return np.sort(piv[:n_m])

    def project(self, qpos: np.ndarray) -> np.ndarray:
        """qpos with its dependent dofs moved onto the manifold (Newton on h, least squares)."""
        m, d = self.m, self.d
        dq = np.zeros(m.nv)
        for _ in range(50):
            d.qpos[:] = qpos
            mujoco.mj_fwdPosition(m, d)
            r = d.efc_pos[: d.ne]
            if not r.size or np.max(np.abs(r)) < 1e-14:
                break
            J = self.jacobian()
            dq[:] = 0.0
            dq[self.dependent] = -np.linalg.lstsq(J[:, self.dependent], r, rcond=None)[0]
            mujoco.mj_integratePos(m, qpos, dq, 1.0)
        else:
            raise ArithmeticError("the closed chains cannot be assembled at this configuration")
        return qpos

    def velocity(self, qpos: np.ndarray, v_ind: np.ndarray) -> np.ndarray:
        """The full qvel on the manifold at qpos with independent velocities v_ind."""
        m, d = self.m, self.d
        d.qpos[:] = qpos
        mujoco.mj_fwdPosition(m, d)
        v = np.zeros(m.nv)
        v[self.independent] = v_ind
        J = self.jacobian()
        if J.shape[0]:
            v[self.dependent] = -np.linalg.lstsq(J[:, self.dependent], J[:, self.independent] @ v_ind, rcond=None)[0]
        return v

    def configuration(self, dq_ind: np.ndarray) -> np.ndarray:
        """The manifold's qpos at q_I = q_I0 + dq_ind."""
        dq = np.zeros(self.m.nv)
        dq[self.independent] = dq_ind
        q = self.q0.copy()
        mujoco.mj_integratePos(self.m, q, dq, 1.0)
        return self.project(q)

    def flow(self, dx, tau, F, body, positions):
        """(x', y) at x = x0 + dx, torques tau (ctrl), force F [N] on ``body``: x' =
        (v_I, a_I) with a_I the rigid chains' accelerations (module docstring), y =
        ``positions(qpos)`` (the sensed positions)."""
        n = len(self.independent)
        q = self.configuration(dx[:n])
        v_I = self.v0[self.independent] + dx[n:]
        W = self.tangent(q)
        v = W @ v_I
        m, d = self.m, self.d
        d.qpos[:], d.qvel[:], d.ctrl[: len(tau)] = q, v, tau
        if body is not None:
            d.xfrc_applied[body, :3] = F
        mujoco.mj_forward(m, d)
        M = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M)
        c = self._drift(q, v)  # qacc = W a_I + c keeps J qacc + J' v = 0
        a_I = np.linalg.solve(W.T @ M @ W, W.T @ (d.qfrc_smooth - M @ c))
        return np.concatenate([v_I, a_I]), positions(q)

    def tangent(self, qpos: np.ndarray) -> np.ndarray:
        """W (nv, n_m): qvel = W v_I is the velocity on the manifold at qpos."""
        return np.stack([self.velocity(qpos, e) for e in np.eye(len(self.independent))], axis=1)

    def _drift(self, qpos, v, h=1e-6):
        """The dependent accelerations of a_I = 0: qacc_D = -J_D^+ J' v (J' v by central
        differences of J along v)."""
        c = np.zeros(self.m.nv)
        if not self.dependent.size or not np.any(v):
            return c
        Jv = []
        for sign in (1.0, -1.0):
            q = qpos.copy()
            mujoco.mj_integratePos(self.m, q, v, sign * h)
            self.d.qpos[:] = q
            mujoco.mj_fwdPosition(self.m, self.d)
            Jv.append(self.jacobian() @ v)
        self.d.qpos[:] = qpos
        mujoco.mj_fwdPosition(self.m, self.d)
        J = self.jacobian()
        c[self.dependent] = -np.linalg.lstsq(J[:, self.dependent], (Jv[0] - Jv[1]) / (2 * h), rcond=None)[0]
        return c


def linearise(manifold: Manifold, tau0, F0, body, positions) -> Mechanics:
    """Central differences of :meth:`Manifold.flow` about (x0, tau0, F0)."""
    n = len(manifold.independent)
    x0 = np.zeros(2 * n)
    tau0, F0 = np.asarray(tau0, float), np.asarray(F0, float)

    def column(step, h):
        (fp, yp), (fm, ym) = step(h), step(-h)
        return (fp - fm) / (2 * h), (yp - ym) / (2 * h)

    A, C = [], []
    for j in range(2 * n):
        e = np.zeros(2 * n)
        e[j] = 1.0
        h = H_Q if j < n else H_V
        a, c = column(lambda s: manifold.flow(x0 + s * e, tau0, F0, body, positions), h)
        A.append(a)
        C.append(c)
    B_tau = [column(lambda s: manifold.flow(x0, tau0 + s * np.eye(len(tau0))[k], F0, body, positions), H_TAU)[0]
             for k in range(len(tau0))]
    B_F = [column(lambda s: manifold.flow(x0, tau0, F0 + s * np.eye(3)[a], body, positions), H_F)[0]
           for a in range(3)] if body is not None else [np.zeros(2 * n)] * 3
    C = np.array(C).T
    C[:, n:] = 0.0  # positions do not depend on velocities (differences of round-off)
    names = tuple(manifold.m.joint(int(manifold.m.dof_jntid[i])).name or f"dof{i}" for i in manifold.independent)
    return Mechanics(np.array(A).T, np.array(B_tau).T, np.array(B_F).T, C, manifold.independent, names)
