"""Many samples of the co-simulation loop in one compiled call.

:func:`simulate`'s interpreted loop (haptic_sim.cosim) calls a compiled kernel per step of
a sample (check, sensors, controller, record, physics: loop_kernels), with Python between
them. Where everything a sample needs has a compiled form, :class:`CompiledSamples` runs
the same kernels, in the same order, on the same records (haptic_sim.loop_state), for many
samples in one call (:func:`_samples`): the numbers are the interpreted loop's bit for bit
(tests/test_compiled_loop.py), only the interpreter between the kernels is gone, and with
it most of what the loop cost beyond MuJoCo's own step (the interpreter's work also evicted
MuJoCo's data from the caches).

One sample k, as CoSimulation's check -> sample -> control -> record -> advance:

- the plant's check (loop_kernels.plant_check, on the plant's time and constraint gap,
  engine.plant: MuJoCo's read in the mjData struct, mujoco_c.data_fields) and the loop's
  (loop_kernels.sample_checks);
- the resolvers (engine.sensors.quantise) and the force sensor (engine.sensors.sense);
- the controller's compiled sample (controllers.base.CompiledSample, the step of
  controllers.impedance.sample_kernel), timed on the monotonic clock (engine.clock), its
  references held (ZOH);
- the log row (loop_kernels.record_sample), every decimation-th sample;
- the physics steps to (k + 1) Tc (loop_kernels.physics_steps, the kernel the interpreted
  loop's advance calls).

The call returns to Python (CoSimulation.run_compiled) at the end, when a check or the
controller fails (the reason is written by CoSimulation), when a current loop saturates
inside a step (Actuators.saturated_step finishes it), when the hand's evaluated block ends
(engine.hand: the interpreted loop takes that sample), and every :data:`SAMPLES_PER_CALL`
samples (progress, live stream, MuJoCo's arena). A loop that needs Python inside a sample
runs interpreted throughout: :meth:`CompiledSamples.of` says which (a controller without a
compiled sample, a device with logged values other than joint positions, a noisy force
sensor, D/A or computation delays, a plant that cannot step compiled: MuJoCo's with a
pre-step or a model that can make contacts, mujoco_plant.MujocoPlant.compiled_struct).

The controller's step time (log column controller_step_us) is then the compiled sample's
own, read on the clock around it; interpreted, it also holds the Python call of
``controller.step``.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from haptic_sim.controllers.base import CompiledSample, Reading
from haptic_sim.controllers.impedance import WHOLE, sample_kernel
from haptic_sim.devices.haptic_interface import kernels as kern
from haptic_sim.devices.simulated import SimulatedDevice
from haptic_sim.engine import clock
from haptic_sim.engine.jit import njit
from haptic_sim.engine.plant import plant_gap, plant_time
from haptic_sim.engine.sensors import quantise, sense
from haptic_sim.loop_kernels import physics_steps, plant_check, record_sample, sample_checks
from haptic_sim.loop_state import Loop

#: samples per compiled call at most: 0.25 s of a 1 kHz loop, so the progress bar, the live
#: stream and the arena guard see the run at least that often
SAMPLES_PER_CALL = 250

#: what a call of :func:`_samples` stopped at (:meth:`CompiledSamples.run` returns it)
DONE, PAUSED, HANDOVER, SATURATED, CHECK_FAILED, UNSTABLE, CONTROLLER_FAILED = range(7)


class Struct(NamedTuple):
    """What a compiled call reads of the plant beyond its record (engine.plant; MuJoCo: of
    mjData in the struct itself, mujoco_c.data_fields; an analytic plant: nothing, empty
    arrays) and of the warning texts: mjData's field offsets, the constraint rows of the gap
    (SimulatedDevice.gap_rows) and how many efc_pos rows cover them, the texts' counter
    (mujoco_log.WarningTexts.number)."""

    fields: np.ndarray
    gap_rows: np.ndarray
    n_rows: int
    texts: np.ndarray


class Sensing(NamedTuple):
    """The sensors in compiled form: the resolvers' LSB and reading theta (engine.sensors.
    quantise), the force sensor's noise-free kernel (ForceSensor.kernel: filtered, M, z, w,
    bias, force its reading) where ``has_sensor``, else a NaN reading; F_neg the true force
    it measures, -F_op."""

    lsb: np.ndarray
    theta: np.ndarray
    has_sensor: bool
    filtered: bool
    M: np.ndarray
    z: np.ndarray
    w: np.ndarray
    bias: np.ndarray
    force: np.ndarray
    F_neg: np.ndarray


class Values(NamedTuple):
    """The device's own log columns, scaled joint positions (devices.simulated.JointSignals):
    out = s qpos[q]."""

    out: np.ndarray
    q: np.ndarray
    s: np.ndarray


class Fast(NamedTuple):
    """What a compiled call needs beyond the loop's records (loop_state.Loop)."""

    struct: Struct
    sensing: Sensing
    control: CompiledSample
    values: Values
    clock_fn: int
    clock_id: int


