"""Sampled virtual wall on the 1-DOF rig: open-loop impedance display from the encoder.

At each sample k (period T = Tc), from the encoder angle theta_k on the motor shaft:

    x_k = r theta_k                                  (capstan, devices/one_dof/params.py)
    v_k = (x_k - x_{k-1}) / T                        (backward difference)
    F_k = a . F_d(x_k a, v_k a)                      (the environment along the slide axis a)
    i_ref = F_k r / K_t                              (F = K_t i / r), clamped to +-i_peak

held by the loop's ZOH. With the Wall environment this is the textbook sampled wall
F_k = -K x_k - B v_k of Colgate and Schenkel (1997) and Gil, Avello, Rubio and Flórez
(2004), whose stability boundary haptic_sim/batch/zwidth/theory.py computes. No force sensor
is read.
"""
from __future__ import annotations

import numpy as np

from haptic_sim import signals as S
from haptic_sim.devices.one_dof.params import DEFAULT, OneDofParams

from .base import Controller, Reading

class VirtualWall(Controller):
    signal_names = (*S.F_D.columns(), *S.P_EST.columns(), S.V_EST.column(), S.TAU_CMD.column(1))

    def __init__(self, environment, Kt: float, Tc: float, i_max: float | None = None,
                 params: OneDofParams = DEFAULT):
        self.env, self.Kt, self.Tc, self.i_max = environment, float(Kt), float(Tc), i_max
        self.r = params.capstan_radius_m
        self.axis = np.asarray(params.axis, float)
        self._x_prev = 0.0
        self._sig = np.zeros(len(self.signal_names))

    def reset(self, reading: Reading) -> None:
        self._x_prev = self.r * float(reading.theta_mot[0])  # at rest: v_0 = 0

    def step(self, reading: Reading) -> np.ndarray:
        x = self.r * float(reading.theta_mot[0])
        v = (x - self._x_prev) / self.Tc
        self._x_prev = x
        P, V = x * self.axis, v * self.axis
        F_d = self.env.desired_force(P, V)
        F = float(self.axis @ F_d)
        i = F * self.r / self.Kt
        if self.i_max is not None:
            i = min(max(i, -self.i_max), self.i_max)
        s = self._sig
        s[0:3], s[3:6], s[6], s[7] = F_d, P, v, i * self.Kt
        return np.array([i])  # a new array: the loop may hold it in its delay line

    def signals(self) -> np.ndarray:
        return self._sig
