"""The co-simulation loop's compiled kernels (haptic_sim.cosim): what one physics step and
one controller sample do to the plant's numbers, each a compiled call on MuJoCo's buffers
(the interpreted loop calls them one at a time, haptic_sim.compiled_loop many samples of
them in one call). The thesis' equations are named in each docstring.
"""
from __future__ import annotations

import math

from haptic_sim import mujoco_c
from haptic_sim.controllers.impedance import environment_force
from haptic_sim.engine import actuators as act
from haptic_sim.engine.jit import njit
from haptic_sim.engine.stability import _check as _stability_check

#: MuJoCo's warning counters are compared every 10 samples (a warning is reported within
#: 10 ms of simulated time), and at once when MuJoCo has written a warning text
WARNING_CHECK_EVERY = 10


@njit
def _contact_force(k, F_hand, K_T, R_T, qpos, qvel, knob_q, knob_v, knob_s, out):
    """out = F_hand[k] - K_T P - R_T V: the operator contact of eq. 8.6 with the hand's part
    F_hand = K_T x_ref + R_T v_ref evaluated on the physics grid (engine.hand.HandOnGrid's
    block, k the step's row in it), the knob's
    P, V = knob_s qpos[knob_q], knob_s qvel[knob_v] (devices.simulated.JointSignals)."""
    for a in range(3):
        out[a] = F_hand[k, a] - K_T * (knob_s[a] * qpos[knob_q[a]]) - R_T * (knob_s[a] * qvel[knob_v[a]])


@njit
def _physics_inputs(k, F_hand, K_T, R_T, qpos, qvel, knob_q, knob_v, knob_s, F_knob, motor_v, motor_s, omega,
                    i_hold, mode, lin, w, y, i_peak, gain, ctrl):
    """What physics step k needs, in one compiled call: the hand's force on the knob F_knob
    (eq. 8.6, :func:`_contact_force`), the motor speeds omega = motor_s qvel[motor_v] and
    the actuators' step on the held references i_hold into ctrl (engine.actuators.drive,
    its arguments from Actuators.kernel). Returns False where a current loop saturates
    within the step (the caller finishes it: Actuators.saturated_step)."""
    _contact_force(k, F_hand, K_T, R_T, qpos, qvel, knob_q, knob_v, knob_s, F_knob)
    for j in range(omega.size):
        omega[j] = motor_s[j] * qvel[motor_v[j]]
    return act.drive(mode, lin, w, y, i_hold, omega, i_peak, gain, ctrl)


@njit
def _sample_checks(k, t, F_hand, K_T, R_T, qpos, qvel, knob_q, knob_v, knob_s, F_op, env_par, env_state, P, V,
                   F_d_true, i_hold, i_clamp, sat_since, j_adr, j_lo, j_hi, hist, lim, out):
    """The numbers of sample k that :meth:`CoSimulation.check` needs, in one compiled call: the
    contact force F_op of physics step k (eq. 8.6, :func:`_contact_force`), the true F_d of the
    environment's compiled law at the knob's true P, V (environment_force, stateful: once per
    sample), and the instability checks on them (engine.stability._check, the monitor's
    arguments from StabilityMonitor.kernel). Returns the check's code."""
    _contact_force(k, F_hand, K_T, R_T, qpos, qvel, knob_q, knob_v, knob_s, F_op)
    for a in range(3):
        P[a], V[a] = knob_s[a] * qpos[knob_q[a]], knob_s[a] * qvel[knob_v[a]]
    environment_force(env_par, env_state, P, V, F_d_true)
    return _stability_check(t, i_hold, i_clamp, sat_since, qpos, j_adr, j_lo, j_hi, F_op, hist, lim, out)


#: the codes of :func:`_plant_check`
NON_FINITE, VIOLATION, WARNING, WARNING_TEXT = 1, 2, 3, 4


