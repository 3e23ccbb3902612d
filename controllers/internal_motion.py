"""Internal-motion control tau_n (thesis §8.1.6, Fig. 8.16) with the null-space acceleration
of method 9 (§4.6, eq. 4.67-4.77).

Switching (method 9):

    G_1j = a f_bar_j^3 + b f_bar_j^2 (f_bar_j <= f_cambio), 1 above;  a = -2/f_c^3, b = 3/f_c^2   (4.71)
    G_1 = max_j G_1j                                                                              (4.72)
    G_2 = smoothstep of w_4 = ICT from 0 at w_4,min to 1 at w_4,max                               (4.73)
    G_3 = G_1 G_2                                                                                 (4.74)

Methods 7 and 8 (``InternalMotionSpec.method``) are this law with G_3 held at 0 (the ICT branch
q_ddot_02 alone) and at 1 (the torque branch q_ddot_01 alone), the rest unchanged.

Null-space acceleration reference (4.75-4.77), from the sampled state (q, q_dot, q_ddot):

    q_ddot_0   = k_1 G_3 q_ddot_01 + k_2 (1 - G_3) q_ddot_02                                     (4.75)
    q_ddot_01  = alpha q_ddot_011 + (1 - alpha) q_ddot_012                                       (4.76)
    q_ddot_011 = -k_01 grad_qdd w_1,   w_1 = |C_m(q, q_dot, q_ddot)|                  (4.62-4.64)
    q_ddot_012 = -k_02 (dw_2/dq + dw_3/dq_dot),  w_2 = k_molla (theta_m - theta_m_bar)^2 / 2,
                                                  w_3 = r_smorz theta_m_dot^2 / 2              (4.65-4.66)
    q_ddot_02  = k_03 grad w_4,   w_4 = 1/cond(J)                                     (4.58-4.59, 4.77)

Null-space controller (8.16-8.27): q_ddot_n = P_H (q_ddot_0 + H^-1 K_n e_n), e_n = P_H (q_dot_0 - q_dot),
P_H = I - J_H^+ J (8.13, 8.17), and tau_n = H_hat q_ddot_n (8.27).

With the one-dimensional null space (``redundancy.null_vector``: J n = 0, n_4 = 1) all of it
is n times a scalar: P q_ddot_0 = n s_0 with s_0 = n . q_ddot_0 / n^T n, P_H q_dot = n nu with
nu = n . H q_dot / n^T H n (the self-motion rate of theta_m), and

    tau_n = H n (s_0 - D_n nu).

Choices where the thesis is silent or does not close (each a parameter, see
``haptic_sim.config.controller.InternalMotionSpec``, where each default has its reason):

- projection of q_ddot_0: the gradients are projected as ch. 4's inverse kinematics does
  (eq. 4.54, Moore-Penrose P = I - J^+ J) before the controller's P_H acts (P_H leaves a
  null-space vector unchanged). Projecting the Euclidean gradient with P_H instead would
  stop the self-motion where n^T H grad w = 0, not at the stationary point n . grad w = 0
  of w on the self-motion; with P only the derivative along n is needed, by the centred
  difference of eq. 4.44 (two evaluations of the analytic kinematics).
- the torque gradient of 4.63: eq. 4.64 differentiates w_1 with respect to q_ddot
  (``torque_gradient: acceleration``; closed form, ``redundancy.motor_torque_norm_gradient``,
  at the acceleration of 4.61, the task part J_H^+ J q_ddot of the estimate, against the
  measured operator force). That gradient asks for the acceleration that lowers the torque
  now, not for a posture that needs less: at P = [0, 0, 0.511] n . grad_qdd w_1 > 0 from
  25 to 120 deg (gravity always pulls theta_m down), so it has no rest point of its own and
  only the spring of 4.65 stops it. The default ``torque_gradient: configuration`` takes
  the gradient of w_1 at rest (gravity and the measured contact force) with respect to q,
  along n by the centred difference of 4.44 (``redundancy.self_motion_slopes``, from the
  same two kinematic evaluations as the ICT gradient): its minimum, 0.108 N m at
  theta_m = 36 deg for that P, is where the self-motion comes to rest.
- q_dot_0: 8.17 calls it "the velocities from the inverse kinematics" and 8.18 makes q_ddot_0
  its derivative, but the ICT branch (4.77) has no dissipative term (4.76 has w_3): integrated,
  it is an undamped oscillator about the ICT maximum. q_dot_0 = 0 is taken: K_n e_n = -K_n P_H q_dot
  damps the self-motion and q_ddot_0 alone drives it; V of 8.21 is then the kinetic energy of
  the self-motion. K_n = D_n H_hat (positive definite), so the self-motion rate decays at D_n
  [1/s] whatever the inertia.
- dropped terms of 8.25: J_H^+dot J (q_dot_0 - q_dot), "negligible" in the thesis' own words
  (it needs dH/dt), and C e_n (C as a matrix costs ~130 us with ``dynamics.coriolis_matrix``;
  it is first order in q_dot against D_n H).
- working ranges: the ICT keeps rising past theta_m = 25 deg (to 0.998 at 24.4 deg, 2.8 deg
  above the lower dead point at P = [0, 0, 0.511]), and neither branch knows the arms' stops
  (-30 and 115 deg): on trajectory 1 the torque branch lowered the base until an arm hit
  115 deg at the top of the stroke and the device jammed. The self-motion is kept inside
  25-130 deg for theta_m (§4.6's working range, 1 deg inside the crank stops) and
  -25-110 deg for the arms (5 deg inside the stops): where it drives a joint towards an end,
  s_0 fades to zero over a band inside that end, so an ascent that ends there rests at the
  end; beyond an end of theta_m's range a spring k_range pulls it back.
- saturation: s_0 is clipped to +-qdd0_max, the linear saturation of eq. 4.46 that methods 1
  and 7 put on the reference.
- speed: both objectives are instantaneous. On trajectory 1 (0.1 m at 1 Hz along z) their
  optima cross the stroke (the best ICT is at theta_m ~ 36 deg for P_z = 0.42 m and ~ 124 deg
  for 0.61 m); a fast self-motion chases them, pushes the base down at the bottom of every
  stroke more than it lifts it at the top, and ratchets theta_m down until the arms stretch.
  The defaults keep it slow (D_n = 300 1/s, |nu| <= qdd0_max/D_n = 3.3 mrad/s, k03 = 4): a
  moving base raises the inertia the operator feels, and with the converged loop
  0.1 rad/s cost transparency 1.86 N against 0.76 N; at 3.3 mrad/s tau_n changes no thesis
  scenario's max |F_d - F_m| by more than 0.02 N (docs/results.md). Where the end-effector
  is held, scenarios/method9_*.yaml take D_n = 100 1/s, qdd0_max = 10 (0.1 rad/s) and 5x
  the gradient gains, and reach the best ICT in about 1 s, as the thesis does.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from haptic_sim import signals as S
from haptic_sim.devices.haptic_interface import dynamics_kernels as dyn_kern
from haptic_sim.devices.haptic_interface import kernels as kern
from haptic_sim.devices.haptic_interface import redundancy_kernels as red_kern
from haptic_sim.devices.haptic_interface.constants import consts
from haptic_sim.devices.haptic_interface import kinematics as K
from haptic_sim.devices.haptic_interface.params import DEFAULT, HapticInterfaceParams
from haptic_sim.engine.jit import dot, matvec, njit, stack_empty

from .acceleration_spectrum import AccelerationSpectrum, spectrum_centroids, push

if TYPE_CHECKING:
    from haptic_sim.config.controller import InternalMotionSpec



@njit
def G1_of(f_bar: float, f_cambio: float) -> float:
    """G_1j of eq. 4.71: the cubic a f^3 + b f^2 with a = -2/f_c^3, b = 3/f_c^2 (through the
    origin, 1 at f_cambio, zero slope at both ends; the thesis' a = 1/[(1 - 3/2) f_c^3],
    b = -3/2 a f_c), 1 above f_cambio."""
    if f_bar >= f_cambio:
        return 1.0
    if f_bar <= 0.0:
        return 0.0
    x = f_bar / f_cambio
    return x * x * (3.0 - 2.0 * x)


@njit
def G2_of(w4: float, w4_min: float, w4_max: float) -> float:
    """G_2 of eq. 4.73: 0 below w_4,min, 1 above w_4,max, between them the cubic
    a_2 w^3 + b_2 w^2 + c_2 w + d_2 of footnote 13 (value 0 and slope 0 at w_4,min, value 1 and
    slope 0 at w_4,max). Footnote 13 prints d_2 = w_min (w_min - 3 w_max)/den; the conditions
    give w_min^2 (w_min - 3 w_max)/den (den = (w_min - w_max)^3), written here as the
    equivalent smoothstep."""
    if w4 <= w4_min:
        return 0.0
    if w4 >= w4_max:
        return 1.0
    x = (w4 - w4_min) / (w4_max - w4_min)
    return x * x * (3.0 - 2.0 * x)


#: the scalar gains the compiled core reads, in this order (G1 = -1: from the spectrum)
GAINS = ("f_cambio", "G1", "w4_min", "w4_max", "k1", "k2", "alpha", "k01", "k02", "k_molla", "r_smorz",
          "theta_m_bar", "k03", "D_n", "qdd0_max", "theta_m_lo", "theta_m_hi", "range_band", "theta_1_lo",
          "theta_1_hi", "theta_1_band", "k_range", "ict_h", "configuration", "G3_held")
#: G3 held by the method (``InternalMotionSpec.method``): 7 the ICT branch alone, 8 the torque
#: branch alone; method 9 schedules it (-1)
G3_HELD = {7: 0.0, 8: 1.0, 9: -1.0}


def gain_vector(g: InternalMotionSpec) -> np.ndarray:
    values = {**{f: getattr(g, f) for f in GAINS if hasattr(g, f)},
              "G1": -1.0 if g.G1 is None else g.G1, "theta_m_lo": g.theta_m_range[0], "theta_m_hi": g.theta_m_range[1],
              "theta_1_lo": g.theta_1_range[0], "theta_1_hi": g.theta_1_range[1],
              "configuration": 1.0 if g.torque_gradient == "configuration" else 0.0,
              "G3_held": G3_HELD[getattr(g, "method", 9)]}
    return np.array([float(values[f]) for f in GAINS])


@njit
def keep_in_range(s, q, n, gv):
    """The working ranges on s_0. The self-motion moves joint j at the rate n_j s_0: where
    that drives a joint towards an end of its range, s_0 fades linearly to 0 over the
    joint's band inside that end (so an ascent that ends there comes to rest at the end,
    with no switching); beyond an end of theta_m's range a spring k_range pulls it back."""
    factor = 1.0
    for j in range(4):
        lo, hi, band = (gv[15], gv[16], gv[17]) if j == 3 else (gv[18], gv[19], gv[20])
        rate = n[j] * s
        d = q[j] - lo if rate < 0.0 else (hi - q[j] if rate > 0.0 else band)
        if d < band:
            factor = min(factor, max(d, 0.0) / band)
    s *= factor
    if q[3] < gv[15]:
        s += gv[21] * (gv[15] - q[3])
    elif q[3] > gv[16]:
        s += gv[21] * (gv[16] - q[3])
    return s


