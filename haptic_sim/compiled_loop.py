"""Many samples of the co-simulation loop in one compiled call (issue 14: the loop within
1.5 times bare physics).

:func:`simulate`'s interpreted loop (haptic_sim.cosim) calls a compiled kernel per step of
a sample (check, sensors, controller, record, physics: loop_kernels), with Python between
them. Where everything a sample needs has a compiled form, :class:`CompiledSamples` runs
the same kernels, in the same order, for many samples in one call (:func:`_samples`): the
numbers are the interpreted loop's bit for bit (tests/test_compiled_loop.py), only the
interpreter between the kernels is gone, and with it most of what the loop cost beyond
MuJoCo's own step (the interpreter's work also evicted MuJoCo's data from the caches).

One sample k, as CoSimulation's check -> sample -> control -> record -> advance:

- the plant's check (loop_kernels._plant_check, on mjData's time and efc_pos read in the
  struct: mujoco_c.data_fields) and the loop's (loop_kernels._sample_checks);
- the resolvers (engine.sensors._quantise) and the force sensor (engine.sensors.sense);
- the impedance controller's sample (controllers.impedance._sample), timed on the monotonic
  clock (engine.clock), its references held (ZOH);
- the log row (loop_kernels._record), every decimation-th sample;
- the physics steps to (k + 1) Tc (loop_kernels._physics_steps).

The call returns to Python (:meth:`CompiledSamples.run`) at the end, when a check or the
controller fails (the reason is written by CoSimulation), when a current loop saturates
inside a step (Actuators.saturated_step finishes it), when the hand's evaluated block ends
(engine.hand: the interpreted loop takes that sample), and every :data:`SAMPLES_PER_CALL`
samples (progress, live stream, MuJoCo's arena). A loop that needs Python inside a sample
runs interpreted throughout: :meth:`CompiledSamples.of` says which (a controller without a
compiled sample, a device with a pre-step or logged values other than joint positions, a
noisy force sensor, D/A or computation delays, a model that can make contacts).

The controller's step time (log column controller_step_us) is then the compiled sample's
own, read on the clock around it; interpreted, it also holds the Python call of
``controller.step`` (about 3 us).
"""
from __future__ import annotations

import mujoco
import numpy as np

from haptic_sim import mujoco_c
from haptic_sim.controllers.base import Reading
from haptic_sim.controllers.impedance import WHOLE, ImpedanceController, _sample
from haptic_sim.devices.haptic_interface import kernels as kern
from haptic_sim.devices.simulated import SimulatedDevice, _largest_abs
from haptic_sim.engine import clock
from haptic_sim.engine.jit import njit
from haptic_sim.engine.sensors import _quantise, sense
from haptic_sim.loop_kernels import _physics_steps, _plant_check, _record, _sample_checks

#: samples per compiled call at most: 0.25 s of a 1 kHz loop, so the progress bar, the live
#: stream and the arena guard see the run at least that often
SAMPLES_PER_CALL = 250

#: what a call of :func:`_samples` stopped at (:meth:`CompiledSamples.run` returns it)
DONE, PAUSED, HANDOVER, SATURATED, CHECK_FAILED, UNSTABLE, CONTROLLER_FAILED = range(7)

#: the integers of the loop's position (``ints``): sample, physics step, last checked
#: sample, log rows, and what a failure returned (code, which)
K, K_PHYS, K_CHECKED, LOG_N, CODE, WHICH = range(6)
#: the floats (``floats``): the constraint gap of the last check, the last step time [us]
GAP, STEP_US = range(2)


