"""An analytic plant: a device's equations of motion in minimal coordinates, integrated on
the loop's physics grid in place of MuJoCo (``device.backend: analytic``), behind the same
three functions of engine.plant.

The record (:class:`Analytic`) holds the state x = [q, q_dot] (n coordinates each), its
time, the integration (method and step) and the small buffers the loop reads and writes as
it does MuJoCo's: ``ctrl`` (the rotor torques the actuators write), ``actuator_force``
(ctrl clamped to the motors' ranges, as MuJoCo's ctrlrange), ``F_knob`` (the hand's force
on the knob), and ``qpos``, ``qvel`` laid out by the device (its JointSignals address them:
the loop's contact, motors, monitor and logged values read them unchanged). ``device`` is
the device's own record (its constants and scratch); its type picks the device's
equations, registered with :func:`register`:

- ``rhs(device, x, tau, F_knob, xdot) -> status``: x_dot = [q_dot, q_ddot] at x under the
  rotor torques tau and the knob force F_knob (0: ok; else the state left the model's
  domain, a singular configuration: the step makes the state NaN, the loop's divergence
  check stops the run);
- ``outputs(device, x, qpos, qvel)``: the loop-facing buffers from x (motor angles and
  speeds by the transmission, the knob's P and V by the direct kinematics).

One physics step of dt = n_int h: tau = clamp(ctrl) and F_knob held (ZOH, as MuJoCo holds
them over its step), n_int steps of h by the record's method (:data:`EULER`: semi-implicit
Euler, q_dot first then q; :data:`MIDPOINT`: explicit midpoint, RK2; :data:`RK4`: classic
Runge-Kutta), then ``outputs`` and time += dt. Each device's README gives the method and
step its convergence study chose.
"""
from __future__ import annotations

import math
from typing import Callable, NamedTuple

import numba
import numpy as np
from numba.extending import overload

from haptic_sim.engine.jit import njit, stack_empty
from haptic_sim.engine.plant import is_record, plant_gap, plant_step, plant_time

#: integration methods (:class:`Analytic` ``method``)
EULER, MIDPOINT, RK4 = 1, 2, 4
#: the largest state (2 n) and number of rotor torques an analytic plant takes (the step's stack scratch)
MAX_STATE = 16


class Analytic(NamedTuple):
    """An analytic plant's record (module docstring)."""

    x: np.ndarray  #: [q, q_dot] (2 n)
    time: np.ndarray  #: (1,) [s]
    h: float  #: the integration step [s]
    n_int: int  #: integration steps per physics step
    method: int  #: EULER, MIDPOINT or RK4
    ctrl: np.ndarray  #: the rotor torques the actuators hand the plant [N m]
    lo: np.ndarray  #: their lower clamp [N m]
    hi: np.ndarray  #: their upper clamp [N m]
    actuator_force: np.ndarray  #: ctrl clamped, what the step applied [N m]
    F_knob: np.ndarray  #: the hand's force on the knob [N]
    qpos: np.ndarray  #: the loop-facing positions (the device's layout)
    qvel: np.ndarray  #: the loop-facing velocities (the device's layout)
    device: tuple  #: the device's record (its constants and scratch)


#: the device records' classes -> (rhs, outputs) kernels (:func:`register`)
_EQUATIONS: dict[type, tuple[Callable, Callable]] = {}


def register(device_record: type, rhs: Callable, outputs: Callable) -> None:
    """The equations of the devices whose :class:`Analytic` ``device`` is a record of the
    NamedTuple class ``device_record`` (module docstring): compiled kernels."""
    _EQUATIONS[device_record] = (rhs, outputs)


def _equations(plant):
    """The registered (rhs, outputs) of an Analytic record's numba type, or None."""
    if not is_record(plant, Analytic):
        return None
    device = plant.types[Analytic._fields.index("device")]
    return _EQUATIONS.get(getattr(device, "instance_class", None))


@njit
def _nan_state(x):
    for i in range(x.size):
        x[i] = math.nan


@overload(plant_step)
def _plant_step(plant):
    eq = _equations(plant)
    if eq is None:
        return None
    rhs, outputs = eq

    def step(plant):
        p = plant
        n2, nu = p.x.size, p.ctrl.size
        n = n2 // 2
        h = p.h
        # the stages on the stack (engine.jit.stack_empty): the kernels' calls pass no heap array but the device's
        buf = stack_empty((6, MAX_STATE))
        x, k1, k2, k3, k4, xs = buf[0, :n2], buf[1, :n2], buf[2, :n2], buf[3, :n2], buf[4, :n2], buf[5, :n2]
        io = stack_empty((2, MAX_STATE))
        tau, F = io[0, :nu], io[1, :3]
        for i in range(n2):
            x[i] = p.x[i]
        for j in range(nu):
            tau[j] = min(max(p.ctrl[j], p.lo[j]), p.hi[j])
            p.actuator_force[j] = tau[j]
        for j in range(3):
            F[j] = p.F_knob[j]
        dev = plant.device
        for _ in range(p.n_int):
            if rhs(dev, x, tau, F, k1) != 0:
                _nan_state(x)
                break
            if p.method == EULER:  # q_dot first, then q with the new q_dot
                for i in range(n):
                    x[n + i] += h * k1[n + i]
                for i in range(n):
                    x[i] += h * x[n + i]
                continue
            if p.method == MIDPOINT:
                for i in range(n2):
                    xs[i] = x[i] + 0.5 * h * k1[i]
                if rhs(dev, xs, tau, F, k2) != 0:
                    _nan_state(x)
                    break
                for i in range(n2):
                    x[i] += h * k2[i]
                continue
            for i in range(n2):
                xs[i] = x[i] + 0.5 * h * k1[i]
            st = rhs(dev, xs, tau, F, k2)
            for i in range(n2):
                xs[i] = x[i] + 0.5 * h * k2[i]
            st |= rhs(dev, xs, tau, F, k3)
            for i in range(n2):
                xs[i] = x[i] + h * k3[i]
            st |= rhs(dev, xs, tau, F, k4)
            if st != 0:
                _nan_state(x)
                break
            for i in range(n2):
                x[i] += h / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])
        for i in range(n2):
            p.x[i] = x[i]
        outputs(dev, x, p.qpos, p.qvel)
        for _ in range(p.n_int):
            p.time[0] += h

    return step


