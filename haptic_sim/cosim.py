"""The multirate co-simulation loop (docs/architecture.md, "One sample"; thesis §8.1.7-8.1.8, §8.2).

Per physics step dt: the operator's hand pulls the knob through K_T, R_T (§8.1.5), the
current loops turn the held current references into motor torques (§8.1.7), MuJoCo
steps. Every Tc = n dt: the sensors sample the plant (resolvers, force sensor), the
controller computes new current references, which are held (ZOH) from the same instant,
or Tc/2 later (D/A delay) or one sample later (computation delay). The controller never
sees MuJoCo's state, only the readings.

Each of these is a compiled kernel (haptic_sim.loop_kernels); :class:`CoSimulation` calls
them one at a time, and :func:`simulate` hands runs whose samples need no Python to
haptic_sim.compiled_loop, which runs many samples of the same kernels per compiled call.
"""
from __future__ import annotations

import gc
import time
from dataclasses import dataclass, field

import mujoco
import numpy as np

from haptic_sim.controllers.base import Reading
from haptic_sim.controllers.impedance import ImpedanceController, environment_force
from haptic_sim.controllers.passive import Passive
from haptic_sim.controllers.slave import build_slave_controller
from haptic_sim.controllers.virtual_wall import VirtualWall

from haptic_sim import mujoco_log
from haptic_sim import signals as S
from haptic_sim.signals import AXES
from haptic_sim.compiled_loop import DONE, HANDOVER, PAUSED, SATURATED, CompiledSamples
from haptic_sim.engine import actuators as act
from haptic_sim.engine.hand import BLOCK_STEPS, HandOnGrid
from haptic_sim import mujoco_c
from .devices import KinematicsError, simulated_device
from .devices.simulated import DeviceModelError, SimulatedDevice
from haptic_sim.outputs.runlog import RunLog
from haptic_sim.config.controller import PassiveSpec, SlaveControllerSpec, VirtualWallSpec
from haptic_sim.config.scenario import Scenario, ScenarioError
from haptic_sim.phases import NoPhases, Phases
from haptic_sim.engine.sensors import ForceSensor, Resolver
from haptic_sim.engine.stability import StabilityMonitor
from haptic_sim.loop_kernels import (NON_FINITE, VIOLATION, WARNING, _contact_force, _physics_inputs, _physics_steps,
                                     _plant_check, _plant_values, _record, _sample_checks)

#: the part of MuJoCo's arena a run may have used (MjData.maxuse_arena) for its steps to run
#: compiled: the compiled step cannot turn a fatal MuJoCo error, its arena full, into
#: mujoco.FatalError (haptic_sim.mujoco_c), so past it the bindings' mj_step takes over
ARENA_COMPILED = 0.5
#: the reading of a device without a force sensor
NO_FORCE = np.full(3, np.nan)


def build_plant(scn: Scenario) -> SimulatedDevice:
    """The scenario's device in MuJoCo, overrides applied, at its keyframe, with what the
    loop reads from it (haptic_sim.devices.simulated); a device section that names no
    usable model is a ScenarioError."""
    try:
        return simulated_device(scn)
    except DeviceModelError as exc:
        raise ScenarioError(str(exc)) from None


def build_actuators(scn: Scenario, pl: SimulatedDevice) -> act.Actuators:
    if not scn.actuators.enabled:
        return act.IdealActuators(pl.motors)
    return act.CurrentLoop(pl.motors, bandwidth_hz=np.array(pl.current_bandwidth_hz),
                           tau_v=scn.actuators.amplifier_time_constant_s,
                           torque_output=scn.actuators.torque_output)


