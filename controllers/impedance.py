"""Impedance controller of the haptic interface (thesis §8.1, eq. 8.2-8.3, Fig. 8.4-8.5).

tau_m = tau_f + tau_d + tau_oss + tau_n                                   (eq. 8.2)

tau_f = T^-1 J^T [PID(F_d - F_m) + F_d]     impedance PID with feedforward (eq. 8.3)
tau_d = T^-1 (alpha H qdd + C qd + G)       inverse-dynamics feedforward (§8.1.1), or
        T^-1 Q_g(q)                         gravity compensation alone (eq. 5.19-5.21)
tau_oss                                     torque disturbance observer (§8.1.4)
tau_n = T^-1 H_hat qdd_n                    internal-motion control (§8.1.6, eq. 8.27,
                                            haptic_sim.controllers.internal_motion), or
        T^-1 N (K_m (theta_m,ref - theta_m) - D_m dtheta_m),  N = I - J^T (J J^T)^-1 J,
        a theta_m PD kept out of the end-effector force
i_ref = tau_m / K_t

with T^-1 = T_v^-T the virtual-work map of eq. 5.30-5.37, and F_d from the virtual
environment at the estimated P and dP/dt.

Built from blocks: the :class:`~haptic_sim.controllers.estimator.Estimator` turns the
readings into q, P, J, q_dot (and q_ddot and the dynamics terms when a term needs them);
each term of eq. 8.2 is a block with its parameters and state, chosen by the scenario's
switches (the table ``haptic_sim.controllers.terms``); the controller sums the blocks
switched on. Every term is exposed per motor as the signals tau_f_k_Nm, tau_d_k_Nm,
tau_oss_k_Nm, tau_n_k_Nm (zero when off; their sum is tau_m before the current clamp);
the signal layout follows from the blocks.

One sample is one compiled call (:func:`sample_kernel`, numba): the blocks keep their state in
the fields of one record (a NumPy structured array, :data:`FIELDS` and each block's
``FIELDS``), which the Python objects set up (``bind``) and reset, and the compiled sample
reads and writes. The record's layout is the same whatever the switches (a block switched
off leaves its fields unread). The blocks that need the dynamics terms (tau_d's inverse
dynamics, tau_oss, tau_n's internal motion) are most of the sample's code: the sample takes
two more arguments, its :class:`Variant`, each None or 1, and numba compiles it once per
variant with the branches of a None left out (its dead-branch pruning of ``x is None`` on
an argument typed None), so a run compiles only the blocks its variant can call: the
baseline never compiles the dynamics or the internal motion. The arrays
whose shapes follow the scenario (:data:`PARTS`: the impedance PID's, by its order, the
acceleration spectrum's, by its window, the environment law's) follow the record in the
same float64 array, the controller's state words, at the offsets and shapes of the
record's table ``parts``: the sample takes one array for all of them (numba's dispatch
costs per array argument). The environment's law is compiled too where it has one
(``haptic_sim.engine.environments.environment_force``), else it is called between the
estimate and the terms. The controller hands its compiled sample to a compiled loop through
the controller protocol (:meth:`ImpedanceController.compiled`, controllers.base.CompiledSample).
"""
from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from haptic_sim import signals as S
from haptic_sim.devices.haptic_interface import dynamics_kernels as dyn_kern
from haptic_sim.devices.haptic_interface import kernels as kern
from haptic_sim.devices.haptic_interface.kinematics import KinematicsError
from haptic_sim.devices.haptic_interface.params import DEFAULT, HapticInterfaceParams
from haptic_sim.engine import environments
from haptic_sim.engine.environments import environment_force
from haptic_sim.engine.jit import njit, stack_empty
from haptic_sim.engine.lti import DiscreteLTI, advance

from .base import CompiledSample, Controller, Reading
from .estimator import FIELDS as ESTIMATE_FIELDS, Estimator, estimate, failure_text
from .internal_motion import InternalMotionControl, Motion, Spectrum, Work, tau_n
from .observers import TorqueDisturbanceObserver, observe
from .terms import NAMES, TERMS

if TYPE_CHECKING:
    from haptic_sim.config.controller import ImpedanceControllerSpec


