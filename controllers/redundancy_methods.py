"""The nine redundancy-resolution methods of thesis ch. 4 (§4.4-4.6) as one family of
internal-motion laws: each gives the null-space part of the joint motion at its level, the
caller (an inverse-kinematics integrator, ``haptic_sim.batch.redundancy``) adds the task part.

| # | level (thesis name) | index or objective | block |
|---|---|---|---|
| 1, 2, 3 | velocity (C^1, §4.4) | ICT of J (4.42), of J_delta (4.47), Kim-Khosla (4.48) | :class:`VelocityLevel` |
| 4, 5, 6 | position (C^0, §4.5) | as 1, 2, 3 (4.49, text) | :class:`PositionLevel` |
| 7 | acceleration (C^2, §4.6) | saturated ICT gradient (4.58-4.59) | :class:`AccelerationLevel` |
| 8 | acceleration | motor-torque norm + theta_m spring-damper (4.60-4.66) | :class:`AccelerationLevel` |
| 9 | acceleration | frequency-scheduled blend of 8 and 7 (4.67-4.77) | :class:`AccelerationLevel` |

Velocity level (4.39-4.46): q_dot = J^+ s_dot_rif + P q_dot_0, P = I - J^+ J (4.29-4.31), with
q_dot_0 = sat(int k0 grad w dt) (4.45-4.46): the four-component gradient of eq. 4.44 is
projected, P grad w = n sigma_g (n: J n = 0, n_4 = 1), and the integrator's state is the
projected rate sigma (explicit Euler), clamped to |sigma| <= y_max so that it does not wind up
(A-11). The saturation acts on the projected rate, not per component before the projection
as A-11 reads 4.46: per component, the clamp turns the direction of the vector, and at the §4.8
start (grad w = [-0.15, -0.15, -0.15, -1.76], n = [-0.92, -0.92, -0.92, 1]) any clamp below
0.4 gives a vector whose projection raises theta_m, down the ICT
(tests/test_redundancy_methods.py). The same holds for the position level and is what the
in-loop law does for s_0 (methods 7-9).

Position level (§4.5, 4.49): Newton-Raphson on the end-effector position from a seed that
carries the null-space motion. The thesis does not write how q_0 enters (REDUNDANCY.md A-14);
both readings are implemented (``PositionLevelParams.reading``), B by default:

- B: seed = q(t - dt) + P dq_0 with P dq_0 = n dt sat(k0 sigma_g), then NR with J^+ to
  ||s - FK(q)|| <= eps: the null-space step is taken from the last solution;
- A: q = q_NR + P q_0, the position analogue of 4.39: q_NR(t) is the task-only solution (the NR
  from q_NR(t - dt), "the first part of 4.39", §4.5) and P q_0 = n(q_NR) rho with
  rho = int sat(k0 sigma_g) dt, the accumulated null-space displacement. Taken literally the
  sum leaves the constraint at second order in rho (P is a tangent at q_NR and the self-motion
  curves), so q_NR + P q_0 seeds a last NR that removes that error: the end-effector is exact
  to eps in both readings.

Why B by default: B applies the null-space step where the configuration is, so the saturation
is a limit on the step of the actual self-motion, which is what the thesis' "much lower
saturation thresholds" (§4.7.1) for these methods act on; A carries a second solution q_NR
along (two NR per step) and offsets it by a displacement measured along the tangent at q_NR,
whose image on the self-motion shrinks as rho grows. In both the saturation is on the rate of
q_0 (a saturated q_0 itself would stop the self-motion after a fixed displacement y_max,
wherever the optimum is).

Acceleration level (4.54): q_ddot = J^+ (s_ddot_rif - J_dot q_dot) + P q_ddot_0. Methods 7 and 8
are the two branches of method 9's blend (4.75: q_ddot_02 is method 7's reference, 4.77,
q_ddot_01 method 8's, 4.76), so all three are the in-loop law of ``internal_motion`` with
G_3 held at 0 (method 7: G1 = 0), at 1 (method 8: G1 = 1 and G2 = 1) or scheduled (9), not
written again: :class:`AccelerationLevel` wraps :class:`~.internal_motion.InternalMotionControl`
and returns q_ddot_n = H^-1 tau_n = n (s_0 - D_n nu) (8.25-8.27 with q_dot_0 = 0: the damping
D_n of the self-motion rate nu). What that law decides where the thesis is silent is written
in internal_motion.py; here, for the thesis' own forms: method 8's torque gradient is eq.
4.64 as printed (d w1/d q_ddot, ``torque_gradient: acceleration``) at the task part of
q_ddot_pseudo (4.61; A-21), and the saturation (4.46) acts on s_0 = n . q_ddot_0 / n^T n, the
projected reference, rather than per component before the projection.

Working range: every method keeps theta_m in 25-130 deg and the arms in -25-110 deg (the
ranges of the in-loop law, ``theta_m_range`` and ``theta_1_range`` of its gains): its null-space
motion fades to zero over a band inside an end it heads for (``internal_motion.keep_in_range``);
beyond an end of theta_m's range a spring pulls it back, ``k_range`` [1/s for the velocity
and position levels, 1/s^2 at the acceleration level].
"""
from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any, Mapping

