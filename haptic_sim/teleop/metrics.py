"""metrics.json of a teleoperation run, computed from its log.

Signals (all true plant values, not the controllers' estimates, so that the metrics judge
the system): the operator's felt force F_h = -F_op (the force the knob applies on the hand,
eq. 8.6), the contact force F_e (the block on the probe, MuJoCo's contact force), the slave's
wrist point P_s and the master's knob mapped to slave coordinates x_m' = M.1(P).

- position error e = P_s - x_m' (max and RMS of |e|) in free motion (|F_e| below the contact
  threshold) and in contact;
- force reflection in contact: the error F_h - k_f F_e (max, RMS of its norm) and the
  least-squares ratio  r = sum F_h . F_e / (k_f sum |F_e|^2)  (1: the operator feels what the
  probe feels);
- transparency: the stiffness felt, the slope of F_h,z against the master's mapped position
  z, against the environment's, the slope of F_e,z against the probe's z, both fitted over
  the settled contact samples (in contact for SETTLE_S without a break: the impact's
  transient is not an impedance); and in free motion the largest |F_h| (what the operator feels of the
  two robots and the coupling when nothing is touched: 0 for a transparent teleoperator);
- the stabiliser's energies (J): dissipated at each port, and the observers' minima;
- stability: status and reason (haptic_sim/engine/stability.py, checked in the loop), largest forces.
"""
from __future__ import annotations

import numpy as np

from haptic_sim import signals as S
from haptic_sim.outputs.metrics import guarded

#: contact samples count as settled (for the transparency fit) after this long in contact [s]
SETTLE_S = 0.1


def _vec(log, signal: S.Signal, slave: bool = False):
    """The (n, 3) series of a per-axis signal (``slave``: the slave's)."""
    return np.stack([log.column(S.slave_column(c) if slave else c) for c in signal.columns()], axis=1)


def _stats(x):
    x = np.asarray(x, float)
    if x.size == 0:
        return {"max": None, "rms": None}
    return {"max": float(np.max(x)), "rms": float(np.sqrt(np.mean(x**2)))}


def _slope(x, y):
    if x.size < 10 or np.ptp(x) < 1e-6:
        return None
    return float(np.polyfit(x, y, 1)[0])


def _settled(flags: np.ndarray, n: int) -> np.ndarray:
    """flags that have been True for at least the n previous samples too."""
    run = np.zeros(flags.size, dtype=int)
    count = 0
    for k, f in enumerate(flags):
        count = count + 1 if f else 0
        run[k] = count
    return run > n


def compute(result, scenario) -> dict:
    """The metrics of a teleoperation run (haptic_sim.outputs.metrics.guarded: ``diverged``
    where they cannot be computed or are not finite)."""
    return guarded(_compute, result, scenario)


def _compute(result, scenario) -> dict:
    log, tp = result.log, scenario.teleop
    k_f = tp.mapping.force_scale
    F_h = -_vec(log, S.F_OP)
    F_e = _vec(log, S.F_E)
    e = _vec(log, S.P, slave=True) - _vec(log, S.X_M_MAP)
    e_n = np.linalg.norm(e, axis=1)
    contact = np.linalg.norm(F_e, axis=1) >= tp.contact_threshold_N
    free = ~contact
    err = np.linalg.norm(F_h - k_f * F_e, axis=1)
    den = float(np.sum(F_e[contact] ** 2))
    ratio = float(np.sum(F_h[contact] * F_e[contact]) / (k_f * den)) if den > 0 else None
    tip_z = log.column(S.slave_column(S.P.column("z"))) - tp.slave.probe_length_m
    x_map_z = log.column(S.X_M_MAP.column("z"))
    # the stiffnesses as positive numbers: pressing down (z decreasing) raises F_z
    settled = _settled(contact, int(round(SETTLE_S / (log.column(S.T.column())[1] - log.column(S.T.column())[0]))) if log.n > 1 else 1)
    K_felt = _slope(x_map_z[settled], F_h[settled, 2])
    K_env = _slope(tip_z[settled], F_e[settled, 2])
    K_felt = -K_felt if K_felt is not None else None
    K_env = -K_env if K_env is not None else None
    E = {k: float(log.column(sig.column())[-1]) for k, sig in (
        ("dissipated_master_J", S.E_DISS_MASTER), ("dissipated_slave_J", S.E_DISS_SLAVE),
        ("in_master_J", S.E_IN_MASTER), ("out_master_J", S.E_OUT_MASTER),
        ("in_slave_J", S.E_IN_SLAVE), ("out_slave_J", S.E_OUT_SLAVE))}
    E["dissipated_J"] = E["dissipated_master_J"] + E["dissipated_slave_J"]
    E["observer_min_master_J"] = float(np.min(log.column(S.W_MASTER.column())))
    E["observer_min_slave_J"] = float(np.min(log.column(S.W_SLAVE.column())))
    return {
        "scenario": scenario.name,
        "status": result.status,
        "reason": result.reason,
        "architecture": tp.architecture,
        "stabiliser": tp.stabiliser.type,
        "delay_one_way_s": tp.channel.delay_s,
        "sim_time_s": float(result.sim_time_s),
        "wall_time_s": float(result.wall_time_s),
        "realtime_factor": float(result.sim_time_s / result.wall_time_s) if result.wall_time_s > 0 else None,
        "samples": int(log.n),
        "contact_samples": int(np.count_nonzero(contact)),
        "position_error_free_m": _stats(e_n[free]),
        "position_error_contact_m": _stats(e_n[contact]),
        "force_error_contact_N": _stats(err[contact]),
        "force_ratio_contact": ratio,
        "contact_force_max_N": float(np.max(np.linalg.norm(F_e, axis=1))) if log.n else None,
        "operator_force_max_N": float(np.max(np.linalg.norm(F_h, axis=1))) if log.n else None,
        "felt_force_free_max_N": _stats(np.linalg.norm(F_h[free], axis=1))["max"],
        "transparency": {"stiffness_felt_N_per_m": K_felt, "stiffness_environment_N_per_m": K_env,
                         "ratio": (K_felt / K_env) if K_felt is not None and K_env else None},
        "stabiliser_energy": E,
        "constraint_violation_max_m": {"master": float(np.max(log.column(S.EQ_GAP.column()))),
                                       "slave": float(np.max(log.column(S.slave_column(S.EQ_GAP.column()))))},
        "slave_motor_torque_max_Nm": [float(np.max(np.abs(log.column(S.slave_column(c)))))
                                      for c in S.TAU_M.columns(len(result.slave_motors))],
        "slave_motor_torque_peak_Nm": [m.C_max for m in result.slave_motors],
        "master_motor_torque_max_Nm": [float(np.max(np.abs(log.column(c)))) for c in S.TAU_M.columns(len(result.motors))],
        "master_motor_torque_peak_Nm": [m.C_max for m in result.motors],
    }
