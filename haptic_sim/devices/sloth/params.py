"""Parameters of the S.L.O.T.H. linear Delta (thesis §2.1; models/sloth/README.md gives each reason).

The thesis gives the architecture (three vertical columns 120° apart, a ball-screw carriage
on each, three aluminium parallelograms to a translating platform), the useful workspace (a
cylinder of 300 mm diameter and 260 mm height) and the design duty (pick-and-place at
2.5 Hz: 200 mm along x, 50 mm along z, two 25 ms pauses). Every number below is our choice,
sized in models/sloth/README.md: the geometry for a well-conditioned workspace, the masses
for aluminium parts of that geometry, the screw and motor from public catalogues.

Symbols: column i at angle phi_i about z, unit radial vector u_i = (cos phi_i, sin phi_i, 0);
carriage joint point A_i = R_c u_i + q_i e_z (q_i: carriage height, the joint coordinate);
platform joint point B_i = P + r_p u_i; rod vector d_i = B_i - A_i = P - R u_i - q_i e_z with
|d_i| = L and R = R_c - r_p (the parallelogram of width w keeps the platform's orientation,
so each pair of rods shares d_i).

Pure Python (no MuJoCo): the analytic model and the controllers read these.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from haptic_sim.engine.motors import YASKAWA_SGM7J_04A, MotorParams


@dataclass(frozen=True)
class SlothParams:
    # ---- geometry ----------------------------------------------------------------------
    R_c: float = 0.250
    """Radius of the column axes (the carriage joint points) about the platform axis [m]."""
    r_p: float = 0.050
    """Radius of the platform joint points [m]."""
    L: float = 0.420
    """Rod length (centre to centre of the parallelogram joints) [m]."""
    w: float = 0.060
    """Parallelogram width (spacing of its two rods) [m]."""
    phi_deg: tuple[float, float, float] = (0.0, 120.0, 240.0)
    """Column angles phi_i about z from the x axis [deg] (column 1 on +x)."""
    # ---- useful workspace (§2.1) --------------------------------------------------------
    workspace_radius: float = 0.150
    """Radius of the useful-workspace cylinder [m] (§2.1: 300 mm diameter)."""
    workspace_z: tuple[float, float] = (0.250, 0.510)
    """Bottom and top of the useful-workspace cylinder [m] (§2.1: 260 mm height)."""
    # ---- masses (aluminium moving parts, §2.1) ------------------------------------------
    m_carriage: float = 0.600
    """Carriage: aluminium plate, ball nut and linear-guide block [kg]."""
    m_rod: float = 0.055
    """One parallelogram rod: Ø12x1 aluminium tube (39 g over 0.42 m) and its two joint ends [kg]."""
    m_platform: float = 0.300
    """Mobile platform with its six joint seats (and a light tool flange) [kg]."""
    b_carriage: float = 5.0
    """Viscous friction of one axis (guide, nut, screw bearings) at the carriage [N·s/m]."""
    # ---- transmission ------------------------------------------------------------------
    lead: float = 0.040
    """Ball-screw lead p [m/rev]: THK WTF2040 (20 mm shaft, 40 mm lead, rolled, large lead)."""
    J_screw: float = 7.4e-5
    """Screw shaft about its axis [kg·m²]: steel, 20 mm x 0.60 m (1/2 m r²)."""
    J_coupling: float = 1.0e-5
    """Oldham coupling (two aluminium hubs and the disc) [kg·m²]."""
    motor: MotorParams = YASKAWA_SGM7J_04A
    """The drive motor of each axis."""
    gravity: float = 9.81
    """g [m/s²], along -z."""
    # ---- home -------------------------------------------------------------------------
    home_P: tuple[float, float, float] = (0.0, 0.0, 0.380)
    """Platform at the centre of the useful workspace: the 'home' keyframe, motor angles 0."""

    # ---- derived ------------------------------------------------------------------------
    @property
    def R(self) -> float:
        """R = R_c - r_p [m]: the radius of the equivalent (point-platform) linear Delta."""
        return self.R_c - self.r_p

    @property
    def phi(self) -> np.ndarray:
        return np.radians(np.asarray(self.phi_deg, float))

    @property
    def u(self) -> np.ndarray:
        """Radial unit vectors u_i (rows), shape (3, 3)."""
        return np.stack([np.cos(self.phi), np.sin(self.phi), np.zeros(3)], axis=1)

    @property
    def t(self) -> np.ndarray:
        """Tangential unit vectors t_i = e_z x u_i (rows): the parallelogram's width direction."""
        return np.stack([-np.sin(self.phi), np.cos(self.phi), np.zeros(3)], axis=1)

    @property
    def screw_ratio(self) -> float:
        """2 pi / p [rad/m]: rotor angle per metre of carriage travel (theta = 2 pi q / p)."""
        return 2.0 * math.pi / self.lead

    @property
    def J_axis(self) -> float:
        """Rotating inertia of one axis at the motor shaft: rotor, coupling, screw [kg·m²]."""
        return self.motor.J_rotor + self.J_coupling + self.J_screw

    @property
    def m_reflected(self) -> float:
        """J_axis (2 pi / p)² [kg]: the rotating parts felt at the carriage."""
        return self.J_axis * self.screw_ratio**2

    @property
    def m_C(self) -> float:
        """Mass moving with one carriage in the point-mass lumping [kg]: the carriage and half
        of its two rods (each rod as two point masses m_rod/2 at its ends, as the thesis
        lumps the Delta rods in §5.1), without the rotating parts."""
        return self.m_carriage + self.m_rod

    @property
    def m_P(self) -> float:
        """Mass moving with the platform [kg]: the platform and half of the six rods."""
        return self.m_platform + 3.0 * self.m_rod


DEFAULT = SlothParams()

#: carriage travel beyond the heights the useful workspace needs, at each end [m] (kinematics.travel_limits)
TRAVEL_MARGIN = 0.010
#: the carriage stops' solref (time constant [s], damping ratio): MuJoCo's soft joint limits,
#: carried by the analytic plant too (analytic.py)
LIMIT_SOLREF = (2e-3, 1.0)
