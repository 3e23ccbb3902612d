"""Blocks of internal-motion control (controllers/internal_motion.py, acceleration_spectrum.py):
the spectral centroid of eq. 4.67-4.70, the switching functions 4.71-4.74 and tau_n of
eq. 8.25-8.27 against their definitions."""
import math

import numpy as np
import pytest

from haptic_sim.controllers.acceleration_spectrum import AccelerationSpectrum
from haptic_sim.config.controller import InternalMotionSpec
from haptic_sim.controllers.internal_motion import G1_of, G2_of, InternalMotionControl
from haptic_sim.devices.haptic_interface import dynamics as D
from haptic_sim.devices.haptic_interface import kinematics as K
from haptic_sim.devices.haptic_interface import redundancy as R
from haptic_sim.devices.haptic_interface.checks import random_configurations

Tc = 1e-3


# ------------------------------------------------------------------ G1, G2 (4.71-4.74)
def test_G1_is_the_thesis_cubic():
    """eq. 4.71 with the thesis' coefficients a = 1/[(1 - 3/2) f_c^3], b = -3/2 a f_c: through
    the origin, 1 at f_cambio, zero slope at both ends (docs/architecture.md: a = -2/f_c^3, b = 3/f_c^2),
    and 1 above f_cambio."""
    fc = 7.0
    a = 1 / ((1 - 1.5) * fc**3)
    b = -1.5 * a * fc
    assert (a, b) == pytest.approx((-2 / fc**3, 3 / fc**2), rel=1e-15)
    for f in np.linspace(0.0, fc, 15):
        assert G1_of(f, fc) == pytest.approx(a * f**3 + b * f**2, abs=1e-14)
    h = 1e-6
    assert (G1_of(h, fc) - G1_of(0.0, fc)) / h == pytest.approx(0.0, abs=1e-5)
    assert (G1_of(fc, fc) - G1_of(fc - h, fc)) / h == pytest.approx(0.0, abs=1e-5)
    assert G1_of(fc, fc) == 1.0 and G1_of(3 * fc, fc) == 1.0


def test_G2_is_the_footnote_13_cubic_with_d2_corrected():
    """eq. 4.73: 0 below w_min, 1 above w_max, between them a_2 w^3 + b_2 w^2 + c_2 w + d_2 of
    footnote 13 with d_2 = w_min^2 (w_min - 3 w_max)/den: value 0 and 1 and zero slope at the
    ends. The printed d_2 = w_min (w_min - 3 w_max)/den misses a factor w_min: it would put
    G_2(w_min) at w_min (1 - w_min)(w_min - 3 w_max)/den = 42 instead of 0 for w_min = 0.4,
    w_max = 0.6."""
    lo, hi = 0.4, 0.6
    den = lo**3 - 3 * lo**2 * hi + 3 * hi**2 * lo - hi**3
    a2, b2, c2 = 2 / den, -3 * (lo + hi) / den, 6 * hi * lo / den
    d2 = lo**2 * (lo - 3 * hi) / den
    for w in np.linspace(lo, hi, 11):
        assert G2_of(w, lo, hi) == pytest.approx(a2 * w**3 + b2 * w**2 + c2 * w + d2, abs=1e-12)
    assert G2_of(0.2, lo, hi) == 0.0 and G2_of(0.9, lo, hi) == 1.0
    printed = a2 * lo**3 + b2 * lo**2 + c2 * lo + lo * (lo - 3 * hi) / den
    assert printed == pytest.approx(lo * (1 - lo) * (lo - 3 * hi) / den, rel=1e-12)
    assert printed == pytest.approx(42.0, rel=1e-12)
    h = 1e-6
    assert (G2_of(lo + h, lo, hi) - G2_of(lo, lo, hi)) / h == pytest.approx(0.0, abs=1e-4)
    assert (G2_of(hi, lo, hi) - G2_of(hi - h, lo, hi)) / h == pytest.approx(0.0, abs=1e-4)