# the terms' switches in the record's "switches": tau_f on; tau_d 0 off, 1 inverse dynamics, 2 gravity
# compensation; tau_oss on (tau_n: the Variant's internal_motion)
F_ON, D_MODE, OSS_ON = 0, 1, 2
INVERSE_DYNAMICS, GRAVITY = 1.0, 2.0
# the signal layout: F_d, the estimated P, the commanded torque, every term of eq. 8.2 per motor, the blocks' own
SIG_F_D, SIG_P, SIG_CMD, SIG_TERMS = 0, 3, 6, 10
SIG_OWN = SIG_TERMS + 4 * len(TERMS)
# what sample_kernel does (stage) and what it returns besides kern.OK and the estimator's failures
WHOLE, TERMS_ONLY = 0, 1
NEEDS_F_D, NULL_SPACE_SINGULAR, INTERNAL_MOTION = -1, 30, 40

#: the arrays of the state whose shapes follow the scenario, after the record in the state's
#: words, in the order of the rows of the record's table "parts" (offset, shape padded to 3-D):
#: the impedance PID's DiscreteLTI arrays, the acceleration spectrum's (AccelerationSpectrum.arrays),
#: the environment law's
PARTS = ("pid_M", "pid_z", "pid_w", "sp_buf", "sp_k", "sp_X", "sp_tw", "sp_f", "env_par", "env_state")
PID_M, PID_Z, PID_W, SP_BUF, SP_K, SP_X, SP_TW, SP_F, ENV_PAR, ENV_STATE = range(len(PARTS))

#: the controller's own fields of the state record: (name, shape)
FIELDS = (("switches", 3), ("F_d", 3), ("Kt", 4), ("i_max", 4), ("clamp", ()), ("tau", 4), ("tau_prev", 4),
          ("i_ref", 4), ("term", 4), ("Q", 4), ("sig", SIG_OWN + len(InternalMotionControl.signal_names)),
          ("parts", (len(PARTS), 4)))


# ----------------------------------------------------------------------------- the terms
class ImpedancePID:
    """tau_f = T^-1 J^T [PID(F_d - F_m) + ff F_d] (eq. 8.3, Fig. 8.15): PID(s) = Kp + Ki/s +
    Kd s / (Tf s + 1) on the force error, discretised at Tc (its state has as many rows as
    the PID has I and D terms, so it stays out of the record)."""

    name, signal_names, needs_dynamics = "tau_f", (), False
    FIELDS = (("pid_ff", ()),)

    def __init__(self, c: ImpedanceControllerSpec, Tc: float):
        self.ff = 1.0 if c.feedforward else 0.0
        self.pid = DiscreteLTI.pid(c.Kp, c.Ki, c.Kd, c.Tf, Tc, n=3, method=c.discretisation)

    def bind(self, s) -> None:
        s["switches"][F_ON] = 1.0
        s["pid_ff"] = self.ff

    def reset(self, s) -> None:
        self.pid.reset()


class InverseDynamics:
    """tau_d = T^-1 (alpha H q_ddot + C q_dot + G) on the estimated motion (§8.1.1, ch. 5),
    with only the fraction alpha of the inertial part (the scenario's field says why)."""

    name, signal_names, needs_dynamics = "tau_d", (), True
    FIELDS = (("id_alpha", ()),)

    def __init__(self, alpha: float):
        self.alpha = float(alpha)

    def bind(self, s) -> None:
        s["switches"][D_MODE] = INVERSE_DYNAMICS
        s["id_alpha"] = self.alpha

    def reset(self, s) -> None:
        pass


class GravityCompensation:
    """tau_d = T^-1 Q_g(q) (eq. 5.19-5.21), the gravity torques at the estimated q."""

    name, signal_names, needs_dynamics = "tau_d", (), False
    FIELDS = ()

    def bind(self, s) -> None:
        s["switches"][D_MODE] = GRAVITY

    def reset(self, s) -> None:
        pass


