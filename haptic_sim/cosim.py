"""The multirate co-simulation loop (DESIGN.md "Architecture"; thesis §8.1.7-8.1.8, §8.2).

Per physics step dt: the operator's hand pulls the knob through K_T, R_T (§8.1.5), the
current loops turn the held current references into motor torques (§8.1.7), MuJoCo
steps. Every Tc = n dt: the sensors sample the plant (resolvers, force sensor), the
controller computes new current references, which are held (ZOH) from the same instant,
or Tc/2 later (D/A delay) or one sample later (computation delay). The controller never
sees MuJoCo's state, only the readings.
"""
from __future__ import annotations

import gc
import math
import time
from dataclasses import dataclass, field

import mujoco
import numpy as np

from controllers.base import Reading
from controllers.impedance_baseline import ImpedanceBaseline
from controllers.passive import Passive
from controllers.virtual_wall import VirtualWall

from . import actuators as act
from .devices import simulated_device
from .devices.simulated import SimulatedDevice
from .runlog import RunLog
from .scenario import Scenario, ScenarioError
from .sensors import ForceSensor, Resolver

AXES = ("x", "y", "z")
#: the reading of a device without a force sensor
NO_FORCE = np.full(3, np.nan)
#: MuJoCo's warning counters cost about 1 us each to read: they are checked every 10
#: samples (a warning is reported within 10 ms of simulated time)
WARNING_CHECK_EVERY = 10


def build_plant(scn: Scenario) -> SimulatedDevice:
    """The scenario's device in MuJoCo, overrides applied, at its keyframe, with what the
    loop reads from it (haptic_sim.devices.simulated)."""
    return simulated_device(scn)


class IdealActuators:
    """actuators.enabled = false: torque = Kt i_ref at once (no electrical dynamics)."""

    def __init__(self, motors):
        self.Kt = np.array([m.Kt for m in motors])
        self.i_peak = np.array([m.i_peak for m in motors])
        self.current = np.zeros(len(motors))
        self.voltage = np.zeros(len(motors))

    def step(self, i_ref, omega, dt):
        self.current = np.clip(i_ref, -self.i_peak, self.i_peak)
        return self.Kt * self.current


def build_actuators(scn: Scenario, pl: SimulatedDevice):
    if not scn.actuators.enabled:
        return IdealActuators(pl.motors)
    return act.CurrentLoop(pl.motors, bandwidth_hz=np.array(pl.current_bandwidth_hz),
                           tau_v=scn.actuators.amplifier_time_constant_s)


def build_controller(scn: Scenario, environment, pl: SimulatedDevice):
    c, motors = scn.controller, pl.motors
    if c.type == "passive":
        return Passive(scn.rates.Tc, n=len(motors))
    if c.type == "virtual_wall":
        return VirtualWall(environment, Kt=motors[0].Kt, Tc=scn.rates.Tc, i_max=motors[0].i_peak, params=pl.params)
    return ImpedanceBaseline(
        environment, Kt=[m.Kt for m in motors], Tc=scn.rates.Tc, Kp=c.Kp, Ki=c.Ki, Kd=c.Kd, Tf=c.Tf,
        discretisation=c.discretisation, feedforward=c.feedforward, gravity_compensation=c.gravity_compensation,
        theta_m_ref=c.theta_m_ref, theta_m_Kp=c.theta_m_Kp, theta_m_Kd=c.theta_m_Kd,
        velocity_filter_hz=c.velocity_filter_hz, inverse_dynamics=c.inverse_dynamics,
        disturbance_observer=c.disturbance_observer, dob_T_f=c.dob_T_f, i_max=[m.i_peak for m in motors],
        params=pl.params)


def plant_columns(pl: SimulatedDevice) -> tuple[str, ...]:
    """The loop's log columns for a device: hand, knob and forces per axis, five per motor,
    the device's own columns, the constraint gap, the controller step time, and the
    device's post-run columns."""
    ks = range(1, len(pl.motors) + 1)
    return (
        "t_s",
        *(f"x_ref_{a}_m" for a in AXES), *(f"P_{a}_m" for a in AXES),
        *(f"F_op_{a}_N" for a in AXES), *(f"F_m_{a}_N" for a in AXES), *(f"F_err_{a}_N" for a in AXES),
        *(f"tau_m_{k}_Nm" for k in ks), *(f"i_ref_{k}_A" for k in ks), *(f"i_{k}_A" for k in ks),
        *(f"v_{k}_V" for k in ks), *(f"omega_mot_{k}_rad_s" for k in ks),
        *pl.columns, "eq_gap_m", "controller_step_us", *pl.post_columns,
    )