import numpy as np

from haptic_sim.devices.haptic_interface import dexterity as X
from haptic_sim.devices.haptic_interface import redundancy_kernels as red_kern
from haptic_sim.devices.haptic_interface.kinematics import KinematicsError
from haptic_sim.devices.haptic_interface.params import DEFAULT, HapticInterfaceParams

from .internal_motion import InternalMotionControl, gain_vector, keep_in_range

#: method number -> (level, index or objective)
METHODS = {1: ("velocity", "ict"), 2: ("velocity", "ict_delta"), 3: ("velocity", "kim_khosla"),
           4: ("position", "ict"), 5: ("position", "ict_delta"), 6: ("position", "kim_khosla"),
           7: ("acceleration", "ict"), 8: ("acceleration", "torque"), 9: ("acceleration", "hybrid")}


#: the position level's readings of how q_0 enters (REDUNDANCY.md A-14)
READINGS = ("A", "B")


# --------------------------------------------------------------------------- parameters
@dataclass(frozen=True)
class VelocityLevelParams:
    """Methods 1-3 (§4.4, eq. 4.40-4.46). The thesis gives no value of any of these."""

    #: gain k0 of the integrated gradient (4.45), rad^2/s^2 per unit of w: with y_max below,
    #: the §4.8 test reaches theta_m = 25 deg from 29.2 deg (ICT 0.70 -> 0.92) in about 1 s
    k0: float = 1.0
    #: clamp of the integrator state q_dot_0 per component (4.46), rad/s: the self-motion's
    #: top speed; 0.1 rad/s crosses the 4.2 deg of the §4.8 ascent in under 1 s and stays
    #: below 2 % of the motors' rated speed at theta_m (it is 1/tau_12 = 14 times faster)
    y_max: float = 0.1
    #: CLIK gain of 4.40-4.41, 1/s: the position error decays as exp(-Kp t); Kp dt = 0.2 at
    #: 1 ms, well inside the explicit-Euler bound of 2 (REDUNDANCY.md §6: 100-500)
    Kp: float = 200.0
    #: step of the centred difference of eq. 4.44, rad (the closed-form ICT has ~1e-9 round-off)
    delta: float = 1e-4
    #: rate gain [1/s] pulling theta_m back beyond an end of its range (k_range)
    k_range: float = 50.0


@dataclass(frozen=True)
class PositionLevelParams:
    """Methods 4-6 (§4.5, eq. 4.49). The thesis gives no value of any of these."""

    #: how q_0 enters (A-14; module docstring): "B" seeds the NR with the last solution plus the
    #: null-space step, "A" offsets the task-only NR solution by the accumulated P q_0
    reading: str = "B"

    #: gain k0 of the gradient (4.49), rad^2/s per unit of w: the null-space rate before
    #: the clamp; on the §4.8 test the ICT slope along the self-motion is ~0.4 per rad at the
    #: start and grows towards 25 deg, so the clamp sets the speed
    k0: float = 1.0
    #: clamp of the rate of q_0 per component, rad/s: 0.1 rad/s as method 1's, so the two levels
    #: cross the §4.8 ascent in the same time
    y_max: float = 0.1
    #: end-effector tolerance of the Newton-Raphson of §2.3, m (REDUNDANCY.md §6: 1e-9)
    eps: float = 1e-9
    #: most Newton-Raphson iterations per step (2-3 are needed at 1 ms)
    max_iter: int = 20
    #: step of the centred difference of eq. 4.44, rad (as method 1's)
    delta: float = 1e-4
    #: rate gain [1/s] pulling theta_m back beyond an end of its range (as method 1's)
    k_range: float = 50.0

    def __post_init__(self):
        if self.reading not in READINGS:
            raise ValueError(f"reading {self.reading!r}: give one of {', '.join(READINGS)} "
                             "(REDUNDANCY.md A-14: 'B' seeds the Newton-Raphson with the null-space step)")


