"""The S.L.O.T.H. as an analytic plant: the joint-space dynamics of dynamics.py (D.1-D.4)
integrated in the carriage heights, no MuJoCo.

State x = [q, q'] (carriage heights [m] and speeds [m/s]); inputs the motor torques tau_m
[N·m] (clamped to the motor's C_max, as the MuJoCo plant's ctrlrange) and the force F_ext on
the platform at P [N] (the operator's hand). The right-hand side is (D.1) solved for q'':

    q'' = M(q)^-1 (F + J^T F_ext - C(q, q') q' - G(q) - b q' + f_stop),  F = (2 pi/p) tau_m

The MuJoCo plant (models/sloth) carries the same bodies: the screw and the Oldham coupling
as equalities (here exact: theta_i = (2 pi/p)(q_i - q_i,home)), the rods as the lumped
masses of dynamics.py, the platform's payload on the platform (m_P + payload), the viscous
friction b at the carriage, gravity, and the carriage travel as joint limits. The stops
f_stop are MuJoCo's soft limit (solref (t_c, zeta) of params.LIMIT_SOLREF, the default
solimp): a carriage past its stop by r < 0 gets the force that sets its acceleration to

    q_i'' = d a_ref + (1 - d) a_free,   a_ref = -(2 / (d_max t_c)) q_i' - (d / (d_max t_c zeta)²) r

on the row's exact effective mass (M^-1)_ii here, MuJoCo's inverse-weight approximation
there; inside the travel f_stop = 0 and nothing of it is evaluated.

Loop-facing outputs: the motor angles theta = (2 pi/p)(q - q_home) and speeds (2 pi/p) q',
the platform P (kinematics K.3) and its velocity J q' (K.4), the carriage heights, the
platform tilt (0: the parallelograms are exact here) and the closure gap (0).

The integrator is an explicit Runge-Kutta scheme (:data:`TABLEAUX`, :func:`rk_step`), the
torque held over the step (the current loop's step mean); models/sloth/README.md gives the
convergence study behind :data:`INTEGRATOR`.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from haptic_sim.engine.jit import njit, stack_empty

from .dynamics import Buffers, Masses, terms_kernel
from .kinematics import KinematicsError, Ru, home_q, inv3, travel_limits
from .params import DEFAULT, LIMIT_SOLREF, SlothParams

#: the integrator of the loop: models/sloth/README.md, "Analytic plant"
INTEGRATOR = "ralston3"

#: explicit Runge-Kutta tableaux (A strictly lower triangular, weights b), by name
TABLEAUX = {
    "euler": (np.zeros((1, 1)), np.array([1.0])),
    "midpoint": (np.array([[0.0, 0.0], [0.5, 0.0]]), np.array([0.0, 1.0])),
    "ralston3": (np.array([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [0.0, 0.75, 0.0]]), np.array([2.0, 3.0, 4.0]) / 9.0),
    "rk4": (np.array([[0.0, 0.0, 0.0, 0.0], [0.5, 0.0, 0.0, 0.0], [0.0, 0.5, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]]),
            np.array([1.0, 2.0, 2.0, 1.0]) / 6.0),
}
#: order of each tableau's global error
ORDER = {"euler": 1, "midpoint": 2, "ralston3": 3, "rk4": 4}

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


class Constants(NamedTuple):
    """What the plant's kernels read: the dynamics' constants (dynamics.Masses, the platform's
    payload included), the screw ratio 2 pi/p [rad/m], the carriage heights at home [m], the
    torque clamp C_max [N·m], the stops and the integrator's tableau."""

    masses: Masses
    ratio: float
    q_home: np.ndarray
    tau_max: float
    stops: Stops
    A: np.ndarray
    b: np.ndarray


def constants(p: SlothParams = DEFAULT, payload_kg: float = 0.0, gravity: bool = True,
              integrator: str = INTEGRATOR) -> Constants:
    """The plant's constants for the parameters ``p`` (the scenario's lead, friction and motor),
    a payload on the platform and gravity on or off."""
    masses = Masses(Ru(p), p.L, p.m_C, p.m_reflected, p.m_P + payload_kg, p.b_carriage, p.gravity if gravity else 0.0)
    lo, hi = travel_limits(p)
    A, b = TABLEAUX[integrator]
    return Constants(masses, p.screw_ratio, home_q(p), p.motor.C_max, Stops(lo, hi, *LIMIT_SOLREF, *SOLIMP_DEFAULT),
                     A.copy(), b.copy())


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
def accel(q, qd, tau, F_ext, k, buf, qdd):
    """q'' of (D.1) at (q, q') into qdd, for the motor torques tau [N·m] (clamped to C_max)
    and the platform force F_ext [N]; buf (dynamics.Buffers) holds P, J, M, h after the call.
    Returns det D (0: the chains cannot close or are singular; qdd is then not written)."""
    det = terms_kernel(q, qd, k.masses, buf)
    if det == 0.0:
        return 0.0
    J, M, h = buf.J, buf.M, buf.h
    rhs = stack_empty(3)
    Minv = stack_empty((3, 3))
    for r in range(3):
        t = min(max(tau[r], -k.tau_max), k.tau_max)
        rhs[r] = k.ratio * t + J[0, r] * F_ext[0] + J[1, r] * F_ext[1] + J[2, r] * F_ext[2] - h[r]
    inv3(M, Minv)
    for r in range(3):
        qdd[r] = Minv[r, 0] * rhs[0] + Minv[r, 1] * rhs[1] + Minv[r, 2] * rhs[2]
    s = k.stops
    for i in range(3):  # the soft stops, one row each on its exact effective mass (module docstring)
        r = q[i] - s.lo if q[i] < s.lo else (q[i] - s.hi if q[i] > s.hi else 0.0)
        if r == 0.0:
            continue
        d = _impedance(r, s)
        dmax_tc = s.d_width * s.t_c
        a_ref = -(2.0 / dmax_tc) * qd[i] - d / (dmax_tc * s.zeta) ** 2 * r
        a_target = d * a_ref + (1.0 - d) * qdd[i]
        f = (a_target - qdd[i]) / Minv[i, i]
        if (r < 0.0 and f > 0.0) or (r > 0.0 and f < 0.0):  # a stop pushes, never pulls
            for j in range(3):
                qdd[j] += Minv[j, i] * f
    return det