@njit
def _tau_n_core(q, qd, J, H, F_ext, fbar, gv, c, s011_acc, n, Qn, sig):
    """Eq. 4.71-4.77 and 8.25-8.27 on the one-dimensional null space (module docstring):
    G1, G2, G3, the null vector n (into n), s_0 = n . q_ddot_0 / n^T n with the working
    ranges and the saturation, nu = n . H q_dot / n^T H n and Q_n = H n (s_0 - D_n nu) into
    Qn; (G1, G2, G3, fbar, w4, s_0, nu) into sig. s011_acc: the torque term of the
    'acceleration' gradient (computed by the caller), ignored for 'configuration'.
    Returns a status code."""
    if gv[1] < 0.0:
        G1 = max(G1_of(fbar[0], gv[0]), max(G1_of(fbar[1], gv[0]), G1_of(fbar[2], gv[0])))
    else:
        G1 = gv[1]
    w4 = red_kern.ict(J)
    G2 = G2_of(w4, gv[2], gv[3])
    G3 = G1 * G2 if gv[24] < 0.0 else gv[24]
    if not red_kern.null_vector(J, n):
        return kern.SINGULAR
    nn = n[0] * n[0] + n[1] * n[1] + n[2] * n[2] + n[3] * n[3]
    Hn = stack_empty(4)
    for r in range(4):
        Hn[r] = H[r, 0] * n[0] + H[r, 1] * n[1] + H[r, 2] * n[2] + H[r, 3] * n[3]
    mn = Hn[0] * n[0] + Hn[1] * n[1] + Hn[2] * n[2] + Hn[3] * n[3]
    w01, w02 = gv[4] * G3, gv[5] * (1.0 - G3)
    alpha = gv[6]
    torque_on = w01 != 0.0 and alpha != 0.0
    configuration = gv[23] != 0.0
    ict_slope = 0.0
    w1_slope = 0.0
    if w02 != 0.0 or (torque_on and configuration):
        st, ict_slope, w1_slope = red_kern.self_motion_slopes(q, n, F_ext, gv[22], c)
        if st != kern.OK:
            return st
    s = 0.0
    if w01 != 0.0:
        s011 = 0.0
        if torque_on and configuration:  # -k01 n . grad_q w1 at rest
            s011 = -gv[7] * w1_slope
        elif torque_on:
            s011 = s011_acc
        s012 = -gv[8] * (gv[9] * (q[3] - gv[11]) + gv[10] * qd[3])  # n . e_4 = 1
        s += w01 * (alpha * s011 + (1.0 - alpha) * s012)
    if w02 != 0.0:
        s += w02 * gv[12] * ict_slope
    s /= nn  # P q_ddot_0 = n (n . q_ddot_0) / n^T n
    s = keep_in_range(s, q, n, gv)
    s = max(-gv[14], min(gv[14], s))
    # null-space controller (8.25, q_dot_0 = 0, K_n = D_n H) and tau_n = H q_ddot_n (8.27)
    nu = (Hn[0] * qd[0] + Hn[1] * qd[1] + Hn[2] * qd[2] + Hn[3] * qd[3]) / mn
    for r in range(4):
        Qn[r] = Hn[r] * (s - gv[13] * nu)
    sig[0], sig[1], sig[2] = G1, G2, G3
    sig[3], sig[4], sig[5] = fbar[0], fbar[1], fbar[2]
    sig[6], sig[7], sig[8] = w4, s, nu
    return kern.OK