@dataclass(frozen=True)
class ClikAccelerationParams:
    """The CLIK of the acceleration level, eq. 4.56-4.57 (not given in the thesis): K_p = w^2,
    K_d = 2 zeta w with w = 2 pi 40 rad/s and zeta = 1, a critically damped error well above the
    10 Hz of the fastest trajectory (REDUNDANCY.md §6 suggests 20 Hz; 40 Hz halves the drift
    of the end-effector that the discretisation of a fast self-motion leaves, which is first
    order in dt; K_d dt = 0.5 at 1 ms, inside the semi-implicit Euler's bound)."""

    Kp: float = (2 * np.pi * 40.0) ** 2
    Kd: float = 2 * (2 * np.pi * 40.0)


@dataclass(frozen=True)
class Method7Params:
    """Method 7 (§4.6, eq. 4.58-4.59): q_ddot_0 = sat(k0 grad w), w = ICT of J, no integral."""

    #: k0 of 4.59 (k03 of the in-loop law), rad/s^2 per unit of w per rad: method 9's §4.8 gain
    k0: float = 20.0
    #: saturation of 4.46 on the projected reference, rad/s^2 (qdd0_max)
    y_max: float = 10.0
    #: damping of the self-motion rate, 1/s (not in the thesis: 4.59 has no velocity term, so
    #: the ascent would be an undamped oscillator about the ICT maximum or the range's end);
    #: with y_max, a top self-motion rate of y_max/D_n = 0.1 rad/s, as methods 1 and 4
    D_n: float = 100.0

    def gains(self) -> dict[str, Any]:
        """The in-loop law's gains (``InternalMotionSpec`` fields) that make it method 7: G1 = 0
        gives G3 = 0 and q_ddot_0 = k2 q_ddot_02 = k03 grad w4 (4.75, 4.77)."""
        return {"G1": 0.0, "k2": 1.0, "k03": self.k0, "qdd0_max": self.y_max, "D_n": self.D_n}


@dataclass(frozen=True)
class Method8Params:
    """Method 8 (§4.6, eq. 4.60-4.66): q_ddot_0 = alpha q_ddot_01 + (1 - alpha) q_ddot_02,
    q_ddot_01 = -k01 grad_qdd |C_m| (4.62-4.64), q_ddot_02 = -(k_molla (theta_m - theta_m_bar)
    + r_smorz theta_m_dot) e_4 (4.65-4.66, w03 of A-22)."""

    #: weight of the torque term (4.60); REDUNDANCY.md §6's 0.5
    alpha: float = 0.5
    #: gain of the torque-norm gradient (4.63), rad/s^2 per kg m^2: |P q_ddot_01| of the order
    #: of 1 rad/s^2 against the ~0.1-1 N m torques (REDUNDANCY.md §6)
    k01: float = 1.0
    #: spring of w02 (4.65), 1/s^2: with (1 - alpha) = 0.5 and the self-motion's n_4^2/n^T n of
    #: ~0.3 at the §4.8 pose, a natural frequency of ~1.2 rad/s (REDUNDANCY.md §6: 1-2 rad/s)
    k_molla: float = 10.0
    #: damper of w03 (4.66), 1/s: zeta ~0.4 with k_molla, an underdamped settling of several
    #: seconds as the thesis' G1 = 1 test of method 9 (whose q_ddot_01 is this blend) shows
    r_smorz: float = 6.0
    #: rest angle of the spring, rad: the mean of the 25-130 deg working range (§4.6)
    theta_m_bar: float = np.radians(77.5)
    #: saturation of the projected reference (4.46), rad/s^2
    y_max: float = 10.0
    #: damping of the self-motion rate, 1/s: the in-loop law always has one (D_n > 0); small
    #: here so that r_smorz, the thesis' own damper, sets the dynamics
    D_n: float = 1.0

    def gains(self) -> dict[str, Any]:
        """G1 = 1 and a G2 band below any ICT (G2 = 1) give G3 = 1 and q_ddot_0 = k1 q_ddot_01,
        the whole method-8 blend of 4.76 (A-23), with the torque gradient of 4.64 as printed."""
        return {"G1": 1.0, "w4_min": 0.0, "w4_max": 1e-6, "k1": 1.0, "alpha": self.alpha, "k01": self.k01,
                "k02": 1.0, "k_molla": self.k_molla, "r_smorz": self.r_smorz, "theta_m_bar": self.theta_m_bar,
                "torque_gradient": "acceleration", "qdd0_max": self.y_max, "D_n": self.D_n}


