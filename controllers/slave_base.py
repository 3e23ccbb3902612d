"""What the S.L.O.T.H. controllers share (controllers/computed_torque.py, pd_gravity.py,
cartesian_impedance.py): sensing, the reference, the dynamics terms and the output.

Per sample, from the encoder angles theta_i only (the controller never reads the plant):

    q = q_home + theta / (2 pi / p)                  (the screw, devices/sloth/params.py)
    q' = s F(s) q                                    (eq. 8.30 filter, Tustin, eq. 8.33)
    P, P', J, J' q', M, h, G at (q, q')              (devices/sloth/kinematics.py, dynamics.py)
    P_d, P'_d, P''_d                                 (the reference: the scenario's trajectory,
                                                      or set_reference() at run time)
    q_d = IK(P_d), q'_d = J^-1 P'_d, q''_d = J^-1 (P''_d - J'(q_d, q'_d) q'_d)   (K.2, K.4, K.5)
    F = law(...)                                     (the subclass: carriage forces, N)
    i_ref = F / (2 pi / p) / K_t, clamped to +-i_peak

held by the loop's ZOH. The reference starts at the platform's estimated start pose P0:
the scenario's trajectory is built from P0 (its start_offset and approach move it).
"""
from __future__ import annotations

import numpy as np

from haptic_sim import signals as S
from haptic_sim.devices.sloth import kinematics as K
from haptic_sim.devices.sloth.dynamics import Terms
from haptic_sim.devices.sloth.params import DEFAULT, SlothParams
from haptic_sim.engine.lti import DiscreteLTI

from .base import Controller, Reading

#: samples of the scenario's reference evaluated per vectorised call
REFERENCE_BLOCK = 500


class SlaveController(Controller):
    """Base of the joint-space and Cartesian controllers of the S.L.O.T.H.; subclasses
    define :meth:`law` (carriage forces F [N] from self.t, self.q, self.qd and the
    reference) and may add signals."""

    extra_signals: tuple[str, ...] = ()

    def __init__(self, reference, Tc: float, velocity_filter_hz: float = 200.0, environment=None,
                 params: SlothParams = DEFAULT):
        self.reference_spec, self.Tc, self.env, self.p = reference, float(Tc), environment, params
        self.Kt, self.i_max = params.motor.Kt, params.motor.i_peak
        self.ratio, self.q_home = params.screw_ratio, K.home_q(params)
        self.deriv = DiscreteLTI.velocity_filter(velocity_filter_hz, Tc, n=3, method="tustin")
        self.t = Terms(params)  # at the measured state
        self.t_ref = Terms(params)  # at the reference
        self.trajectory = None
        self._block, self._block_t0 = None, 0.0
        self._Ru = K.Ru(params)
        self._override = None
        self.q, self.qd = np.zeros(3), np.zeros(3)
        self.P_d, self.V_d, self.A_d = np.zeros(3), np.zeros(3), np.zeros(3)
        self.q_d, self.qd_d, self.qdd_d = np.zeros(3), np.zeros(3), np.zeros(3)
        self.signal_names = (*S.P_REF.columns(), *S.P_EST.columns(), *S.Q_REF.columns(), *S.TAU_CMD.columns(3),
                             *self.extra_signals)
        self._sig = np.zeros(len(self.signal_names))

    # ---- reference ------------------------------------------------------------------
    def set_reference(self, P, V=None, A=None) -> None:
        """Track P [m] (velocity V, acceleration A; default 0) from the next step on,
        instead of the scenario's trajectory (a master's command in teleoperation);
        ``clear_reference()`` returns to the trajectory."""
        z = np.zeros(3)
        self._override = (np.asarray(P, float), z if V is None else np.asarray(V, float),
                          z if A is None else np.asarray(A, float))

    def clear_reference(self) -> None:
        self._override = None

    def _reference(self, t: float) -> None:
        if self._override is not None:
            self.P_d[:], self.V_d[:], self.A_d[:] = self._override
        else:
            j = round((t - self._block_t0) / self.Tc) if self._block is not None else -1
            if not 0 <= j < REFERENCE_BLOCK:  # evaluate the next block of samples at once (vectorised)
                self._block_t0, j = t, 0
                times = t + self.Tc * np.arange(REFERENCE_BLOCK)
                tr = self.trajectory
                self._block = (tr.position(times), tr.velocity(times), tr.acceleration(times))
            X, V, A = self._block
            self.P_d[:], self.V_d[:], self.A_d[:] = X[j], V[j], A[j]
        if not K.ik_kernel(self.P_d, self._Ru, self.p.L, self.q_d):
            raise K.KinematicsError(f"reference P_d = {self.P_d.tolist()} is out of reach")
        # q'_d = J^-1 P'_d with J^-1 = D_z^-1 D (K.4), then q''_d from (K.5)
        tr_ = self.t_ref.update(self.q_d, np.zeros(3))
        np.divide(tr_.D @ self.V_d, tr_.D[:, 2], out=self.qd_d)
        tr_ = self.t_ref.update(self.q_d, self.qd_d)
        np.divide(tr_.D @ (self.A_d - tr_.Jdot_qd), tr_.D[:, 2], out=self.qdd_d)

    # ---- loop contract ----------------------------------------------------------------
    def _sense(self, reading: Reading) -> None:
        self.q[:] = self.q_home + reading.theta_mot / self.ratio
        self.qd[:] = self.deriv.step(self.q)
        self.t.update(self.q, self.qd)

    def reset(self, reading: Reading) -> None:
        q0 = self.q_home + reading.theta_mot / self.ratio
        self.deriv.reset(q0)  # at rest: q' = 0 and the filter's state at q0
        self.trajectory = self.reference_spec.build(K.dk(q0, self.p)) if self.reference_spec is not None else None
        self._block = None
        if self.trajectory is None and self._override is None:
            self.set_reference(K.dk(q0, self.p))

    def step(self, reading: Reading) -> np.ndarray:
        self._sense(reading)
        self._reference(reading.t)
        F = self.law()
        tau = F / self.ratio
        i = np.clip(tau / self.Kt, -self.i_max, self.i_max)
        s = self._sig
        s[0:3], s[3:6], s[6:9], s[9:12] = self.P_d, self.t.P, self.q_d, tau
        return i  # a new array: the loop may hold it in its delay line

    def law(self) -> np.ndarray:
        raise NotImplementedError

    def signals(self) -> np.ndarray:
        return self._sig
