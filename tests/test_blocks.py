"""haptic_sim.engine.lti: each discrete block against its continuous transfer function."""

import numpy as np
import pytest
from scipy import signal

from haptic_sim.engine.lti import DiscreteLTI

TC = 1e-3


def run(block, u):
    """Outputs for an input sequence u of shape (steps, n)."""
    return np.array([block.step(uk).copy() for uk in u])


def test_lowpass1_zoh_is_exact_for_a_step():
    # ZOH discretisation is exact for piecewise-constant input: y(kTc) = 1 - exp(-k Tc/tau).
    tau, n = 7e-3, 3
    lp = DiscreteLTI.lowpass1(tau, TC, n, "zoh")
    gains = np.array([1.0, -2.0, 0.0])
    y = run(lp, np.tile(gains, (50, 1)))
    k = np.arange(50)[:, None]
    np.testing.assert_allclose(y, (1.0 - np.exp(-k * TC / tau)) * gains, rtol=0, atol=1e-13)


def test_channels_are_independent():
    # Each channel runs the same SISO system on its own state (to rounding: BLAS may
    # order the sums differently for different channel counts).
    lp = DiscreteLTI.lowpass1(5e-3, TC, 2, "tustin")
    u = np.random.default_rng(1).normal(size=(100, 2))
    single = DiscreteLTI.lowpass1(5e-3, TC, 1, "tustin")
    np.testing.assert_allclose(run(lp, u)[:, 1], run(single, u[:, 1:])[:, 0], rtol=0, atol=1e-14)


def test_tustin_velocity_filter_is_eq_8_33():
    # eq. 8.30 F(s) = k1 k2/(s^2 + k1 s + k1 k2) by Tustin (8.32) gives eq. 8.33:
    # alpha y[k] + beta y[k-1] + gamma y[k-2] = k1 k2 Tc^2 (u[k] + 2 u[k-1] + u[k-2]).
    wn, r = 2 * np.pi * 60.0, 0.8  # eq. 8.31: wn = sqrt(k1 k2), r = 0.5 sqrt(k1/k2)
    k1, k2 = 2 * r * wn, wn / (2 * r)
    f = DiscreteLTI.from_tf([k1 * k2], [1.0, k1, k1 * k2], TC, 1, "tustin")
    u = np.random.default_rng(2).normal(size=400)
    y = run(f, u[:, None])[:, 0]
    alpha = 4 + 2 * TC * k1 + k1 * k2 * TC**2
    beta = 2 * k1 * k2 * TC**2 - 8
    gamma = 4 - 2 * k1 * TC + k1 * k2 * TC**2
    y833 = signal.lfilter(k1 * k2 * TC**2 * np.array([1.0, 2.0, 1.0]), [alpha, beta, gamma], u)
    np.testing.assert_allclose(y, y833, rtol=0, atol=1e-12 * np.abs(y833).max())


def test_pid_zoh_step_response_equals_continuous():
    # Kp + Ki/s + Kd s/(1+Tf s) (eq. 8.3 with proper derivative): continuous step response
    # y(t) = Kp + Ki t + Kd/Tf exp(-t/Tf); ZOH is exact at the samples for a step input.
    Kp, Ki, Kd, Tf = 3.0, 40.0, 0.05, 2e-3
    pid = DiscreteLTI.pid(Kp, Ki, Kd, Tf, TC, 1, "zoh")
    y = run(pid, np.ones((30, 1)))[:, 0]
    t = np.arange(30) * TC
    y_c = Kp + Ki * t + Kd / Tf * np.exp(-t / Tf)
    np.testing.assert_allclose(y, y_c, rtol=1e-12)


@pytest.mark.parametrize("gains", [(3.0, 40.0, 0.05, 2e-3), (3.0, 0.0, 0.0, 0.0),
                                   (0.0, 40.0, 0.0, 0.0)])
