"""The co-simulation loop's compiled kernels (haptic_sim.cosim): what one physics step and
one controller sample do to the plant's numbers, each a compiled call on the loop's records
(haptic_sim.loop_state: the plant's buffers and the blocks' state); the interpreted loop calls
them one at a time (:func:`bind`), haptic_sim.compiled_loop many samples of them in one
call. The thesis' equations are named in each docstring.

A physics step is the plant's (engine.plant.plant_step on the loop's plant record: MuJoCo's
C mj_step, haptic_sim.mujoco_plant, or an analytic plant's, engine.analytic_plant), taken in
one of three ways, all on the same inputs kernel (:func:`_physics_inputs`: the hand's force,
the motor speeds, the actuators' step), so a trajectory is the same bit for bit whichever
takes it:

- :func:`physics_steps`, compiled, the plant's step called from compiled code: the
  interpreted loop's advance and the compiled samples both call it;
- :func:`_physics_inputs` then the plant object's ``step`` (CoSimulation.advance; MuJoCo:
  the bindings' ``mujoco.mj_step``): kept where Python must run between steps (a device's
  ``pre_step``) and past MuJoCo's arena guard (mujoco_plant.ARENA_COMPILED), where only the
  bindings turn a fatal MuJoCo error into ``mujoco.FatalError`` instead of ending the process;
- a step whose current loop saturates: :func:`_physics_inputs` returns False with its
  linear flow computed, and every path finishes that step with the one NumPy
  ``Actuators.saturated_step`` (mode switches and sub-steps of a rare case, kept out of the
  compiled kernels), then the plant's step.

tests/test_compiled_loop.py holds the compiled samples to the interpreted loop, and
tests/test_mujoco_c.py the bindings' path to the compiled one (with saturating steps too)
and the compiled C step to the bindings' step.
"""
from __future__ import annotations

import math
from typing import Callable, NamedTuple

import numpy as np

from haptic_sim import mujoco_plant  # noqa: F401 - MuJoCo's plant functions (engine.plant)
from haptic_sim.engine import actuators as act
from haptic_sim.engine.environments import environment_force
from haptic_sim.engine.jit import njit
from haptic_sim.engine.plant import plant_step
from haptic_sim.engine.stability import instability_check
from haptic_sim.loop_state import Loop, bound

#: MuJoCo's warning counters are compared every 10 samples (a warning is reported within
#: 10 ms of simulated time), and at once when MuJoCo has written a warning text
WARNING_CHECK_EVERY = 10


@njit
def _contact_force(k, contact, out):
    """out = F_hand[k] - K_T P - R_T V: the operator contact of eq. 8.6 (loop_state.Contact)
    with the hand's part F_hand = K_T x_ref + R_T v_ref evaluated on the physics grid
    (engine.hand.HandOnGrid's block, k the step's row in it), the knob's
    P, V = knob_s qpos[knob_q], knob_s qvel[knob_v] (devices.simulated.JointSignals)."""
    c = contact
    F_hand, qpos, qvel, knob_q, knob_v, knob_s = c.F_hand, c.qpos, c.qvel, c.knob_q, c.knob_v, c.knob_s
    for a in range(3):
        out[a] = F_hand[k, a] - c.K_T * (knob_s[a] * qpos[knob_q[a]]) - c.R_T * (knob_s[a] * qvel[knob_v[a]])


@njit
def _physics_inputs(k, contact, motors, drive):
    """What physics step k needs, in one compiled call: the hand's force on the knob F_knob
    (eq. 8.6, :func:`_contact_force`), the motor speeds omega = scale qvel[v_adr] and the
    actuators' step on the held references i_hold into ctrl (engine.actuators.drive on the
    records loop_state.Motors and Drive). Returns False where a current loop saturates
    within the step (the caller finishes it: Actuators.saturated_step)."""
    _contact_force(k, contact, contact.F_knob)
    m, qvel = motors, contact.qvel
    for j in range(m.omega.size):
        m.omega[j] = m.scale[j] * qvel[m.v_adr[j]]
    d = drive
    return act.drive(d.mode, d.lin, d.w, d.y, m.i_hold, m.omega, d.i_peak, d.gain, m.ctrl)


@njit
def sample_checks(k, t, contact, motors, truth, monitor):
    """The numbers of sample k that :meth:`CoSimulation.check` needs, in one compiled call: the
    contact force F_op of physics step k (eq. 8.6, :func:`_contact_force`), the true F_d of the
    environment's compiled law at the knob's true P, V (engine.environments.environment_force,
    stateful: once per sample), and the instability checks on them (engine.stability.instability_check on
    the monitor's record). Returns the check's code."""
    c, tr, mo = contact, truth, monitor
    _contact_force(k, c, c.F_op)
    for a in range(3):
        tr.P[a], tr.V[a] = c.knob_s[a] * c.qpos[c.knob_q[a]], c.knob_s[a] * c.qvel[c.knob_v[a]]
    environment_force(tr.par, tr.state, tr.P, tr.V, tr.F_d)
    return instability_check(t, motors.i_hold, mo.i_clamp, mo.sat_since, c.qpos, mo.j_adr, mo.j_lo, mo.j_hi,
                            c.F_op, mo.hist, mo.lim, mo.out)


#: the codes of :func:`plant_check`
NON_FINITE, VIOLATION, WARNING, WARNING_TEXT = 1, 2, 3, 4