@njit
def _acceleration_gradient(q, qdd, H, cv, G, J, F_ext, gv, c, n):
    """(status, -k01 n . grad_qdd w_1) of eq. 4.63-4.64 at the task part of q_ddot
    (J_H^+ J q_ddot, eq. 4.61): n . H T_v^-1 C_m / w_1 = (T_v^-T H n) . C_m / w_1, with C_m the
    motor torques of the inverse dynamics against the operator's force (redundancy.motor_torque_norm)."""
    if not red_kern.null_vector(J, n):
        return kern.SINGULAR, math.nan
    Hn = matvec(H, n, stack_empty(4))
    r = dot(Hn, qdd) / dot(n, Hn)
    qdd_task = stack_empty(4)
    for j in range(4):
        qdd_task[j] = qdd[j] - n[j] * r
    Q = stack_empty(4)
    dyn_kern.inverse_dynamics(H, cv, G, J, qdd_task, F_ext, Q)
    C_m = stack_empty(4)
    kern.motor_torques(Q, q[3], c, C_m)
    w1 = math.sqrt(dot(C_m, C_m))
    if not w1 > 0.0:
        return kern.OK, 0.0
    kern.motor_torques(Hn, q[3], c, Q)
    return kern.OK, -gv[7] * dot(Q, C_m) / w1


