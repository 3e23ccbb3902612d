"""The S.L.O.T.H.'s analytic plant (``device.backend: analytic``): the joint-space dynamics
of dynamics.py (D.1-D.4) in the carriage heights q, integrated by engine.analytic_plant.

State x = [q, q'] (carriage heights [m] and speeds [m/s]); inputs the motor torques tau_m
[N·m] (clamped to the motors' ctrlrange C_max by the analytic plant, as MuJoCo clamps ctrl)
and the hand's force F_knob on the platform [N]. The right-hand side is (D.1) solved for q'':

    q'' = M(q)^-1 (F + J^T F_knob - C(q, q') q' - G(q) - b q' + f_stop),  F = (2 pi/p) tau_m

The MuJoCo plant (models/sloth) carries the same bodies: the screw and the Oldham coupling
as equalities (here exact: theta_i = (2 pi/p)(q_i - q_i,home)), the rods as the lumped
masses of dynamics.py (exactly: the MJCF's rods are two point masses m_rod/2 at their ends
as a rigid body), the platform's payload on the platform (m_P + payload), the viscous
friction b at the carriage, gravity, and the carriage travel as joint limits. The stops
f_stop are MuJoCo's soft limit (solref (t_c, zeta) of params.LIMIT_SOLREF, the default
solimp): a carriage past its stop by r (q - bound) gets the force that sets its acceleration to

    q_i'' = d a_ref + (1 - d) a_free,   a_ref = -(2 / (d_max t_c)) q_i' - (d / (d_max t_c zeta)²) r

on the row's exact effective mass (M^-1)_ii, where MuJoCo's regularisation takes its
inverse-weight approximation at qpos0; inside the travel f_stop = 0.

The loop-facing buffers (what the device's JointSignals address): qpos = [theta (3), P (3),
q (3), tilt], qvel = [theta' (3), V (3), q' (3), 0]: the motor angles theta = (2 pi/p)(q -
q_home) and speeds (2 pi/p) q', the platform P by the direct kinematics (K.3) and V = J q'
(K.4), the carriage heights, and the platform tilt, 0: the parallelograms are exact here
(so is the closure: the plant's gap is 0).
"""
from __future__ import annotations

from dataclasses import replace
from typing import NamedTuple

import numpy as np

from haptic_sim import signals as S
from haptic_sim.engine import analytic_plant as ap
from haptic_sim.engine.jit import njit, stack_empty

from ..simulated import analytic_refusal, contacts_possible, poses_from_qpos
from .dynamics import Buffers, Masses, terms_kernel
from .kinematics import Ru, home_q, inv3, motion_kernel, travel_limits
from .params import DEFAULT, LIMIT_SOLREF, SlothParams
from .plant import configuration_qpos

#: the MJCF the analytic model's numbers are those of (mjcf.py writes it from params.py;
#: check-model holds the two to 1e-9)
SHIPPED_MODEL = "models/sloth/scene.xml"

#: the integration chosen by the convergence study of models/sloth/README.md ("Analytic plant"):
#: method and integration steps per physics step
METHOD, N_INT = ap.RK4, 1
#: qpos (and qvel) layout: the motor angles, P, q, the tilt
MOT, KNOB, Q, TILT = 0, 3, 6, 9
N_QPOS = 10

#: MuJoCo's default solimp (d0, d_width, width, midpoint, power): the stops of the MJCF set none
SOLIMP_DEFAULT = (0.9, 0.95, 0.001, 0.5, 2.0)


class Stops(NamedTuple):
    """The carriage travel [lo, hi] [m] and its soft limit: time constant t_c [s], damping
    ratio zeta, impedance (d0, d_width, width [m], midpoint, power) (MuJoCo's solref, solimp)."""

    lo: float
    hi: float
    t_c: float
    zeta: float
    d0: float
    d_width: float
    width: float
    mid: float
    power: float


