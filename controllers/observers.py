"""Torque disturbance observer (thesis §8.1.4, Fig. 8.11-8.13).

The disturbance (mostly friction) is estimated from the balance between the torque the
inverse dynamics needs to produce the measured motion, tau_d, and the torque actually
commanded over the last sample, tau_m: with the plant M qdd = tau_m + d, tau_d - tau_m = d.
Filtered by Q(s) = 1/(1 + T_f s) (T_f = 1 ms in the thesis), discretised for the
controller rate, its negative is the compensation tau_oss, so that, with a good nominal
model, d_hat = -Q d (eq. 8.5) and the output sees P (1 - Q) d instead of P d.
"""
from __future__ import annotations

import numpy as np

from haptic_sim.engine.jit import njit
from haptic_sim.engine.lti import DiscreteLTI, advance


@njit
def observe(M, z, w, tau_d, tau_m_prev, out):
    """tau_oss = -Q(z) (tau_d - tau_m) (eq. 8.4-8.5) into out, Q the block (M, z, w) of
    DiscreteLTI; tau_m_prev is the torque held over the sample that produced the measured
    motion."""
    for j in range(out.shape[0]):
        out[j] = tau_d[j] - tau_m_prev[j]
    advance(M, z, w, out)
    ns = M.shape[0] - 1
    for j in range(out.shape[0]):
        out[j] = -w[ns, j]


class TorqueDisturbanceObserver:
    """Q(s) = 1/(1 + T_f s) discretised at Tc for n channels; ``step`` is :func:`observe` on
    its own arrays (the impedance controller calls it on its state record's, see ``Q.bind``)."""

    def __init__(self, T_f: float, Tc: float, n: int = 4, method: str = "zoh"):
        self.Q = DiscreteLTI.lowpass1(T_f, Tc, n, method)
        self._out = np.zeros(n)

    def reset(self) -> None:
        self.Q.reset()
        self._out[:] = 0.0

    def step(self, tau_d: np.ndarray, tau_m_prev: np.ndarray) -> np.ndarray:
        """tau_oss (eq. 8.4-8.5), an array owned by the observer."""
        observe(*self.Q.arrays, np.asarray(tau_d, dtype=float), np.asarray(tau_m_prev, dtype=float), self._out)
        return self._out
