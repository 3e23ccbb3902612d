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
import numba
import numpy as np

from controllers.base import Reading
from controllers.impedance_baseline import ImpedanceBaseline
from controllers.passive import Passive

from . import actuators as act
from .devices.haptic_interface import plant as hi_plant
from .devices.haptic_interface.params import DEFAULT as HI_PARAMS
from .paths import REPO_ROOT
from .metrics import ict_series
from .runlog import RunLog
from .scenario import Scenario, ScenarioError
from .sensors import ForceSensor, Resolver

AXES = ("x", "y", "z")
MOTORS = (1, 2, 3, 4)
#: MuJoCo's warning counters cost about 1 us each to read: they are checked every 10
#: samples (a warning is reported within 10 ms of simulated time)
WARNING_CHECK_EVERY = 10


@dataclass
class Plant:
    model: mujoco.MjModel
    data: mujoco.MjData
    idx: hi_plant.Indices
    knob: int
    ee_qadr: int
    ee_dadr: int


def build_plant(scn: Scenario) -> Plant:
    """The MuJoCo model of the scenario, overrides applied, at its keyframe."""
    path = REPO_ROOT / scn.device.model
    if not path.is_file():
        raise ScenarioError(f"device.model: {scn.device.model!r} does not exist (a path relative to the "
                            f"repository root, e.g. models/haptic_interface/scene.xml)")
    model = mujoco.MjModel.from_xml_path(str(path))
    model.opt.timestep = scn.rates.dt
    ov = scn.device.overrides
    pins = [j for j in range(model.njnt) if model.joint(j).name.startswith("pin_")]
    for j in pins:
        dof = model.jnt_dofadr[j]
        if ov.frictionloss is not None:
            model.dof_frictionloss[dof] = ov.frictionloss
        if ov.damping is not None:
            model.dof_damping[dof] = ov.damping
    ee_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "end_effector")
    if ov.payload_mass_kg:
        model.body_mass[ee_body] += ov.payload_mass_kg
    if not ov.gravity:
        model.opt.gravity[:] = 0.0
    data = mujoco.MjData(model)
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, scn.device.keyframe)
    if key < 0:
        names = [model.key(k).name for k in range(model.nkey)]
        raise ScenarioError(f"device.keyframe: {scn.device.keyframe!r} is not a keyframe of {scn.device.model}; "
                            f"allowed: {', '.join(names)}")
    mujoco.mj_resetDataKeyframe(model, data, key)
    mujoco.mj_forward(model, data)
    jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "ee_free")
    return Plant(model, data, hi_plant.Indices(model), mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "knob"),
                 int(model.jnt_qposadr[jid]), int(model.jnt_dofadr[jid]))


def motor_params(scn: Scenario) -> list[act.MotorParams]:
    """Motors 1-3 are Kollmorgen 1214, motor 4 a 1514 (§2.2), with the scenario's overrides."""
    from dataclasses import replace

    out = []
    for base, ov in ((act.KOLLMORGEN_1214, scn.actuators.kollmorgen_1214), (act.KOLLMORGEN_1514, scn.actuators.kollmorgen_1514)):
        kw = {k: v for k, v in (("Kt", ov.Kt), ("R", ov.R), ("L", ov.L), ("v_bus", ov.v_bus), ("i_peak", ov.i_peak))
              if v is not None}
        if "Kt" in kw:
            kw["Ke"] = kw["Kt"]
        out.append(replace(base, **kw))
    return [out[0], out[0], out[0], out[1]]


class IdealActuators:
    """actuators.enabled = false: torque = Kt i_ref at once (no electrical dynamics)."""

    def __init__(self, motors):
        self.Kt = np.array([m.Kt for m in motors])
        self.i_peak = np.array([m.i_peak for m in motors])
        self.current = np.zeros(4)
        self.voltage = np.zeros(4)

    def step(self, i_ref, omega, dt, out=None):
        self.current = np.clip(i_ref, -self.i_peak, self.i_peak)
        return np.multiply(self.Kt, self.current, out=out)


def build_actuators(scn: Scenario, motors):
    if not scn.actuators.enabled:
        return IdealActuators(motors)
    bw = [scn.actuators.kollmorgen_1214.current_bandwidth_hz] * 3 + [scn.actuators.kollmorgen_1514.current_bandwidth_hz]
    bw = [act.BANDWIDTH_HZ if b is None else b for b in bw]
    return act.CurrentLoop(motors, bandwidth_hz=np.array(bw))


