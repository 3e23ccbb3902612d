"""The motor torques of the redundancy study (ch. 5 inverse dynamics, dynamics.py) against
MuJoCo's inverse dynamics (mj_inverse) on the MJCF model along a study trajectory
(plant.InverseDynamics, indices.mujoco_torque_difference).

Tolerance: 1e-5 of the trajectory's peak motor torque. The plant's rods also spin about their
own axes, which the thesis' point masses do not (~1e-5 of H, tests/test_hi_dynamics.py), and
the dependent joints' rates come from centred differences of the closures (O(h^2), h = 1e-4);
measured along the trajectories of the study: 1e-10..1e-7 N m."""
import numpy as np

from haptic_sim.batch.redundancy import indices as I
from haptic_sim.batch.redundancy.study import integrate, row
from haptic_sim.batch.redundancy.trajectories import TRAJECTORIES


def test_study_torques_match_mujoco_inverse_dynamics():
    motion = integrate(4, TRAJECTORIES["sine_fast_5hz"], 1e-3)
    q, qd, qdd = I.joint_rates(motion.q, motion.dt)
    tau, _ = I.motor_series(q, qd, qdd)
    peak = np.abs(tau).max()
    diff = I.mujoco_torque_difference(q, qd, qdd, tau, samples=40)
    print(f"\nmax |C_m,mujoco - C_m| = {diff:.2e} N m of a peak {peak:.3f} N m")
    assert diff < 1e-5 * peak
    # the check sees the inertial terms: at the peak acceleration they are far above the bound
    k = int(np.argmax(np.abs(qdd).max(axis=1)))
    tau_static, _ = I.motor_series(q[k:k + 1], qd[k:k + 1], np.zeros((1, 4)))
    assert np.abs(tau[k] - tau_static[0]).max() > 1e4 * 1e-5 * peak


def test_rows_carry_the_cross_check():
    r = row(4, "sine_fast_5hz")
    assert r["status"] == "ok" and 0.0 <= r["tau_mujoco_max_diff_Nm"] < 1e-5 * max(r["cmax_Nm"])