def build_controller(scn: Scenario, environment, pl: SimulatedDevice):
    """The scenario's controller, built from its spec (haptic_sim.config.scenario) and the
    device's motors (torque constants, current clamps) and parameters."""
    c, motors = scn.controller, pl.motors
    if isinstance(c, PassiveSpec):
        return Passive(scn.rates.Tc, n=len(motors))
    if isinstance(c, SlaveControllerSpec):
        return build_slave_controller(scn, environment, pl)
    if isinstance(c, VirtualWallSpec):
        return VirtualWall(environment, Kt=motors[0].Kt, Tc=scn.rates.Tc, i_max=motors[0].i_peak, params=pl.params)
    return ImpedanceController(c, environment, Kt=[m.Kt for m in motors], Tc=scn.rates.Tc,
                               i_max=[m.i_peak for m in motors], params=pl.params)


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
        self.pl = pl = _built("device", build_plant, scn) if plant is None else plant
        self.model, self.data = pl.model, pl.data
        d = pl.data
        self.Tc, self.dt, self.n_sub = scn.rates.Tc, scn.rates.dt, scn.rates.substeps
        self.n_samples = int(round(scn.duration / self.Tc))
        self.P0 = P0 = pl.P().copy()
        self.environment = _built("environment", scn.environment.build, P0, self.Tc)
        self._environment_true = scn.environment.build(P0, self.Tc)  # the same at the plant's true P, V
        self.motors = pl.motors
        self.actuators = _built("actuators", build_actuators, scn, pl)
        self.resolver = Resolver(bits=scn.sensors.resolver_bits, n=len(self.motors))
        fs = scn.sensors.force
        self.force_sensor = (_built("sensors.force", ForceSensor, 3, noise_std=fs.noise_std_N,
                                    bias=np.asarray(fs.bias_N), bandwidth_hz=fs.bandwidth_hz, Tc=self.Tc, seed=scn.seed)
                             if pl.force_sensor else None)

        # the hand on the physics grid, a block of steps at a time (engine.hand); no operator: no hand force
        dt, n_sub = self.dt, self.n_sub
        trajectory = None
        if scn.operator is not None:
            if pl.knob is None:
                raise ScenarioError(f"operator: the {scn.device.type} device has no knob to hold; set operator: null")
            trajectory = _built("operator.trajectory", scn.operator.trajectory.build, P0)
            self.K_T, self.R_T = scn.operator.K_T, scn.operator.R_T
        else:
            self.K_T = self.R_T = 0.0
        self.hand = _built("operator.trajectory", HandOnGrid, trajectory, self.K_T, self.R_T, dt,
                           self.n_samples * n_sub, max(BLOCK_STEPS, n_sub))

        # output timing: which physics step a new output becomes active at
        self.delay_steps = (n_sub // 2 if scn.rates.da_delay else 0) + (n_sub if scn.rates.compute_delay else 0)
        self.controller = None if controller is None else _built("controller", controller, scn, self.environment, pl)
        self._plant_columns = plant_columns(pl)
        #: the columns result() fills after the run (hand reference, force error, the device's)
        self.post_columns = (*(f"x_ref_{a}_m" for a in AXES), *(f"F_err_{a}_N" for a in AXES), *pl.post_columns)
        self.n_plant = len(self._plant_columns)
        self._per_sample = slice(self._plant_columns.index("P_x_m"), self._plant_columns.index("eq_gap_m"))
        self.log_signals_of(self.controller)

        # readers of MuJoCo's buffers (qpos, qvel, ctrl, xfrc_applied, warning keep their memory)
        knob, mot = pl.knob_joints, pl.motor_joints
        self.P_now, self.V_now = knob.position, knob.velocity
        self.F_knob = d.xfrc_applied[pl.knob, :3] if scn.operator is not None else np.zeros(3)
        self._pre_step = pl.pre_step  # e.g. state-dependent friction limits
        self._motor_force = d.actuator_force[:len(self.motors)]  # passive (friction) actuators may follow the motors
        # every warning counts (BADCTRL too: MuJoCo zeroes non-finite controls and carries on)
        self._warnings = d.warning.number
        self._warn0 = self._warnings.copy()
        self._n_warnings0 = len(self.warnings)  # those of loading the model are kept, not failures

        # F_op = K_T (x_ref - P) + R_T (v_ref - V) (§8.1.5), with the hand's part F_hand on the grid
        self.F_op = np.zeros(3)
        self._contact = (self.hand.F, self.K_T, self.R_T, d.qpos, d.qvel, knob.qpos_adr, knob.dof_adr, knob.scale)
        self._motor_angles = (d.qpos, mot.qpos_adr, mot.scale)  # what the resolvers read
        self._F_hand_side = np.zeros(3)  # -F_op, what the force sensor measures
        self._contact_force(0, out=self.F_op)
        self.F_d_true = np.zeros(3)  # of sample 0 now, then by check() (_sample_checks)
        env = self._environment_true
        environment_force(env.par, env.state, self.P_now(), self.V_now(), self.F_d_true)
        self._gap_bound = scn.divergence.max_constraint_violation_m
        self.monitor = StabilityMonitor(scn.divergence, self.Tc, [mo.i_peak for mo in self.motors], self.model)
        self.reading = self._read(0.0)
        if self.force_sensor is not None:
            _built("sensors.force", self.force_sensor.reset, self.reading.force - np.asarray(fs.bias_N))
            self.reading = self._read(0.0)
        if hasattr(self.actuators, "reset"):
            self.actuators.reset()
        self.i_hold = np.zeros(len(self.motors))
        # the arguments of the compiled kernels: one call per physics step, one per log row
        mode, lin, w, y, i_peak, gain = _built("actuators", self.actuators.kernel, dt)
        head = (*self._contact, self.F_knob, mot.dof_adr, mot.scale, np.zeros(len(self.motors)), self.i_hold, mode, lin)
        self._physics = (*head, w, y, i_peak, gain, d.ctrl)
        self._steps = (*mujoco_c.addresses(self.model, d), *self._physics)
        self._arena_compiled = ARENA_COMPILED * self.model.narena if mujoco_c.MJ_STEP else 0  # 0: never compiled
        self._plant = (d.qpos, d.qvel, knob.qpos_adr, knob.scale, self.F_op)
        self._poses = (d.xpos, d.xquat)
        self._motors = (self._motor_force, self.i_hold, w, mot.dof_adr, mot.scale)
        self._checks = (*self._contact, self.F_op, env.par, env.state, np.zeros(3), np.zeros(3), self.F_d_true,
                        self.i_hold, *self.monitor.kernel())
        # the kernels load (or compile, on a machine's first run) now, before a run's clock
        # starts, each called once on copies of the state it would change
        _physics_inputs(0, *head, w.copy(), y, i_peak, gain, d.ctrl.copy())
        _physics_steps(0, 0, 0, *self._steps)  # stops at once: loads, steps nothing
        i_clamp, sat_since, j_adr, j_lo, j_hi, hist, lim, out = self.monitor.kernel()
        _sample_checks(0, 0.0, *self._contact, self.F_op.copy(), env.par, env.state.copy(), np.zeros(3), np.zeros(3),
                       np.zeros(3), self.i_hold, i_clamp, sat_since.copy(), j_adr, j_lo, j_hi, hist.copy(), lim,
                       out.copy())
        log = self.log
        _record(np.zeros_like(log.data[:1]), 0, 0.0, 0.0, 0.0, self._per_sample.start, self._i_gap, self._i_us,
                self.n_plant, self._no_signals, np.zeros_like(log.body_xpos[:1]), np.zeros_like(log.body_xquat[:1]),
                d.xpos, d.xquat, *self._plant, self.reading.force, self.F_d_true, *self._motors, pl.values())
        _plant_check(0, 1, 0.0, pl.gap(), 0.0, 1.0, self._warnings, self._warn0, False, True)
        self._pending: list[tuple[int, np.ndarray]] = []
        self.status, self.reason = "ok", ""
        self.gap = 0.0
        self.k = 0
        self.k_phys = 0
        self._k_read = 0  # the sample of self.reading
        self._k_contact = 0  # the sample whose contact force self.F_op holds
        self._k_checked = 0  # the sample of the stability check and of F_d_true
        self.step_us = float("nan")
        if self.controller is not None:
            _built("controller", self.controller.reset, self.reading)

    def log_signals_of(self, source) -> None:
        """Log the signals of ``source`` (a controller: ``signal_names``, ``signals()``; None:
        none) with the plant's columns; before the first sample only (it starts the log)."""
        if getattr(self, "log", None) is not None and self.log.n:
            raise RuntimeError("log_signals_of: the log has started")
        self._signals = source
        self.signal_names = () if source is None else tuple(source.signal_names)
        m, decim = self.model, self.scn.logging.decimation
        # every decim-th sample, and the sample a divergence stops at (which may fall between)
        self.log = log = RunLog(list(self._plant_columns) + list(self.signal_names), self.n_samples // decim + 2,
                                m.nbody, [m.body(b).name for b in range(m.nbody)])
        self._i_gap, self._i_us = log.index["eq_gap_m"], log.index["controller_step_us"]
        self._decimation = decim
        self._no_signals = np.zeros(0)

    @property
    def t(self) -> float:
        """The time of sample k [s]."""
        return self.k * self.Tc

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def done(self) -> bool:
        """Sample k is the last one: the run's duration is reached or it diverged."""
        return self.status != "ok" or self.k >= self.n_samples

    def _contact_force(self, k, out):
        """F_op at physics step k into out (eq. 8.6)."""
        _contact_force(k - self.hand.cover(k, k), *self._contact, out)

    def _read(self, t):
        # the force sensor measures what the knob applies on the hand: -F_op (§8.1.5);
        # the sensors' output buffers are reused, so the reading keeps copies
        theta = self.resolver.read_joints(*self._motor_angles).copy()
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
        d, k = self.data, self.k
        t = k * self.Tc
        gap = self.gap = self.pl.gap()
        code, which = _plant_check(k, self.n_samples, d.time, gap, self.k_phys * self.dt - 0.5 * self.dt,
                                   self._gap_bound, self._warnings, self._warn0,
                                   len(self.warnings) > self._n_warnings0, self.status == "ok")
        if code:
            self.fail(self.plant_reason(code, which))
        if self.status == "ok" and k > self._k_checked:  # once per sample: the true F_d is stateful
            self._k_checked = self._k_contact = k
            row = self.k_phys - self.hand.cover(self.k_phys, self.k_phys)  # the step's row of the hand's block
            code = _sample_checks(row, t, *self._checks)  # F_op, F_d_true, the monitor's checks
            if code:
                self.fail(self.monitor.reason(code, t), "unstable")
        return self.status == "ok"

    def plant_reason(self, code: int, which: int) -> str:
        """The reason of a failed :func:`_plant_check` (code, which) at sample k."""
        t = self.k * self.Tc
        if code == NON_FINITE:
            return f"non-finite or reset state at t = {t:.4f} s"
        if code == VIOLATION:
            return f"constraint violation {self.gap:.3e} m > {self._gap_bound:g} m at t = {t:.4f} s"
        if code == WARNING:
            return f"MuJoCo warning {mujoco.mjtWarning(which).name} at t = {t:.4f} s"
        return f"MuJoCo warning at t = {t:.4f} s: {self.warnings[self._n_warnings0]}"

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
        _plant_values(out, 0, *self._plant, self.reading.force, self.F_d_true, *self._motors, self.pl.values())
        return out

    def record(self) -> None:
        """Log row of sample k (every ``logging.decimation``-th sample, and the last one
        of a diverged run), with the signals of the loop's controller (log_signals_of)."""
        if self.k % self._decimation and self.status == "ok":
            return
        log = self.log
        sig = self._no_signals if self._signals is None else self._signals.signals()
        _record(log.data, log.n, self.k * self.Tc, self.gap, self.step_us, self._per_sample.start, self._i_gap,
                self._i_us, self.n_plant, sig, log.body_xpos, log.body_xquat, *self._poses, *self._plant,
                self.reading.force, self.F_d_true, *self._motors, self.pl.values())
        log.n += 1
        self.step_us = float("nan")

    def advance(self) -> None:
        """The physics substeps from k Tc to (k + 1) Tc: the hand's force on the knob, the
        current loops on the held references (MuJoCo clamps ctrl to ctrlrange = C_max).
        Compiled (:func:`_physics_steps`) between changes of the held references, up to a
        step whose current loop saturates (finished here: Actuators.saturated_step); one
        step at a time, through the bindings' mj_step, where the device runs a ``pre_step``
        or once the run has used half of MuJoCo's arena (a fatal error there then raises
        mujoco.FatalError instead of ending the process)."""
        m, d, pre_step = self.model, self.data, self._pre_step
        pending, i_hold, k_phys = self._pending, self.i_hold, self.k_phys
        end = (self.k + 1) * self.n_sub  # k_phys there, or a step inside the period (compiled_loop's SATURATED)
        first = self.hand.cover(k_phys, end - 1)  # the hand's rows of these steps
        while k_phys < end:
            while pending and pending[0][0] <= k_phys:
                i_hold[:] = pending.pop(0)[1]
            if pre_step is None and d.maxuse_arena < self._arena_compiled:
                stop = min(end, pending[0][0]) if pending else end
                k_phys = _physics_steps(k_phys, stop, first, *self._steps)
                if k_phys == stop:
                    continue
                self.actuators.saturated_step(self.dt, d.ctrl)
            else:
                if not _physics_inputs(k_phys - first, *self._physics):
                    self.actuators.saturated_step(self.dt, d.ctrl)
                if pre_step is not None:
                    pre_step()
            mujoco.mj_step(m, d)
            k_phys += 1
        self.k_phys = k_phys
        self.k += 1

    def finish_saturated_step(self) -> None:
        """Physics step k_phys, whose inputs a compiled call computed and found a current loop
        saturating (haptic_sim.compiled_loop's SATURATED), finished as :meth:`advance` does;
        :meth:`advance` then takes the period's remaining steps."""
        self.actuators.saturated_step(self.dt, self.data.ctrl)
        mujoco.mj_step(self.model, self.data)
        self.k_phys += 1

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
                         log.column("t_s")[-1] if log.n else 0.0, self.motors, list(self.warnings))