@dataclass(frozen=True)
class Method9Params:
    """Method 9 (§4.6, eq. 4.67-4.77): the in-loop law with its own defaults (internal_motion.py
    and ``InternalMotionSpec`` give each one's reason) except these, the values of
    scenarios/method9_*.yaml that reach the §4.8 ICT in about 1 s: the in-loop defaults keep
    the self-motion at 3.3 mrad/s so that a moving base does not load the operator, which an
    offline comparison of the methods' kinematics has no reason to do."""

    #: None: from the spectrum (4.70-4.72); §4.8 imposes 0 or 1
    G1: float | None = None
    #: torque gradient (4.63) and ICT gradient (4.77) gains, the theta_m spring (4.65): 5x the
    #: in-loop defaults, as scenarios/method9_*.yaml
    k01: float = 75.0
    k03: float = 20.0
    k_molla: float = 50.0
    #: self-motion damping and saturation: a top self-motion rate of qdd0_max/D_n = 0.1 rad/s,
    #: as methods 1, 4 and 7
    D_n: float = 100.0
    qdd0_max: float = 10.0
    #: spectrum window, s (n_p samples at the step dt: 1024 at 1 ms, one period of trajectory 1)
    window_s: float = 1.024

    def gains(self, dt: float) -> dict[str, Any]:
        n_p = max(8, 2 * int(round(self.window_s / (2 * dt))))
        return {"G1": self.G1, "k01": self.k01, "k03": self.k03, "k_molla": self.k_molla, "D_n": self.D_n,
                "qdd0_max": self.qdd0_max, "n_p": n_p}


def default_params(method: int):
    """The parameter record of ``method`` (1..9) with its defaults."""
    level = METHODS[method][0]
    if level == "velocity":
        return VelocityLevelParams()
    if level == "position":
        return PositionLevelParams()
    return {7: Method7Params, 8: Method8Params, 9: Method9Params}[method]()


