"""The two plants in lockstep.

The master (the scenario's haptic interface, operator's hand on its knob, its impedance
controller) and the slave (haptic_sim/teleop/slave.py, the S.L.O.T.H. with probe, wrist
sensor and block, controllers/sloth_cartesian.py) are two MuJoCo models stepped side by
side at the same dt, one controller period Tc at a time. Each keeps its own actuators
(current loops, engine/actuators.py), sensors (resolvers/encoders, force sensors) and
controller, and each controller sees only its own device's readings plus what has arrived
over the channel (haptic_sim/teleop/channel.py). Two models, not one: the devices do not
touch, so one model would only couple their constraint solvers (the haptic interface's
closure and the slave's stiff contact) and their warnings; each keeps the solver settings
measured for it. The composed scene (MjSpec.attach, haptic_sim/teleop/scene.py) is for
visualisation.

Per sample k (t = k Tc), in this order:
1. both plants are checked (NaN, reset, constraint gap, MuJoCo warnings; each plant's
   instability checks, engine/stability.py StabilityMonitor) and sampled;
2. each side reads the packet the channel delivers at k (hold-last);
3. the master's impedance controller steps, its environment the master coupling (its
   F_d); the slave senses, its coupling gives the platform force, its controller the
   currents; both packets are sent;
   the coupled signals (contact force, operator force, master-slave error) are checked by
   the same mechanism (engine/stability.py SignalMonitor: bounds, oscillation about the
   trend); a run that fails any check ends ``unstable`` there, with the reason;
4. both plants advance Tc (CoSimulation.advance), outputs held (ZOH).
The log of the run joins the master's (its columns as in any run), the slave's (the same
plant columns prefixed ``s_``) and the teleoperation columns (contact force, channel,
couplings, stabiliser), row by row.
The controllers' outputs apply from the same instant (no D/A or computation delay: the
channel's delay is the one studied).
"""
from __future__ import annotations

import gc
import time
from dataclasses import dataclass

import mujoco
import numpy as np

from haptic_sim import signals as S
from haptic_sim.config.scenario import validate_scenario
from haptic_sim.controllers.cartesian_impedance import CartesianImpedance
from haptic_sim.cosim import CoSimulation, build_controller
from haptic_sim.devices.sloth.simulated import device_params
from haptic_sim.engine.stability import Signal, SignalMonitor
from haptic_sim.engine.sensors import ForceSensor
from haptic_sim.outputs.runlog import RunLog

from .channel import DelayLine
from .coupling import MasterCoupling, Mapping, SlaveCoupling
from .slave import SlavePlant

#: the teleoperation columns (besides the two plants' own)
TELEOP_COLUMNS = tuple(c for sig in S.TELEOP for c in sig.columns())


@dataclass
class TeleopResult:
    status: str  #: "ok", "unstable" or "diverged"
    reason: str
    log: RunLog
    master_model: mujoco.MjModel
    slave_model: mujoco.MjModel
    master_bodies: int
    wall_time_s: float
    sim_time_s: float
    motors: list
    slave_motors: list
    mapping: Mapping


def slave_scenario(scn):
    """The slave's own scenario: the S.L.O.T.H. with the master's rates, actuator model and
    logging, nobody on it, commanded from the teleoperation loop (its controller unused)."""
    tp = scn.teleop
    return validate_scenario({
        "name": f"{scn.name} (slave)", "duration": scn.duration, "seed": scn.seed + 1, "device": {"type": "sloth"},
        "rates": scn.rates.model_dump(mode="json"), "actuators": scn.actuators.model_dump(mode="json"),
        "sensors": {"resolver_bits": tp.slave.encoder_bits}, "operator": None, "environment": {"type": "none"},
        "controller": {"type": "passive"}, "logging": scn.logging.model_dump(mode="json"),
        "divergence": scn.divergence.model_dump(mode="json")}, f"{scn.name}: the slave")