def warm_up(make, reading: Reading, own=None, key=None) -> None:
    """Reset and step a spare controller ``make()`` once on ``reading``: its compiled (numba)
    kernels load, or compile on a machine's first run, now, before a run's clock starts; the
    run's own controller is left untouched. (A spare from the same factory, not a copy: a
    deep copy can change an array's flags, and numba would compile again for those.) A
    factory that hands back ``own``, the run's controller, gets no warm-up, and neither does
    a ``key`` warmed before in this process (:data:`_WARMED`: a sweep worker's later runs;
    the warm-up changes no number, only when the kernels load)."""
    if key is not None and key in _WARMED:
        return
    try:
        spare = make()
        if spare is own:
            return
        spare.reset(reading)
        spare.step(reading)
    except Exception:  # noqa: BLE001 - a failing first step is the run's to report, not the warm-up's
        return
    if key is not None:
        _WARMED.add(key)


#: the controllers :func:`warm_up` has stepped in this process, by :func:`_warm_up_key`
_WARMED: set = set()


def _warm_up_key(scn: Scenario, controller) -> tuple:
    """What decides which kernels a controller's step runs: its class, its section's type and
    switches (the blocks of eq. 8.2 on), the environment's type (numbers such as gains run
    the same kernels)."""
    switches = tuple(sorted(k for k, v in scn.controller.model_dump().items() if v is True))
    return type(controller), scn.controller.type, switches, scn.environment.type