# --------------------------------------------------------------------------- blocks
def pinv_and_projector(J: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """J^+ = J^T (J J^T)^-1 (4.29) and P = I - J^+ J (4.30-4.31)."""
    Jp = J.T @ np.linalg.inv(J @ J.T)
    return Jp, np.eye(4) - Jp @ J


def _null_vector(J: np.ndarray) -> np.ndarray:
    n = np.empty(4)
    if not red_kern.null_vector(J, n):
        raise KinematicsError("J_delta is singular: no null vector with n_4 = 1")
    return n


class _GuardedGradient:
    """What the velocity and position levels share: the index w, its gradient (4.44) projected
    on the self-motion, P grad w = n sigma_g with sigma_g = n . grad w / n^T n (n: J n = 0,
    n_4 = 1, so sigma is the rate of theta_m), and the working range on sigma. ``law_gains``:
    the in-loop law's gains (``InternalMotionSpec`` fields), whose working ranges every method
    keeps to."""

    def __init__(self, index: str, params, law_gains: Mapping[str, Any], p: HapticInterfaceParams):
        self.kind = X.INDEX[index]
        self.par, self.p = params, p
        # the in-loop law's gain vector, for its working ranges (k_range as a rate here)
        self._gv = gain_vector(SimpleNamespace(**{**law_gains, "k_range": params.k_range}))

    def projected_slope(self, q: np.ndarray, J: np.ndarray) -> tuple[float, np.ndarray]:
        """(sigma_g, n): P grad w = n sigma_g."""
        n = _null_vector(J)
        return float(n @ X.gradient(q, self.kind, self.par.delta, self.p)) / float(n @ n), n

    def guarded(self, sigma: float, q: np.ndarray, n: np.ndarray) -> np.ndarray:
        """n sigma with the working ranges applied to sigma."""
        return n * keep_in_range(sigma, q, n, self._gv)

    def clamped_rate(self, q: np.ndarray, J: np.ndarray) -> tuple[float, np.ndarray]:
        """(sat(k0 sigma_g) with the working ranges, n): the projected null-space rate."""
        slope, n = self.projected_slope(q, J)
        y = self.par.y_max
        return keep_in_range(min(y, max(-y, self.par.k0 * slope)), q, n, self._gv), n


class VelocityLevel(_GuardedGradient):
    """Methods 1-3: the null-space velocity P q_dot_0 with q_dot_0 = sat(int k0 grad w dt)
    (eq. 4.39, 4.43-4.46); w by ``index`` (dexterity.py: ict 4.42, ict_delta 4.47,
    kim_khosla 4.48). The integrator's state is the projected rate sigma (P q_dot_0 = n sigma),
    clamped to |sigma| <= y_max (module docstring: why not per component before P)."""

    level = "velocity"

    def __init__(self, index: str, params: VelocityLevelParams, law_gains: Mapping[str, Any],
                 p: HapticInterfaceParams = DEFAULT):
        super().__init__(index, params, law_gains, p)
        self.sigma = 0.0

    def null_rate(self, q: np.ndarray, J: np.ndarray, dt: float) -> np.ndarray:
        """Step the integrator by dt (explicit Euler, 4.45), clamp it (4.46), return P q_dot_0."""
        slope, n = self.projected_slope(q, J)
        y = self.par.y_max
        self.sigma = min(y, max(-y, self.sigma + self.par.k0 * slope * dt))
        return self.guarded(self.sigma, q, n)


class PositionLevel(_GuardedGradient):
    """Methods 4-6 (4.49; the module docstring for the two readings): reading B's null-space
    step P dq_0 = n dt sat(k0 sigma_g) that seeds the Newton-Raphson of §2.3 from the last
    solution, or reading A's offset P q_0 = n(q_NR) rho of the task-only solution q_NR, with
    rho = int sat(k0 sigma_g) dt (explicit Euler, sigma_g at the actual configuration)."""

    level = "position"

    def __init__(self, index: str, params: PositionLevelParams, law_gains: Mapping[str, Any],
                 p: HapticInterfaceParams = DEFAULT):
        super().__init__(index, params, law_gains, p)
        self.rho = 0.0

    def null_step(self, q: np.ndarray, J: np.ndarray, dt: float) -> np.ndarray:
        """Reading B: P dq_0 at the last solution q (J = J(q))."""
        rate, n = self.clamped_rate(q, J)
        return dt * n * rate

    def offset_seed(self, q: np.ndarray, J: np.ndarray, q_nr: np.ndarray, J_nr: np.ndarray,
                    dt: float) -> np.ndarray:
        """Reading A: advance rho by the rate at the actual configuration q (J = J(q)) and
        return q_NR + n(q_NR) rho, the seed of the last NR (J_nr = J(q_NR))."""
        rate, _ = self.clamped_rate(q, J)
        self.rho += dt * rate
        return q_nr + self.rho * _null_vector(J_nr)


class AccelerationLevel:
    """Methods 7-9: q_ddot_n = H^-1 tau_n (eq. 4.54's P q_ddot_0 with the self-motion damping of
    8.25) from the in-loop law (:class:`~.internal_motion.InternalMotionControl`) with the
    gains of :class:`Method7Params`, :class:`Method8Params` or :class:`Method9Params` over the
    ``InternalMotionSpec`` defaults (``spec``: the validated record, built by the caller)."""

    level = "acceleration"
    signal_names = InternalMotionControl.signal_names

    def __init__(self, spec, dt: float, p: HapticInterfaceParams = DEFAULT):
        self.control = InternalMotionControl(spec, dt, p)

    def null_acceleration(self, dyn, qdd_pseudo: np.ndarray) -> np.ndarray:
        """``dyn``: the dynamics terms at (q, q_dot) (dynamics.terms_at); ``qdd_pseudo``: J^+
        (s_ddot_rif - J_dot q_dot) of 4.61, whose end-effector acceleration J q_ddot + J_dot q_dot
        = s_ddot_rif enters the spectrum of 4.67-4.70 and at which method 8's torque gradient is
        taken (A-21). No force on the end-effector (the offline study prescribes its motion)."""
        Qn = self.control.step(dyn.q, dyn.qd, qdd_pseudo, dyn.J, dyn, np.zeros(3))
        return np.linalg.solve(dyn.H, Qn)

    def signals(self) -> np.ndarray:
        """The in-loop law's signals of the last step, in the order of ``signal_names``."""
        return self.control.signals()