class DisturbanceObserver:
    """tau_oss (§8.1.4, eq. 8.4-8.5): the model torque of the measured motion, with the
    operator's force -F_m on the end-effector, against the torque held over the last sample.
    ``balance`` 'aligned': the inertial torque comes from q_ddot = s^2 F(s) q, late by the
    filter F of eq. 8.30, so the torques it is balanced against pass through the same F;
    'direct': as the thesis' block diagram (the scenario's field dob_balance says why)."""

    name, signal_names, needs_dynamics = "tau_oss", (), True
    FIELDS = (("dob_aligned", ()), ("dob_M", (2, 2)), ("dob_z", (2, 4)), ("dob_w", (2, 4)),
              ("align_M", (3, 3)), ("align_z", (3, 4)), ("align_w", (3, 4)),
              ("tau_inert", 4), ("tau_rest", 4), ("F_op", 3))

    def __init__(self, T_f: float, balance: str, Tc: float, velocity_filter_hz: float):
        self.dob = TorqueDisturbanceObserver(T_f, Tc, n=4)
        self.aligned = balance == "aligned"
        # F(s) of eq. 8.30 itself, for the torques the aligned balance weighs against s^2 F(s) q
        self.align = DiscreteLTI.velocity_filter(velocity_filter_hz, Tc, n=4, method="tustin", derivative=0)

    def bind(self, s) -> None:
        s["switches"][OSS_ON] = 1.0
        s["dob_aligned"] = 1.0 if self.aligned else 0.0
        self.dob.Q.bind(s["dob_M"], s["dob_z"], s["dob_w"])
        self.align.bind(s["align_M"], s["align_z"], s["align_w"])

    def reset(self, s) -> None:
        self.dob.reset()
        self.align.reset()


class InternalMotion:
    """tau_n = T^-1 H_hat q_ddot_n (§8.1.6, eq. 8.27) with method 9 (haptic_sim.controllers.internal_motion)."""

    name, needs_dynamics = "tau_n", True
    FIELDS = InternalMotionControl.FIELDS

    def __init__(self, gains, Tc: float, params: HapticInterfaceParams):
        self.im = InternalMotionControl(gains, Tc, params)
        self.signal_names = self.im.signal_names

    def bind(self, s) -> None:
        self.im.bind(s)

    def reset(self, s) -> None:
        self.im.reset()


class NullSpacePD:
    """tau_n = T^-1 N (K_m (theta_m,ref - theta_m) - D_m dtheta_m), N = I - J^T (J J^T)^-1 J:
    a theta_m PD kept out of the end-effector force (only the last column of N is needed)."""

    name, signal_names, needs_dynamics = "tau_n", (), False
    FIELDS = (("pd_gains", 3), ("pd_n", 4))

    def __init__(self, theta_m_ref: float, Km: float, Dm: float):
        self.gains = (theta_m_ref, Km, Dm)

    def bind(self, s) -> None:
        s["pd_gains"] = self.gains

    def reset(self, s) -> None:
        pass


BLOCKS = (ImpedancePID, InverseDynamics, GravityCompensation, DisturbanceObserver, InternalMotion, NullSpacePD)
#: the state record of one controller: the estimate, every block's fields, the controller's
STATE = np.dtype([(f, np.float64, shape) for f, shape in ESTIMATE_FIELDS + sum((b.FIELDS for b in BLOCKS), ())
                  + FIELDS])
RECORD_WORDS = STATE.itemsize // 8  #: the record's float64 words, at the start of the state's


def state_words(shapes: dict) -> tuple[np.ndarray, np.void, dict]:
    """A controller's state, zeroed: its float64 words, the record (STATE) on the first
    RECORD_WORDS of them, and the views of the parts of ``shapes`` (name -> shape, every name
    of PARTS) after it, whose offsets and shapes the record's table "parts" holds."""
    sizes = [int(np.prod(shapes[name], dtype=np.int64)) for name in PARTS]
    words = np.zeros(RECORD_WORDS + sum(sizes))
    record = words[:RECORD_WORDS].view(STATE)[0]
    views, offset = {}, RECORD_WORDS
    for i, (name, size) in enumerate(zip(PARTS, sizes)):
        shape = tuple(shapes[name])
        record["parts"][i] = (offset, *((1,) * (3 - len(shape)) + shape))
        views[name] = words[offset:offset + size].reshape(shape)
        offset += size
    return words, record, views


@njit
def part(words, i):
    """Part i of PARTS of the state's words, as a 3-D view (its shape padded with leading 1s)."""
    table = words[:RECORD_WORDS].view(STATE)[0].parts[:]
    o, d0, d1, d2 = int(table[i, 0]), int(table[i, 1]), int(table[i, 2]), int(table[i, 3])
    return words[o:o + d0 * d1 * d2].reshape((d0, d1, d2))


