"""The state estimate the impedance controller's terms share, from the sampled readings only.

Per sample, from the resolver angles theta_mot and the force-sensor reading F_m:

    q, P, J, Q_g           kernels.controller_state: q through the transmission
                           (eq. 3.30-3.38 inverted), P by the direct kinematics (eq. 3.26),
                           J (eq. 4.28), the gravity torques Q_g (eq. 5.19-5.21)
    q_dot                  the second-order filter of eq. 8.30 (r: lti.VELOCITY_FILTER_DAMPING), Tustin (eq. 8.33)
    v = J q_dot            the end-effector velocity (the virtual environment's input)
    q_ddot, dynamics       s^2 F(s) q from the same filter, and H, C q_dot, G, J, dJ/dt q_dot
                           at (q, q_dot) (dynamics_kernels.dynamics_terms), only when a term needs them

The estimate lives in the controller's state record (controllers/impedance.py), in the
fields of :data:`FIELDS`; :func:`estimate` is the compiled step, called by the controller's
compiled sample with its variant's ``dynamics`` (None: the dynamics are left out of the
compiled code). The controller never reads the plant's state: only these estimates.
"""
from __future__ import annotations

import numpy as np

from haptic_sim.devices.haptic_interface import dynamics_kernels as dyn_kern
from haptic_sim.devices.haptic_interface import kernels as kern
from haptic_sim.devices.haptic_interface import kinematics as K
from haptic_sim.devices.haptic_interface.constants import consts
from haptic_sim.devices.haptic_interface.params import DEFAULT, HapticInterfaceParams
from haptic_sim.engine.jit import njit
from haptic_sim.engine.lti import DiscreteLTI, advance

#: the estimator's fields of the controller's state record: (name, shape)
FIELDS = (
    ("q", 4), ("P", 3), ("p_rel", 3), ("J", (3, 4)), ("Qg", 4),  # q [rad, m], P, P - O', dP/dq, Q_g
    ("v", 3), ("qdd", 4),  # J q_dot [m/s]; q_ddot = s^2 F(s) q
    # the dynamics terms at (q, q_dot): q and q_dot as given, H, C q_dot, G, J, dJ/dt q_dot, T_v,
    # the lower mechanism's rates (dynamics_kernels.dynamics_terms)
    ("dq", 4), ("dqd", 4), ("H", (4, 4)), ("cv", 4), ("G", 4), ("dJ", (3, 4)), ("Jdot_qd", 3), ("Tv", (4, 4)),
    ("rates", 3),
    # the velocity and acceleration filters (DiscreteLTI's [[Ad, Bd], [Cd, Dd]], [x; u], [x+; y])
    ("deriv_M", (3, 3)), ("deriv_z", (3, 4)), ("deriv_w", (3, 4)),
    ("accel_M", (3, 3)), ("accel_z", (3, 4)), ("accel_w", (3, 4)),
)

#: the estimator's failures, added to the kernel's status code
RESOLVERS, DYNAMICS = 10, 20


#: the record's fields of the dynamics terms, in the order of dynamics_kernels.Terms
TERMS_FIELDS = ("H", "cv", "G", "dJ", "Jdot_qd", "Tv", "rates")


@njit
def terms_of(s) -> dyn_kern.Terms:
    """The dynamics terms' fields of the record s (:data:`TERMS_FIELDS`) as the kernel's
    record, in compiled code (each as ``s.name[:]``, a plain array)."""
    return dyn_kern.Terms(s.H[:], s.cv[:], s.G[:], s.dJ[:], s.Jdot_qd[:], s.Tv[:], s.rates[:])


