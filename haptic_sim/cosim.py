"""The multirate co-simulation loop (docs/architecture.md, "One sample"; thesis §8.1.7-8.1.8, §8.2).

Per physics step dt: the operator's hand pulls the knob through K_T, R_T (§8.1.5), the
current loops turn the held current references into motor torques (§8.1.7), MuJoCo
steps. Every Tc = n dt: the sensors sample the plant (resolvers, force sensor), the
controller computes new current references, which are held (ZOH) from the same instant,
or Tc/2 later (D/A delay) or one sample later (computation delay). The controller never
sees MuJoCo's state, only the readings.

Each of these is a compiled kernel (haptic_sim.loop_kernels) on the loop's records
(haptic_sim.loop_state, owned by :class:`CoSimulation`), called one at a time, or many
samples per compiled call (haptic_sim.compiled_loop) where a sample needs no Python.
"""
from __future__ import annotations

import gc
import time
from dataclasses import dataclass, field

import mujoco
import numpy as np

from haptic_sim import mujoco_log
from haptic_sim import signals as S
from haptic_sim.compiled_loop import (CHECK_FAILED, CONTROLLER_FAILED, DONE, HANDOVER, PAUSED, SAMPLES_PER_CALL,
                                      SATURATED, UNSTABLE, CompiledSamples)
from haptic_sim.config.scenario import Scenario, ScenarioError
from haptic_sim.controllers.base import Reading
from haptic_sim.devices import KinematicsError
from haptic_sim.devices.simulated import SimulatedDevice
from haptic_sim.engine.environments import environment_force
from haptic_sim.engine.hand import BLOCK_STEPS, HandOnGrid
from haptic_sim.engine.sensors import ForceSensor, Resolver
from haptic_sim.engine.stability import StabilityMonitor
from haptic_sim.loop_kernels import NON_FINITE, VIOLATION, WARNING, plant_values_into, bind
from haptic_sim.loop_parts import built_for, warm_up_key, build_actuators, build_controller, build_plant, warm_up
from haptic_sim.loop_state import POSITION, Contact, Divergence, Drive, LogTargets, Loop, Monitor, Motors, Rates, Truth, vector
from haptic_sim.mujoco_plant import MujocoPlant
from haptic_sim.outputs.runlog import RunLog
from haptic_sim.phases import NoPhases, Phases

#: the reading of a device without a force sensor
NO_FORCE = np.full(3, np.nan)


def plant_columns(pl: SimulatedDevice) -> tuple[str, ...]:
    """The loop's log columns for a device: time and hand reference; the block the loop
    copies in one call per sample (knob, forces, five per motor, the device's own columns);
    the constraint gap and the controller step time; the columns filled after the run
    (force error against the controller's F_d and against the true F_d, the device's
    post-run columns). The true F_d (F_d_true) is the environment's at the plant's true P
    and V (a second instance of the environment, stepped in the same samples)."""
    n = len(pl.motors)
    return (
        S.T.column(), *S.X_REF.columns(), *S.P.columns(), *S.F_OP.columns(), *S.F_M.columns(), *S.F_D_TRUE.columns(),
        *(c for sig in (S.TAU_M, S.I_REF, S.I_MOT, S.V_MOT, S.OMEGA_MOT) for c in sig.columns(n)),
        *pl.columns,
        S.EQ_GAP.column(), S.CONTROLLER_STEP.column(),
        *S.F_ERR.columns(), *S.F_ERR_TRUE.columns(), *pl.post_columns,
    )


@dataclass
class RunResult:
    status: str  #: "ok", "diverged" (the plant's numbers broke down) or "unstable" (engine/stability.py)
    reason: str
    log: RunLog
    model: mujoco.MjModel
    wall_time_s: float
    sim_time_s: float
    motors: list = field(default_factory=list)
    mujoco_warnings: list = field(default_factory=list)  #: MuJoCo's warning texts, in order