# ------------------------------------------------------------------ spectrum (4.67-4.70)
def _fill(spec, n, fn):
    for k in range(n):
        spec.push(fn(k * Tc))


def test_resolution_and_nyquist():
    """eq. 4.67-4.68: f_max = f_c/2 = 500 Hz at Tc = 1 ms; Delta f = 1/(n_p Tc); bins 0 .. n_p/2 - 1."""
    s = AccelerationSpectrum(1024, Tc)
    assert s.f_max == 500.0
    assert s.delta_f == pytest.approx(1 / 1.024)
    assert s.f[0] == 0.0 and s.f[-1] == pytest.approx(511 / 1.024)


@pytest.mark.parametrize("f0", [3.0, 5.0, 10.0, 40.0])
def test_centroid_of_a_tone_is_its_frequency(f0):
    """eq. 4.70 on a pure tone per axis (Hann window, 1.024 s): the PSD centroid is the tone's
    frequency to 1 % for any phase (a Hann main lobe is symmetric; the leakage of the
    rectangular window would pull it up by up to 70 % at 5 Hz, module note)."""
    for phase in (0.0, 1.0, 2.5):
        s = AccelerationSpectrum(1024, Tc)
        _fill(s, 1500, lambda t: [np.sin(2 * np.pi * f0 * t + phase), 2 * np.cos(2 * np.pi * f0 * t),
                                  0.3 * np.sin(2 * np.pi * f0 * t - phase)])
        np.testing.assert_allclose(s.centroids(), f0, rtol=0.01)


def test_psd_parseval_and_the_window_order():
    """eq. 4.69 scaled so that the sum of PSD Delta f over all bins is the Hann-weighted mean
    square of the segment (two-sided: the positive bins count twice, DC and Nyquist once);
    the segment is the last n_p samples, oldest first."""
    rng = np.random.default_rng(0)
    x = rng.normal(size=(3, 1300))
    s = AccelerationSpectrum(512, Tc)
    for k in range(x.shape[1]):
        s.push(x[:, k])
    np.testing.assert_array_equal(s.segment(), x[:, -512:])
    P = s.psd()
    w = s.window
    X = np.fft.rfft(x[:, -512:] * w, axis=1)
    nyq = np.abs(X[:, -1]) ** 2 / (512 * (w @ w) * s.delta_f)
    total = (2 * P[:, 1:].sum(axis=1) + P[:, 0] + nyq) * s.delta_f
    np.testing.assert_allclose(total, (x[:, -512:] ** 2 * w**2).sum(axis=1) / (w @ w), rtol=1e-12)


def test_still_window_reads_as_low_frequency():
    """The power floor: noise of RMS 0.01 m/s^2 centred at 250 Hz reads below 0.2 Hz with
    a_floor = 0.5 m/s^2 (weight a^2/(a^2 + a_floor^2) = 4e-4), while a 5 Hz motion of RMS
    3.5 m/s^2 keeps 98 % of its centroid; an empty window reads 0."""
    rng = np.random.default_rng(1)
    s = AccelerationSpectrum(1024, Tc, a_floor=0.5)
    assert np.all(s.centroids() == 0.0)
    _fill(s, 1100, lambda t: 0.01 * rng.normal(size=3))
    assert np.all(s.centroids() < 0.2)
    _fill(s, 1100, lambda t: [5.0 * np.sin(2 * np.pi * 5 * t)] * 3)
    np.testing.assert_allclose(s.centroids(), 5.0 * 12.5 / (12.5 + 0.25), rtol=0.01)