def build_controller(scn: Scenario, environment, motors):
    c = scn.controller
    if c.type == "passive":
        return Passive(scn.rates.Tc)
    return ImpedanceBaseline(
        environment, Kt=[m.Kt for m in motors], Tc=scn.rates.Tc, Kp=c.Kp, Ki=c.Ki, Kd=c.Kd, Tf=c.Tf,
        discretisation=c.discretisation, feedforward=c.feedforward, gravity_compensation=c.gravity_compensation,
        theta_m_ref=c.theta_m_ref, theta_m_Kp=c.theta_m_Kp, theta_m_Kd=c.theta_m_Kd,
        velocity_filter_hz=c.velocity_filter_hz, inverse_dynamics=c.inverse_dynamics,
        inverse_dynamics_inertia=c.inverse_dynamics_inertia,
        disturbance_observer=c.disturbance_observer, dob_T_f=c.dob_T_f, dob_balance=c.dob_balance,
        force_control=c.force_control,
        internal_motion=c.internal_motion_params.gains() if c.internal_motion else None,
        i_max=[m.i_peak for m in motors], params=HI_PARAMS)


PLANT_COLUMNS = (
    "t_s", *(f"x_ref_{a}_m" for a in AXES),
    # the block the loop copies in one call per sample (``_PER_SAMPLE``), in this order
    *(f"P_{a}_m" for a in AXES), *(f"F_op_{a}_N" for a in AXES), *(f"F_m_{a}_N" for a in AXES),
    *(f"tau_m_{k}_Nm" for k in MOTORS), *(f"i_ref_{k}_A" for k in MOTORS), *(f"i_{k}_A" for k in MOTORS),
    *(f"v_{k}_V" for k in MOTORS), *(f"omega_mot_{k}_rad_s" for k in MOTORS),
    "theta_11_rad", "theta_12_rad", "theta_13_rad", "theta_m_rad",
    "eq_gap_m", "controller_step_us",
    # filled after the run, vectorised
    *(f"F_err_{a}_N" for a in AXES), "ict",
)
_PER_SAMPLE = slice(PLANT_COLUMNS.index("P_x_m"), PLANT_COLUMNS.index("eq_gap_m"))


@numba.njit(cache=True, nogil=True)
def _contact_force(F_hand, k, P, V, K_T, R_T, out):
    """out = F_hand[k] - K_T P - R_T V: the operator contact of eq. 8.6 with the hand's part
    F_hand = K_T x_ref + R_T v_ref precomputed on the physics grid (k its step)."""
    for a in range(3):
        out[a] = F_hand[k, a] - K_T * P[a] - R_T * V[a]