@njit(nogil=False)  # not nogil: the controller's sample may take the GIL (its spectrum's FFT)
def _samples(ints, floats, n_samples, n_sub, decim, Tc, dt, bound, max_samples, hand_first, hand_stop,
             fields, gap_rows, n_rows, number, number0, texts, n_texts0, checks, F_op,
             qpos, motor_q, motor_s, lsb, theta, has_sensor, sensor, F_neg, force,
             words, c, i_ref, i_hold, clock_fn, clock_id,
             log_rows, body_xpos, body_xquat, record_at, sig, poses, plant, F_d_true, motors, values, value_q,
             value_s, steps):
    """Samples ints[K], ints[K] + 1, ... of the loop (module docstring), each as the
    interpreted loop runs it, from its check to its physics steps; ``ints``/``floats`` the
    loop's position (updated), the rest the arguments of the kernels it calls (see
    :meth:`CompiledSamples.run`). Returns what it stopped at: DONE (sample n_samples
    logged), HANDOVER (at a sample's start: the hand's block ends there, the interpreted
    loop takes the sample), PAUSED (at a sample's start: max_samples ran),
    SATURATED (ints[K_PHYS] a step whose inputs are computed, not stepped), CHECK_FAILED /
    UNSTABLE (ints[CODE], ints[WHICH]: the failed check of sample ints[K]) or
    CONTROLLER_FAILED (ints[CODE] the controller's code)."""
    mj_d = steps[2]  # mujoco_c.addresses: (mj_step, model, data)
    ran = 0
    while True:
        k, k_phys = ints[K], ints[K_PHYS]
        last = k_phys if k >= n_samples else k_phys + n_sub - 1  # the hand's steps this sample needs
        if k_phys < hand_first or last >= hand_stop:
            return HANDOVER
        if ran >= max_samples:
            return PAUSED
        ran += 1
        t = k * Tc
        # check: the plant (CoSimulation.check), then the loop's checks once per sample
        gap = _largest_abs(mujoco_c.efc_pos(mj_d, fields, n_rows), gap_rows)
        floats[GAP] = gap
        code, which = _plant_check(k, n_samples, mujoco_c.time_of(mj_d, fields), gap, k_phys * dt - 0.5 * dt,
                                   bound, number, number0, texts[0] > n_texts0, True)
        if code != 0:
            ints[CODE], ints[WHICH] = code, which
            return CHECK_FAILED
        if k > ints[K_CHECKED]:
            ints[K_CHECKED] = k
            code = _sample_checks(k_phys - hand_first, t, *checks)
            if code != 0:
                ints[CODE] = code
                return UNSTABLE
        # sample: the resolvers and the force sensor (what the knob applies on the hand: -F_op)
        _quantise(qpos, motor_q, motor_s, lsb, theta)
        if has_sensor:
            for a in range(3):
                F_neg[a] = -F_op[a]
            sense(F_neg, *sensor)
        # control: the controller's sample, timed, its references held from now
        t0 = clock.now_ns(clock_fn, clock_id)
        st = _sample(WHOLE, words, c, theta, force)
        floats[STEP_US] = (clock.now_ns(clock_fn, clock_id) - t0) * 1e-3
        if st != kern.OK:
            ints[CODE] = st
            return CONTROLLER_FAILED
        for j in range(i_hold.size):
            i_hold[j] = i_ref[j]
        # record
        if k % decim == 0:
            for j in range(values.size):  # the device's columns: scaled joint positions (JointSignals)
                values[j] = value_s[j] * qpos[value_q[j]]
            _record(log_rows, ints[LOG_N], t, gap, floats[STEP_US], *record_at, sig, body_xpos, body_xquat, *poses,
                    *plant, force, F_d_true, *motors, values)
            ints[LOG_N] += 1
            floats[STEP_US] = np.nan
        if k >= n_samples:
            return DONE
        # advance: the physics steps to (k + 1) Tc
        end = k_phys + n_sub
        stop = _physics_steps(k_phys, end, hand_first, *steps)
        ints[K_PHYS] = stop
        if stop < end:
            return SATURATED
        ints[K] = k + 1


def _contacts_possible(model) -> bool:
    """Whether MuJoCo can make a contact in this model: a pair, a flex, or two geoms whose
    contype and conaffinity match (mj_collision's filter), contacts not disabled."""
    if model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT:
        return False
    if model.npair or model.nflex:
        return True
    ct, ca = model.geom_contype, model.geom_conaffinity
    return bool(np.any((ct[:, None] & ca[None, :]) | (ca[:, None] & ct[None, :])))