class CoSimulation:
    """The loop of :func:`simulate`, one controller period Tc at a time, with the controller
    outside it: whoever steps it (simulate, the dm_env environment, the FMU) reads the
    sampled sensors and commands the current references. One period, sample k:

    ``check()`` (divergence of the plant, instability of the loop) -> ``sample()`` (the readings at t = k Tc) ->
    ``command(i_ref)`` (held from now, Tc/2 or Tc later) -> ``record()`` (log row k) ->
    ``advance()`` (the physics substeps to (k + 1) Tc).

    ``plant``: the device already built (e.g. the teleoperation slave, built in code with its
    probe and block: haptic_sim.teleop.slave), or None: :func:`build_plant` of the scenario.

    ``controller``: a callable ``(environment, device) -> controller`` (e.g.
    :func:`build_controller`) for a loop that runs its own controller (``control()`` does
    sample, step and command, its signals are logged), or None: the caller commands.
    """

    def __init__(self, scn: Scenario, controller=None, plant: SimulatedDevice | None = None,
                 warnings: list | None = None):
        """``warnings``: the list MuJoCo's warning texts go to (mujoco_log.captured()); one
        arriving during the run stops it as diverged."""
        self.scn = scn
        self.warnings = [] if warnings is None else warnings
        self.pl = pl = built_for("device", build_plant, scn) if plant is None else plant
        self.model, self.data = pl.model, pl.data  # the device's MuJoCo model (an analytic plant's description)
        #: the plant the loop steps: MuJoCo's, or the device's analytic plant (device.backend)
        self.plant = d = MujocoPlant(pl) if pl.analytic is None else pl.analytic
        self.Tc, self.dt, self.n_sub = scn.rates.Tc, scn.rates.dt, scn.rates.substeps
        self.n_samples = int(round(scn.duration / self.Tc))
        self.P0 = P0 = pl.P().copy()
        self.environment = built_for("environment", scn.environment.build, P0, self.Tc)
        self._environment_true = scn.environment.build(P0, self.Tc)  # the same at the plant's true P, V
        self.motors = pl.motors
        self.actuators = built_for("actuators", build_actuators, scn, pl)
        self.resolver = Resolver(bits=scn.sensors.resolver_bits, n=len(self.motors))
        fs = scn.sensors.force
        self.force_sensor = (built_for("sensors.force", ForceSensor, 3, noise_std=fs.noise_std_N,
                                    bias=np.asarray(fs.bias_N), bandwidth_hz=fs.bandwidth_hz, Tc=self.Tc, seed=scn.seed)
                             if pl.force_sensor else None)

        # the hand on the physics grid, a block of steps at a time (engine.hand); no operator: no hand force
        dt, n_sub, trajectory = self.dt, self.n_sub, None
        if scn.operator is not None:
            if pl.knob is None:
                raise ScenarioError(f"operator: the {scn.device.type} device has no knob to hold; set operator: null")
            trajectory = built_for("operator.trajectory", scn.operator.trajectory.build, P0)
            self.K_T, self.R_T = scn.operator.K_T, scn.operator.R_T
        else:
            self.K_T = self.R_T = 0.0
        self.hand = built_for("operator.trajectory", HandOnGrid, trajectory, self.K_T, self.R_T, dt,
                           self.n_samples * n_sub, max(BLOCK_STEPS, n_sub))

        # output timing: which physics step a new output becomes active at
        self.delay_steps = (n_sub // 2 if scn.rates.da_delay else 0) + (n_sub if scn.rates.compute_delay else 0)
        self.controller = None if controller is None else built_for("controller", controller, scn, self.environment, pl)
        self._plant_columns = plant_columns(pl)
        #: the columns result() fills after the run (hand reference, force error, the device's)
        self.post_columns = (*S.X_REF.columns(), *S.F_ERR.columns(), *pl.post_columns)
        self.n_plant = len(self._plant_columns)
        self._per_sample = slice(self._plant_columns.index(S.P.column("x")),
                                 self._plant_columns.index(S.EQ_GAP.column()))

        # readers of the plant's buffers (qpos, qvel, ctrl, the knob force, warning keep their memory)
        knob, mot = pl.knob_joints, pl.motor_joints
        self.P_now, self.V_now = knob.position, knob.velocity
        F_knob = d.knob_force(pl.knob) if scn.operator is not None else np.zeros(3)
        self.F_op = np.zeros(3)  # F_op = K_T (x_ref - P) + R_T (v_ref - V) (§8.1.5), K_T x_ref + R_T v_ref on the grid
        self.F_d_true = np.zeros(3)  # of sample 0 now, then by check() (sample_checks)
        self.i_hold = np.zeros(n := len(self.motors))
        self._F_hand_side = np.zeros(3)  # -F_op, what the force sensor measures
        env = self._environment_true
        self.monitor = StabilityMonitor(scn.divergence, self.Tc, [mo.i_peak for mo in self.motors], self.model,
                                        d.limits)
        # the loop's records (haptic_sim.loop_state), passed whole to its kernels; every warning
        # counts (BADCTRL too: MuJoCo zeroes non-finite controls and carries on), those of
        # loading the model are kept, not failures
        self.loop = Loop(
            Rates(self.n_samples, n_sub, scn.logging.decimation, self.Tc, dt),
            Contact(self.hand.F, self.K_T, self.R_T, d.qpos, d.qvel, knob.qpos_adr, knob.dof_adr, knob.scale, F_knob,
                    self.F_op),
            Motors(mot.qpos_adr, mot.dof_adr, mot.scale, np.zeros(n), self.i_hold, d.actuator_force[:n], d.ctrl),
            Drive(*built_for("actuators", self.actuators.kernel, dt)),
            Truth(env.par, env.state, np.zeros(3), np.zeros(3), self.F_d_true),
            Monitor(*self.monitor.kernel()),
            Divergence(scn.divergence.max_constraint_violation_m, self.data.warning.number,
                       self.data.warning.number.copy(), len(self.warnings)),
            d.record,
            None)  # the log's targets: log_signals_of
        self._position, self.fast = np.zeros(1, dtype=POSITION), None  # the compiled samples' (compile_samples)
        self.log_signals_of(self.controller)
        self._contact_force(0, out=self.F_op)
        environment_force(env.par, env.state, self.P_now(), self.V_now(), self.F_d_true)
        self.reading = self._read(0.0)
        if self.force_sensor is not None:
            built_for("sensors.force", self.force_sensor.reset, self.reading.force - np.asarray(fs.bias_N))
            self.reading = self._read(0.0)
        if hasattr(self.actuators, "reset"):
            self.actuators.reset()
        self._pending: list[tuple[int, np.ndarray]] = []
        self.status, self.reason = "ok", ""
        self.gap, self.step_us, self.k, self.k_phys = 0.0, float("nan"), 0, 0
        # the samples of self.reading, of the contact force in self.F_op, of the stability check and F_d_true
        self._k_read = self._k_contact = self._k_checked = 0
        if self.controller is not None:
            built_for("controller", self.controller.reset, self.reading)

    def log_signals_of(self, source) -> None:
        """Log the signals of ``source`` (a controller: ``signal_names``, ``signals()``; None:
        none) with the plant's columns; before the first sample only (it starts the log)."""
        if getattr(self, "log", None) is not None and self.log.n:
            raise RuntimeError("log_signals_of: the log has started")
        self._signals = source
        self.signal_names = () if source is None else tuple(source.signal_names)
        m, d, decim = self.model, self.data, self.scn.logging.decimation
        # every decim-th sample, and the sample a divergence stops at (which may fall between)
        self.log = log = RunLog(list(self._plant_columns) + list(self.signal_names), self.n_samples // decim + 2,
                                m.nbody, [m.body(b).name for b in range(m.nbody)])
        self.loop = self.loop._replace(log=LogTargets(
            log.data, log.body_xpos, log.body_xquat, d.xpos, d.xquat, self._per_sample.start,
            log.index[S.EQ_GAP.column()], log.index[S.CONTROLLER_STEP.column()], self.n_plant))
        self._no_signals = np.zeros(0)
        self._kernels = bind(self.loop)  # they load (or compile) now

    @property
    def t(self) -> float:
        """The time of sample k [s]."""
        return self.k * self.Tc

    ok = property(lambda self: self.status == "ok")

    @property
    def done(self) -> bool:
        """Sample k is the last one: the run's duration is reached or it diverged."""
        return self.status != "ok" or self.k >= self.n_samples

    def _contact_force(self, k, out):
        """F_op at physics step k into out (eq. 8.6)."""
        self._kernels.contact_force(k - self.hand.cover(k, k), self.loop.contact, out)

    def _read(self, t):
        # the force sensor measures -F_op, the knob's force on the hand (§8.1.5); the reading keeps copies
        mo = self.loop.motors
        theta = self.resolver.read_joints(self.plant.qpos, mo.q_adr, mo.scale).copy()
        if self.force_sensor is None:
            return Reading(t, theta, NO_FORCE)
        return Reading(t, theta, self.force_sensor.read(np.negative(self.F_op, out=self._F_hand_side)).copy())

    def fail(self, reason: str, status: str = "diverged") -> None:
        """Stop the run here as diverged (e.g. the controller failed) or unstable."""
        self.status, self.reason = status, reason

    def check(self) -> bool:
        """Divergence of the plant at sample k: non-finite or reset state, exploding
        constraint violation, MuJoCo warnings (checked every WARNING_CHECK_EVERY samples
        and at the end); then instability of the loop (StabilityMonitor: sustained current
        saturation, a joint through its stop, a wild contact force, growing oscillation),
        on the contact force and the true F_d of sample k computed here. Returns whether
        the run is still ok.

        MuJoCo answers a bad state (NaN, huge qacc) by a warning and a reset of mjData, which
        sets its time back to zero: a time behind the schedule flags it at once, the warning
        counters name it."""
        k, lp, dv = self.k, self.loop, self.loop.divergence
        t, gap = k * self.Tc, self.plant.gap()
        self.gap = gap
        code, which = self._kernels.plant_check(k, self.n_samples, self.plant.time(), gap, self.k_phys * self.dt - 0.5 * self.dt,
                                                dv, len(self.warnings) > dv.n_texts0, self.status == "ok")
        if code:
            self.fail(self.plant_reason(code, which))
        if self.status == "ok" and k > self._k_checked:  # once per sample: the true F_d is stateful
            self._k_checked = self._k_contact = k
            row = self.k_phys - self.hand.cover(self.k_phys, self.k_phys)  # the step's row of the hand's block
            code = self._kernels.sample_checks(row, t, lp.contact, lp.motors, lp.truth, lp.monitor)  # F_op, F_d_true
            if code:
                self.fail(self.monitor.reason(code, t), "unstable")
        return self.status == "ok"

    def plant_reason(self, code: int, which: int) -> str:
        """The reason of a failed :func:`plant_check` (code, which) at sample k."""
        t, dv = self.k * self.Tc, self.loop.divergence
        if code == NON_FINITE:
            return f"non-finite or reset state at t = {t:.4f} s"
        if code == VIOLATION:
            return f"constraint violation {self.gap:.3e} m > {dv.bound:g} m at t = {t:.4f} s"
        if code == WARNING:
            return f"MuJoCo warning {mujoco.mjtWarning(which).name} at t = {t:.4f} s"
        return f"MuJoCo warning at t = {t:.4f} s: {self.warnings[dv.n_texts0]}"

    def _operator_force(self) -> None:
        """F_op of sample k into self.F_op, evaluated once per sample (check and sample both
        need it, and the plant does not move between them)."""
        if self.k > self._k_contact:
            self._contact_force(self.k_phys, out=self.F_op)
            self._k_contact = self.k

    def sample(self) -> Reading:
        """The sensors' readings at t = k Tc (what the controller sees), read once per sample."""
        if self.k > self._k_read:
            self._operator_force()
            self.reading = self._read(self.t)
            self._k_read = self.k
        return self.reading

    def command(self, i_ref) -> None:
        """The current references computed at sample k: held (ZOH) from now, or after the
        D/A and computation delays."""
        if self.delay_steps:
            self._pending.append((self.k_phys + self.delay_steps, np.array(i_ref, dtype=float)))
        else:
            self.i_hold[:] = i_ref

    def control(self) -> None:
        """Sample, step the loop's controller (timed: ``step_us``), command its output; a
        controller whose kinematics leave the workspace (the device's KinematicsError) or
        whose arithmetic fails stops the run as diverged; any other error is a bug and raises."""
        reading = self.sample()
        t0 = time.perf_counter()
        try:
            i_new = self.controller.step(reading)
        except (KinematicsError, FloatingPointError, ZeroDivisionError, OverflowError) as exc:
            # its estimate left the device's workspace, or its arithmetic failed: the run diverged
            self.fail(f"controller failed at t = {self.t:.4f} s: {exc}")
        self.step_us = (time.perf_counter() - t0) * 1e6
        if self.status == "ok":
            self.command(i_new)

    def plant_values(self) -> np.ndarray:
        """The plant's monitored signals of sample k, the log columns from ``P_x_m`` up to
        ``eq_gap_m`` (plant_columns): knob position, F_op, the force reading, the true F_d,
        the motors' torques, held references, currents, voltages, speeds, the device's joints."""
        out = np.empty(self._per_sample.stop - self._per_sample.start)
        lp = self.loop
        plant_values_into(out, 0, lp.contact, lp.motors, lp.drive, lp.truth, self.reading.force, self.pl.values())
        return out

    def record(self) -> None:
        """Log row of sample k (every ``logging.decimation``-th sample, and the last one
        of a diverged run), with the signals of the loop's controller (log_signals_of)."""
        if self.k % self.loop.rates.decimation and self.status == "ok":
            return
        log, lp = self.log, self.loop
        sig = self._no_signals if self._signals is None else vector(self._signals.signals())
        self._kernels.record(log.n, self.k * self.Tc, self.gap, self.step_us, sig, lp.log, lp.contact, lp.motors,
                             lp.drive, lp.truth, self.reading.force, vector(self.pl.values()))
        log.n += 1
        self.step_us = float("nan")

    def advance(self) -> None:
        """The physics substeps from k Tc to (k + 1) Tc: the hand's force on the knob, the
        current loops on the held references (the plant clamps ctrl to its range = C_max).
        Compiled (:func:`physics_steps`) between changes of the held references, up to a
        step whose current loop saturates (:meth:`finish_saturated_step`); one step at a
        time, :func:`_physics_inputs` then the plant object's step, where it cannot step
        compiled (MuJoCo's: a device ``pre_step``, or past mujoco_plant.ARENA_COMPILED: a
        fatal error then raises mujoco.FatalError)."""
        plant, lp, kn = self.plant, self.loop, self._kernels
        pending, i_hold, k_phys = self._pending, self.i_hold, self.k_phys
        end = (self.k + 1) * self.n_sub  # k_phys there, or a step inside the period (compiled_loop's SATURATED)
        first = self.hand.cover(k_phys, end - 1)  # the hand's rows of these steps
        while k_phys < end:
            while pending and pending[0][0] <= k_phys:
                i_hold[:] = pending.pop(0)[1]
            if plant.can_step_compiled():
                stop = min(end, pending[0][0]) if pending else end
                k_phys = kn.physics_steps(k_phys, stop, first, lp.plant, lp.contact, lp.motors, lp.drive)
                if k_phys == stop:
                    continue
                self.actuators.saturated_step(self.dt, plant.ctrl)  # as finish_saturated_step
            elif not kn.physics_inputs(k_phys - first, lp.contact, lp.motors, lp.drive):
                self.actuators.saturated_step(self.dt, plant.ctrl)
            plant.step()
            k_phys += 1
        self.k_phys = k_phys
        self.k += 1

    def finish_saturated_step(self) -> None:
        """Physics step k_phys, where a current loop saturates: Actuators.saturated_step, the plant's step."""
        self.actuators.saturated_step(self.dt, self.plant.ctrl)
        self.plant.step()
        self.k_phys += 1

    def compile_samples(self) -> None:
        """``fast``: the compiled samples (CompiledSamples.of, or None), loaded by a call of none."""
        self.fast = CompiledSamples.of(self)
        if self.fast is not None:
            self.run_compiled(0)

    def run_compiled(self, max_samples: int = SAMPLES_PER_CALL) -> int:
        """Samples from k on, up to max_samples, in one compiled call; the loop is left where
        it stopped (sample, step, log rows, reading, a failure's reason). Returns the stop
        (compiled_loop's codes), or HANDOVER uncalled where the plant cannot step compiled
        (past mujoco_plant.ARENA_COMPILED of MuJoCo's arena)."""
        if not self.plant.can_step_compiled():
            return HANDOVER
        pos, log = self._position, self.log
        pos[0] = (self.k, self.k_phys, self._k_checked, log.n, 0, 0, self.gap, self.step_us)
        out = self.fast.run(pos, self.hand.first, self.hand.stop, max_samples)
        self.k, self.k_phys, self._k_checked, log.n, code, which, self.gap, self.step_us = pos[0].tolist()
        self._k_contact = max(self._k_contact, self._k_checked)  # F_op is the last checked sample's
        read = self.k if out in (DONE, SATURATED, CONTROLLER_FAILED) else self.k - 1  # the last sample read
        if read > self._k_read:
            self._k_read = read
            self.reading = self.fast.reading(read * self.Tc)
        if out == CHECK_FAILED:
            self.fail(self.plant_reason(code, which))
        elif out == UNSTABLE:
            self.fail(self.monitor.reason(code, self.t), "unstable")
        elif out == CONTROLLER_FAILED:
            exc = self.controller.error(code, self.reading)
            self.fail(f"controller failed at t = {self.t:.4f} s: {exc}")
        return out

    def result(self, wall_time_s: float) -> RunResult:
        """The finished run: the post-run columns filled (force error, the device's own)."""
        log = self.log
        _fill_derived(log, self.hand.x_ref, self.dt, self.signal_names)
        try:
            with np.errstate(all="ignore"):
                self.pl.finish(log)
        except (ArithmeticError, ValueError) as exc:  # e.g. an SVD of a wild state (LinAlgError)
            if self.status == "ok":
                self.fail(f"the device's post-run columns failed on the logged state: {exc}")
        return RunResult(self.status, self.reason, log, self.model, wall_time_s,
                         log.column(S.T.column())[-1] if log.n else 0.0, self.motors, list(self.warnings))


def simulate(scn: Scenario, progress=None, live=None, phases: Phases | None = None) -> RunResult:
    """Run the scenario; stops early, keeping what was logged until then, with status
    "diverged" on NaN/Inf, an exploding constraint violation or a MuJoCo solver warning,
    and "unstable" when the StabilityMonitor finds the closed loop unstable (sustained
    current saturation, a joint through its stop, a wild contact force, growing
    oscillation).

    ``progress(k, n)`` is called after each interpreted sample and each compiled call of samples;
    ``live`` (e.g. haptic_sim.outputs.live.LiveStream) gets ``start(sim)`` before the clock
    starts, ``update(sim)`` after each logged sample or compiled call and ``finish(sim)``
    with the finished log.

    Python's garbage collector is paused during the run, as in a real-time loop: its
    pauses would otherwise land inside the 1 kHz cycle (the loop allocates little)."""
    if scn.teleop is not None:
        raise ValueError(f"scenario {scn.name!r} is a teleoperation run (two plants): "
                         "haptic_sim.teleop.loop.simulate_teleop runs it")
    enabled = gc.isenabled()
    gc.disable()
    try:
        with mujoco_log.captured() as warnings:
            return _simulate(scn, progress, live, warnings, NoPhases() if phases is None else phases)
    finally:
        if enabled:
            gc.enable()


def _simulate(scn: Scenario, progress, live, warnings: list, phases: Phases) -> RunResult:
    """The run of :func:`simulate`; ``phases`` (haptic_sim.phases) records the set-up (plant
    build, controller, sensors), the controller's warm-up (its compiled kernels load), the
    loop and the columns filled after it."""
    with phases("simulation set-up (plant, controller)"):
        sim = CoSimulation(scn, build_controller, warnings=warnings)
    with phases("controller warm-up (kernels load)"):
        # the spare gets an environment of its own: its step must not advance the run's (a
        # stateful law, the obstacle's time ramp, would start the run one sample in)
        warm_up(lambda: build_controller(scn, scn.environment.build(sim.P0, sim.Tc), sim.pl), sim.reading,
                sim.controller, warm_up_key(scn, sim.controller))
        sim.compile_samples()  # its kernel loads (haptic_sim.compiled_loop)
    if live is not None:
        live.start(sim)
    t_wall, c_loop = time.perf_counter(), time.process_time()
    while True:
        if sim.fast is not None and sim.k > 0:  # sample 0 interpreted: its reading is the set-up's
            stopped = sim.run_compiled()
            if stopped == SATURATED:  # inside a step of sample k: the rest of its advance here
                sim.finish_saturated_step()
                sim.advance()
            elif stopped not in (DONE, PAUSED, HANDOVER):  # a failed check or controller: the sample is logged
                sim.record()
            if live is not None:
                live.update(sim)
            if stopped == DONE or not sim.ok:
                break
            if stopped != HANDOVER:  # else the interpreted loop takes sample k (the hand's block ends)
                if progress is not None:
                    progress(sim.k, sim.n_samples)
                continue
        if sim.check():
            sim.control()
        sim.record()
        if live is not None:
            live.update(sim)
        if sim.done:
            break
        sim.advance()
        if progress is not None:
            progress(sim.k, sim.n_samples)
    wall = time.perf_counter() - t_wall
    phases.add("simulation loop", wall, time.process_time() - c_loop)
    with phases("simulation derived columns"):
        result = sim.result(wall)
    if live is not None:
        live.finish(sim)
    return result


def _fill_derived(log: RunLog, x_ref, dt: float, signal_names) -> None:
    """The columns computed after the run from what the loop logged: the hand reference
    (``x_ref(k)`` at the logged samples' physics steps k, dt the step), the force error F_d - F_m (F_d = 0 for a
    controller without one) and F_d_true - F_m (the same for a controller without F_d); the
    device fills its own (SimulatedDevice.finish)."""
    col, data = log.index, log.data[: log.n]

    def of(sig: S.Signal) -> list[int]:
        return [col[c] for c in sig.columns()]

    k_phys = np.rint(data[:, col[S.T.column()]] / dt).astype(int)
    data[:, of(S.X_REF)] = x_ref(k_phys)
    F_m = data[:, of(S.F_M)]
    has_F_d = S.F_D.column("x") in signal_names
    F_d = data[:, of(S.F_D)] if has_F_d else 0.0
    data[:, of(S.F_ERR)] = F_d - F_m
    F_d_true = data[:, of(S.F_D_TRUE)] if has_F_d else 0.0
    data[:, of(S.F_ERR_TRUE)] = F_d_true - F_m
