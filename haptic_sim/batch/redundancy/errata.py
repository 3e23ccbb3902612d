"""The three result-changing errata of the thesis' ch. 3-4 formulas (REDUNDANCY.md A-5, A-7,
A-25): each formula in the thesis' printed form, and its verdict against the project's own
kinematics (kinematics.py) or the conditions it was built from, found by a scan, not stated.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from haptic_sim.devices.haptic_interface import kinematics as K
from haptic_sim.devices.haptic_interface.params import DEFAULT, HapticInterfaceParams


def pz_base(theta_m: float, p: HapticInterfaceParams = DEFAULT) -> float:
    return K.lower_dk(theta_m, p).pz_base


def lift_rate(theta_m: float, p: HapticInterfaceParams = DEFAULT, h: float = 1e-6) -> float:
    """dp_z'/dtheta_m by a centred difference of the lift's direct kinematics (Gamma_4, 5.4)."""
    return (pz_base(theta_m + h, p) - pz_base(theta_m - h, p)) / (2 * h)


def thesis_J_base(theta_m: float, p: HapticInterfaceParams = DEFAULT) -> float:
    """J_base = -m sin theta_n / cos(theta_m + theta_n) (4.24-4.26) with theta_n from the arccos
    of eq. 3.11, theta_n = -theta_m + arccos((d - p_z' - m cos theta_m)/n)."""
    theta_n = -theta_m + np.arccos((p.d - pz_base(theta_m, p) - p.m * np.cos(theta_m)) / p.n)
    return -p.m * np.sin(theta_n) / np.cos(theta_m + theta_n)


def thesis_carnot_theta_m(pz: float, p: HapticInterfaceParams = DEFAULT) -> float:
    """theta_m = pi - beta - alpha (4.1-4.4), Carnot's theorem on the triangles AMT and AMN with
    the lengths |AM| = sqrt(g^2 + k^2), k = |l - r| and g = |p_z' - d|."""
    g, k = abs(pz - p.d), p.k
    AM = np.hypot(g, k)
    alpha = np.arccos(-(k**2 - AM**2 - g**2) / (2 * AM * g))
    beta = np.arccos(-(p.n**2 - AM**2 - p.m**2) / (2 * AM * p.m))
    return np.pi - beta - alpha


def g2_cubic(w: float, w_min: float, w_max: float, printed: bool) -> float:
    """G_2 of eq. 4.73 by footnote 13's coefficients; ``printed``: its d_2 = w_min (w_min -
    3 w_max)/den, else the corrected w_min^2 (w_min - 3 w_max)/den (den = (w_min - w_max)^3)."""
    den = (w_min - w_max) ** 3
    a2, b2, c2 = 2 / den, -3 * (w_min + w_max) / den, 6 * w_max * w_min / den
    d2 = (w_min if printed else w_min**2) * (w_min - 3 * w_max) / den
    return a2 * w**3 + b2 * w**2 + c2 * w + d2


@dataclass(frozen=True)
class Verdict:
    erratum: str  #: REDUNDANCY.md's id
    formula: str
    claim: str  #: what the spec says is wrong
    confirmed: bool
    found: str  #: what the scan found


def _interval(deg: np.ndarray, bad: np.ndarray) -> str:
    if not bad.any():
        return "nowhere"
    return f"{deg[bad].min():.1f}-{deg[bad].max():.1f} deg"


def verdicts(p: HapticInterfaceParams = DEFAULT, w4_min: float = 0.5, w4_max: float = 0.7) -> list[Verdict]:
    """The three errata scanned over theta_m in the chain's closure range (0.1 deg steps; A-5
    on the branch below the alignment dead point, where p_z' determines theta_m) and,
    for A-25, at the in-loop G2 band (``InternalMotionSpec`` defaults)."""
    deg = np.arange(22.0, 158.0, 0.1)
    t = np.radians(deg)
    fd = np.array([lift_rate(x, p) for x in t])
    a7 = np.abs(np.array([thesis_J_base(x, p) for x in t]) / fd - 1) > 1e-6
    pz = np.array([pz_base(x, p) for x in t])
    with np.errstate(invalid="ignore"):
        back = np.array([thesis_carnot_theta_m(z, p) for z in pz])
    rising = deg < np.degrees(p.theta_m_alignment)  # the branch where p_z' rises with theta_m
    a5 = ~(np.abs(back - t) < 1e-6) & rising
    below = (pz < p.d) & rising
    g2_lo = g2_cubic(w4_min, w4_min, w4_max, printed=True)
    return [
        Verdict("A-7", "J_base with theta_n from arccos (3.11, 4.24-4.26)", "wrong for 63.5 < theta_m < 116.5 deg",
                bool(a7.any() and abs(deg[a7].min() - 63.5) < 0.6 and abs(deg[a7].max() - 116.5) < 0.6),
                f"differs from dp_z'/dtheta_m by more than 1e-6 at {_interval(deg, a7)}"),
        Verdict("A-5", "Carnot inverse of the lift (4.1-4.4)", "fails below the crank pivot's height (p_z' < d)",
                bool(a5.any() and np.array_equal(a5, below)),
                f"does not return theta_m at {_interval(deg, a5)}; p_z' < d at {_interval(deg, below)}"),
        Verdict("A-25", "d_2 of the G2 polynomial (footnote 13)", "missing a factor w_min",
                bool(abs(g2_lo) > 1e-9 and abs(g2_cubic(w4_min, w4_min, w4_max, printed=False)) < 1e-12),
                f"printed: G2(w_min = {w4_min}) = {g2_lo:.3f} (should be 0); with w_min^2: "
                f"{g2_cubic(w4_min, w4_min, w4_max, printed=False):.1e}"),
    ]