def test_pid_tustin_frequency_response_is_the_warped_continuous_one(gains):
    # Tustin (eq. 8.32) maps z = e^{jwTc} to s = j (2/Tc) tan(w Tc/2): H_d(e^{jwTc}) = H_c(j w').
    Kp, Ki, Kd, Tf = gains
    pid = DiscreteLTI.pid(*gains, TC, 1, "tustin")
    w = np.linspace(1.0, 0.95 * np.pi / TC, 200)
    _, H_d = signal.dfreqresp((pid.Ad, pid.Bd, pid.Cd, pid.Dd, TC), w * TC)
    s = 1j * 2 / TC * np.tan(w * TC / 2)
    H_c = Kp + Ki / s + Kd * s / (1 + Tf * s)
    np.testing.assert_allclose(H_d.ravel(), H_c, rtol=1e-9)


def test_pid_needs_tf_for_derivative():
    with pytest.raises(ValueError):
        DiscreteLTI.pid(1.0, 0.0, 0.1, 0.0, TC)


def test_unknown_method_is_rejected():
    with pytest.raises(ValueError):
        DiscreteLTI.lowpass1(1e-2, TC, 1, "euler")


@pytest.mark.parametrize("method", ["zoh", "tustin"])
def test_reset_at_steady_state(method):
    # x = (I - Ad)^-1 Bd u0 is a fixed point: the output is the DC gain times u0 at once.
    u0 = np.array([0.5, -3.0])
    f = DiscreteLTI.from_tf([2.0, 30.0], [1.0, 12.0, 100.0], TC, 2, method)  # DC gain 0.3
    f.reset(u0)
    y = run(f, np.tile(u0, (20, 1)))
    np.testing.assert_allclose(y, np.tile(0.3 * u0, (20, 1)), rtol=1e-12)


def test_reset_refuses_an_integrator():
    # A PI has a pole at z = 1: no steady state for a constant non-zero input.
    with pytest.raises(ValueError):
        DiscreteLTI.pid(1.0, 2.0, 0.0, 0.0, TC).reset(1.0)


def test_reset_zero_restarts_the_block():
    lp = DiscreteLTI.lowpass1(3e-3, TC, 2)
    u = np.random.default_rng(3).normal(size=(20, 2))
    first = run(lp, u)
    lp.reset()
    np.testing.assert_array_equal(run(lp, u), first)


def test_step_reuses_its_output_buffer():
    # Allocation-free contract: step returns the same preallocated array every call.
    lp = DiscreteLTI.pid(1.0, 2.0, 0.1, 1e-3, TC, 4)
    u = np.ones(4)
    assert lp.step(u) is lp.step(u)


def test_velocity_filter_is_eq_8_30_by_tustin():
    """s F(s) with F of eq. 8.30 by Tustin: F(z) of eq. 8.33 times 2/Tc (z - 1)/(z + 1), i.e.
    y_k = [2 k1 k2 Tc (u_k - u_{k-2}) - beta y_{k-1} - gamma y_{k-2}] / alpha; and a ramp of
    slope 0.3 reads 0.3 once the transient has died out (unit gain of s F at DC on a ramp)."""
    Tc, fn, r = 1e-3, 80.0, 0.7
    wn = 2 * np.pi * fn
    k1, k2 = 2 * r * wn, wn / (2 * r)
    alpha = 4 + 2 * Tc * k1 + k1 * k2 * Tc**2
    beta = 2 * k1 * k2 * Tc**2 - 8
    gamma = 4 - 2 * k1 * Tc + k1 * k2 * Tc**2
    blk = DiscreteLTI.velocity_filter(fn, Tc, r=r)
    rng = np.random.default_rng(1)
    u = rng.normal(size=200)
    y = np.array([blk.step(np.array([x]))[0] for x in u])
    ref = np.zeros(200)
    for k in range(200):
        up = lambda j: u[j] if j >= 0 else 0.0
        yp = lambda j: ref[j] if j >= 0 else 0.0
        ref[k] = (2 * k1 * k2 * Tc * (up(k) - up(k - 2)) - beta * yp(k - 1) - gamma * yp(k - 2)) / alpha
    np.testing.assert_allclose(y, ref, atol=1e-9)
    ramp = DiscreteLTI.velocity_filter(fn, Tc, r=r)
    v = [ramp.step(np.array([0.3 * k * Tc]))[0] for k in range(400)]
    assert v[-1] == pytest.approx(0.3, rel=1e-9)