def term_blocks(c: ImpedanceControllerSpec, Tc: float, params: HapticInterfaceParams = DEFAULT) -> list:
    """The blocks of the terms of eq. 8.2 that ``c`` switches on, in the order of the equation."""
    blocks = []
    if c.force_control:
        blocks.append(ImpedancePID(c, Tc))
    if c.inverse_dynamics:
        blocks.append(InverseDynamics(c.inverse_dynamics_inertia))
    elif c.gravity_compensation:
        blocks.append(GravityCompensation())
    if c.disturbance_observer:
        blocks.append(DisturbanceObserver(c.dob_T_f, c.dob_balance, Tc, c.velocity_filter_hz))
    if c.internal_motion:
        blocks.append(InternalMotion(c.internal_motion_params, Tc, params))
    else:
        blocks.append(NullSpacePD(c.theta_m_ref, c.theta_m_Kp, c.theta_m_Kd))
    return blocks


# ----------------------------------------------------------------------------- one sample
@njit
def _add(term, i, tau, sig):
    """Term i of eq. 8.2 (the order of TERMS) into its signals and onto tau."""
    for j in range(4):
        sig[SIG_TERMS + 4 * i + j] = term[j]
        tau[j] += term[j]


class Variant(NamedTuple):
    """What :func:`sample_kernel` is compiled for, each None (left out) or 1: ``dynamics``, q_ddot and
    the dynamics terms estimated, and the blocks that need them (tau_d's inverse dynamics,
    tau_oss) compiled; ``internal_motion``, tau_n by the internal motion (else the null-space PD)."""

    dynamics: int | None
    internal_motion: int | None