@njit
def rk_step(x, tau, F_ext, dt, k, buf, stages):
    """One step of dt of the state x = [q, q'] in place, with the explicit Runge-Kutta tableau
    (k.A, k.b) and the inputs held over the step; ``stages`` (s, 6) is scratch. Returns
    False where a stage's configuration cannot close (x then unchanged)."""
    A, b = k.A, k.b
    n_st = b.size
    xs = stack_empty(6)
    qdd = stack_empty(3)
    for s in range(n_st):
        for j in range(6):
            acc = x[j]
            for m in range(s):
                acc += dt * A[s, m] * stages[m, j]
            xs[j] = acc
        if accel(xs[:3], xs[3:], tau, F_ext, k, buf, qdd) == 0.0:
            return False
        for j in range(3):
            stages[s, j] = xs[3 + j]
            stages[s, 3 + j] = qdd[j]
    for j in range(6):
        acc = 0.0
        for s in range(n_st):
            acc += b[s] * stages[s, j]
        x[j] += dt * acc
    return True


@njit
def outputs(x, k, buf, theta, dtheta, P, V):
    """The loop-facing signals of the state x: motor angles theta = (2 pi/p)(q - q_home) [rad],
    speeds (2 pi/p) q' [rad/s], the platform P (K.3) and V = J q' (K.4). Returns det D (0:
    unreachable, nothing written)."""
    q, qd = x[:3], x[3:]
    det = terms_kernel(q, qd, k.masses, buf)
    if det == 0.0:
        return 0.0
    for i in range(3):
        theta[i] = k.ratio * (q[i] - k.q_home[i])
        dtheta[i] = k.ratio * qd[i]
        P[i] = buf.P[i]
        V[i] = buf.Pd[i]
    return det


class Plant:
    """The analytic S.L.O.T.H. stepped from Python: ``step(tau, F_ext)`` advances dt, ``theta``,
    ``dtheta``, ``P``, ``V`` the outputs after it (tests, studies; the co-simulation loop calls
    the kernels)."""

    def __init__(self, k: Constants, dt: float, q0=None, qd0=None):
        self.k, self.dt = k, dt
        self.x = np.concatenate([k.q_home if q0 is None else np.asarray(q0, float),
                                 np.zeros(3) if qd0 is None else np.asarray(qd0, float)])
        z3, z33 = np.zeros(3), np.zeros((3, 3))
        self.buf = Buffers(z3.copy(), z3.copy(), *(z33.copy() for _ in range(3)), z3.copy(), z33.copy(), z3.copy(),
                           z3.copy())
        self.stages = np.zeros((k.b.size, 6))
        self.theta, self.dtheta, self.P, self.V = (np.zeros(3) for _ in range(4))
        self._update()

    def _update(self):
        if outputs(self.x, self.k, self.buf, self.theta, self.dtheta, self.P, self.V) == 0.0:
            raise KinematicsError(f"q = {self.x[:3].tolist()} is unreachable or singular")

    def step(self, tau, F_ext=None) -> None:
        F = np.zeros(3) if F_ext is None else np.asarray(F_ext, float)
        if not rk_step(self.x, np.asarray(tau, float), F, self.dt, self.k, self.buf, self.stages):
            raise KinematicsError(f"q = {self.x[:3].tolist()}: the chains cannot close within the step")
        self._update()


def hold_torques(p: SlothParams = DEFAULT, q=None, payload_kg: float = 0.0) -> np.ndarray:
    """The motor torques that hold the platform still at q (home by default): G(q) p / (2 pi) [N·m]."""
    k = constants(p, payload_kg)
    buf = Plant(k, 1e-3, q).buf
    return buf.G / k.ratio


__all__ = ["Constants", "Plant", "Stops", "TABLEAUX", "ORDER", "INTEGRATOR", "accel", "rk_step", "outputs",
           "constants", "hold_torques", "math"]
