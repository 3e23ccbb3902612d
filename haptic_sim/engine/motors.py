"""Data of the current-controlled motors: the amplifier constants of thesis §8.1.7, the
motor type :class:`MotorParams` and the catalogue entries of the haptic interface's motors
(Fig. 2.10 ratings, electrical constants our choices, each with its reason). Pure data:
the scenario schema and the device models read it without loading the compiled current
loop of :mod:`haptic_sim.engine.actuators`.
"""

import math
from dataclasses import dataclass

MU_V = 1.0
"""Amplifier gain mu_v [V/V] (thesis §8.1.7)."""
TAU_V = 250e-6
"""Amplifier time constant tau_v [s] (thesis §8.1.7)."""


@dataclass(frozen=True)
class MotorParams:
    """One motor: electrical constants (SI) and the catalogue ratings of Fig. 2.10."""

    Kt: float
    """Torque constant [N·m/A]."""
    Ke: float
    """Back-EMF constant [V·s/rad]; equal to Kt in SI units for a loss-free machine."""
    R: float
    """Winding resistance [Ohm]."""
    L: float
    """Winding inductance [H]."""
    i_peak: float
    """Peak current [A], the clamp on i_ref (= C_max / Kt)."""
    i_cont: float
    """Continuous (stall) current [A] (= C_stall / Kt), for rating checks."""
    v_bus: float
    """Amplifier bus voltage [V], the clamp on the amplifier output."""
    C_stall: float
    """Continuous stall torque [N·m] (Fig. 2.10 C_sta)."""
    C_nom: float
    """Rated torque [N·m] (Fig. 2.10 C_nom)."""
    C_max: float
    """Peak torque [N·m] (Fig. 2.10 C_max)."""
    speed_max_rpm: float
    """Rated speed [rpm] (Fig. 2.10 RPM)."""
    J_rotor: float
    """Rotor inertia [kg·m²] (Fig. 2.10 J_m)."""

    @property
    def omega_max(self):
        """speed_max_rpm in rad/s."""
        return self.speed_max_rpm * 2.0 * math.pi / 60.0


KOLLMORGEN_1214 = MotorParams(
    Kt=0.060, Ke=0.060, R=0.58, L=0.46e-3,
    i_peak=1.990 / 0.060, i_cont=0.469 / 0.060, v_bus=48.0,
    C_stall=0.469, C_nom=0.311, C_max=1.990, speed_max_rpm=6230.0, J_rotor=1.98e-5,
)
"""Kollmorgen frameless 1214 (the three Delta motors).  Ratings: Fig. 2.10.  Our choices:

- v_bus = 48 V: a common DC bus for servo amplifiers of small frameless motors.
- Kt = Ke = 0.060 N·m/A (= V·s/rad): the largest round winding constant whose back-EMF
  at the rated 6230 rpm (652.4 rad/s), Ke·omega = 39.1 V, plus R·i at rated torque
  (0.58 Ohm · 0.311/0.060 A = 3.0 V) = 42.1 V fits in 48 V with ~6 V left for L di/dt.
- i_peak = C_max/Kt = 33.2 A; i_cont = C_stall/Kt = 7.82 A (torque linear in current).
- R = 0.58 Ohm: from a motor constant Km = Kt/sqrt(R) = 0.079 N·m/sqrt(W), so that the
  copper loss at continuous stall, (C_stall/Km)² = 35 W, is what a ~0.5 N·m frameless
  stator built into the structure can shed.
- L = 0.46 mH: electrical time constant L/R = 0.79 ms, mid-range for a small slotted
  frameless motor (0.5-2 ms).
"""