class SlothDevice(NamedTuple):
    """The S.L.O.T.H.'s record in an analytic plant (engine.analytic_plant.Analytic.device):
    the constants of (D.2)-(D.4) (dynamics.Masses, the platform's payload in m_P), the screw
    ratio 2 pi/p [rad/m], the carriage heights at home [m] and the stops. The kernels take
    their scratch on the stack (engine.jit.stack_empty): no record of heap arrays is
    passed per call beyond the constants' own."""

    masses: Masses
    ratio: float
    q_home: np.ndarray
    stops: Stops


def device(p: SlothParams = DEFAULT, payload_kg: float = 0.0, gravity: bool = True) -> SlothDevice:
    """The record for the parameters ``p`` (the scenario's lead, friction and motor), a payload
    on the platform and gravity on or off."""
    lo, hi = travel_limits(p)
    return SlothDevice(Masses(Ru(p), p.L, p.m_C, p.m_reflected, p.m_P + payload_kg, p.b_carriage,
                              p.gravity if gravity else 0.0), p.screw_ratio, home_q(p),
                       Stops(lo, hi, *LIMIT_SOLREF, *SOLIMP_DEFAULT))


@njit
def _impedance(r, s):
    """MuJoCo's constraint impedance d(r) of solimp (s.d0, s.d_width, s.width, s.mid, s.power)."""
    x = abs(r) / s.width
    if x >= 1.0 or s.d0 == s.d_width:
        return s.d_width
    if s.power == 1.0:
        y = x
    elif x <= s.mid:
        y = (1.0 / s.mid ** (s.power - 1.0)) * x ** s.power
    else:
        y = 1.0 - (1.0 / (1.0 - s.mid) ** (s.power - 1.0)) * (1.0 - x) ** s.power
    return s.d0 + y * (s.d_width - s.d0)


@njit
def rhs(dev, x, tau, F, xdot):
    """[q', q''] of (D.1) at x = [q, q'] into xdot (module docstring), for the clamped motor
    torques tau [N·m] and the platform force F [N]. Returns 0, or 1 where the chains cannot
    close or are singular (xdot not written)."""
    q, qd = x[:3], x[3:]
    out = Buffers(stack_empty(3), stack_empty(3), stack_empty((3, 3)), stack_empty((3, 3)), stack_empty((3, 3)),
                  stack_empty(3), stack_empty((3, 3)), stack_empty(3), stack_empty(3))
    if terms_kernel(q, qd, dev.masses, out) == 0.0:
        return 1
    J, M, h, Minv = out.J, out.M, out.h, stack_empty((3, 3))
    f_q = stack_empty(3)
    for r in range(3):
        f_q[r] = dev.ratio * tau[r] + J[0, r] * F[0] + J[1, r] * F[1] + J[2, r] * F[2] - h[r]
    inv3(M, Minv)
    for r in range(3):
        xdot[r] = qd[r]
        xdot[3 + r] = Minv[r, 0] * f_q[0] + Minv[r, 1] * f_q[1] + Minv[r, 2] * f_q[2]
    s = dev.stops
    for i in range(3):  # the soft stops, one row each on its exact effective mass (module docstring)
        r = q[i] - s.lo if q[i] < s.lo else (q[i] - s.hi if q[i] > s.hi else 0.0)
        if r == 0.0:
            continue
        d = _impedance(r, s)
        dmax_tc = s.d_width * s.t_c
        a_ref = -(2.0 / dmax_tc) * qd[i] - d / (dmax_tc * s.zeta) ** 2 * r
        f = d * (a_ref - xdot[3 + i]) / Minv[i, i]
        if (r < 0.0 and f > 0.0) or (r > 0.0 and f < 0.0):  # a stop pushes, never pulls
            for j in range(3):
                xdot[3 + j] += Minv[j, i] * f
    return 0


