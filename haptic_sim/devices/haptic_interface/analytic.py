"""The haptic interface's analytic plant (``device.backend: analytic``): the Lagrangian
dynamics of ch. 5 in the minimal coordinates q = [theta_11, theta_12, theta_13, theta_m],

    H(q) q_ddot + C(q, q_dot) q_dot + G(q) = T_v^T tau_mot + J^T F_knob      (eq. 5.6-5.37)

(dynamics_kernels.dynamics_terms: H with the rotor inertias J_mot through T_v, C q_dot,
G, J = dP/dq, T_v = d theta_mot/dq), solved for q_ddot by a Cholesky factorisation of H
and integrated by engine.analytic_plant. tau_mot are the rotor torques the current loops
hand the plant (clamped to the motors' ranges, as MuJoCo's ctrlrange), F_knob the hand's
force on the knob: the knob is fixed to the end-effector, which the parallelograms keep
from turning, so a force anywhere on it does the virtual work of the same force at P.

The loop-facing buffers (what the device's JointSignals address):
qpos = [q (4), theta_mot (4), P (3)], qvel = [q_dot (4), omega_mot (4), V (3)]: the motor
angles by the transmission (eq. 3.30, 3.35, 3.38; transmission.motor_angles), omega_mot
= T_v q_dot, P by the direct kinematics (eq. 3.26), V = J q_dot (eq. 4.28).

What it carries: the scenario's payload at P (it enters m_P of H, C and G) and gravity
off; what it cannot (friction of any kind: the pins' dry friction and damping of the MJCF,
the friction models of device.overrides.friction; contacts; MuJoCo's integrator choice) is
refused by :func:`refusal` or stated in models/haptic_interface/README.md.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from haptic_sim.engine import analytic_plant as ap
from haptic_sim.engine.jit import njit, stack_empty

from ..simulated import analytic_refusal, contacts_possible, poses_from_qpos
from . import dynamics_kernels as dyn
from . import kernels as kern
from .constants import consts
from .joint_map import ARM_JOINTS
from .params import DEFAULT
from .plant import qpos_along

#: the integration chosen by the convergence study of models/haptic_interface/README.md:
#: method and integration steps per physics step
METHOD, N_INT = ap.MIDPOINT, 1
#: qpos (and qvel) layout: q, the motor angles, P
Q, MOT, KNOB = 0, 4, 8
N_QPOS = 11


class HIDevice(NamedTuple):
    """The haptic interface's record in an analytic plant (engine.analytic_plant.Analytic.device):
    the constants, the payload and the memo of the state-only terms. The kernels take their
    scratch on the stack (engine.jit.stack_empty), no record of arrays is passed per call."""

    c: np.ndarray  #: the kernels' constants (constants.consts; G = 0 without gravity)
    payload_kg: float  #: the point mass carried by P [kg]
    memo: np.ndarray  #: (N_MEMO,) the terms of :func:`outputs`' last state, keyed by it (:func:`rhs`)


#: the memo's layout: the state x it is of (NaN: none), then at x the Cholesky factor L of H
#: (4x4, row-major), C q_dot, G, J (3x4) and T_v (4x4); none of them depends on the inputs
M_X, M_L, M_CV, M_G, M_J, M_TV, N_MEMO = 0, 8, 24, 28, 32, 44, 60


def new_memo() -> np.ndarray:
    """An empty memo (:class:`HIDevice`)."""
    return np.full(N_MEMO, math.nan)


@njit
def _cholesky(H, L):
    """L L^T = H, H (4x4) symmetric positive definite, into L (its lower triangle). Returns
    False where H is not positive definite."""
    for i in range(4):
        for j in range(i + 1):
            s = H[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            if i == j:
                if not s > 0.0:
                    return False
                L[i, i] = math.sqrt(s)
            else:
                L[i, j] = s / L[j, j]
    return True


@njit
def _cholesky_solve(L, b, out):
    """out = H^-1 b by the factor L of :func:`_cholesky` (forward, then back substitution)."""
    y = stack_empty(4)
    for i in range(4):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * y[k]
        y[i] = s / L[i, i]
    for i in range(3, -1, -1):
        s = y[i]
        for k in range(i + 1, 4):
            s -= L[k, i] * out[k]
        out[i] = s / L[i, i]


@njit
def _state_terms(dev, x, L, cv, G, J, Tv):
    """At x = [q, q_dot]: P relative to O' (eq. 3.15-3.22), the factor L of H (4x4), C q_dot,
    G, J and T_v of dynamics_terms (eq. 5.6-5.25), into the arrays given.
    Returns (status, px, py, pz): kernels.OK, a kinematics status, or SINGULAR where H is not
    positive definite."""
    q, qd = stack_empty(4), stack_empty(4)
    for i in range(4):
        q[i], qd[i] = x[i], x[4 + i]
    c = dev.c
    trig = stack_empty((4, 3))
    sin_m = dyn.arm_trig(q, c, trig)
    st, px, py, pz = kern.delta_dk_trig(trig[0, 0], trig[1, 0], trig[0, 1], trig[1, 1], trig[0, 2], trig[1, 2], c)
    if st != kern.OK:
        return st, px, py, pz
    H = stack_empty((4, 4))
    t = dyn.Terms(H, cv, G, J, stack_empty(3), Tv, stack_empty(3))
    st = dyn.dynamics_terms_trig(q, qd, trig, sin_m, px, py, pz, dev.payload_kg, c, t)
    if st != kern.OK:
        return st, px, py, pz
    if not _cholesky(H, L):
        return kern.SINGULAR, px, py, pz
    return kern.OK, px, py, pz


@njit
def _memo_holds(memo, x):
    """Whether the memo is of the state x (every component equal; NaN never is)."""
    for i in range(8):
        if memo[M_X + i] != x[i]:
            return False
    return True


@njit
def _memo_copy(memo, to_memo, L, cv, G, J, Tv):
    """The memo's terms into L, cv, G, J, Tv, or (to_memo) theirs into the memo."""
    for r in range(4):
        for k in range(4):
            if to_memo:
                memo[M_L + 4 * r + k], memo[M_TV + 4 * r + k] = L[r, k], Tv[r, k]
            else:
                L[r, k], Tv[r, k] = memo[M_L + 4 * r + k], memo[M_TV + 4 * r + k]
        if to_memo:
            memo[M_CV + r], memo[M_G + r] = cv[r], G[r]
        else:
            cv[r], G[r] = memo[M_CV + r], memo[M_G + r]
    for r in range(3):
        for k in range(4):
            if to_memo:
                memo[M_J + 4 * r + k] = J[r, k]
            else:
                J[r, k] = memo[M_J + 4 * r + k]


