"""The offline redundancy study of thesis §4.7: the end-effector motion is prescribed
(trajectories.py), each of the nine methods (controllers/redundancy_methods.py) gives the
joint motion through its inverse kinematics, and the indices come from that motion
(indices.py).

The integrators, one per level, at the fixed step dt (the thesis' kinematics rate; 1 ms):

- velocity (4.39-4.41): q_dot_k = J^+ (s_dot_k + K_p (s_k - FK(q_k))) + P q_dot_0,
  q_{k+1} = q_k + q_dot_k dt (explicit Euler, the CLIK error of the last step fed back);
- position (§2.3, 4.49): reading B, q_k = NR(s_k) from q_{k-1} + P dq_0; reading A,
  q_k = NR(s_k) from q_NR,k + P q_0 with q_NR,k = NR(s_k) from q_NR,k-1 (the task-only track);
- acceleration (4.54-4.57): q_ddot_k = J^+ (s_ddot_rif - J_dot q_dot) + q_ddot_n with
  s_ddot_rif = s_ddot_k + K_p (s_k - FK(q_k)) + K_d (s_dot_k - J q_dot_k), then
  q_dot_{k+1} = q_dot_k + q_ddot_k dt, q_{k+1} = q_k + q_dot_{k+1} dt (semi-implicit Euler: the
  self-motion oscillators of methods 7-9 keep their energy, where explicit Euler adds some).

The motion starts at rest at q_0 = ik(s(0), theta_m = 77.5 deg) (the mean of the working range,
§4.6; the thesis does not say), or at a given q_0 (the §4.8 test).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from haptic_sim.config.controller import InternalMotionSpec
from haptic_sim.controllers import redundancy_methods as RM
from haptic_sim.devices import KinematicsError
from haptic_sim.devices.haptic_interface import dynamics as D
from haptic_sim.devices.haptic_interface import kinematics as K
from haptic_sim.devices.haptic_interface.params import DEFAULT, HapticInterfaceParams

from .indices import indices
from .trajectories import TRAJECTORIES, Trajectory

#: the start angle of the crank when no q_0 is given, rad
THETA_M_START = np.radians(77.5)
#: the end-effector error beyond which a run is reported as diverged, m
DIVERGED_M = 1e-3


@dataclass
class Motion:
    """The integrated joint motion: ``t`` (N,), ``q`` (N, 4) [rad], ``P`` (N, 3) the end-effector
    by the direct kinematics of q, ``s`` (N, 3) the prescribed one [m]; ``status`` 'ok',
    'failed' (the kinematics broke: ``reason``) or 'diverged' (|s - P| > DIVERGED_M); the
    arrays stop at the last sample reached."""

    method: int
    trajectory: str
    dt: float
    t: np.ndarray
    q: np.ndarray
    P: np.ndarray
    s: np.ndarray
    status: str = "ok"
    reason: str = ""
    #: methods 7-9: the in-loop law's signals at each sample (N, 9), named by
    #: ``AccelerationLevel.signal_names`` (G1, G2, G3, the centroids, ICT, s_0, nu); else None
    signals: np.ndarray | None = None


def law_gains(overrides: dict | None = None) -> dict:
    """The in-loop law's gains (``InternalMotionSpec``, validated) with ``overrides``."""
    return InternalMotionSpec(**(overrides or {})).model_dump()


def make_method(method: int, dt: float, params=None, p: HapticInterfaceParams = DEFAULT):
    """The block of ``method`` (1..9) with ``params`` (its record; None: the defaults)."""
    if method not in RM.METHODS:
        raise ValueError(f"method must be one of 1..9, got {method!r}")
    level, index = RM.METHODS[method]
    par = params if params is not None else RM.default_params(method)
    if level == "velocity":
        return RM.VelocityLevel(index, par, law_gains(), p), par
    if level == "position":
        return RM.PositionLevel(index, par, law_gains(), p), par
    gains = par.gains(dt) if method == 9 else par.gains()
    return RM.AccelerationLevel(InternalMotionSpec(**gains), dt, p), par


def start_configuration(traj: Trajectory, p: HapticInterfaceParams = DEFAULT) -> np.ndarray:
    return K.ik(traj.sample(0.0)[0][0], THETA_M_START, p)