# The NumPy designs of lti.py against scipy (the independent reference): the same formulas,
# so the same matrices to rounding.

@pytest.mark.parametrize("scale", [1e-6, 1e-2, 1.0, 10.0])
def test_expm_equals_scipy_linalg_expm(scale):
    from scipy.linalg import expm as scipy_expm

    from haptic_sim.engine.lti import expm

    A = np.random.default_rng(4).normal(size=(5, 6, 6)) * scale
    ref = scipy_expm(A)
    # Higham 2005: backward error ~ unit roundoff; the forward error grows with the
    # condition of the exponential, so entries are compared relative to the largest
    np.testing.assert_allclose(expm(A), ref, rtol=1e-11, atol=1e-13 * np.abs(ref).max())


def test_expm_of_a_stiff_stable_matrix_equals_scipy():
    # eigenvalues -1 .. -1e4 (a stiff R-L-amplifier loop over dt is of this kind): many squarings
    from scipy.linalg import expm as scipy_expm

    from haptic_sim.engine.lti import expm

    Q, _ = np.linalg.qr(np.random.default_rng(5).normal(size=(6, 6)))
    A = -Q @ np.diag(np.geomspace(1.0, 1e4, 6)) @ Q.T
    np.testing.assert_allclose(expm(A * 1e-3), scipy_expm(A * 1e-3), rtol=0, atol=1e-14)


def test_expm_of_a_rotation_generator_is_the_rotation():
    # exp([[0, w], [-w, 0]] t) = [[cos wt, sin wt], [-sin wt, cos wt]]
    from haptic_sim.engine.lti import expm

    w, t = 2 * np.pi * 50.0, 0.0123
    c, s = np.cos(w * t), np.sin(w * t)
    np.testing.assert_allclose(expm(np.array([[0.0, w], [-w, 0.0]]) * t), [[c, s], [-s, c]], atol=1e-14)


@pytest.mark.parametrize("num, den", [([1.0], [7e-3, 1.0]), ([2.0, 30.0], [1.0, 12.0, 100.0]),
                                      ([5.0, 0.0, 0.0], [1.0, 700.0, 2e5]), ([0.0, 3.0], [2.0, 4.0, 8.0]),
                                      ([4.0], [2.0])])
@pytest.mark.filterwarnings("ignore:Badly conditioned filter coefficients")  # scipy on the leading 0
def test_tf2ss_is_scipy_signal_tf2ss(num, den):
    from haptic_sim.engine.lti import tf2ss

    for mine, ref in zip(tf2ss(num, den), signal.tf2ss(num, den)):
        np.testing.assert_allclose(mine, ref, rtol=1e-15, atol=0)


@pytest.mark.parametrize("method, scipy_method", [("zoh", "zoh"), ("tustin", "bilinear")])
@pytest.mark.parametrize("num, den", [([1.0], [7e-3, 1.0]), ([2.0, 30.0], [1.0, 12.0, 100.0]),
                                      ([5.0, 0.0, 0.0], [1.0, 700.0, 2e5]), ([1.0, 2.0], [1.0, 0.0])])
def test_discretisation_is_scipy_signal_cont2discrete(method, scipy_method, num, den):
    blk = DiscreteLTI.from_tf(num, den, TC, 1, method)
    ref = signal.cont2discrete(signal.tf2ss(num, den), TC, method=scipy_method)[:4]
    for mine, r in zip((blk.Ad, blk.Bd, blk.Cd, blk.Dd), ref):
        np.testing.assert_allclose(mine, r, rtol=1e-12, atol=1e-15 * max(1.0, np.abs(r).max()))