def simulate_teleop(scn, progress=None) -> TeleopResult:
    """Run a teleoperation scenario (scn.teleop set); the garbage collector is paused as in
    :func:`haptic_sim.cosim.simulate`."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        return _simulate(scn, progress)
    finally:
        if enabled:
            gc.enable()


def _simulate(scn, progress) -> TeleopResult:
    tp = scn.teleop
    Tc = scn.rates.Tc
    # ---- the two plants ----------------------------------------------------------------------
    s_scn = slave_scenario(scn)
    sl = SlavePlant(tp.slave, scn.rates.dt, device_params(s_scn))
    slave = CoSimulation(s_scn, plant=sl)
    made = {}

    def master_controller(m_scn, environment, pl):  # the master renders the coupling's force
        made["mapping"] = mapping = Mapping(tp.mapping, pl.P().copy(), sl.P().copy())
        made["env"] = MasterCoupling(tp, mapping, Tc)
        return build_controller(m_scn, made["env"], pl)

    master = CoSimulation(scn, controller=master_controller)
    mapping, master_env = made["mapping"], made["env"]
    weight = np.array([0.0, 0.0, tp.slave.probe_mass_kg * sl.p.gravity])  # the probe's weight, known (tare)
    slave_coupling = SlaveCoupling(tp, Tc, weight)
    # the S.L.O.T.H.'s Cartesian impedance controller: K, B of L.1 through J^T with G(q); its
    # reference set each sample from the channel, its environment the rest of the coupling
    slave_ctrl = CartesianImpedance(None, K=tp.coupling.K, B=tp.coupling.B, inverse_dynamics=False, Tc=Tc,
                                    velocity_filter_hz=tp.slave.velocity_filter_hz, environment=slave_coupling,
                                    params=sl.p)
    slave.log_signals_of(slave_ctrl)
    wrist = ForceSensor(3, noise_std=tp.slave.force_noise_std_N, bandwidth_hz=tp.slave.force_bandwidth_hz, Tc=Tc,
                        seed=scn.seed + 2)

    # ---- channel: two lines, each its own seeded stream -------------------------------------
    ch = tp.channel
    back = ch.delay_s if ch.delay_back_s is None else ch.delay_back_s
    fwd = DelayLine(ch.delay_s, Tc, np.concatenate((mapping.to_slave(master.P0), np.zeros(3), [0.0])), ch.jitter_s,
                    ch.jitter, ch.loss, seed=scn.seed * 2 + 11)
    bwd = DelayLine(back, Tc, np.concatenate((sl.P().copy(), np.zeros(6), [0.0])), ch.jitter_s, ch.jitter, ch.loss,
                    seed=scn.seed * 2 + 12)
    master_env.receive(bwd.receive(0))
    slave_ctrl.reset(slave.sample())
    t_s = slave_ctrl.t  # the controller's terms at its estimate (P, P')

    extra = np.full((master.log.n_max, len(TELEOP_COLUMNS)), np.nan)
    n_extra = 0
    # instability (engine/stability.py): each plant's own checks run in its check() (current
    # saturation, stops, |F_op|); the coupled signals are checked here by the same mechanism
    dv = scn.divergence
    coupled = SignalMonitor(dv, Tc, (Signal("contact force F_e", "N", bound=dv.force_max_N),
                                     Signal("operator force F_op", "N"),  # bounded by the master's own check
                                     Signal("position error x_s - x_m", "mm", 1e3, dv.position_error_max_m, False)))
    status, reason = "ok", ""
    F_meas = np.zeros(3)
    t_wall = time.perf_counter()
    while True:
        k, t = master.k, master.t
        # ---- 1. divergence of either plant: the other side stops with it ---------------------
        for side, other, name in ((master, slave, "master"), (slave, master, "slave")):
            if side.ok and not side.check():
                other.fail(f"the {name} stopped: {side.reason}", side.status)
                side.reason = f"{name}: {side.reason}"
        if master.ok:
            # ---- 2-3. sample, receive, control, send --------------------------------------------
            try:
                master_env.receive(bwd.receive(k))
                master.control()
                fwd.send(k, master_env.packet())
                s_read = slave.sample()
                sl.settle_readings()  # the wrist sensor at t = k Tc, not at t - dt
                F_meas = weight - wrist.read(sl.wrist_force())  # the force the block applies on the probe
                x_r, v_r = slave_coupling.prepare(fwd.receive(k), F_meas)
                slave_ctrl.set_reference(x_r, v_r)
                slave.command(slave_ctrl.step(s_read))
                x_s, v_s = t_s.P, t_s.Pd
                bwd.send(k, np.concatenate((x_s, v_s, F_meas, [slave_coupling.E_in()])))
            except (ArithmeticError, ValueError) as exc:
                master.fail(f"controller failed at t = {t:.4f} s: {exc}")
            if not master.ok:
                slave.fail(master.reason)
        F_e = sl.contact_force()
        if master.ok and status == "ok":
            why = coupled.check(t, F_e, master.F_op, sl.P() - mapping.to_slave(master.P_now()))
            if why:
                status, reason = "unstable", why
                master.fail(why)
                slave.fail(why)
        # ---- log: the three parts of one row --------------------------------------------------
        logged = master.log.n
        master.record()
        slave.record()
        if master.log.n > logged:
            pm, ps = master_env.port, slave_coupling.port
            extra[n_extra] = np.concatenate([np.asarray(v, float).ravel() for v in (
                F_e, F_meas,
                slave_coupling.x_r, mapping.to_slave(master.P_now()), slave_coupling.F,
                [fwd.age(k) * 1e3 if k else 0.0, bwd.age(k) * 1e3 if k else 0.0], master_env.F_raw,
                [pm.E_in, pm.E_out, pm.E_diss, pm.W] if pm else [0.0] * 4,
                [ps.E_in, ps.E_out, ps.E_diss, ps.W] if ps else [0.0] * 4, slave_coupling.drift)])
            n_extra += 1
        if master.done:
            break
        # ---- 4. physics -------------------------------------------------------------------------
        master.advance()
        slave.advance()
        if progress is not None:
            progress(master.k, master.n_samples)
    wall = time.perf_counter() - t_wall
    m_res, s_res = master.result(wall), slave.result(wall)
    if status == "ok" and master.status != "ok":
        status, reason = master.status, master.reason
    log = _join(m_res.log, s_res.log, extra[:n_extra])
    return TeleopResult(status, reason, log, master.model, slave.model, master.model.nbody, wall,
                        log.column(S.T.column())[-1] if log.n else 0.0, master.motors, sl.motors, mapping)


def _join(m_log: RunLog, s_log: RunLog, extra: np.ndarray) -> RunLog:
    """One log of the run: the master's columns, the slave's prefixed ``s_`` (its time column
    dropped), the teleoperation columns; the poses of both models' bodies (names prefixed
    ``master/`` and ``slave/``, as in the composed scene)."""
    n = min(m_log.n, s_log.n, len(extra))
    s_cols = [c for c in s_log.columns if c != S.T.column()]
    columns = list(m_log.columns) + [S.slave_column(c) for c in s_cols] + list(TELEOP_COLUMNS)
    log = RunLog(columns, n, m_log.n_bodies + s_log.n_bodies,
                 [f"master/{b}" for b in m_log.body_names] + [f"slave/{b}" for b in s_log.body_names])
    s_idx = [s_log.index[c] for c in s_cols]
    log.data[:] = np.concatenate((m_log.data[:n], s_log.data[:n][:, s_idx], extra[:n]), axis=1)
    log.body_xpos[:] = np.concatenate((m_log.body_xpos[:n], s_log.body_xpos[:n]), axis=1)
    log.body_xquat[:] = np.concatenate((m_log.body_xquat[:n], s_log.body_xquat[:n]), axis=1)
    log.n = n
    return log