@njit(nogil=False)  # not nogil: the controller's sample may take the GIL (its spectrum's FFT)
def _samples(pos, max_samples, hand_first, hand_stop, loop, fast):
    """Samples pos.k, pos.k + 1, ... of the loop (module docstring), each as the interpreted
    loop runs it, from its check to its physics steps; ``pos`` the loop's position
    (loop_state.POSITION, updated), ``loop`` its records, ``fast`` the rest (:class:`Fast`);
    the hand's block covers steps hand_first to hand_stop (excluded). Returns what it
    stopped at: DONE (sample n_samples logged), HANDOVER (at a sample's start: the hand's
    block ends there, the interpreted loop takes the sample), PAUSED (at a sample's start:
    max_samples ran), SATURATED (pos.k_phys a step whose inputs are computed, not stepped),
    CHECK_FAILED / UNSTABLE (pos.code, pos.which: the failed check of sample pos.k) or
    CONTROLLER_FAILED (pos.code the controller's code)."""
    p, r, c, m, dv = pos[0], loop.rates, loop.contact, loop.motors, loop.divergence
    st_, se, ctl, va = fast.struct, fast.sensing, fast.control, fast.values
    plant, qpos, i_hold = loop.plant, c.qpos, m.i_hold
    ran = 0
    while True:
        k, k_phys = p.k, p.k_phys
        last = k_phys if k >= r.n_samples else k_phys + r.n_sub - 1  # the hand's steps this sample needs
        if k_phys < hand_first or last >= hand_stop:
            return HANDOVER
        if ran >= max_samples:
            return PAUSED
        ran += 1
        t = k * r.Tc
        # check: the plant (CoSimulation.check), then the loop's checks once per sample
        gap = plant_gap(plant, st_)
        p.gap = gap
        code, which = plant_check(k, r.n_samples, plant_time(plant, st_), gap,
                                   k_phys * r.dt - 0.5 * r.dt, dv, st_.texts[0] > dv.n_texts0, True)
        if code != 0:
            p.code, p.which = code, which
            return CHECK_FAILED
        if k > p.k_checked:
            p.k_checked = k
            code = sample_checks(k_phys - hand_first, t, c, m, loop.truth, loop.monitor)
            if code != 0:
                p.code = code
                return UNSTABLE
        # sample: the resolvers and the force sensor (what the knob applies on the hand: -F_op)
        quantise(qpos, m.q_adr, m.scale, se.lsb, se.theta)
        if se.has_sensor:
            for a in range(3):
                se.F_neg[a] = -c.F_op[a]
            sense(se.F_neg, se.filtered, se.M, se.z, se.w, se.bias, se.force)
        # control: the controller's sample, timed, its references held from now
        t0 = clock.now_ns(fast.clock_fn, fast.clock_id)
        st = sample_kernel(WHOLE, ctl.words, ctl.c, se.theta, se.force, ctl.variant.dynamics, ctl.variant.internal_motion)
        p.step_us = (clock.now_ns(fast.clock_fn, fast.clock_id) - t0) * 1e-3
        if st != kern.OK:
            p.code = st
            return CONTROLLER_FAILED
        for j in range(i_hold.size):
            i_hold[j] = ctl.i_ref[j]
        # record
        if k % r.decimation == 0:
            for j in range(va.out.size):  # the device's columns: scaled joint positions (JointSignals)
                va.out[j] = va.s[j] * qpos[va.q[j]]
            record_sample(p.log_n, t, gap, p.step_us, ctl.signals, loop.log, c, m, loop.drive, loop.truth, se.force,
                          va.out)
            p.log_n += 1
            p.step_us = np.nan
        if k >= r.n_samples:
            return DONE
        # advance: the physics steps to (k + 1) Tc
        end = k_phys + r.n_sub
        stop = physics_steps(k_phys, end, hand_first, plant, c, m, loop.drive)
        p.k_phys = stop
        if stop < end:
            return SATURATED
        p.k = k + 1


