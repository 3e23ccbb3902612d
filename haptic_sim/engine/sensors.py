"""What the real device measures, sampled at the controller period Tc (thesis §2.2, §8.1.8).

- :class:`Resolver`: motor-shaft angles quantised by the resolver-to-digital converter.
- :class:`ForceSensor`: the strain-gauge force sensor in the end-effector (Fig. 2.12):
  first-order low-pass, constant bias and Gaussian white noise.

``read`` returns an array owned by the sensor and overwritten by the next ``read``.
"""

import numpy as np

from haptic_sim.engine.jit import njit
from haptic_sim.engine.lti import DiscreteLTI, advance

RESOLVER_BITS = 16
"""Default resolution: 2^16 counts/rev (LSB = 96 µrad = 0.33 arcmin).  16 bit is the finest
mode of common resolver-to-digital converters (e.g. AD2S1210), whose tracking rate in that
mode (125 rev/s = 7500 rpm) still covers the 6230 rpm of the 1214 motors (Fig. 2.10).  The
thesis neglects quantisation (§8.1.8); this makes it a parameter."""


@njit
def quantise(x, index, scale, lsb, out):
    """out = lsb round(scale x[index] / lsb) (round half to even, as numpy.rint), compiled."""
    for i in range(out.size):
        out[i] = np.rint(scale[i] * x[index[i]] / lsb) * lsb
    return out


class Resolver:
    """Quantises n shaft angles to counts_per_rev steps (give either counts_per_rev or bits).

    read(theta) = LSB * round(theta / LSB), LSB = 2 pi / counts_per_rev, so the error is at
    most LSB/2.  Angles are not wrapped: the converter's turn counter is assumed to track
    multiple turns, as the controller needs a continuous angle."""

    def __init__(self, counts_per_rev=None, bits=None, n=1):
        if counts_per_rev is not None and bits is not None:
            raise ValueError("give counts_per_rev or bits, not both")
        if counts_per_rev is None:
            counts_per_rev = 2 ** (RESOLVER_BITS if bits is None else int(bits))
        self.counts_per_rev = int(counts_per_rev)
        self.lsb = 2.0 * np.pi / self.counts_per_rev
        self.n = int(n)
        self._out = np.zeros(self.n)
        self._all, self._ones = np.arange(self.n), np.ones(self.n)

    def read(self, theta):
        """Quantised angles [rad], shape (n,)."""
        return quantise(np.asarray(theta, dtype=float), self._all, self._ones, self.lsb, self._out)

    def read_joints(self, x, index, scale):
        """Quantised angles theta = scale x[index] [rad], shape (n,): the motor shafts as
        scaled joint coordinates of the plant (haptic_sim.devices.simulated.JointSignals:
        x its qpos, its qpos_adr, its scale), read without a copy."""
        return quantise(x, index, scale, self.lsb, self._out)


@njit
def sense(f_true, filtered, M, z, w, bias, out):
    """out = LP(f_true) + bias (LP: the filter's :func:`engine.lti.advance` on M, z, w where
    ``filtered``, else none), compiled: the noise-free part of :meth:`ForceSensor.read`."""
    if filtered:
        advance(M, z, w, f_true)
        f = w[z.shape[0] - 1]
    else:
        f = f_true
    for a in range(out.size):
        out[a] = f[a] + bias[a]
    return out


class ForceSensor:
    """f_meas = LP(f_true) + bias + noise, per axis, sampled at Tc.

    LP is 1/(1 + s/(2 pi bandwidth_hz)), discretised with :meth:`DiscreteLTI.lowpass1`;
    bandwidth_hz None means no filtering.  The default method "tustin" (trapezoidal rule,
    eq. 8.32) suits a continuously varying force and uses the current sample; "zoh"
    assumes the force held between samples, so its output lags by one sample.  The noise is white,
    Gaussian, of standard deviation noise_std [N] (scalar or per axis), drawn from
    numpy.random.default_rng(seed), so a seed gives a reproducible sequence; it is added
    after the filter (electronics and A/D noise).  bias [N] is constant (scalar or per axis).

    The defaults (no noise, no bias, no filter) are the ideal sensor the thesis simulates;
    set measured or assumed values in the scenario.
    """

    def __init__(self, n_axes=3, noise_std=0.0, bias=0.0, bandwidth_hz=None, *, Tc,
                 seed=0, method="tustin"):
        self.n_axes = int(n_axes)
        self.noise_std = np.broadcast_to(np.asarray(noise_std, float), (self.n_axes,)).copy()
        self.bias = np.broadcast_to(np.asarray(bias, float), (self.n_axes,)).copy()
        self.bandwidth_hz, self.Tc, self.seed = bandwidth_hz, float(Tc), seed
        self.filter = None
        if bandwidth_hz is not None:
            tau = 1.0 / (2.0 * np.pi * bandwidth_hz)
            self.filter = DiscreteLTI.lowpass1(tau, Tc, self.n_axes, method)
        self._noise = np.zeros(self.n_axes)
        self._out = np.zeros(self.n_axes)
        self._noisy = bool(np.any(self.noise_std != 0.0))
        M, z, w = self.filter.arrays if self.filter is not None else (np.zeros((1, 1)),) * 3
        self._kernel = (self.filter is not None, M, z, w, self.bias, self._out)
        self.reset()

    def reset(self, f0=None):
        """Restart the noise sequence from the seed and the filter at rest, or at the
        steady state of a constant true force f0 [N] (scalar or (n_axes,))."""
        self._rng = np.random.default_rng(self.seed)
        if self.filter is not None:
            self.filter.reset(f0)

    def kernel(self) -> tuple:
        """(filtered, M, z, w, bias, out): the arguments of :func:`sense` after f_true (for a
        compiled caller, which reads a noise-free sensor: ``noisy`` False)."""
        return self._kernel

    @property
    def noisy(self) -> bool:
        """Whether the sensor draws noise (from NumPy's generator, interpreted)."""
        return self._noisy

    def read(self, f_true):
        """Measured force [N], shape (n_axes,), for the true force f_true at this sample."""
        if type(f_true) is not np.ndarray or f_true.shape != self._out.shape or f_true.dtype != np.float64:
            f_true = np.broadcast_to(np.asarray(f_true, dtype=float), self._out.shape).copy()
        sense(f_true, *self.kernel())
        if self._noisy:  # an ideal sensor draws nothing (the same numbers either way)
            self._rng.standard_normal(out=self._noise)
            np.multiply(self._noise, self.noise_std, out=self._noise)
            np.add(self._out, self._noise, out=self._out)
        return self._out