class CompiledSamples:
    """The loop ``sim`` (a cosim.CoSimulation) run many samples per compiled call (module
    docstring); build it with :meth:`of`."""

    def __init__(self, sim, fields: np.ndarray, words, c, i_ref):
        """``fields``: mujoco_c.data_fields of the loop's mjData; words, c, i_ref: the
        controller's compiled sample (ImpedanceController.compiled)."""
        self.sim = sim
        pl, fs = sim.pl, sim.force_sensor
        self.ints = np.zeros(6, dtype=np.int64)
        self.floats = np.zeros(2)
        self._theta = np.zeros(len(sim.motors))  # the resolvers' reading
        # the force sensor's reading (its own output array), or the loop's NaN reading of no sensor
        sensor = fs.kernel() if fs is not None else (False, *(np.zeros((1, 1)),) * 3, np.zeros(3), sim.reading.force)
        self._force = sensor[-1]
        gap_rows = pl.gap_rows
        qpos, motor_q, motor_s = sim._motor_angles
        vj = pl.value_joints  # the device's columns, scaled joint positions (or none)
        values = ((np.zeros(0), np.zeros(0, dtype=np.int64), np.zeros(0)) if vj is None
                  else (np.zeros(vj.qpos_adr.size), vj.qpos_adr, vj.scale))
        self._check = (fields, gap_rows, int(gap_rows.max()) + 1 if gap_rows.size else 0, sim._warnings, sim._warn0,
                       sim.warnings.number, sim._n_warnings0, sim._checks, sim.F_op)
        self._sense = (qpos, motor_q, motor_s, sim.resolver.lsb, self._theta, fs is not None, sensor, np.zeros(3),
                       self._force)
        self._control = (words, c, i_ref, sim.i_hold, clock.CLOCK_GETTIME, clock.MONOTONIC)
        log, columns = sim.log, (sim._per_sample.start, sim._i_gap, sim._i_us, sim.n_plant)
        self._log = (log.data, log.body_xpos, log.body_xquat, columns, sim.controller.signals(), sim._poses,
                     sim._plant, sim.F_d_true, sim._motors, *values)
        self.run(0)  # the kernel loads (or compiles, on a machine's first run) now, and returns at once

    @classmethod
    def of(cls, sim) -> CompiledSamples | None:
        """The compiled samples of ``sim``'s loop, or None where a sample needs Python: no C
        mj_step or clock, a controller without a compiled sample (only the impedance
        controller has one, with a compiled environment law), a device with a pre-step or
        logged values other than joint positions (SimulatedDevice.value_joints), a noisy
        force sensor (NumPy's generator), output delays, a model that can make contacts (the
        arena guard of cosim.ARENA_COMPILED is checked between calls, so a call must not be
        able to fill the arena), warnings not counted (mujoco_log.WarningTexts)."""
        pl = sim.pl
        if not (mujoco_c.MJ_STEP and clock.CLOCK_GETTIME) or not isinstance(sim.controller, ImpedanceController):
            return None
        own_values = pl.value_joints is not None and pl.values is pl.value_joints.position
        if pl.pre_step is not None or sim.delay_steps or not (own_values or type(pl).values is SimulatedDevice.values):
            return None
        if sim.force_sensor is not None and sim.force_sensor.noisy:
            return None
        if not hasattr(sim.warnings, "number") or _contacts_possible(sim.model):
            return None
        own = sim.controller.compiled()
        fields = mujoco_c.data_fields(sim.data)
        if own is None or fields is None:
            return None
        return cls(sim, fields, *own)

    def run(self, max_samples: int = SAMPLES_PER_CALL) -> int:
        """Samples from sim.k on, up to max_samples of them, in one compiled call; the
        loop is left where the call stopped (its sample, step, log rows, reading, and the
        reason of a failure). Returns HANDOVER without a call where the run has used half of
        MuJoCo's arena (cosim.ARENA_COMPILED: the interpreted loop steps through the bindings)."""
        sim = self.sim
        if sim.data.maxuse_arena >= sim._arena_compiled:
            return HANDOVER
        ints, floats, log, hand = self.ints, self.floats, sim.log, sim.hand
        ints[:] = sim.k, sim.k_phys, sim._k_checked, log.n, 0, 0
        floats[:] = sim.gap, sim.step_us
        out = _samples(ints, floats, sim.n_samples, sim.n_sub, sim._decimation, sim.Tc, sim.dt, sim._gap_bound,
                       max_samples, hand.first, hand.stop, *self._check, *self._sense, *self._control, *self._log,
                       sim._steps)
        sim.k, sim.k_phys, sim._k_checked, log.n = (int(v) for v in ints[:4])
        sim.gap, sim.step_us = float(floats[GAP]), float(floats[STEP_US])
        sim._k_contact = max(sim._k_contact, sim._k_checked)  # F_op is the last checked sample's
        read = sim.k if out in (DONE, SATURATED, CONTROLLER_FAILED) else sim.k - 1  # the last sample read
        if read > sim._k_read:
            sim._k_read = read
            sim.reading = Reading(read * sim.Tc, self._theta.copy(), self._force.copy())
        if out == CHECK_FAILED:
            sim.fail(sim.plant_reason(int(ints[CODE]), int(ints[WHICH])))
        elif out == UNSTABLE:
            sim.fail(sim.monitor.reason(int(ints[CODE]), sim.k * sim.Tc), "unstable")
        elif out == CONTROLLER_FAILED:
            exc = sim.controller.error(int(ints[CODE]), sim.reading)
            sim.fail(f"controller failed at t = {sim.t:.4f} s: {exc}")
        return out