@njit
def plant_check(k, n, time, gap, time_due, divergence, new_text, ok):
    """The plant's divergence at sample k of n (:meth:`CoSimulation.check`): (code, which),
    code 0 or the last failure found: NON_FINITE (a non-finite constraint gap, or MuJoCo's
    time behind time_due: it reset mjData), VIOLATION (gap > divergence.bound), WARNING
    (counter ``which`` of MuJoCo's warnings above its start: compared when something failed,
    every WARNING_CHECK_EVERY samples, at the last and when a new text arrived), WARNING_TEXT
    (new_text alone). ``ok``: the run had not failed before."""
    code, which = 0, -1
    if not math.isfinite(gap) or time < time_due:
        code = NON_FINITE
    elif gap > divergence.bound:
        code = VIOLATION
    if code != 0 or not ok or k % WARNING_CHECK_EVERY == 0 or k == n or new_text:
        number, number0 = divergence.number, divergence.number0
        for i in range(number.size):
            if number[i] > number0[i]:
                code, which = WARNING, i
                break
        if code == 0 and ok and new_text:
            code = WARNING_TEXT
    return code, which


@njit
def physics_steps(k, stop, first, plant, contact, motors, drive):
    """Physics steps k, k + 1, ... up to stop (excluded) in one compiled call: each one
    :func:`_physics_inputs`, then the plant's step (engine.plant.plant_step on its record:
    MuJoCo's C mj_step, haptic_sim.mujoco_c.step, or an analytic plant's); the contact's F_hand holds the hand's block
    from step ``first`` (engine.hand.HandOnGrid). Returns the step it stopped at: stop, or a
    step whose current loop saturates (its inputs computed, not stepped: the caller finishes it)."""
    while k < stop:
        if not _physics_inputs(k - first, contact, motors, drive):
            return k
        plant_step(plant)
        k += 1
    return k


@njit
def plant_values_into(out, i, contact, motors, drive, truth, force, values):
    """The block of :meth:`CoSimulation.plant_values` into out from index i, compiled: P,
    F_op, the force reading, the true F_d, the motors' torques, the held references, the
    currents and voltages (the actuators' state w), the motor speeds, the device's values."""
    c, m, w, F_d_true = contact, motors, drive.w, truth.F_d
    qpos, qvel, knob_q, knob_s, F_op = c.qpos, c.qvel, c.knob_q, c.knob_s, c.F_op
    for a in range(3):
        out[i + a], out[i + 3 + a], out[i + 6 + a], out[i + 9 + a] = (knob_s[a] * qpos[knob_q[a]], F_op[a], force[a],
                                                                      F_d_true[a])
    i += 12
    n = w.shape[0]
    motor_force, i_hold, motor_v, motor_s = m.torque, m.i_hold, m.v_adr, m.scale
    for j in range(n):
        out[i + j], out[i + n + j], out[i + 2 * n + j] = motor_force[j], i_hold[j], w[j, 0]
        out[i + 3 * n + j], out[i + 4 * n + j] = w[j, 1], motor_s[j] * qvel[motor_v[j]]
    i += 5 * n
    for j in range(values.size):
        out[i + j] = values[j]


@njit
def record_sample(n, t, gap, step_us, signals, log, contact, motors, drive, truth, force, values):
    """Log row n of one sample, compiled (:meth:`CoSimulation.record`), into the arrays of
    ``log`` (loop_state.LogTargets): time, the plant's block from column ``start``
    (:func:`plant_values_into`), the constraint gap, the controller's step time and signals
    (from column n_plant); the body poses into their rows n (RunLog's arrays)."""
    row, xpos_row, xquat_row, xpos, xquat = log.rows[n], log.body_xpos[n], log.body_xquat[n], log.xpos, log.xquat
    row[0], row[log.i_gap], row[log.i_us] = t, gap, step_us
    plant_values_into(row, log.start, contact, motors, drive, truth, force, values)
    for j in range(signals.size):
        row[log.n_plant + j] = signals[j]
    for b in range(xpos.shape[0]):
        for c in range(3):
            xpos_row[b, c] = xpos[b, c]
        for c in range(4):
            xquat_row[b, c] = xquat[b, c]



class Kernels(NamedTuple):
    """The kernels the interpreted loop calls per sample or step, as compiled entry points for
    one loop's records (:func:`bind`)."""

    physics_steps: Callable
    physics_inputs: Callable
    sample_checks: Callable
    plant_check: Callable
    record: Callable
    contact_force: Callable


def bind(loop: Loop) -> Kernels:
    """The kernels bound to the types of ``loop``'s records (loop_state.bound), loaded (or
    compiled, on a machine's first run) now, before a run's clock starts; their vector
    arguments are plain float64 vectors (loop_state.vector)."""
    c, mo, dr, tr, v = loop.contact, loop.motors, loop.drive, loop.truth, np.zeros(0)
    return Kernels(bound(physics_steps, 0, 0, 0, loop.plant, c, mo, dr), bound(_physics_inputs, 0, c, mo, dr),
                   bound(sample_checks, 0, 0.0, c, mo, tr, loop.monitor),
                   bound(plant_check, 0, 0, 0.0, 0.0, 0.0, loop.divergence, False, True),
                   bound(record_sample, 0, 0.0, 0.0, 0.0, v, loop.log, c, mo, dr, tr, v, v),
                   bound(_contact_force, 0, c, v))
