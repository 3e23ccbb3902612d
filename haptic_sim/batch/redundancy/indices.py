"""The indices of the ch. 4 comparison (§4.7.1-4.7.4; REDUNDANCY.md §4.2) from an integrated
joint motion (study.Motion).

Every method's q(t) is differentiated by the same scheme (REDUNDANCY.md §4.2, [S]): the
centred differences q_dot_k = (q_{k+1} - q_{k-1}) / 2 dt and q_ddot_k = (q_{k+1} - 2 q_k +
q_{k-1}) / dt^2 at the interior samples. For the acceleration level (semi-implicit Euler,
study.py) the second difference is exactly the q_ddot_k the method commanded. Then at each
interior sample:

- ICT(t) = sigma_min/sigma_max of J(q) (4.34, A.27);
- the motor torques C_m = T^-1 (H q_ddot + C q_dot + G) of the ch. 5 inverse dynamics
  (dynamics.py, eq. 5.26-5.37), no external force;
- the motor speeds omega_mot = T_v q_dot (3.29, 3.33, 3.37).

and over the samples: ICT mean and standard deviation; CRMS_i = sqrt(mean C_m,i^2) (the
rectangle rule of (1/T) int C^2 dt on the uniform grid); CMAX_i = max |C_m,i|; WMAX_i = max
|omega_mot,i| 60/(2 pi) [rpm]; the range of theta_m [deg].
"""
from __future__ import annotations

import numpy as np

from haptic_sim.devices.haptic_interface import dynamics as D
from haptic_sim.devices.haptic_interface import redundancy_kernels as red_kern
from haptic_sim.devices.haptic_interface import transmission as tr
from haptic_sim.devices.haptic_interface.constants import consts
from haptic_sim.devices.haptic_interface.params import DEFAULT, HapticInterfaceParams

RPM = 60.0 / (2.0 * np.pi)
#: the motor limits of Fig. 2.10 (REDUNDANCY.md §1.7): motors 1-3 (Kollmorgen 1214), motor 4 (1514)
C_NOM_NM = (0.311, 0.311, 0.311, 0.386)
C_MAX_NM = (1.99, 1.99, 1.99, 2.85)
W_MAX_RPM = (6230.0, 6230.0, 6230.0, 3570.0)


#: the indices of a row that the step convergence is judged on
INDEX_KEYS = ("ict_mean", "ict_std", "crms_Nm", "cmax_Nm", "wmax_rpm", "theta_m_range_deg")


def relative_change(row: dict, finer: dict) -> dict[str, float]:
    """The largest relative change |a - b| / |b| of each index (over its components) from ``row``
    to ``finer`` (the same method and trajectory at half the step)."""
    return {k: float(np.max(np.abs(np.subtract(row[k], finer[k])) / np.abs(finer[k]))) for k in INDEX_KEYS}


def joint_rates(q: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(q, q_dot, q_ddot) at the interior samples by the centred differences."""
    return q[1:-1], (q[2:] - q[:-2]) / (2 * dt), (q[2:] - 2 * q[1:-1] + q[:-2]) / dt**2


def motor_series(q, qd, qdd, p: HapticInterfaceParams = DEFAULT) -> tuple[np.ndarray, np.ndarray]:
    """(C_m (N, 4) [N m], omega_mot (N, 4) [rad/s]) along the motion."""
    tau, omega = np.empty_like(q), np.empty_like(q)
    for k in range(q.shape[0]):
        dyn = D.terms(q[k], qd[k], p)
        tau[k] = tr.motor_torques(dyn.inverse_dynamics(qdd[k]), q[k], p)
        omega[k] = dyn.Tv @ qd[k]
    return tau, omega


def ict_series(q: np.ndarray, p: HapticInterfaceParams = DEFAULT) -> np.ndarray:
    out = np.empty(q.shape[0])
    red_kern.ict_along(np.ascontiguousarray(q), consts(p), out)
    return out


def indices(motion, p: HapticInterfaceParams = DEFAULT) -> dict:
    """The row of §4.7's indices for ``motion`` (study.Motion); NaN where it is not 'ok'."""
    row = {"method": motion.method, "trajectory": motion.trajectory, "status": motion.status, "dt_s": motion.dt}
    if motion.status != "ok" or motion.q.shape[0] < 3:
        nan4 = [float("nan")] * 4
        return {**row, "reason": motion.reason, "ict_mean": float("nan"), "ict_std": float("nan"),
                "crms_Nm": nan4, "cmax_Nm": nan4, "wmax_rpm": nan4, "theta_m_range_deg": [float("nan")] * 2,
                "ee_error_max_m": float("nan")}
    q, qd, qdd = joint_rates(motion.q, motion.dt)
    ict = ict_series(q, p)
    tau, omega = motor_series(q, qd, qdd, p)
    th = np.degrees(q[:, 3])
    return {**row, "reason": "", "ict_mean": float(ict.mean()), "ict_std": float(ict.std()),
            "crms_Nm": np.sqrt(np.mean(tau**2, axis=0)).tolist(), "cmax_Nm": np.abs(tau).max(axis=0).tolist(),
            "wmax_rpm": (np.abs(omega).max(axis=0) * RPM).tolist(),
            "theta_m_range_deg": [float(th.min()), float(th.max())],
            "ee_error_max_m": float(np.linalg.norm(motion.P - motion.s, axis=1).max())}