def integrate(method: int, traj: Trajectory, dt: float = 1e-3, q0=None, params=None,
              clik: RM.ClikAccelerationParams | None = None, p: HapticInterfaceParams = DEFAULT) -> Motion:
    """The joint motion of ``method`` along ``traj`` at the step ``dt`` (module docstring)."""
    block, par = make_method(method, dt, params, p)
    n = int(round(traj.duration / dt)) + 1
    t = np.arange(n) * dt
    S, V, A = traj.sample(t)
    q = np.asarray(start_configuration(traj, p) if q0 is None else q0, dtype=float).copy()
    Q, P = np.full((n, 4), np.nan), np.full((n, 3), np.nan)
    out = Motion(method, traj.name, dt, t, Q, P, S)
    if block.level == "acceleration":
        out.signals = np.full((n, len(block.signal_names)), np.nan)
    step = {"velocity": _velocity_steps, "position": _position_steps, "acceleration": _acceleration_steps}
    try:
        step[block.level](block, par, clik or RM.ClikAccelerationParams(), q, S, V, A, dt, Q, P, p, out.signals)
    except KinematicsError as exc:
        out.status, out.reason = "failed", str(exc)
    reached = int(np.sum(np.all(np.isfinite(Q), axis=1)))
    out.t, out.q, out.P, out.s = t[:reached], Q[:reached], P[:reached], S[:reached]
    if out.signals is not None:
        out.signals = out.signals[:reached]
    if out.status == "ok":
        err = np.linalg.norm(out.P - out.s, axis=1).max()
        if not err <= DIVERGED_M:
            out.status, out.reason = "diverged", f"end-effector error {err:.3g} m > {DIVERGED_M} m"
    return out


def row(method: int, trajectory: str, dt: float = 1e-3, params=None, p: HapticInterfaceParams = DEFAULT) -> dict:
    """One row of the comparison: ``method`` (1..9) on the trajectory named ``trajectory``
    (trajectories.TRAJECTORIES) at the step ``dt``: method, trajectory, status, ict_mean,
    ict_std, crms_Nm (4), cmax_Nm (4), wmax_rpm (4), theta_m_range_deg ([min, max]), with
    dt_s, ee_error_max_m, tau_mujoco_max_diff_Nm (the MuJoCo cross-check) and reason
    (indices.indices)."""
    if trajectory not in TRAJECTORIES:
        raise ValueError(f"trajectory must be one of {sorted(TRAJECTORIES)}, got {trajectory!r}")
    return indices(integrate(method, TRAJECTORIES[trajectory], dt, params=params, p=p), p)


def _velocity_steps(block, par, _clik, q, S, V, _A, dt, Q, P, p, _sig):
    for k in range(S.shape[0]):
        pose = K.dk(q, p)
        J = K.jacobian(q, p, pose)
        Q[k], P[k] = q, pose.P
        if not np.linalg.norm(S[k] - pose.P) <= DIVERGED_M:
            return
        Jp, _ = RM.pinv_and_projector(J)
        qd = Jp @ (V[k] + par.Kp * (S[k] - pose.P)) + block.null_rate(q, J, dt)
        q = q + qd * dt


def _newton_raphson(q, s, par, p):
    """§2.3: q <- q + J^+ (s - FK(q)) until ||s - FK(q)|| <= eps; returns (q, FK(q))."""
    for _ in range(par.max_iter):
        pose = K.dk(q, p)
        e = s - pose.P
        if np.linalg.norm(e) <= par.eps:
            return q, pose.P
        Jp, _ = RM.pinv_and_projector(K.jacobian(q, p, pose))
        q = q + Jp @ e
    raise KinematicsError(f"Newton-Raphson did not reach {par.eps} m in {par.max_iter} iterations at q = {list(q)}")


def _position_steps(block, par, _clik, q, S, _V, _A, dt, Q, P, p, _sig):
    q, P[0] = _newton_raphson(q, S[0], par, p)
    Q[0], q_nr = q, q
    for k in range(1, S.shape[0]):
        J = K.jacobian(q, p)
        if par.reading == "A":
            q_nr, _ = _newton_raphson(q_nr, S[k], par, p)
            seed = block.offset_seed(q, J, q_nr, K.jacobian(q_nr, p), dt)
        else:
            seed = q + block.null_step(q, J, dt)
        q, P[k] = _newton_raphson(seed, S[k], par, p)
        Q[k] = q


def _acceleration_steps(block, _par, clik, q, S, V, A, dt, Q, P, p, sig):
    qd = np.zeros(4)
    dyn = D.DynamicsTerms.empty()
    for k in range(S.shape[0]):
        pose = K.dk(q, p)
        D.terms_at(q, qd, pose.p_rel, p, out=dyn)
        Q[k], P[k] = q, pose.P
        if not np.linalg.norm(S[k] - pose.P) <= DIVERGED_M:
            return
        J = dyn.J
        a = A[k] + clik.Kp * (S[k] - pose.P) + clik.Kd * (V[k] - J @ qd)
        Jp, _ = RM.pinv_and_projector(J)
        qdd_p = Jp @ (a - dyn.Jdot_qd)
        qdd = qdd_p + block.null_acceleration(dyn, qdd_p)
        sig[k] = block.signals()
        qd = qd + qdd * dt
        q = q + qd * dt