@njit
def outputs(dev, x, qpos, qvel):
    """The loop-facing buffers of x (module docstring); P, V NaN where the chains cannot close."""
    q, qd = x[:3], x[3:]
    P, Pd, Jdqd = stack_empty(3), stack_empty(3), stack_empty(3)
    D, Dinv, J = stack_empty((3, 3)), stack_empty((3, 3)), stack_empty((3, 3))
    ok = motion_kernel(q, qd, dev.masses.Ru, dev.masses.L, P, D, Dinv, J, Jdqd, Pd) != 0.0
    for i in range(3):
        qpos[MOT + i] = dev.ratio * (q[i] - dev.q_home[i])
        qvel[MOT + i] = dev.ratio * qd[i]
        qpos[KNOB + i] = P[i] if ok else np.nan
        qvel[KNOB + i] = Pd[i] if ok else np.nan
        qpos[Q + i] = q[i]
        qvel[Q + i] = qd[i]
    qpos[TILT] = 0.0
    qvel[TILT] = 0.0


ap.register(SlothDevice, rhs, outputs)


def analytic_plant(dev: SlothDevice, dt: float, q0, qd0=None, ctrl_range=None, method: int | None = None,
                   n_int: int | None = None) -> ap.AnalyticPlant:
    """The analytic plant of the record ``dev`` from the carriage heights q0 and speeds qd0,
    the motor torques clamped to ``ctrl_range`` (3, 2) [N·m] (default +-C_max of the motor),
    stepping dt by ``n_int`` steps of ``method`` (default METHOD, N_INT); the stability monitor
    checks the carriage stops."""
    x0 = np.concatenate([np.asarray(q0, float), np.zeros(3) if qd0 is None else np.asarray(qd0, float)])
    s = dev.stops
    limits = (Q + np.arange(3, dtype=np.int64), np.full(3, s.lo), np.full(3, s.hi),
              [f"carriage_{k}" for k in (1, 2, 3)])
    if ctrl_range is None:
        ctrl_range = np.tile([-DEFAULT.motor.C_max, DEFAULT.motor.C_max], (3, 1))
    return ap.AnalyticPlant(dev, x0, dt, N_INT if n_int is None else n_int, METHOD if method is None else method,
                            ctrl_range, N_QPOS, N_QPOS, limits)


def plant(scn, p: SlothParams, model, data, idx) -> ap.AnalyticPlant:
    """The scenario's analytic plant (``p``: its parameters, devices.sloth.simulated.device_params)
    from the MJCF at the scenario's keyframe (the carriage heights and speeds; the motors'
    ctrlrange); refuses what the joint-space model cannot carry."""
    if scn.rates.integrator != "model":
        raise analytic_refusal(f"rates.integrator = {scn.rates.integrator!r}", "it chooses MuJoCo's integrator; the "
                               "analytic plant has its own (models/sloth/README.md)", "remove rates.integrator")
    if scn.device.model != SHIPPED_MODEL:
        raise analytic_refusal(f"device.model = {scn.device.model!r}", "the joint-space model is that of params.py, "
                               f"the numbers of {SHIPPED_MODEL}; another MJCF's are not read", "use the shipped model")
    if contacts_possible(model):
        raise analytic_refusal(f"device.model = {scn.device.model!r}", "its geoms can make contacts, which the "
                               "joint-space model does not have", "use a model without contacts")
    ov = scn.device.overrides
    return analytic_plant(device(p, ov.payload_mass_kg, ov.gravity), scn.rates.dt, data.qpos[idx.q],
                          data.qvel[idx.qd], model.actuator_ctrlrange[:3])


def fill_poses(log, model, data, p: SlothParams, idx) -> None:
    """The logged body poses from the logged carriage heights: the MJCF's configuration that
    realises each q (plant.configuration_qpos), its kinematics."""
    Q_log = np.stack([log.column(c) for c in S.Q.columns()], axis=1)
    q_home = home_q(p)
    poses_from_qpos(log, model, data, lambda n: configuration_qpos(model, Q_log[n], p, idx, q_home))


def hold_torques(p: SlothParams = DEFAULT, q=None, payload_kg: float = 0.0) -> np.ndarray:
    """The motor torques that hold the platform still at q (home by default): G(q) p / (2 pi) [N·m]."""
    from .dynamics import terms

    t = terms(home_q(p) if q is None else q, p=replace(p, m_platform=p.m_platform + payload_kg))
    return t.G / p.screw_ratio