KOLLMORGEN_1514 = MotorParams(
    Kt=0.100, Ke=0.100, R=0.61, L=0.73e-3,
    i_peak=2.850 / 0.100, i_cont=0.808 / 0.100, v_bus=48.0,
    C_stall=0.808, C_nom=0.386, C_max=2.850, speed_max_rpm=3570.0, J_rotor=5.44e-5,
)
"""Kollmorgen frameless 1514 (the median-base motor).  Ratings: Fig. 2.10.  Our choices:

- v_bus = 48 V: same amplifier bus as the 1214.
- Kt = Ke = 0.100 N·m/A: back-EMF at the rated 3570 rpm (373.8 rad/s) is 37.4 V, plus
  R·i at rated torque (0.61 Ohm · 0.386/0.100 A = 2.4 V) = 39.7 V, inside 48 V.
- i_peak = C_max/Kt = 28.5 A; i_cont = C_stall/Kt = 8.08 A.
- R = 0.61 Ohm: motor constant Km = 0.128 N·m/sqrt(W) (larger frame than the 1214),
  copper loss at continuous stall (C_stall/Km)² = 40 W.
- L = 0.73 mH: L/R = 1.2 ms, a little longer than the 1214 (larger frame, more turns
  per unit resistance).
"""

YASKAWA_SGM7J_04A = MotorParams(
    Kt=0.544, Ke=0.544, R=5.6, L=28e-3,
    i_peak=4.46 / 0.544, i_cont=1.27 / 0.544, v_bus=370.0,
    C_stall=1.27, C_nom=1.27, C_max=4.46, speed_max_rpm=6000.0, J_rotor=0.486e-4,
)
"""Yaskawa Sigma-7 SGM7J-04A (400 W, 200 V class), the S.L.O.T.H. axis motor (models/sloth/).
Ratings from Yaskawa's Sigma-7 rotary servomotor product manual (SGM7J ratings table):
rated torque 1.27 N·m (continuous), instantaneous maximum 4.46 N·m, rated speed 3000 rpm,
maximum speed 6000 rpm, torque constant 0.544 N·m/A_rms, rotor inertia 0.486e-4 kg·m².
speed_max_rpm here is the catalogue's *maximum* speed (the intermittent zone reaches it).
The machine is modelled as its DC equivalent (torque = Kt i, i in A_rms). Our choices:

- Kt = Ke = 0.544 (power-invariant equivalent: Kt i omega = Ke omega i);
- i_peak = C_max/Kt = 8.2 A, i_cont = C_nom/Kt = 2.33 A (catalogue: 9.3 and 2.5 A_rms;
  the torque is kept linear in the current);
- v_bus = 370 V: the equivalent of the ~300 V DC link of a 200 V SERVOPACK (a three-phase
  bridge gives sqrt(3/2) V_dc line-to-line in this DC equivalent); back-EMF at the duty's
  ~3700 rpm is 211 V;
- R = 5.6 Ohm: copper loss R i_cont² = 30 W at rated torque, what a 60 mm flange shed;
- L = 28 mH: electrical time constant L/R = 5 ms, the order of the Sigma series (the
  older SGMP-04A lists 8.5 ms).
"""

HAPTIC_INTERFACE_MOTORS = (KOLLMORGEN_1214,) * 3 + (KOLLMORGEN_1514,)
"""The haptic interface's motors 1-4 (§2.2): three 1214 at the Delta arms, a 1514 at the
median base."""

BANDWIDTH_HZ = 500.0
"""Default closed-loop current bandwidth [Hz].  The amplifier pole 1/(2 pi tau_v) = 637 Hz
caps it: with the PI design of :func:`design_pi` the loop is a second-order system with
2 zeta omega_n = 1/tau_v, so 500 Hz gives zeta = 0.67 (6 % step overshoot), while 1 kHz
would need zeta = 0.43 (22 %) and 2 kHz zeta = 0.24 (46 %).  500 Hz is two decades above
the 5 Hz operator motions (§2.2) and as fast as anything the 1 kHz controller can command
(its Nyquist frequency)."""


def ratings_of(motors) -> dict:
    """{"C_nom": [...], "C_max": [...]} [N m] and {"speed_max_rpm": [...]} of a run's motors
    (MotorParams), as report.png and the recording draw them."""
    return {"C_nom": [m.C_nom for m in motors], "C_max": [m.C_max for m in motors],
            "speed_max_rpm": [m.speed_max_rpm for m in motors]}