@pytest.mark.parametrize("n_push", [300, 511, 512, 513, 1000, 2047])
def test_sliding_dft_gives_the_fft_centroids(n_push):
    """update() (sliding DFT, Hann applied in the frequency domain, resynchronised by an FFT
    once per window) equals centroids() (a fresh FFT of the Hann-weighted segment) to 1e-9
    relative, just before, at and after a resynchronisation and in mid-window; with the
    power floor on (its mean square comes from Parseval on the same bins)."""
    rng = np.random.default_rng(2)
    s = AccelerationSpectrum(512, Tc, a_floor=0.3)
    for k in range(n_push):
        t = k * Tc
        s.push([np.sin(2 * np.pi * 20 * t), 0.5 * np.sin(2 * np.pi * 40 * t) + 0.1 * rng.normal(),
                np.sin(2 * np.pi * 80 * t + 1.0)])
    online = s.update().copy()
    assert np.all(online > 0)
    np.testing.assert_allclose(online, s.centroids(), rtol=1e-9)


# ------------------------------------------------------------------ tau_n (8.25-8.27)
def _step(gains, q, qd, qdd=None, force=(0.0, 0.0, 0.0)):
    im = InternalMotionControl(gains, Tc)
    pose = K.dk(q)
    J = K.jacobian_rows(pose)
    dyn = D.terms(q, qd, pose=pose)
    qdd = np.zeros(4) if qdd is None else np.asarray(qdd, dtype=float)
    Qn = im.step(list(q), list(qd), qdd, J, dyn, np.asarray(force, dtype=float)).copy()
    return Qn, im.signals(), dyn


@pytest.mark.parametrize("q", random_configurations(10, seed=5))
def test_tau_n_acts_in_the_null_space_only(q):
    """tau_n = H q_ddot_n with q_ddot_n in the null space of J (8.25-8.27): it accelerates P by
    J H^-1 tau_n = 0 and it is invisible to the end-effector force, J_H^+T tau_n = 0 (8.19,
    the dynamic consistency of App. A.5). Round-off: 1e-10 of |tau_n|."""
    rng = np.random.default_rng(int(1e3 * q[0]))
    qd, qdd = rng.normal(size=4) * 0.2, rng.normal(size=4)
    Qn, _, dyn = _step(InternalMotionSpec(G1=0.5), q, qd, qdd, force=rng.normal(size=3))
    assert np.abs(Qn).max() > 0
    assert np.abs(dyn.J @ np.linalg.solve(dyn.H, Qn)).max() < 1e-10 * np.abs(np.linalg.solve(dyn.H, Qn)).max()
    assert np.abs(R.J_H_pinv(dyn.J, dyn.H).T @ Qn).max() < 1e-10 * np.abs(Qn).max()


def test_tau_n_is_the_matrix_form_of_8_25_with_4_75():
    """The scalar form tau_n = H n (s_0 - D_n nu) against the matrix form written from the
    equations: q_ddot_0 of 4.75-4.77 with the full 4-component gradients by the centred
    difference 4.44 (ICT and holding torque) and q_ddot_012 = -k02 (k_molla (theta_m - theta_bar)
    + r_smorz theta_m_dot) e_4, projected by P = I - J^+ J (4.54); then q_ddot_n = P_H (P q_ddot_0
    + H^-1 K_n e_n), e_n = P_H (0 - q_dot), K_n = D_n H, tau_n = H q_ddot_n (8.25, 8.27).
    Agreement: the O(h^2) of the differences (h = 1e-4 rad), 1e-6 relative."""
    q = np.array([0.95, 1.0, 0.9, 1.1])
    qd = np.array([0.05, -0.02, 0.03, 0.1])
    F_m = np.array([1.0, -2.0, 3.0])
    g = InternalMotionSpec(G1=0.6, k01=15.0, k03=4.0, k_molla=10.0, r_smorz=2.0, alpha=0.7, qdd0_max=1e9)
    Qn, sig, dyn = _step(g, q, qd, force=F_m)
    J, H = dyn.J, dyn.H
    G3 = sig[2]
    assert G3 == pytest.approx(0.6 * G2_of(R.ict_floats(J.tolist()), g.w4_min, g.w4_max))
    h = 1e-4

    def grad(fn):
        out = np.empty(4)
        for k in range(4):
            e = np.zeros(4)
            e[k] = h
            out[k] = (fn(q + e) - fn(q - e)) / (2 * h)
        return out

    def w1(qs):
        rows = K.jacobian_rows(K.dk(qs))
        return R.rest_torque_norm(list(qs), rows, -F_m)

    q011 = -g.k01 * grad(w1)
    q012 = -g.k02 * (g.k_molla * (q[3] - g.theta_m_bar) + g.r_smorz * qd[3]) * np.eye(4)[3]
    q02 = g.k03 * grad(R.ict_at)
    qdd0 = g.k1 * G3 * (g.alpha * q011 + (1 - g.alpha) * q012) + g.k2 * (1 - G3) * q02
    P = R.null_projector(J, R.pinv(J))
    PH = R.null_projector(J, R.J_H_pinv(J, H))
    e_n = PH @ (-qd)
    qdd_n = PH @ (P @ qdd0 + np.linalg.solve(H, g.D_n * H @ e_n))
    np.testing.assert_allclose(Qn, H @ qdd_n, rtol=1e-6, atol=1e-9)


