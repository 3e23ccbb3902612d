"""haptic_sim.engine.sensors: resolver quantisation and the force sensor model."""

import numpy as np
import pytest
from scipy import signal

from haptic_sim.engine.sensors import RESOLVER_BITS, ForceSensor, Resolver

TC = 1e-3


def read_all(sensor, f):
    return np.array([sensor.read(fk).copy() for fk in f])


def test_resolver_resolution():
    # LSB = 2 pi / counts_per_rev, with counts_per_rev = 2^bits (default 16 bit).
    assert Resolver().lsb == 2 * np.pi / 2**RESOLVER_BITS == 2 * np.pi / 65536
    assert Resolver(bits=12).lsb == Resolver(counts_per_rev=4096).lsb
    with pytest.raises(ValueError):
        Resolver(counts_per_rev=4096, bits=12)


@pytest.mark.parametrize("counts", [2**16, 2**12, 1000])
def test_resolver_error_is_at_most_half_an_lsb(counts):
    # Rounding to the nearest count: |theta_q - theta| <= LSB/2 (plus the rounding of
    # theta/LSB itself, a few ulp of theta), and theta_q is a multiple of the LSB.
    n = 4
    res = Resolver(counts_per_rev=counts, n=n)
    theta = np.random.default_rng(7).uniform(-20.0, 20.0, (5000, n))
    q = read_all(res, theta)
    assert np.all(np.abs(q - theta) <= res.lsb / 2 + 8 * np.finfo(float).eps * np.abs(theta))
    np.testing.assert_allclose(q / res.lsb, np.rint(q / res.lsb), rtol=0, atol=1e-9)
    # The error of a fine uniform quantiser is uniform on [-LSB/2, LSB/2]: std LSB/sqrt(12).
    assert np.std(q - theta) == pytest.approx(res.lsb / np.sqrt(12), rel=0.03)


def test_resolver_is_exact_on_grid_points():
    res = Resolver(n=5)
    counts = np.array([0, 1, -1, 12345, -65536 * 3 + 7])
    theta = counts * res.lsb
    np.testing.assert_array_equal(res.read(theta), theta)


def test_force_sensor_ideal_by_default():
    # Defaults: no noise, no bias, no filter: f_meas = f_true.
    fs = ForceSensor(Tc=TC)
    f = np.random.default_rng(8).normal(size=(10, 3))
    np.testing.assert_array_equal(read_all(fs, f), f)


@pytest.mark.parametrize("method", ["tustin", "zoh"])
def test_force_sensor_filter_is_scipy_first_order(method):
    # LP 1/(1 + s/(2 pi f_bw)) discretised by cont2discrete, run by dlsim: same sequence.
    f_bw = 80.0
    fs = ForceSensor(bandwidth_hz=f_bw, Tc=TC, method=method)
    f = np.random.default_rng(9).normal(size=(300, 3))
    tau = 1 / (2 * np.pi * f_bw)
    sysd = signal.cont2discrete(signal.tf2ss([1.0], [tau, 1.0]), TC,
                                method={"tustin": "bilinear"}.get(method, method))
    expected = np.column_stack([signal.dlsim(sysd, f[:, a])[1][:, 0] for a in range(3)])
    np.testing.assert_allclose(read_all(fs, f), expected, rtol=0, atol=1e-12)


def test_force_sensor_dc_gain_is_one_plus_bias():
    # Unit DC gain of the low-pass, then the constant bias.
    bias = np.array([0.3, -0.1, 2.0])
    fs = ForceSensor(bias=bias, bandwidth_hz=50.0, Tc=TC)
    f = np.array([1.0, -20.0, 40.0])
    y = read_all(fs, np.tile(f, (300, 1)))  # 300 ms = 94 time constants of the 50 Hz pole
    np.testing.assert_allclose(y[-1], f + bias, rtol=1e-12)


def test_force_sensor_reset_at_steady_state():
    # reset(f0): the filter starts at the steady state of f0, so the first reading is f0 + bias.
    fs = ForceSensor(bias=0.5, bandwidth_hz=30.0, Tc=TC)
    f0 = np.array([5.0, -3.0, 10.0])
    fs.reset(f0)
    y = read_all(fs, np.tile(f0, (5, 1)))
    np.testing.assert_allclose(y, np.tile(f0 + 0.5, (5, 1)), rtol=1e-12)


def test_force_sensor_noise_statistics():
    # White Gaussian noise of std noise_std per axis: over N samples the sample std has
    # relative standard error 1/sqrt(2N) = 0.22 % and the mean has standard error std/sqrt(N);
    # the bounds below are about 5 standard errors.
    N = 100_000
    std = np.array([0.05, 0.2, 1.0])
    fs = ForceSensor(noise_std=std, seed=11, Tc=TC)
    y = read_all(fs, np.zeros((N, 3)))
    np.testing.assert_allclose(y.std(axis=0), std, rtol=5 / np.sqrt(2 * N))
    assert np.all(np.abs(y.mean(axis=0)) < 5 * std / np.sqrt(N))
    lag1 = np.mean(y[1:] * y[:-1], axis=0) / y.var(axis=0)  # white: no correlation
    assert np.all(np.abs(lag1) < 5 / np.sqrt(N))


def test_force_sensor_seed_determinism():
    # numpy.random.default_rng(seed): same seed -> same sequence; other seed -> another;
    # reset() restarts the sequence.
    f = np.ones((200, 3))
    kw = dict(noise_std=0.1, bias=0.2, bandwidth_hz=100.0)
    a = read_all(ForceSensor(seed=1, Tc=TC, **kw), f)
    b_sensor = ForceSensor(seed=1, Tc=TC, **kw)
    np.testing.assert_array_equal(read_all(b_sensor, f), a)
    b_sensor.reset()
    np.testing.assert_array_equal(read_all(b_sensor, f), a)
    assert not np.allclose(read_all(ForceSensor(seed=2, Tc=TC, **kw), f), a)