@njit
def rhs(dev, x, tau, F, xdot):
    """x_dot = [q_dot, q_ddot] of the module docstring's equation at x = [q, q_dot], tau the
    rotor torques (4) [N m], F the knob force (3) [N]. The terms that depend on x alone come
    from the memo where it is of x (the step's first stage after :func:`outputs`), else from
    :func:`_state_terms`. Returns a status (kernels.OK, or where the kinematics or H fail)."""
    L, cv, G, J, Tv = stack_empty((4, 4)), stack_empty(4), stack_empty(4), stack_empty((3, 4)), stack_empty((4, 4))
    if _memo_holds(dev.memo, x):
        _memo_copy(dev.memo, False, L, cv, G, J, Tv)
    else:
        st = _state_terms(dev, x, L, cv, G, J, Tv)[0]
        if st != kern.OK:
            return st
    b = stack_empty(4)
    for r in range(4):
        b[r] = (Tv[0, r] * tau[0] + Tv[1, r] * tau[1] + Tv[2, r] * tau[2] + Tv[3, r] * tau[3]
                + J[0, r] * F[0] + J[1, r] * F[1] + J[2, r] * F[2] - cv[r] - G[r])
    qdd = stack_empty(4)
    _cholesky_solve(L, b, qdd)
    for i in range(4):
        xdot[i], xdot[4 + i] = x[4 + i], qdd[i]
    return kern.OK