@njit
def estimate(s, c, theta_mot, dynamics) -> int:
    """One sample's estimate into the record s (module docstring), c the device's constants
    (kernels.consts), with q_ddot and the dynamics terms unless ``dynamics`` is None; returns
    kern.OK, or RESOLVERS / DYNAMICS + the kernel's status. (A field is read as ``s.name[:]``:
    a plain array, so the kernels run as compiled for arrays and not once more for a
    record's.) It allocates nothing: the kernels' scratch arrays are on the
    stack (engine/jit.py stack_empty; tests/test_jit.py counts the sample's allocations)."""
    q, P, p_rel, J, v = s.q[:], s.P[:], s.p_rel[:], s.J[:], s.v[:]
    st = kern.controller_state(theta_mot, c, q, P, p_rel, J, s.Qg[:])
    if st != kern.OK:
        return RESOLVERS + st
    advance(s.deriv_M[:], s.deriv_z[:], s.deriv_w[:], q)
    qd = s.deriv_w[:][2]
    for r in range(3):
        v[r] = J[r, 0] * qd[0] + J[r, 1] * qd[1] + J[r, 2] * qd[2] + J[r, 3] * qd[3]
    if dynamics is not None:
        dq, dqd = s.dq[:], s.dqd[:]
        for j in range(4):
            dq[j], dqd[j] = q[j], qd[j]
        st = dyn_kern.dynamics_terms(dq, dqd, p_rel[0], p_rel[1], p_rel[2], 0.0, c, terms_of(s))
        if st != kern.OK:
            return DYNAMICS + st
        advance(s.accel_M[:], s.accel_z[:], s.accel_w[:], q)
        qdd, y = s.qdd[:], s.accel_w[:][2]
        for j in range(4):
            qdd[j] = y[j]
    return kern.OK


def failure_text(st: int, theta_mot, q) -> str:
    """The message of an :func:`estimate` failure."""
    if st >= DYNAMICS:
        return f"dynamics at q = {np.asarray(q).tolist()}: {kern.STATUS_TEXT[st - DYNAMICS]}"
    return (f"the resolver angles {np.asarray(theta_mot).tolist()} rad give no assembly: "
            f"{kern.STATUS_TEXT[st - RESOLVERS]}")


class Estimator:
    """``Estimator(Tc, velocity_filter_hz, params, dynamics)``: ``dynamics`` switches on
    q_ddot and the dynamics terms (a term of eq. 8.2 that needs them says so; the compiled
    sample is compiled for it, controllers.impedance.Variant). ``bind(s)`` puts its filters
    into the fields of the record s."""

    def __init__(self, Tc: float, velocity_filter_hz: float, params: HapticInterfaceParams = DEFAULT,
                 dynamics: bool = False):
        self.p = params
        self.c = consts(params)  #: the device's constants (read-only, as every caller of the kernels has them)
        self.dynamics = dynamics
        self.deriv = DiscreteLTI.velocity_filter(velocity_filter_hz, Tc, n=4, method="tustin")
        self.accel = DiscreteLTI.velocity_filter(velocity_filter_hz, Tc, n=4, method="tustin", derivative=2)

    def bind(self, s) -> None:
        self.deriv.bind(s["deriv_M"], s["deriv_z"], s["deriv_w"])
        self.accel.bind(s["accel_M"], s["accel_z"], s["accel_w"])

    def reset(self, s, theta_mot) -> None:
        """The filters at rest at the first reading's q (the steady state for a constant
        input), the dynamics terms at rest."""
        if kern.controller_state(theta_mot, self.c, s["q"], s["P"], s["p_rel"], s["J"], s["Qg"]) != kern.OK:
            raise K.KinematicsError(f"the first resolver angles {theta_mot.tolist()} rad give no assembly")
        q = s["q"].copy()
        if self.dynamics:
            s["dq"], s["dqd"] = q, 0.0
            px, py, pz = s["p_rel"].tolist()
            terms = dyn_kern.Terms(*(s[n] for n in TERMS_FIELDS))
            st = dyn_kern.dynamics_terms(s["dq"], s["dqd"], px, py, pz, 0.0, self.c, terms)
            if st != kern.OK:
                raise K.KinematicsError(f"dynamics at q = {q.tolist()}: {kern.STATUS_TEXT[st]}")
            s["qdd"] = 0.0
        self.deriv.reset(q)
        self.accel.reset(q)