@njit
def _plant_check(k, n, time, gap, time_due, bound, number, number0, new_text, ok):
    """The plant's divergence at sample k of n (:meth:`CoSimulation.check`): (code, which),
    code 0 or the last failure found: NON_FINITE (a non-finite constraint gap, or MuJoCo's
    time behind time_due: it reset mjData), VIOLATION (gap > bound), WARNING (counter
    ``which`` of MuJoCo's warnings above number0: compared when something failed, every
    WARNING_CHECK_EVERY samples, at the last and when a new text arrived), WARNING_TEXT
    (new_text alone). ``ok``: the run had not failed before."""
    code, which = 0, -1
    if not math.isfinite(gap) or time < time_due:
        code = NON_FINITE
    elif gap > bound:
        code = VIOLATION
    if code != 0 or not ok or k % WARNING_CHECK_EVERY == 0 or k == n or new_text:
        for i in range(number.size):
            if number[i] > number0[i]:
                code, which = WARNING, i
                break
        if code == 0 and ok and new_text:
            code = WARNING_TEXT
    return code, which


@njit
def _physics_steps(k, stop, first, mj_step, m, d, F_hand, K_T, R_T, qpos, qvel, knob_q, knob_v, knob_s, F_knob, motor_v,
                   motor_s, omega, i_hold, mode, lin, w, y, i_peak, gain, ctrl):
    """Physics steps k, k + 1, ... up to stop (excluded) in one compiled call: each one
    :func:`_physics_inputs`, then MuJoCo's C mj_step (haptic_sim.mujoco_c.step, on the
    addresses mj_step, m, d); F_hand holds the hand's block from step ``first``
    (engine.hand.HandOnGrid). Returns the step it stopped at: stop, or a step whose current
    loop saturates (its inputs computed, not stepped: the caller finishes it)."""
    while k < stop:
        if not _physics_inputs(k - first, F_hand, K_T, R_T, qpos, qvel, knob_q, knob_v, knob_s, F_knob, motor_v,
                               motor_s, omega, i_hold, mode, lin, w, y, i_peak, gain, ctrl):
            return k
        mujoco_c.step(mj_step, m, d)
        k += 1
    return k


@njit
def _plant_values(out, i, qpos, qvel, knob_q, knob_s, F_op, force, F_d_true, motor_force, i_hold, w, motor_v,
                  motor_s, values):
    """The block of :meth:`CoSimulation.plant_values` into out from index i, compiled: P,
    F_op, the force reading, the true F_d, the motors' torques, the held references, the
    currents and voltages (the actuators' state w), the motor speeds, the device's values."""
    for a in range(3):
        out[i + a], out[i + 3 + a], out[i + 6 + a], out[i + 9 + a] = (knob_s[a] * qpos[knob_q[a]], F_op[a], force[a],
                                                                      F_d_true[a])
    i += 12
    n = w.shape[0]
    for j in range(n):
        out[i + j], out[i + n + j], out[i + 2 * n + j] = motor_force[j], i_hold[j], w[j, 0]
        out[i + 3 * n + j], out[i + 4 * n + j] = w[j, 1], motor_s[j] * qvel[motor_v[j]]
    i += 5 * n
    for j in range(values.size):
        out[i + j] = values[j]


@njit
def _record(rows, n, t, gap, step_us, start, i_gap, i_us, n_plant, signals, body_xpos, body_xquat, xpos, xquat,
            qpos, qvel, knob_q, knob_s, F_op, force, F_d_true, motor_force, i_hold, w, motor_v, motor_s, values):
    """Log row n of one sample, compiled (:meth:`CoSimulation.record`): time, the plant's block
    from column ``start`` (:func:`_plant_values`), the constraint gap, the controller's step
    time and signals (from column n_plant); the body poses into their rows n (RunLog's arrays)."""
    row, xpos_row, xquat_row = rows[n], body_xpos[n], body_xquat[n]
    row[0], row[i_gap], row[i_us] = t, gap, step_us
    _plant_values(row, start, qpos, qvel, knob_q, knob_s, F_op, force, F_d_true, motor_force, i_hold, w,
                  motor_v, motor_s, values)
    for j in range(signals.size):
        row[n_plant + j] = signals[j]
    for b in range(xpos.shape[0]):
        for c in range(3):
            xpos_row[b, c] = xpos[b, c]
        for c in range(4):
            xquat_row[b, c] = xquat[b, c]