def test_the_acceleration_form_of_the_torque_gradient():
    """torque_gradient = 'acceleration' (eq. 4.64 as printed): n . q_ddot_011 = -k01 n . grad_qdd w1
    at the task part of q_ddot (J_H^+ J q_ddot, eq. 4.61), from the closed-form gradient."""
    q = np.array([0.95, 1.0, 0.9, 1.1])
    qd, qdd = np.array([0.05, -0.02, 0.03, 0.1]), np.array([0.3, -0.1, 0.2, 0.5])
    F_m = np.array([1.0, -2.0, 3.0])
    g = InternalMotionSpec(G1=1.0, w4_min=0.01, w4_max=0.02, alpha=1.0, k01=0.05,
                           torque_gradient="acceleration", qdd0_max=1e9)
    Qn, _, dyn = _step(g, q, qd, qdd, force=F_m)
    J, H = dyn.J, dyn.H
    Jh = R.J_H_pinv(J, H)
    grad = R.motor_torque_norm_gradient(dyn, Jh @ J @ qdd, -F_m)
    P = R.null_projector(J, R.pinv(J))
    PH = R.null_projector(J, Jh)
    qdd_n = PH @ (P @ (-g.k01 * grad) - g.D_n * PH @ qd)
    np.testing.assert_allclose(Qn, H @ qdd_n, rtol=1e-9, atol=1e-12)


def test_working_range_fades_outward_pushes_and_springs_back():
    """The self-motion stops at the ends of the working ranges: at theta_m = 25 deg the outward
    (downward) ICT push of the §4.8 pose is zero; beyond it a spring k_range (lo - theta_m)
    pushes back; half-way through the band the push is halved."""
    P = np.array([0.0, 0.0, 0.511])
    g = InternalMotionSpec(G1=0.0, qdd0_max=1e9, D_n=20.0)
    lo = g.theta_m_range[0]

    def s0(theta_m):
        return _step(g, K.ik(P, theta_m), np.zeros(4))[1][7]

    free = s0(lo + 3 * g.range_band)
    assert free < 0  # the ICT rises towards 25 deg
    assert s0(lo) == pytest.approx(0.0, abs=1e-12)
    below = lo - math.radians(0.2)
    assert s0(below) == pytest.approx(g.k_range * math.radians(0.2), rel=1e-9)
    half = s0(lo + 0.5 * g.range_band)
    q_half = K.ik(P, lo + 0.5 * g.range_band)
    n = R.null_vector(K.jacobian_rows(K.dk(q_half)))
    raw = g.k03 * R.self_motion_slopes(list(q_half), n, h=g.ict_h)[0] / sum(x * x for x in n)
    assert half == pytest.approx(0.5 * raw, rel=1e-9)