def simulate(scn: Scenario, progress=None, live=None, phases: Phases | None = None) -> RunResult:
    """Run the scenario; stops early, keeping what was logged until then, with status
    "diverged" on NaN/Inf, an exploding constraint violation or a MuJoCo solver warning,
    and "unstable" when the StabilityMonitor finds the closed loop unstable (sustained
    current saturation, a joint through its stop, a wild contact force, growing
    oscillation).

    ``progress(k, n)`` is called after each interpreted sample and after each compiled call
    of samples (haptic_sim.compiled_loop: up to 250 of them, where no sample needs Python);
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


def _built(section: str, build, *args, **kwargs):
    """``build(*args)`` for one section of the scenario; a value the schema let through but
    the block's design cannot use (a filter pole that rounds to z = 1, an overflowing gain)
    is bad input naming the section, not a traceback."""
    try:
        return build(*args, **kwargs)
    except (ArithmeticError, ValueError) as exc:
        if isinstance(exc, ScenarioError):
            raise
        raise ScenarioError(f"{section}: cannot be simulated with these values: {type(exc).__name__}: "
                            f"{str(exc)[:200]} (bring the section's values to a physical range)") from None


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
                sim.controller, _warm_up_key(scn, sim.controller))
        fast = CompiledSamples.of(sim)  # its kernel loads (haptic_sim.compiled_loop)
    if live is not None:
        live.start(sim)
    t_wall, c_loop = time.perf_counter(), time.process_time()
    while True:
        if fast is not None and sim.k > 0:  # sample 0 interpreted: its reading is the set-up's
            stopped = fast.run()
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
    k_phys = np.rint(data[:, col["t_s"]] / dt).astype(int)
    data[:, [col[f"x_ref_{a}_m"] for a in AXES]] = x_ref(k_phys)
    F_m = data[:, [col[f"F_m_{a}_N"] for a in AXES]]
    F_d = data[:, [col[f"F_d_{a}_N"] for a in AXES]] if "F_d_x_N" in signal_names else 0.0
    data[:, [col[f"F_err_{a}_N"] for a in AXES]] = F_d - F_m
    F_d_true = data[:, [col[f"F_d_true_{a}_N"] for a in AXES]] if "F_d_x_N" in signal_names else 0.0
    data[:, [col[f"F_err_true_{a}_N"] for a in AXES]] = F_d_true - F_m