@njit(nogil=False)  # not nogil: the spectrum's object-mode FFT takes the GIL
def sample_kernel(stage, words, c, theta_mot, force, dynamics, internal_motion):
    """One sample of eq. 8.2 on the state ``words`` (:func:`state_words`: the record, then the
    parts; one plain float64 array, dispatched faster than a structured one), c the device's
    constants (stage WHOLE; TERMS_ONLY starts from F_d in the record): the estimate, F_d at
    the estimated P and velocity (the environment's par empty: returns NEEDS_F_D, and the
    caller evaluates it), every term switched on and their sum, i_ref = tau_m / K_t clamped,
    the signals; ``dynamics``, ``internal_motion`` the controller's :class:`Variant`. Returns
    kern.OK or a failure code. (Fields are read as ``s.name[:]``, plain arrays:
    estimator.estimate.)"""
    s = words[:RECORD_WORDS].view(STATE)[0]
    if stage != TERMS_ONLY:
        st = estimate(s, c, theta_mot, dynamics)
        if st != kern.OK:
            return st
        env_par = part(words, ENV_PAR)[0, 0]
        if env_par.size == 0:
            return NEEDS_F_D
        environment_force(env_par, part(words, ENV_STATE)[0, 0], s.P[:], s.v[:], s.F_d[:])
    q3, J, F_d, on = s.q[3], s.J[:], s.F_d[:], s.switches[:]
    H, cv, G, dJ, qdd = s.H[:], s.cv[:], s.G[:], s.dJ[:], s.qdd[:]
    tau, tau_prev, term, Q, sig = s.tau[:], s.tau_prev[:], s.term[:], s.Q[:], s.sig[:]
    for j in range(4):
        tau[j] = 0.0
    if on[F_ON] != 0.0:  # tau_f = T^-1 J^T [PID(F_d - F_m) + ff F_d]   (eq. 8.3)
        pid_M, pid_z, pid_w = part(words, PID_M)[0], part(words, PID_Z)[0], part(words, PID_W)[0]
        for j in range(3):
            Q[j] = F_d[j] - force[j]
        advance(pid_M, pid_z, pid_w, Q[:3])
        y, ff = pid_w[pid_M.shape[0] - 1], s.pid_ff
        u0, u1, u2 = y[0] + ff * F_d[0], y[1] + ff * F_d[1], y[2] + ff * F_d[2]
        for col in range(4):
            Q[col] = J[0, col] * u0 + J[1, col] * u1 + J[2, col] * u2
        kern.motor_torques(Q, q3, c, term)
        _add(term, 0, tau, sig)
    if dynamics is not None and on[D_MODE] == INVERSE_DYNAMICS:  # tau_d = T^-1 (alpha H q_ddot + C q_dot + G)   (§8.1.1)
        for j in range(4):
            term[j] = s.id_alpha * qdd[j]
        dyn_kern.inverse_dynamics(H, cv, G, dJ, term, stack_empty(0), Q)  # no external force
        kern.motor_torques(Q, q3, c, term)
        _add(term, 1, tau, sig)
    elif on[D_MODE] == GRAVITY:  # tau_d = T^-1 Q_g(q)   (eq. 5.19-5.21)
        kern.motor_torques(s.Qg[:], q3, c, term)
        _add(term, 1, tau, sig)
    if dynamics is not None and on[OSS_ON] != 0.0:  # tau_oss = -Q(z) (tau_model - tau_m,prev)   (eq. 8.4-8.5)
        F_op = s.F_op[:]
        for j in range(3):
            F_op[j] = -force[j]  # the operator's force on the end-effector
        if s.dob_aligned != 0.0:
            tau_inert, tau_rest = s.tau_inert[:], s.tau_rest[:]
            dyn_kern.motor_side_split(q3, H, qdd, cv, G, dJ, F_op, c, tau_inert, tau_rest)
            for j in range(4):
                term[j] = tau_prev[j] - tau_rest[j]
            advance(s.align_M[:], s.align_z[:], s.align_w[:], term)
            observe(s.dob_M[:], s.dob_z[:], s.dob_w[:], tau_inert, s.align_w[:][2], term)
        else:
            dyn_kern.inverse_dynamics(H, cv, G, dJ, qdd, F_op, term)
            kern.motor_torques(term, q3, c, Q)
            observe(s.dob_M[:], s.dob_z[:], s.dob_w[:], Q, tau_prev, term)
        _add(term, 2, tau, sig)
    if internal_motion is not None:  # tau_n = T^-1 H_hat q_ddot_n   (eq. 8.27)
        Qn, own = s.im_Qn[:], s.im_sig[:]
        buf, k, X = part(words, SP_BUF)[0], part(words, SP_K)[0, 0], part(words, SP_X)
        tw, f_ext = part(words, SP_TW)[0], part(words, SP_F)[0, 0]
        st = tau_n(Motion(s.dq[:], s.dqd[:], qdd, H, cv, G, dJ, s.Jdot_qd[:]), force,
                   Spectrum(buf, k, X, tw, f_ext, s.im_spectrum_par[:]), s.im_gv[:], c,
                   Work(s.im_a[:], s.im_F_ext[:], s.im_n[:], s.im_fbar[:]), Qn, own)
        if st != kern.OK:
            return INTERNAL_MOTION + st
        kern.motor_torques(Qn, q3, c, term)
        for j in range(own.size):
            sig[SIG_OWN + j] = own[j]
    else:  # tau_n = T^-1 N (K_m (theta_m,ref - theta_m) - D_m dtheta_m)
        g, n4 = s.pd_gains[:], s.pd_n[:]
        q4 = g[1] * (g[0] - q3) - g[2] * s.deriv_w[:][2, 3]
        if not kern.null_space_column(J, n4):
            return NULL_SPACE_SINGULAR
        for j in range(4):
            Q[j] = q4 * n4[j]
        kern.motor_torques(Q, q3, c, term)
    _add(term, 3, tau, sig)
    i_ref, Kt, i_max, P = s.i_ref[:], s.Kt[:], s.i_max[:], s.P[:]
    for j in range(4):  # i_ref = tau_m / K_t, clamped
        tau_prev[j] = tau[j]
        i = tau[j] / Kt[j]
        if s.clamp != 0.0:
            i = i_max[j] if i > i_max[j] else i
            i = -i_max[j] if i < -i_max[j] else i
        i_ref[j] = i
        sig[SIG_CMD + j] = i * Kt[j]
    for j in range(3):
        sig[SIG_F_D + j], sig[SIG_P + j] = F_d[j], P[j]
    return kern.OK