def _view(arr: np.ndarray, index: np.ndarray):
    """A cheap reader of arr[index]: a slice view when the indices are contiguous."""
    index = np.asarray(index)
    if index.size and np.all(np.diff(index) == 1):
        v = arr[index[0] : index[-1] + 1]
        return lambda: v
    return lambda: arr[index]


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
    m, d, idx = pl.model, pl.data, pl.idx
    Tc, dt, n_sub = scn.rates.Tc, scn.rates.dt, scn.rates.substeps
    n_samples = int(round(scn.duration / Tc))
    P0 = d.qpos[pl.ee_qadr : pl.ee_qadr + 3].copy()
    hand = scn.operator.trajectory.build(P0)
    env = scn.environment.build(P0)
    motors = motor_params(scn)
    actuators = build_actuators(scn, motors)
    resolver = Resolver(bits=scn.sensors.resolver_bits, n=4)
    fs = scn.sensors.force
    force_sensor = ForceSensor(3, noise_std=fs.noise_std_N, bias=np.asarray(fs.bias_N), bandwidth_hz=fs.bandwidth_hz,
                               Tc=Tc, seed=scn.seed)
    controller = build_controller(scn, env, motors)
    K_T, R_T = scn.operator.K_T, scn.operator.R_T

    # the hand on the physics grid, evaluated once (vectorised)
    t_phys = np.arange(n_samples * n_sub + 1) * dt
    x_ref, v_ref = hand.position(t_phys), hand.velocity(t_phys)

    # output timing: which physics step a new output becomes active at
    delay_steps = (n_sub // 2 if scn.rates.da_delay else 0) + (n_sub if scn.rates.compute_delay else 0)
    columns = list(PLANT_COLUMNS) + list(controller.signal_names)
    decim = scn.logging.decimation
    log = RunLog(columns, n_samples // decim + 1, m.nbody, [m.body(b).name for b in range(m.nbody)])
    n_plant = len(PLANT_COLUMNS)

    # views into MuJoCo's buffers (qpos, qvel, ctrl, xfrc_applied keep their memory)
    P_now = d.qpos[pl.ee_qadr : pl.ee_qadr + 3]
    V_now = d.qvel[pl.ee_dadr : pl.ee_dadr + 3]
    F_knob = d.xfrc_applied[pl.knob, :3]
    ctrl = d.ctrl
    mq, mdq = _view(d.qpos, idx.motor_q), _view(d.qvel, idx.motor_dq)
    qv = _view(d.qpos, idx.q)
    bad = [int(w) for w in (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
                            mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_CNSTRFULL)]
    warn0 = [d.warning[i].number for i in bad]

    # F_op = K_T (x_ref - P) + R_T (v_ref - V) (§8.1.5), with the hand's part precomputed
    F_hand = K_T * x_ref + R_T * v_ref
    F_op = np.zeros(3)

    def contact_force(k, out):
        _contact_force(F_hand, k, P_now, V_now, K_T, R_T, out)

    contact_force(0, out=F_knob)  # loads the compiled kernel before the clock starts

    def read(t):
        # the force sensor measures what the knob applies on the hand: -F_op (§8.1.5);
        # the sensors' output buffers are reused, so the reading keeps copies
        return Reading(t, resolver.read(mq()).copy(), force_sensor.read(np.negative(F_op)).copy())

    contact_force(0, out=F_op)
    reading = read(0.0)
    force_sensor.reset(reading.force - np.asarray(fs.bias_N))
    reading = read(0.0)
    controller.reset(reading)
    if hasattr(actuators, "reset"):
        actuators.reset()
        actuators.prepare(dt)
    i_hold = np.zeros(4)
    pending: list[tuple[int, np.ndarray]] = []
    status, reason = "ok", ""
    gap_bound = scn.divergence.max_constraint_violation_m
    i_gap, i_us = log.index["eq_gap_m"], log.index["controller_step_us"]
    # MuJoCo answers a bad state (NaN, huge qacc) by a warning and a reset of mjData, which
    # sets its time back to zero: a time behind the schedule flags it at once, the warning
    # counters (1 us each to read) name it
    t_reset_flag = 0.5 * dt
    t_wall = time.perf_counter()
    k_phys = 0
    for k in range(n_samples + 1):
        t = k * Tc
        # ---- divergence of the plant ------------------------------------------------
        gap = idx.connect_gap(d)
        if not math.isfinite(gap) or d.time < k_phys * dt - t_reset_flag:
            status, reason = "diverged", f"non-finite or reset state at t = {t:.4f} s"
        elif gap > gap_bound:
            status, reason = "diverged", f"constraint violation {gap:.3e} m > {gap_bound:g} m at t = {t:.4f} s"
        if status != "ok" or k % WARNING_CHECK_EVERY == 0 or k == n_samples:
            for i, n0 in zip(bad, warn0):
                if d.warning[i].number > n0:
                    status, reason = "diverged", f"MuJoCo warning {mujoco.mjtWarning(i).name} at t = {t:.4f} s"
                    break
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
                pending.append((k_phys + delay_steps, i_new.copy()))
            else:
                i_hold[:] = i_new
        # ---- log ---------------------------------------------------------------------
        if k % decim == 0 or status != "ok":
            row = log.next_row()
            row[0] = t
            np.concatenate((P_now, F_op, reading.force, d.actuator_force, i_hold, actuators.current,
                            actuators.voltage, mdq(), qv()), out=row[_PER_SAMPLE])
            row[i_gap] = gap
            row[i_us] = step_us
            sig = controller.signals()
            row[n_plant:n_plant + sig.size] = sig
            log.store_pose(d.xpos, d.xquat)
        if status != "ok" or k == n_samples:
            break
        # ---- physics substeps ----------------------------------------------------------
        for _ in range(n_sub):
            while pending and pending[0][0] <= k_phys:
                i_hold[:] = pending.pop(0)[1]
            contact_force(k_phys, out=F_knob)
            actuators.step(i_hold, mdq(), dt, out=ctrl)  # MuJoCo clamps ctrl to ctrlrange (= C_max)
            mujoco.mj_step(m, d)
            k_phys += 1
        if progress is not None:
            progress(k + 1, n_samples)
    wall = time.perf_counter() - t_wall
    _fill_derived(log, x_ref, dt, controller.signal_names)
    return RunResult(status, reason, log, m, wall, log.column("t_s")[-1] if log.n else 0.0, motors)


def _fill_derived(log: RunLog, x_ref: np.ndarray, dt: float, signal_names) -> None:
    """The columns computed after the run from what the loop logged: the hand reference
    (x_ref on the physics grid of step dt), the force error F_d - F_m (F_d = 0 for a
    controller without one) and the ICT."""
    col, data = log.index, log.data[: log.n]
    k_phys = np.rint(data[:, col["t_s"]] / dt).astype(int)
    data[:, [col[f"x_ref_{a}_m"] for a in AXES]] = x_ref[k_phys]
    F_m = data[:, [col[f"F_m_{a}_N"] for a in AXES]]
    F_d = data[:, [col[f"F_d_{a}_N"] for a in AXES]] if "F_d_x_N" in signal_names else 0.0
    data[:, [col[f"F_err_{a}_N"] for a in AXES]] = F_d - F_m
    data[:, col["ict"]] = ict_series(log)
