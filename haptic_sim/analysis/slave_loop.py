"""The S.L.O.T.H.'s Cartesian impedance controller (controllers/cartesian_impedance.py on
controllers/slave_base.py) linearised at the operating point: its discrete sample as an LTI
block from the encoder angles to the current references, for the closed loop of
:mod:`.impedance_prediction`.

The controller is interpreted Python. Its state is that of the discrete LTI blocks it owns
(:func:`blocks`): for the slave controllers the velocity filter s F(s) of eq. 8.30,
discretised by Tustin (eq. 8.32-8.33), on each of the 3 carriage positions, 2 states per
carriage: 6 states. Everything else of the sample is recomputed from the reading at every
sample: q from theta (the screw), the dynamics terms M, h, G, J, J' q' at (q, q') (K.3-K.5,
D.2-D.4), the held reference P_d, P'_d, P''_d (a parameter of the point) and the
environment's law at the estimated (P, P'). One sample is the map

    (x_v, theta_mot) -> (x_v+, i_ref),   i_ref = clamp(F / (2 pi / p) / K_t),

differentiated by central differences (:func:`.controller_words.central_differences`: a
column's step shrinks until the differences at h and h/2 agree) about a copy of the state at
the point, written into the controller's blocks for each evaluation and restored after it.
The safeguards are those of the haptic interface's sample (:mod:`.controller_words`):

- the current clamp is switched off while differentiating (its derivative inside is the
  identity) and a point at or within CORNER_MARGIN of it is refused (:func:`check_clamp`);
- a column whose differences never agree (a corner of the law: an obstacle's or a wall's
  edge) is refused;
- the sample must be a function of (x_v, theta_mot) alone: evaluated twice from the same
  state it must give the same words, else the controller holds a state the blocks do not
  carry, and the linearisation is refused.

The resolver quantisation is left out, as for the haptic interface.
"""
from __future__ import annotations

from contextlib import contextmanager

import control
import numpy as np

from haptic_sim import signals as S
from haptic_sim.config.scenario import ScenarioError
from haptic_sim.controllers.base import Reading
from haptic_sim.engine.lti import DiscreteLTI

from .controller_words import CORNER_MARGIN, central_differences

#: the clamp's field, for the refusal
CLAMP_FIELD = "actuators.yaskawa_sgm7j_04a.i_peak"


def blocks(ctrl) -> list[tuple[str, DiscreteLTI]]:
    """The controller's discrete LTI blocks (its public attributes that are one), by name."""
    return [(name, b) for name, b in vars(ctrl).items() if not name.startswith("_") and isinstance(b, DiscreteLTI)]


def state_names(ctrl) -> list[str]:
    """``block[state, channel]`` per state, in the order of the state vector."""
    return [f"{name}[{i},{j}]" for name, b in blocks(ctrl) for i in range(b.n_states) for j in range(b.n)]


class Sampler:
    """The controller's sample at the operating point as a function of (x, theta_mot) ->
    (x+, i_ref), on the run's controller with its state restored after every evaluation."""

    def __init__(self, op):
        self.ctrl, self.t = op.controller, op.t
        self.blocks = [b for _, b in blocks(self.ctrl)]
        self.x0 = np.concatenate([b.arrays[1][:b.n_states].ravel() for b in self.blocks])
        self.theta0 = np.asarray(op.data.qpos[op.plant.motor_joints.qpos_adr] * op.plant.motor_joints.scale, float)
        self.n_mot = self.theta0.size

    def _write(self, x) -> None:
        k = 0
        for b in self.blocks:
            z = b.arrays[1]
            size = b.n_states * b.n
            z[:b.n_states] = x[k:k + size].reshape(b.n_states, b.n)
            k += size

    @contextmanager
    def unclamped(self):
        """The current clamp switched off (the sample's derivative inside it)."""
        i_max = self.ctrl.i_max
        self.ctrl.i_max = np.inf
        try:
            yield
        finally:
            self.ctrl.i_max = i_max

    def __call__(self, x, theta) -> np.ndarray:
        saved = [(b.arrays[1].copy(), b.arrays[2].copy()) for b in self.blocks]
        try:
            self._write(x)
            i_ref = np.array(self.ctrl.step(Reading(self.t, np.asarray(theta, float), np.full(3, np.nan))))
            x1 = np.concatenate([b.arrays[1][:b.n_states].ravel() for b in self.blocks])
        finally:
            for b, (z, w) in zip(self.blocks, saved):
                b.arrays[1][...], b.arrays[2][...] = z, w
        return np.concatenate([x1, i_ref])


def check_clamp(sample: Sampler) -> None:
    """Refuse a point where a current reference is at or within CORNER_MARGIN of its clamp."""
    with sample.unclamped():
        i = sample(sample.x0, sample.theta0)[-sample.n_mot:]
    i_max = sample.ctrl.i_max
    for k, v in enumerate(i):
        if abs(v) >= i_max * (1.0 - CORNER_MARGIN):
            raise ScenarioError(f"--at: a current reference is at its clamp at the operating point (motor {k + 1}, "
                                f"{CLAMP_FIELD}); the loop is not linear there (give a time when the currents "
                                "are inside their limits)")


def controller_ss(op) -> control.StateSpace:
    """The controller's sample linearised at the operating point (module docstring): a
    discrete state space over Tc, inputs theta_mot_<k>_rad, outputs i_ref_<k>_A, its states
    the blocks' (:func:`state_names`)."""
    sample = Sampler(op)
    check_clamp(sample)
    nx, n = sample.x0.size, sample.n_mot
    with sample.unclamped():
        def f(v):
            return sample(v[:nx], v[nx:])

        v0 = np.concatenate([sample.x0, sample.theta0])
        if not np.array_equal(f(v0), f(v0)):
            raise ScenarioError("controller: its sample depends on a state its discrete LTI blocks do not carry; "
                                "it is not linearised here")
        J, rough = central_differences(f, v0)
    if rough:
        j = rough[0]
        what = state_names(sample.ctrl)[j] if j < nx else f"theta_mot_{j - nx + 1}"
        raise ScenarioError(f"--at: the controller's sample is not differentiable in {what} at the operating "
                            "point (its central differences do not converge; give --at another time)")
    M = J.toarray()
    return control.ss(M[:nx, :nx], M[:nx, nx:], M[nx:, :nx], M[nx:, nx:], op.Tc,
                      inputs=[S.THETA_MOT.column(k + 1) for k in range(n)],
                      outputs=[S.I_REF.column(k + 1) for k in range(n)],
                      states=state_names(sample.ctrl))