@overload(plant_time)
def _plant_time(plant, struct):
    if _equations(plant) is None:
        return None
    return lambda plant, struct: plant.time[0]


@overload(plant_gap)
def _plant_gap(plant, struct):
    if _equations(plant) is None:
        return None

    def gap(plant, struct):
        x = plant.x
        for i in range(x.size):
            if not math.isfinite(x[i]):
                return math.nan
        return 0.0

    return gap


@njit
def _step(plant):
    plant_step(plant)


@njit
def _gap(plant):
    return plant_gap(plant, 0)


class AnalyticPlant:
    """The Python side of an analytic plant (the loop's plant object, as
    haptic_sim.mujoco_plant.MujocoPlant is MuJoCo's): its ``record`` (:class:`Analytic`) and
    buffers, one step (:meth:`step`, compiled), its time and gap, and the joint limits
    the loop's stability monitor checks (``limits``: qpos addresses, lower and upper bounds
    [rad or m], names), and ``memo``: the device record's ``memo`` field, if it has one, the
    array in which its kernels keep what they carry from one step to the next (part of the
    plant's state, as x: the bare steps restore it with x). A device builds it (its
    ``analytic`` module)."""

    pre_step = None  #: nothing runs between steps

    def __init__(self, device, x0, dt: float, n_int: int, method: int, ctrl_range, n_qpos: int, n_qvel: int,
                 limits: tuple | None = None):
        x0 = np.ascontiguousarray(x0, dtype=float)
        if x0.size > MAX_STATE or len(ctrl_range) > MAX_STATE:
            raise ValueError(f"an analytic plant takes at most {MAX_STATE} states and torques, not {x0.size} and "
                             f"{len(ctrl_range)}: raise engine.analytic_plant.MAX_STATE")
        lo, hi = (np.ascontiguousarray(np.asarray(ctrl_range, dtype=float)[:, i]) for i in (0, 1))
        self.record = Analytic(x0.copy(), np.zeros(1), float(dt) / n_int, int(n_int), int(method), np.zeros(lo.size),
                               lo, hi, np.zeros(lo.size), np.zeros(3), np.zeros(n_qpos), np.zeros(n_qvel),
                               device)
        r = self.record
        self.qpos, self.qvel, self.ctrl, self.actuator_force, self.F_knob = r.qpos, r.qvel, r.ctrl, r.actuator_force, \
            r.F_knob
        self.limits = limits
        self.memo = getattr(device, "memo", np.zeros(0))
        self.refresh()
        sig = (numba.typeof(self.record),)  # the Python-side kernels load (or compile) now, not inside a run
        self._step, self._gap = _step.compile(sig), _gap.compile(sig)

    def refresh(self) -> None:
        """qpos, qvel from the state (the device's outputs), as after a step."""
        _EQUATIONS[type(self.record.device)][1](self.record.device, self.record.x, self.qpos, self.qvel)

    @property
    def x(self) -> np.ndarray:
        """The state [q, q_dot] (the record's array)."""
        return self.record.x

    def knob_force(self, knob) -> np.ndarray:
        """The buffer the hand's force on the knob goes to (the loop's Contact.F_knob)."""
        return self.F_knob

    def step(self) -> None:
        """One physics step (compiled :func:`plant_step`)."""
        self._step(self.record)

    def time(self) -> float:
        return float(self.record.time[0])

    def gap(self) -> float:
        """0, or NaN where the state is not finite (no constraints to violate)."""
        return float(self._gap(self.record))

    def can_step_compiled(self) -> bool:
        """Always: nothing of the step needs Python."""
        return True

    def compiled_struct(self):
        """What the compiled samples read beyond the record: nothing (haptic_sim.compiled_loop)."""
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)


@njit
def _bare_steps(plant, x0, memo, memo0, n):
    for _ in range(n):
        for i in range(x0.size):
            plant.x[i] = x0[i]
        for i in range(memo0.size):
            memo[i] = memo0[i]
        plant_step(plant)


def bare_steps_s(plant: AnalyticPlant, n: int) -> float:
    """Wall time [s] of ``n`` physics steps of the plant alone (the bench's bare physics),
    each from its initial state (x and the device's memo of it) with zero torque and no
    hand (a free fall would leave the workspace: the steps' arithmetic is the same at every
    state); the state is restored after."""
    import time

    r = plant.record
    x0, t0_, ctrl0 = r.x.copy(), r.time.copy(), r.ctrl.copy()
    r.ctrl[:] = 0.0
    r.F_knob[:] = 0.0
    plant.refresh()  # the memo of x0
    memo0 = plant.memo.copy()
    _bare_steps(r, x0, plant.memo, memo0, 1)  # loads (or compiles) before the clock
    t0 = time.perf_counter()
    _bare_steps(r, x0, plant.memo, memo0, n)
    wall = time.perf_counter() - t0
    r.x[:], r.time[:], r.ctrl[:] = x0, t0_, ctrl0
    plant.refresh()
    return wall