@njit
def outputs(dev, x, qpos, qvel):
    """qpos, qvel of the module docstring from x (NaN where the kinematics or H fail), with the
    terms of x into the memo (for the next step's first :func:`rhs`; the memo is emptied
    where they fail)."""
    c, memo = dev.c, dev.memo
    L, cv, G, J, Tv = stack_empty((4, 4)), stack_empty(4), stack_empty(4), stack_empty((3, 4)), stack_empty((4, 4))
    st, px, py, pz = _state_terms(dev, x, L, cv, G, J, Tv)
    if st == kern.OK:
        _memo_copy(memo, True, L, cv, G, J, Tv)
        for i in range(8):
            memo[M_X + i] = x[i]
    else:
        memo[M_X] = math.nan
    st2, theta_n, beta, pz_base, _, _ = kern.lower_dk(x[3], c)
    if st != kern.OK or st2 != kern.OK:
        for i in range(N_QPOS):
            qpos[i] = qvel[i] = math.nan
        return
    for i in range(4):
        qpos[Q + i], qvel[Q + i] = x[i], x[4 + i]
    # the motor angles, eq. 3.30, 3.35, 3.38 (transmission.motor_angles), and omega_mot = T_v q_dot
    dm = x[3] - c[kern.THETA_M0]
    db = (beta - c[kern.BETA_0]) * (1.0 + 1.0 / c[kern.TAU_56])
    for i in range(3):
        ing = (x[i] - c[kern.THETA_10]) / c[kern.TAU_56] + db
        qpos[MOT + i] = ing / c[kern.TAU_34] + dm * (1.0 - 1.0 / c[kern.TAU_34])
        qvel[MOT + i] = Tv[i, i] * x[4 + i] + Tv[i, 3] * x[7]
    qpos[MOT + 3], qvel[MOT + 3] = dm / c[kern.TAU_12], Tv[3, 3] * x[7]
    qpos[KNOB], qpos[KNOB + 1], qpos[KNOB + 2] = px, py, pz + pz_base  # eq. 3.26
    for a in range(3):
        qvel[KNOB + a] = J[a, 0] * x[4] + J[a, 1] * x[5] + J[a, 2] * x[6] + J[a, 3] * x[7]


ap.register(HIDevice, rhs, outputs)


def refusal(scn, model):
    """The first part of the scenario the analytic plant cannot carry, as the error to raise
    (devices.simulated.analytic_refusal), or None."""
    ov = scn.device.overrides
    for name in ("frictionloss", "damping"):
        if getattr(ov, name):
            return analytic_refusal(f"device.overrides.{name} = {getattr(ov, name)!r}", "the minimal model has no "
                                    "pin friction", f"remove device.overrides.{name} (or set it to 0)")
    if ov.friction.active:
        return analytic_refusal("device.overrides.friction", "the minimal model has no friction (tight pins, "
                                "LuGre, stage friction)", "switch device.overrides.friction off")
    if scn.rates.integrator != "model":
        return analytic_refusal(f"rates.integrator = {scn.rates.integrator!r}", "it chooses MuJoCo's integrator; "
                                "the analytic plant has its own (models/haptic_interface/README.md)",
                                "remove rates.integrator")
    if contacts_possible(model):
        return analytic_refusal(f"device.model = {scn.device.model!r}", "its geoms can make contacts, which the "
                                "minimal model does not have", "use a model without contacts")
    return None


def plant(scn, model, data, idx) -> ap.AnalyticPlant:
    """The analytic plant of the scenario, from the device's MuJoCo model at its keyframe
    (``data``: q, q_dot, the actuators' ranges and the joints' stops); raises the
    :func:`refusal`."""
    why = refusal(scn, model)
    if why is not None:
        raise why
    c = consts(DEFAULT)
    if not scn.device.overrides.gravity:
        c = c.copy()
        c[kern.G] = 0.0
    dev = HIDevice(c, float(scn.device.overrides.payload_mass_kg), new_memo())
    x0 = np.concatenate([data.qpos[idx.q], data.qvel[idx.dq]])
    limited = model.actuator_ctrllimited.astype(bool)[:, None]
    ctrl_range = np.where(limited, model.actuator_ctrlrange, [-np.inf, np.inf])
    names = [*ARM_JOINTS, "theta_m"]
    jids = [model.joint(n).id for n in names]
    on = [i for i, j in enumerate(jids) if model.jnt_limited[j]]
    limits = (np.array(on, dtype=np.int64), model.jnt_range[[jids[i] for i in on], 0],
              model.jnt_range[[jids[i] for i in on], 1], [names[i] for i in on])
    return ap.AnalyticPlant(dev, x0, scn.rates.dt, N_INT, METHOD, ctrl_range, N_QPOS, N_QPOS, limits)


def fill_poses(log, model, data, columns) -> None:
    """The logged body poses from the logged q (``columns``: theta_11..13, theta_m): the
    MJCF's configuration that realises each q (plant.qpos_along), its kinematics."""
    qpos = qpos_along(model, np.stack([log.column(c) for c in columns], axis=1))
    poses_from_qpos(log, model, data, lambda n: qpos[n])