# ----------------------------------------------------------------------------- the controller
class ImpedanceController(Controller):
    """The controller of eq. 8.2 with the gains and switches of ``spec`` (a
    ``haptic_sim.config.controller.ImpedanceControllerSpec``: its fields, defaults and
    reasons are the one place they are declared); ``Kt`` and ``i_max`` per motor, the
    motors' torque constants and current clamps (None: no clamp)."""

    def __init__(self, spec: ImpedanceControllerSpec, environment, Kt, Tc: float, i_max=None,
                 params: HapticInterfaceParams = DEFAULT):
        self.spec, self.Tc, self.env, self.p = spec, Tc, environment, params
        self.Kt = np.asarray(Kt, dtype=float)
        if self.Kt.shape != (4,):
            raise ValueError(f"the impedance controller drives 4 motors, got Kt = {self.Kt.tolist()}")
        self.i_max = None if i_max is None else np.asarray(i_max, dtype=float)
        self.blocks = term_blocks(spec, Tc, params)
        self.estimator = Estimator(Tc, spec.velocity_filter_hz, params,
                                   dynamics=any(b.needs_dynamics for b in self.blocks))
        im = next((b.im for b in self.blocks if isinstance(b, InternalMotion)), None)
        self.variant = Variant(1 if self.estimator.dynamics else None, None if im is None else 1)
        pid = next((b.pid for b in self.blocks if isinstance(b, ImpedancePID)), None)
        law = environment if isinstance(environment, environments.Law) else None
        spectrum = im.spectrum if im is not None else None
        # the parts' owners, their parts and the shapes that stand in where an owner is absent
        # (a block switched off, an environment without a compiled law: those stay unread)
        owners = ((pid, ("pid_M", "pid_z", "pid_w"), ((1, 1), (1, 3), (1, 3))),
                  (spectrum, ("sp_buf", "sp_k", "sp_X", "sp_tw", "sp_f"), ((3, 4), (1,), (3, 2, 3), (2, 3), (3,))),
                  (law, ("env_par", "env_state"), ((0,), (0,))))
        shapes = {}
        for owner, names, spare in owners:
            shapes.update(zip(names, [a.shape for a in owner.arrays] if owner is not None else spare))
        self._words, s, views = state_words(shapes)  # sample_kernel's state
        self._s = s
        for owner, names, _ in owners:
            if owner is not None:
                owner.bind(*(views[n] for n in names))
        self.estimator.bind(s)
        for b in self.blocks:
            b.bind(s)
        s["Kt"] = self.Kt
        if self.i_max is not None:
            s["i_max"], s["clamp"] = self.i_max, 1.0
        # the signal layout (the offsets SIG_*): F_d, the estimated P, the commanded torque, every
        # term of eq. 8.2 per motor (those switched off stay zero), then the blocks' own signals
        n = len(self.Kt)
        names = [*S.F_D.columns(), *S.P_EST.columns(), *S.TAU_CMD.columns(n),
                 *(c for t in NAMES for c in S.TERMS[t].columns(n))]
        for b in self.blocks:
            names.extend(b.signal_names)
        self.signal_names = tuple(names)
        self._sig = s["sig"][:len(names)]
        self._c = self.estimator.c
        self._i_ref = s["i_ref"]

    def reset(self, reading: Reading) -> None:
        s = self._s
        self.estimator.reset(s, reading.theta_mot)
        for b in self.blocks:
            b.reset(s)
        s["tau_prev"] = 0.0

    def step(self, reading: Reading) -> np.ndarray:
        """One sample (:func:`sample_kernel`): the estimate, F_d at the estimated P and velocity,
        every term switched on, their sum (eq. 8.2), i_ref = tau_m / K_t clamped. Returns an
        array owned by the controller and overwritten by the next step, as :meth:`signals`:
        copy it to keep it."""
        st = sample_kernel(WHOLE, self._words, self._c, reading.theta_mot, reading.force, *self.variant)
        if st == NEEDS_F_D:
            s = self._s
            s["F_d"] = self.env.desired_force(s["P"], s["v"])
            st = sample_kernel(TERMS_ONLY, self._words, self._c, reading.theta_mot, reading.force, *self.variant)
        if st != kern.OK:
            raise self.error(st, reading)
        return self._i_ref

    def compiled(self) -> CompiledSample | None:
        """This controller's step as a compiled loop (haptic_sim.compiled_loop) takes it
        itself, ``sample_kernel(WHOLE, words, c, theta_mot, force, *variant)`` (then :meth:`error` on a
        failure code); None where the step needs Python (an environment without a compiled law)."""
        if part(self._words, ENV_PAR)[0, 0].size == 0:
            return None
        return CompiledSample(self._words, self._c, self._i_ref, self._sig, self.variant)

    def error(self, st: int, reading: Reading) -> KinematicsError:
        """The failure of a step that returned code ``st`` on ``reading``."""
        return KinematicsError(self._failure(st, reading))

    def _failure(self, st: int, reading: Reading) -> str:
        q = self._s["q"].tolist()
        if st == NULL_SPACE_SINGULAR:
            return f"J J^T is singular at q = {q}"
        if st >= INTERNAL_MOTION:
            return f"internal motion at q = {q}: {kern.STATUS_TEXT[st - INTERNAL_MOTION]}"
        return failure_text(st, reading.theta_mot, q)

    def signals(self) -> np.ndarray:
        return self._sig
