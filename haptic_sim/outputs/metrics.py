"""Headline figures of a run (metrics.json), computed from its log: :func:`compute` for a
run of one plant; :func:`guarded` is the contract every run kind's metrics keep (a
teleoperation run's are haptic_sim.teleop.metrics')."""
from __future__ import annotations

import numpy as np

from haptic_sim import signals as S
from haptic_sim.signals import AXES


def _force_stats(log, force: S.Signal) -> tuple[dict | None, dict | None]:
    """(max |.|, RMS) of a per-axis ``force`` along each axis and of its norm,
    each {"x", "y", "z", "norm"}; (None, None) where the quantity does not exist: no such
    column, or a column that is NaN throughout (a device without a force sensor). One pass
    over the four series (a series at a time: each reduction sums as NumPy does a 1-D one)."""
    if force.column("x") not in log.index:
        return None, None
    cols = log.data[: log.n, [log.index[c] for c in force.columns()]].T  # (3, n)
    if cols.size and np.isnan(cols).all():
        return None, None
    keys = (*AXES, "norm")
    if not cols.size:
        return dict.fromkeys(keys, float("nan")), dict.fromkeys(keys, float("nan"))
    series = np.empty((4, cols.shape[1]))  # x, y, z and |F| (as np.linalg.norm(axis=1))
    series[:3] = cols
    series[3] = np.sqrt(np.square(cols).sum(axis=0))
    peak = np.max(np.abs(series), axis=1)
    rms = np.sqrt(np.mean(np.square(series), axis=1))
    return dict(zip(keys, map(float, peak))), dict(zip(keys, map(float, rms)))


def _max_abs(x):
    return float(np.max(np.abs(x))) if x.size else float("nan")


def _rms(x):
    return float(np.sqrt(np.mean(x**2))) if x.size else float("nan")


def non_finite(data, prefix: str = "") -> list[str]:
    """Dotted paths of the NaN and infinite numbers in nested metrics (None is "does not
    apply" and passes)."""
    if isinstance(data, dict):
        return [p for k, v in data.items() for p in non_finite(v, f"{prefix}.{k}" if prefix else str(k))]
    if isinstance(data, (list, tuple)):
        return [p for i, v in enumerate(data) for p in non_finite(v, f"{prefix}.{i}")]
    if isinstance(data, (float, np.floating)) and not np.isfinite(data):
        return [prefix]
    return []


def compute(result, scenario) -> dict:
    """The metrics of a run of one plant (:func:`guarded`)."""
    if scenario.teleop is not None:
        raise ValueError(f"scenario {scenario.name!r} is a teleoperation run: haptic_sim.teleop.metrics.compute "
                         "computes its metrics")
    return guarded(_compute, result, scenario)


def guarded(of_run, result, scenario) -> dict:
    """``of_run(result, scenario)``, the metrics of a run, kept to their contract: a run whose
    log the metrics cannot digest (an exception on a wild state) or whose metrics are not
    all finite numbers is ``diverged`` with the reason; a status ``ok`` always comes with
    finite metrics (docs/robustness.md)."""
    try:
        with np.errstate(all="ignore"):
            m = of_run(result, scenario)
    except (ArithmeticError, ValueError) as exc:  # np.linalg.LinAlgError is a ValueError
        return {"scenario": scenario.name, "status": "diverged",
                "reason": f"metrics failed on the logged state: {type(exc).__name__}: {str(exc)[:200]}"
                          + (f" (after {result.reason})" if result.reason else ""),
                "sim_time_s": float(result.sim_time_s), "wall_time_s": float(result.wall_time_s),
                "samples": int(result.log.n), "mujoco_warnings": list(getattr(result, "mujoco_warnings", []))}
    bad = non_finite(m)
    if bad and m["status"] == "ok":
        m["status"] = "diverged"
        m["reason"] = f"non-finite metrics: {', '.join(bad[:4])}{' ...' if len(bad) > 4 else ''}"
    return m