@dataclass
class RunResult:
    status: str  #: "ok" or "diverged"
    reason: str
    log: RunLog
    model: mujoco.MjModel
    wall_time_s: float
    sim_time_s: float
    motors: list = field(default_factory=list)


def simulate(scn: Scenario, progress=None) -> RunResult:
    """Run the scenario; stops early (status "diverged") on NaN/Inf, an exploding constraint
    violation or a MuJoCo solver warning, keeping what was logged until then.

    Python's garbage collector is paused during the run, as in a real-time loop: its
    pauses would otherwise land inside the 1 kHz cycle (the loop allocates little)."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        return _simulate(scn, progress)
    finally:
        if enabled:
            gc.enable()


def _simulate(scn: Scenario, progress) -> RunResult:
    pl = build_plant(scn)
    m, d = pl.model, pl.data
    Tc, dt, n_sub = scn.rates.Tc, scn.rates.dt, scn.rates.substeps
    n_samples = int(round(scn.duration / Tc))
    P0 = pl.P().copy()
    env = scn.environment.build(P0)
    motors = pl.motors
    actuators = build_actuators(scn, pl)
    resolver = Resolver(bits=scn.sensors.resolver_bits, n=len(motors))
    fs = scn.sensors.force
    force_sensor = (ForceSensor(3, noise_std=fs.noise_std_N, bias=np.asarray(fs.bias_N), bandwidth_hz=fs.bandwidth_hz,
                                Tc=Tc, seed=scn.seed) if pl.force_sensor else None)
    controller = build_controller(scn, env, pl)

    # the hand on the physics grid, evaluated once (vectorised); no operator: no hand force
    t_phys = np.arange(n_samples * n_sub + 1) * dt
    if scn.operator is not None:
        if pl.knob is None:
            raise ScenarioError(f"operator: the {scn.device.type} device has no knob to hold; set operator: null")
        hand = scn.operator.trajectory.build(P0)
        K_T, R_T = scn.operator.K_T, scn.operator.R_T
        x_ref, v_ref = hand.position(t_phys), hand.velocity(t_phys)
    else:
        K_T = R_T = 0.0
        x_ref, v_ref = np.full((t_phys.size, 3), np.nan), np.zeros((t_phys.size, 3))

    # output timing: which physics step a new output becomes active at
    delay_steps = (n_sub // 2 if scn.rates.da_delay else 0) + (n_sub if scn.rates.compute_delay else 0)
    plant = plant_columns(pl)
    columns = list(plant) + list(controller.signal_names)
    decim = scn.logging.decimation
    log = RunLog(columns, n_samples // decim + 1, m.nbody, [m.body(b).name for b in range(m.nbody)])
    n_plant, nm = len(plant), len(motors)
    # motor columns from 16: tau_m, i_ref, i, v, omega_mot; then the device's, gap, step time
    s_tau, s_iref, s_i, s_v, s_w = (slice(16 + j * nm, 16 + (j + 1) * nm) for j in range(5))
    s_dev = slice(16 + 5 * nm, 16 + 5 * nm + len(pl.columns))
    i_gap = s_dev.stop

    # readers of MuJoCo's buffers (qpos, qvel, ctrl, xfrc_applied keep their memory)
    P_now, V_now = pl.P, pl.V
    F_knob = d.xfrc_applied[pl.knob, :3] if scn.operator is not None else np.zeros(3)
    ctrl = d.ctrl
    mq, mdq = pl.motor_q, pl.motor_dq
    qv = pl.values
    bad = [int(w) for w in (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
                            mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_CNSTRFULL)]
    warn0 = [d.warning[i].number for i in bad]

    # F_op = K_T (x_ref - P) + R_T (v_ref - V) (§8.1.5), with the hand's part precomputed
    F_hand = K_T * x_ref + R_T * v_ref if scn.operator is not None else np.zeros_like(v_ref)

    def contact_force(k, out=None):
        return np.subtract(F_hand[k], K_T * P_now() + R_T * V_now(), out=out)

    F_op = np.zeros(3)

    def read(t):
        # the force sensor measures what the knob applies on the hand: -F_op (§8.1.5);
        # the sensors' output buffers are reused, so the reading keeps copies
        return Reading(t, resolver.read(mq()).copy(), force_sensor.read(-F_op).copy() if force_sensor else NO_FORCE)

    contact_force(0, out=F_op)
    reading = read(0.0)
    if force_sensor is not None:
        force_sensor.reset(reading.force - np.asarray(fs.bias_N))
        reading = read(0.0)
    controller.reset(reading)
    if hasattr(actuators, "reset"):
        actuators.reset()
        actuators.prepare(dt)
    i_hold = np.zeros(nm)
    pending: list[tuple[int, np.ndarray]] = []
    status, reason = "ok", ""
    gap_bound = scn.divergence.max_constraint_violation_m
    t_wall = time.perf_counter()
    k_phys = 0
    for k in range(n_samples + 1):
        t = k * Tc
        # ---- divergence of the plant ------------------------------------------------
        gap = pl.gap()
        if not math.isfinite(float(d.qpos.sum()) + float(d.qvel.sum())):  # NaN or Inf anywhere
            status, reason = "diverged", f"non-finite state at t = {t:.4f} s"
        elif gap > gap_bound:
            status, reason = "diverged", f"constraint violation {gap:.3e} m > {gap_bound:g} m at t = {t:.4f} s"
        elif k % WARNING_CHECK_EVERY == 0 or k == n_samples:
            for i, n0 in zip(bad, warn0):
                if d.warning[i].number > n0:
                    status, reason = "diverged", f"MuJoCo warning {mujoco.mjtWarning(i).name} at t = {t:.4f} s"
        # ---- sample and control (at t = k Tc) --------------------------------------
        step_us = float("nan")
        if status == "ok":
            if k > 0:
                contact_force(k_phys, out=F_op)
                reading = read(t)
            t0 = time.perf_counter()
            try:
                i_new = controller.step(reading)
            except (ArithmeticError, ValueError) as exc:  # e.g. its kinematics leave the workspace
                status, reason = "diverged", f"controller failed at t = {t:.4f} s: {exc}"
                i_new = i_hold
            step_us = (time.perf_counter() - t0) * 1e6
            if delay_steps:
                pending.append((k_phys + delay_steps, i_new))
            else:
                i_hold = i_new
        # ---- log ---------------------------------------------------------------------
        if k % decim == 0 or status != "ok":
            row = log.next_row()
            row[0] = t
            row[1:4] = x_ref[k_phys]
            row[4:7] = P_now()
            row[7:10] = F_op
            row[10:13] = reading.force
            sig = controller.signals()
            row[13:16] = (sig[0:3] if sig.size else 0.0) - reading.force
            row[s_tau] = d.actuator_force  # ctrl as MuJoCo applied it (clamped to C_max)
            row[s_iref] = i_hold
            row[s_i] = actuators.current
            row[s_v] = actuators.voltage
            row[s_w] = mdq()
            row[s_dev] = qv()
            row[i_gap] = gap
            row[i_gap + 1] = step_us
            row[n_plant:n_plant + sig.size] = sig
            log.store_pose(d.xpos, d.xquat)
        if status != "ok" or k == n_samples:
            break
        # ---- physics substeps ----------------------------------------------------------
        for _ in range(n_sub):
            while pending and pending[0][0] <= k_phys:
                i_hold = pending.pop(0)[1]
            contact_force(k_phys, out=F_knob)
            ctrl[:] = actuators.step(i_hold, mdq(), dt)  # MuJoCo clamps ctrl to ctrlrange (= C_max)
            mujoco.mj_step(m, d)
            k_phys += 1
        if progress is not None:
            progress(k + 1, n_samples)
    wall = time.perf_counter() - t_wall
    pl.finish(log)
    return RunResult(status, reason, log, m, wall, log.column("t_s")[-1] if log.n else 0.0, motors)
