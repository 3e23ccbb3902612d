"""The three result-changing errata of the thesis' ch. 3-4 formulas (REDUNDANCY.md A-5, A-7,
A-25), each written here in the thesis' printed form and checked at a configuration where it
is wrong against an independent computation (finite differences of the direct kinematics, the
direct kinematics itself, the conditions the cubic was built from), with the project's form
(kinematics.py, kernels.py, controllers/internal_motion.py) agreeing there."""
import numpy as np
import pytest

from haptic_sim.controllers.internal_motion import G2_of
from haptic_sim.devices.haptic_interface import kinematics as K
from haptic_sim.devices.haptic_interface.params import DEFAULT as p


def _pz_base(theta_m):
    return K.lower_dk(theta_m, p).pz_base


def _fd_rate(theta_m, h=1e-6):
    """dp_z'/dtheta_m by a centred difference of the lift's direct kinematics (Gamma_4, 5.4)."""
    return (_pz_base(theta_m + h) - _pz_base(theta_m - h)) / (2 * h)


def _thesis_J_base(theta_m):
    """J_base = J_q/J_x = -m sin theta_n / cos(theta_m + theta_n) (4.24-4.26) with theta_n
    from the arccos of eq. 3.11, theta_n = -theta_m + arccos((d - p_z' - m cos theta_m)/n)."""
    theta_n = -theta_m + np.arccos((p.d - _pz_base(theta_m) - p.m * np.cos(theta_m)) / p.n)
    return -p.m * np.sin(theta_n) / np.cos(theta_m + theta_n)


def _project_J_base(theta_m):
    return K.jacobian(K.ik([0.0, 0.0, 0.511], theta_m))[2, 3]


@pytest.mark.parametrize("deg", [64.0, 74.6, 100.0, 116.0])
def test_A7_the_arccos_lift_jacobian_is_wrong_where_u_is_negative(deg):
    """Between 63.5 and 116.5 deg u = (l - r) - m sin theta_m < 0, theta_m + theta_n lies beyond
    pi and the arccos of 3.11 returns its mirror: the thesis' J_base is then J_base(180 deg -
    theta_m), 7.6 % off at 74.6 deg, while the project's (theta_n by the signed asin of
    kernels.lower_dk) is the derivative of p_z'(theta_m) to the difference's 1e-9."""
    t = np.radians(deg)
    assert p.k - p.m * np.sin(t) < 0
    fd = _fd_rate(t)
    assert _project_J_base(t) == pytest.approx(fd, rel=1e-8)
    assert abs(_thesis_J_base(t) / fd - 1) > 5e-3
    assert _thesis_J_base(t) == pytest.approx(_fd_rate(np.pi - t), rel=1e-8)


@pytest.mark.parametrize("deg", [30.0, 50.0, 130.0])
def test_A7_the_arccos_form_is_right_where_u_is_positive(deg):
    t = np.radians(deg)
    assert _thesis_J_base(t) == pytest.approx(_fd_rate(t), rel=1e-8)


def _thesis_carnot_theta_m(pz_base):
    """theta_m = pi - beta - alpha (4.1-4.4), Carnot's theorem on the triangles AMT and AMN
    with the lengths |AM| = sqrt(g^2 + k^2), k = |l - r| and g = |p_z' - d|."""
    g, k = abs(pz_base - p.d), p.k
    AM = np.hypot(g, k)
    alpha = np.arccos(-(k**2 - AM**2 - g**2) / (2 * AM * g))
    beta = np.arccos(-(p.n**2 - AM**2 - p.m**2) / (2 * AM * p.m))
    return np.pi - beta - alpha


@pytest.mark.parametrize("deg", [22.0, 25.0, 29.16, 40.0])
def test_A5_the_carnot_inverse_fails_below_the_crank_pivot(deg):
    """Below theta_m = 58.4 deg the median base is lower than the crank pivot M (p_z' < d): the
    unsigned g of 4.2 puts A on the wrong side of M and 4.4 returns another angle (99.0 deg for
    25 deg) whose p_z' is not the given one; the project's kinematics.lower_ik (the signed
    A sin + B cos = C of Gamma_4) returns the angle the direct kinematics started from."""
    t = np.radians(deg)
    z = _pz_base(t)
    assert z < p.d
    wrong = _thesis_carnot_theta_m(z)
    assert abs(wrong - t) > np.radians(10.0)
    assert abs(_pz_base(wrong) - z) > 1e-2
    assert K.lower_ik(z, p) == pytest.approx(t, abs=1e-12)


@pytest.mark.parametrize("deg", [60.0, 90.0, 120.0])
def test_A5_the_carnot_inverse_holds_above_the_crank_pivot(deg):
    t = np.radians(deg)
    assert _pz_base(t) > p.d
    assert _thesis_carnot_theta_m(_pz_base(t)) == pytest.approx(t, abs=1e-9)


def test_A25_the_printed_d2_breaks_G2_at_the_method9_defaults():
    """Footnote 13's d_2 = w_min (w_min - 3 w_max)/den at the in-loop defaults w_4,min = 0.5,
    w_4,max = 0.7: G_2(w_min) should be 0 (the cubic's own condition) and is not; with
    d_2 = w_min^2 (w_min - 3 w_max)/den it is, and the project's G2_of equals that cubic inside
    the band (tests/test_internal_motion.py checks the slopes)."""
    lo, hi = 0.5, 0.7
    den = lo**3 - 3 * lo**2 * hi + 3 * hi**2 * lo - hi**3
    a2, b2, c2 = 2 / den, -3 * (lo + hi) / den, 6 * hi * lo / den

    def cubic(w, d2):
        return a2 * w**3 + b2 * w**2 + c2 * w + d2

    printed, corrected = lo * (lo - 3 * hi) / den, lo**2 * (lo - 3 * hi) / den
    assert abs(cubic(lo, printed)) > 1.0
    assert cubic(lo, corrected) == pytest.approx(0.0, abs=1e-12)
    assert cubic(hi, corrected) == pytest.approx(1.0, abs=1e-12)
    for w in (0.55, 0.6, 0.65):
        assert G2_of(w, lo, hi) == pytest.approx(cubic(w, corrected), abs=1e-12)
        assert abs(G2_of(w, lo, hi) - cubic(w, printed)) > 1.0