class CompiledSamples:
    """The samples of a loop (its records, :class:`Fast`) run many per compiled call
    (module docstring); build it with :meth:`of`. CoSimulation.run_compiled calls it and
    takes the loop's position back."""

    def __init__(self, loop: Loop, fast: Fast):
        self.loop, self.fast = loop, fast

    @classmethod
    def of(cls, sim) -> CompiledSamples | None:
        """The compiled samples of ``sim``'s loop (a cosim.CoSimulation), or None where a
        sample needs Python: no clock, a controller without a compiled sample
        (Controller.compiled), a device with logged values other than joint positions
        (SimulatedDevice.value_joints), a noisy force sensor (NumPy's generator), output
        delays, a plant that cannot step compiled (its ``compiled_struct`` None: MuJoCo's
        without the C mj_step, with a pre-step or a model that can make contacts), warnings
        not counted (mujoco_log.WarningTexts)."""
        pl, fs = sim.pl, sim.force_sensor
        if not clock.CLOCK_GETTIME or sim.controller is None:
            return None
        own_values = pl.value_joints is not None and pl.values is pl.value_joints.position
        if sim.delay_steps or not (own_values or type(pl).values is SimulatedDevice.values):
            return None
        if fs is not None and fs.noisy:
            return None
        if not hasattr(sim.warnings, "number"):
            return None
        found = sim.plant.compiled_struct()
        if found is None:
            return None
        control = sim.controller.compiled()
        if control is None:
            return None
        fields, gap_rows = found
        struct = Struct(fields, gap_rows, int(gap_rows.max()) + 1 if gap_rows.size else 0, sim.warnings.number)
        # the force sensor's kernel, or the loop's NaN reading of no sensor (its own copy)
        sensor = fs.kernel() if fs is not None else (False, *(np.zeros((1, 1)),) * 3, np.zeros(3),
                                                     sim.reading.force.copy())
        sensing = Sensing(sim.resolver.lsb, np.zeros(len(sim.motors)), fs is not None, *sensor, np.zeros(3))
        vj = pl.value_joints
        values = (Values(np.zeros(0), np.zeros(0, dtype=np.int64), np.zeros(0)) if vj is None
                  else Values(np.zeros(vj.qpos_adr.size), vj.qpos_adr, vj.scale))
        return cls(sim.loop, Fast(struct, sensing, control, values, clock.CLOCK_GETTIME, clock.MONOTONIC))

    def run(self, pos: np.ndarray, hand_first: int, hand_stop: int, max_samples: int = SAMPLES_PER_CALL) -> int:
        """Samples from pos.k on, up to max_samples of them, in one compiled call
        (:func:`_samples`); ``pos`` (loop_state.POSITION) is left where the call stopped."""
        return _samples(pos, max_samples, hand_first, hand_stop, self.loop, self.fast)

    def reading(self, t: float) -> Reading:
        """The sensors' reading the last compiled sample read, at time t."""
        se = self.fast.sensing
        return Reading(t, se.theta.copy(), se.force.copy())