def _compute(result, scenario) -> dict:
    log = result.log
    motors = result.motors
    n = len(motors)
    tau, omega = _per_motor(log, S.TAU_M, n), _per_motor(log, S.OMEGA_MOT, n)
    # the haptic interface's device fills the ICT after the run (its simulated.ict_series)
    ict = log.column(S.ICT.column()) if S.ICT.column() in log.index else np.full(log.n, np.nan)
    step = log.column(S.CONTROLLER_STEP.column())[1:]  # the first call includes warm-up
    step = step[np.isfinite(step)]
    theta_m = log.column(S.THETA_M.column()) if S.THETA_M.column() in log.index else None
    err, err_true, measured = (_force_stats(log, f) for f in (S.F_ERR, S.F_ERR_TRUE, S.F_M))
    return {
        "scenario": scenario.name,
        "status": result.status,
        "reason": result.reason,
        "sim_time_s": float(result.sim_time_s),
        "wall_time_s": float(result.wall_time_s),
        "realtime_factor": float(result.sim_time_s / result.wall_time_s) if result.wall_time_s > 0 else None,
        "force_error_max_N": err[0],
        "force_error_rms_N": err[1],
        "force_error_true_max_N": err_true[0],
        "force_error_true_rms_N": err_true[1],
        "force_measured_max_N": measured[0],
        "force_measured_rms_N": measured[1],
        "force_desired_max_N": _force_stats(log, S.F_D)[0],
        "motor_torque_rms_Nm": [_rms(tau[:, k]) for k in range(n)],
        "motor_torque_max_Nm": [_max_abs(tau[:, k]) for k in range(n)],
        "motor_torque_nominal_Nm": [m.C_nom for m in motors],
        "motor_torque_peak_Nm": [m.C_max for m in motors],
        "motor_speed_max_rpm": [_max_abs(omega[:, k]) * 60 / (2 * np.pi) for k in range(n)],
        "motor_speed_rated_rpm": [m.speed_max_rpm for m in motors],
        "ict_min": float(np.nanmin(ict)) if np.isfinite(ict).any() else None,
        "ict_mean": float(np.nanmean(ict)) if np.isfinite(ict).any() else None,
        "theta_m_range_deg": (None if theta_m is None else
                              [float(np.degrees(np.min(theta_m))), float(np.degrees(np.max(theta_m)))]),
        "constraint_violation_max_m": _max_abs(log.column(S.EQ_GAP.column())),
        S.CONTROLLER_STEP.column(): {"p50": float(np.percentile(step, 50)) if step.size else None,
                                    "p99": float(np.percentile(step, 99)) if step.size else None},
        "samples": int(log.n),
        "mujoco_warnings": list(getattr(result, "mujoco_warnings", [])),
        **tracking_metrics(log, motors),
    }


def _per_motor(log, signal: S.Signal, n: int) -> np.ndarray:
    """The (samples, n) series of a per-motor signal."""
    return np.stack([log.column(c) for c in signal.columns(n)], axis=1)


def tracking_metrics(log, motors) -> dict:
    """For a position-controlled device (a log with the tracking error ``track_err_m``, e.g.
    the S.L.O.T.H.): the platform tracking error, the platform tilt and whether the duty is
    within the motors' ratings (RMS torque <= the continuous C_nom, peak <= C_max, speed <=
    the catalogue's speed_max_rpm). Empty for other devices."""
    track_err = S.TRACK_ERR.column()
    if track_err not in log.index or not np.isfinite(log.column(track_err)).any():
        return {}
    n = len(motors)
    tau, omega = _per_motor(log, S.TAU_M, n), _per_motor(log, S.OMEGA_MOT, n)
    rms, peak = np.sqrt(np.mean(tau**2, axis=0)), np.max(np.abs(tau), axis=0)
    rpm = np.max(np.abs(omega), axis=0) * 60 / (2 * np.pi)
    err = log.column(track_err)
    return {
        "tracking_error_max_m": _max_abs(err),
        "tracking_error_rms_m": _rms(err),
        "tracking_error_axes_max_m": {a: _max_abs(log.column(S.TRACK_ERR_AXES.column(a))) for a in AXES},
        "tilt_max_rad": _max_abs(log.column(S.TILT.column())) if S.TILT.column() in log.index else None,
        "within_ratings": bool(np.all(rms <= [m.C_nom for m in motors]) and np.all(peak <= [m.C_max for m in motors])
                               and np.all(rpm <= [m.speed_max_rpm for m in motors])),
    }