class Motion(NamedTuple):
    """The sampled motion and its dynamics terms (dynamics_kernels.dynamics_terms at (q, q_dot)): q,
    q_dot, the estimated q_ddot, H, the Coriolis and gravity terms cv, G, J and dJ/dt q_dot."""

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    H: np.ndarray
    cv: np.ndarray
    G: np.ndarray
    J: np.ndarray
    Jdot_qd: np.ndarray


class Spectrum(NamedTuple):
    """The acceleration spectrum's arrays (AccelerationSpectrum.arrays: buf, k, X, tw, f_ext)
    and its parameters par = (a_floor, ms_scale)."""

    buf: np.ndarray
    k: np.ndarray
    X: np.ndarray
    tw: np.ndarray
    f_ext: np.ndarray
    par: np.ndarray


class Work(NamedTuple):
    """tau_n's work arrays: the end-effector acceleration a, -F_m, the null vector n, the centroids."""

    a: np.ndarray
    F_ext: np.ndarray
    n: np.ndarray
    fbar: np.ndarray


@njit(nogil=False)  # not nogil: the spectrum's object-mode FFT takes the GIL
def tau_n(m, force, sp, gv, c, w, Qn, sig):
    """Q_n of eq. 8.27 (joint side) into Qn, the signals into sig; returns a status code.

    m: the :class:`Motion`, force the force-sensor reading [N] (on the operator's hand); sp
    the :class:`Spectrum`; gv the gains (GAINS), c the device's constants; w the
    :class:`Work` arrays."""
    q, qdd, J, a, F_ext = m.q, m.qdd, m.J, w.a, w.F_ext
    # end-effector acceleration d/dt (J q_dot) = J q_ddot + dJ/dt q_dot and its spectrum (4.67-4.72)
    for j in range(3):
        a[j] = dot(J[j], qdd) + m.Jdot_qd[j]
        F_ext[j] = -force[j]  # the operator's force on the end-effector
    push(sp.buf, sp.k, a, sp.X, sp.tw)
    spectrum_centroids(sp.X, sp.f_ext, sp.buf.shape[1] // 2, sp.par[0], sp.par[1], w.fbar)
    s011 = math.nan
    if gv[23] == 0.0 and gv[6] != 0.0:  # torque_gradient 'acceleration' with alpha != 0
        st, s011 = _acceleration_gradient(q, qdd, m.H, m.cv, m.G, J, F_ext, gv, c, w.n)
        if st != kern.OK:
            return st
    return _tau_n_core(q, m.qd, J, m.H, F_ext, w.fbar, gv, c, s011, w.n, Qn, sig)


class InternalMotionControl:
    """tau_n of eq. 8.27 (joint side) from the sampled state, one call per controller sample
    (:func:`tau_n`).

    ``step(q, qd, qdd, J, dyn, force)``: qdd (4,) the estimated joint acceleration, dyn the
    ``dynamics.DynamicsTerms`` at (q, qd) (q, qd and J are read from it), force the
    force-sensor reading [N] (force on the operator's hand). Returns Q_n (4,) [N m] at the
    joints; the caller maps it to the motors (T_v^-T, eq. 5.37). The impedance controller
    calls :func:`tau_n` on its state record instead, after ``bind``.
    """

    #: internal signals, in the order of :meth:`signals`
    signal_names = (S.G1.column(), S.G2.column(), S.G3.column(), *S.FBAR.columns(), S.ICT_CTRL.column(),
                    S.QDD0_M.column(), S.NU_M.column())
    #: its fields of the impedance controller's state record: (name, shape)
    FIELDS = (("im_gv", len(GAINS)), ("im_spectrum_par", 2), ("im_a", 3), ("im_F_ext", 3), ("im_n", 4),
              ("im_fbar", 3), ("im_Qn", 4), ("im_sig", len(signal_names)))

    def __init__(self, gains: InternalMotionSpec, Tc: float, params: HapticInterfaceParams = DEFAULT):
        """``gains``: a validated ``haptic_sim.config.controller.InternalMotionSpec`` (its
        fields are the gains, its validation their ranges)."""
        g = gains
        self.g, self.Tc, self.p = g, Tc, params
        self.spectrum = sp = AccelerationSpectrum(g.n_p, Tc, g.a_floor)
        self._c = consts(params)
        self._arrays = {"im_gv": gain_vector(g), "im_spectrum_par": np.array([sp.a_floor, sp.ms_scale]),
                        **{f: np.zeros(shape) for f, shape in self.FIELDS[2:]}}

    def bind(self, s) -> None:
        """Keep the gains and the work arrays in the fields of the record s."""
        for f, arr in self._arrays.items():
            s[f] = arr
            self._arrays[f] = s[f]

    def reset(self) -> None:
        self.spectrum.reset()
        self._arrays["im_sig"][:] = 0.0

    def step(self, q, qd, qdd: np.ndarray, J, dyn, force: np.ndarray) -> np.ndarray:
        w = self._arrays
        st = tau_n(Motion(dyn.q, dyn.qd, np.asarray(qdd, dtype=float), dyn.H, dyn.c, dyn.G, dyn.J, dyn.Jdot_qd),
                   np.asarray(force, dtype=float), Spectrum(*self.spectrum.arrays, w["im_spectrum_par"]), w["im_gv"],
                   self._c, Work(w["im_a"], w["im_F_ext"], w["im_n"], w["im_fbar"]), w["im_Qn"], w["im_sig"])
        if st != kern.OK:
            raise K.KinematicsError(f"internal motion at q = {dyn.q.tolist()}: {kern.STATUS_TEXT[st]}")
        return w["im_Qn"]

    def signals(self) -> np.ndarray:
        return self._arrays["im_sig"]
