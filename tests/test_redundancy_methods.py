"""The nine redundancy methods of ch. 4 (controllers/redundancy_methods.py) in the offline
study (haptic_sim/batch/redundancy): the §4.8 test, each method's defining property, and the
indices against independent computations."""
import numpy as np
import pytest

from haptic_sim.batch.redundancy import indices as I
from haptic_sim.batch.redundancy import study as S
from haptic_sim.batch.redundancy import trajectories as T
from haptic_sim.controllers import redundancy_methods as RM
from haptic_sim.controllers.internal_motion import G1_of
from haptic_sim.devices.haptic_interface import dexterity as X
from haptic_sim.devices.haptic_interface import dynamics as D
from haptic_sim.devices.haptic_interface import kinematics as K
from haptic_sim.devices.haptic_interface import redundancy as R
from haptic_sim.devices.haptic_interface import transmission as tr

Q48 = np.array([1.18, 1.18, 1.18, 0.509])
P48 = K.forward(Q48)  # [0, 0, 0.5115] m
DT = 1e-3
#: the best ICT on the self-motion through P48 inside the working range, at its 25 deg end
ICT_BEST = 0.923


@pytest.fixture(scope="module")
def held():
    """Each method on the §4.8 test: the end-effector held at P48 from Q48 for 1.12 s."""
    return {m: S.integrate(m, T.still(P48, 1.12), DT, q0=Q48) for m in range(1, 10)}


@pytest.mark.parametrize("method", range(1, 10))
def test_the_self_motion_keeps_the_end_effector_fixed(held, method):
    mo = held[method]
    assert mo.status == "ok", mo.reason
    assert np.linalg.norm(mo.P - P48, axis=1).max() < 1e-6


@pytest.mark.parametrize("method", [1, 4, 7, 9])
def test_48_the_ict_methods_climb_from_070_to_092_within_about_a_second(held, method):
    """§4.8: from ICT 0.70 the ICT ascent (methods 1, 4, 7; 9 with G1 = 0, its default here being
    the spectrum of a still hand, which reads 0) reaches the best ICT for that P, 0.923 at the
    theta_m = 25 deg end of the working range, by 1.1 s, and theta_m never goes below 25 deg."""
    mo = held[method]
    ict = I.ict_series(mo.q)
    assert ict[0] == pytest.approx(0.704, abs=1e-3)
    late = mo.t >= 1.1
    assert np.all(np.abs(ict[late] - ICT_BEST) < 5e-3)
    assert np.degrees(mo.q[:, 3]).min() > 25.0 - 0.05


def test_method_9_still_hand_is_method_7():
    """G1 = 0 makes G3 = 0 (4.74) and method 9 the ICT ascent of method 7 (4.75, 4.77): on the
    §4.8 test the spectrum of a still hand reads 0 (to the round-off of the CLIK's acceleration),
    so the two give the same motion."""
    a = S.integrate(7, T.still(P48, 0.3), DT, q0=Q48)
    b = S.integrate(9, T.still(P48, 0.3), DT, q0=Q48)
    assert np.abs(b.signals[:, 0]).max() < 1e-12
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-10)


def test_method_1_raises_the_ict_faster_than_no_null_motion(held):
    """k0 = 0 (no null-space motion) keeps theta_m and the ICT where they start."""
    still = S.integrate(1, T.still(P48, 0.5), DT, q0=Q48, params=RM.VelocityLevelParams(k0=0.0))
    ict0 = I.ict_series(still.q)
    ict1 = I.ict_series(held[1].q[: ict0.size])
    assert np.abs(ict0 - ict0[0]).max() < 1e-6
    assert np.all(ict1[100:] > ict0[100:] + 1e-3)


@pytest.mark.parametrize("method, kind", [(2, X.ICT_DELTA), (3, X.KIM_KHOSLA), (5, X.ICT_DELTA),
                                          (6, X.KIM_KHOSLA)])
def test_each_gradient_method_raises_its_own_index(held, method, kind):
    """Methods 2 and 5 climb 1/cond(J_delta) (4.47), which grows with theta_m from the §4.8 pose
    (the opposite way from the full J's ICT), methods 3 and 6 the Kim-Khosla index (4.48)."""
    mo = held[method]
    w = np.array([X.value(q, kind) for q in mo.q[::100]])
    assert np.all(np.diff(w) > -1e-9)
    assert w[-1] > w[0] + 1e-2


def test_per_component_saturation_before_the_projection_turns_the_ascent():
    """Why the methods clamp the projected rate: at the §4.8 start grad w = [-0.15 x 3, -1.76]
    and the self-motion that raises the ICT lowers theta_m; clamped per component at 0.1 before
    P (A-11's reading of 4.46), the vector's projection raises it instead."""
    J = K.jacobian(Q48)
    _, Pn = RM.pinv_and_projector(J)
    g = X.gradient(Q48, X.ICT)
    assert (Pn @ g)[3] < 0
    assert (Pn @ np.clip(g, -0.1, 0.1))[3] > 0


def test_position_level_keeps_the_end_effector_on_the_trajectory():
    """Reading B of 4.49: the Newton-Raphson from the seeded null-space step meets eps = 1e-9 m
    at every sample, on a moving trajectory too."""
    mo = S.integrate(4, T.TRAJECTORIES["sine_fast_5hz"], DT)
    assert mo.status == "ok"
    assert np.linalg.norm(mo.P - mo.s, axis=1).max() <= 1e-9


@pytest.mark.parametrize("method", [4, 5, 6])
def test_reading_a_keeps_the_end_effector_fixed_and_climbs(method):
    """Reading A of 4.49 (q = q_NR + P q_0, then the NR): on the §4.8 hold the end-effector stays
    within 1e-6 m and the index climbs as with reading B (methods 4, 5, 6: ICT of J, of J_delta,
    Kim-Khosla); method 4 to the best ICT at the 25 deg bound, as with reading B, later (by 1.5 s,
    not 1.1 s): rho is measured along the tangent at q_NR, and the self-motion covers less."""
    a = S.integrate(method, T.still(P48, 1.6), DT, q0=Q48, params=RM.PositionLevelParams(reading="A"))
    assert a.status == "ok", a.reason
    assert np.linalg.norm(a.P - P48, axis=1).max() < 1e-6
    kind = {4: X.ICT, 5: X.ICT_DELTA, 6: X.KIM_KHOSLA}[method]
    w = np.array([X.value(q, kind) for q in a.q[::100]])
    assert np.all(np.diff(w) > -1e-9)
    assert w[-1] > w[0] + 1e-2
    if method == 4:
        assert w[-1] == pytest.approx(ICT_BEST, abs=5e-3)
        assert np.degrees(a.q[:, 3]).min() > 25.0 - 0.05


def test_reading_a_without_its_last_newton_raphson_leaves_the_constraint_at_second_order():
    """The literal sum q_NR + P q_0 (P a tangent at q_NR) moves the end-effector by O(rho^2): the
    error quadruples when rho doubles, which is why reading A ends with a NR."""
    J = K.jacobian(Q48)
    n = -np.linalg.solve(J[:, :3], J[:, 3])
    errs = [np.linalg.norm(K.forward(Q48 + rho * np.append(n, 1.0)) - P48) for rho in (0.01, 0.02)]
    assert errs[0] > 1e-6
    assert errs[1] / errs[0] == pytest.approx(4.0, rel=0.05)


def test_an_unknown_reading_names_the_field():
    with pytest.raises(ValueError, match="reading"):
        RM.PositionLevelParams(reading="C")


def _torque_norm(mo):
    q, qd, qdd = I.joint_rates(mo.q, mo.dt)
    tau, _ = I.motor_series(q, qd, qdd)
    return np.linalg.norm(tau, axis=1)


def test_method_8_needs_less_torque_than_method_7():
    """Method 8 minimises the motor-torque norm (4.62-4.64), method 7 the ICT (4.59): on the
    5 Hz sinusoid of ch. 8 the mean norm of the motor torques is lower with method 8."""
    traj = T.Trajectory("sine_5hz_short", "sine", 1.2, amplitude=0.01, frequency=5.0, ramp=0.5)
    n7 = _torque_norm(S.integrate(7, traj, DT))
    n8 = _torque_norm(S.integrate(8, traj, DT))
    assert n8.mean() < 0.95 * n7.mean()


def test_method_9_switches_with_the_spectral_centroid():
    """eq. 4.70-4.72: once the 1.024 s window is full of the 5 Hz motion the centroid of the z
    acceleration reads about 5 Hz and G1 = G1_of(f_bar) with f_cambio = 10 Hz (the in-loop law's
    default), about 0.5, where the still hand of §4.8 reads G1 = 0."""
    traj = T.Trajectory("sine_5hz_long", "sine", 1.6, amplitude=0.01, frequency=5.0, ramp=0.3)
    mo = S.integrate(9, traj, DT)
    names = RM.AccelerationLevel.signal_names
    G1, fz = mo.signals[:, names.index("G1")], mo.signals[:, names.index("fbar_z_Hz")]
    late = mo.t > 1.4
    assert np.all(np.abs(fz[late] - 5.0) < 0.5)
    np.testing.assert_allclose(G1[late], [G1_of(f, 10.0) for f in fz[late]], rtol=1e-12)
    assert 0.3 < G1[late].mean() < 0.7


# ------------------------------------------------------------------ the indices
@pytest.fixture(scope="module")
def moving():
    traj = T.Trajectory("sine_5hz_short", "sine", 0.4, amplitude=0.01, frequency=5.0, ramp=0.2)
    mo = S.integrate(7, traj, DT)
    return mo, I.indices(mo)


def test_ict_index_against_an_svd(moving):
    mo, row = moving
    q = mo.q[1:-1]
    ict = []
    for qk in q:
        s = np.linalg.svd(K.jacobian(qk), compute_uv=False)
        ict.append(s[-1] / s[0])
    assert row["ict_mean"] == pytest.approx(np.mean(ict), abs=1e-9)
    assert row["ict_std"] == pytest.approx(np.std(ict), abs=1e-9)


def test_torque_indices_against_the_multiplier_route_and_the_trapezoid(moving):
    """The motor torques of the index against the thesis' own route to the joint torques (Tsai's
    multipliers, 5.26-5.29, independent of H, C q_dot, G) and (5.33-5.36) at every 10th sample,
    to round-off; CRMS against the mean square by the trapezoidal rule, to 5e-3 (the rectangle
    rule's mean over N samples and the trapezoid's integral over (N - 1) dt differ by the end
    samples' weight, ~1/N); CMAX as the largest |C_m|."""
    mo, row = moving
    q, qd, qdd = I.joint_rates(mo.q, mo.dt)
    tau, _ = I.motor_series(q, qd, qdd)
    for k in range(0, q.shape[0], 10):
        Q, _ = D.inverse_dynamics_multipliers(q[k], qd[k], qdd[k])
        np.testing.assert_allclose(tau[k], tr.motor_torques(Q, q[k]), rtol=1e-9, atol=1e-12)
    T_len = (tau.shape[0] - 1) * mo.dt
    np.testing.assert_allclose(row["crms_Nm"], np.sqrt(np.trapezoid(tau**2, dx=mo.dt, axis=0) / T_len), rtol=5e-3)
    np.testing.assert_allclose(row["cmax_Nm"], np.abs(tau).max(axis=0), rtol=1e-12)


def test_speed_and_range_indices_against_the_motor_angles(moving):
    """WMAX from the motor angles of 3.30, 3.35 (transmission.motor_angles) differentiated in
    time, instead of T_v q_dot: agreement to the O(dt^2) of the differences; theta_m's range
    from q itself."""
    mo, row = moving
    th = np.array([tr.motor_angles(qk) for qk in mo.q])
    w = np.abs((th[2:] - th[:-2]) / (2 * mo.dt)).max(axis=0) * 60 / (2 * np.pi)
    np.testing.assert_allclose(row["wmax_rpm"], w, rtol=1e-3)
    tm = np.degrees(mo.q[1:-1, 3])
    assert row["theta_m_range_deg"] == pytest.approx([tm.min(), tm.max()], abs=1e-12)


def test_row_has_the_contract_fields():
    row = I.indices(S.integrate(4, T.still(P48, 0.05), DT, q0=Q48))
    for key in ("method", "trajectory", "status", "ict_mean", "ict_std", "crms_Nm", "cmax_Nm", "wmax_rpm",
                "theta_m_range_deg"):
        assert key in row
    assert len(row["crms_Nm"]) == len(row["cmax_Nm"]) == len(row["wmax_rpm"]) == 4
    with pytest.raises(ValueError, match="trajectory"):
        S.row(1, "nope")
    with pytest.raises(ValueError, match="method"):
        S.integrate(10, T.still(P48, 0.01))


# ------------------------------------------------------------------ the step
def _rows(method, traj, dt):
    return I.indices(S.integrate(method, traj, dt))


@pytest.mark.parametrize("method", [1, 7])
def test_halving_the_step_moves_each_index_less_than_2_percent(method):
    traj = T.Trajectory("sine_5hz_short", "sine", 0.8, amplitude=0.01, frequency=5.0, ramp=0.3)
    change = I.relative_change(_rows(method, traj, 1e-3), _rows(method, traj, 5e-4))
    assert max(change.values()) < 0.02, change


@pytest.mark.slow
@pytest.mark.parametrize("method", range(1, 10))
def test_the_step_converges_on_the_fastest_trajectory(method):
    """At dt = 1 ms every index of every method on sine_fast (10 Hz, 0.01 m) moves by less than
    2 % at 0.5 ms (the largest change over the nine methods and five trajectories is 1.4 %, WMAX
    of method 8 here), except method 4-5's CMAX on sine_1hz (next test)."""
    traj = T.TRAJECTORIES["sine_fast"]
    change = I.relative_change(_rows(method, traj, 1e-3), _rows(method, traj, 5e-4))
    assert max(change.values()) < 0.02, change


@pytest.mark.slow
def test_the_position_level_self_motion_jumps_where_two_singular_values_cross():
    """Methods 4-5 on sine_1hz: the ICT's gradient is discontinuous where the two largest
    singular values of J cross (t = 3.96 s here), so the position-level rate k0 grad w jumps
    there by ~0.2 rad/s in one step; the acceleration of the difference, and with it CMAX of
    motor 4, then doubles when dt halves: no step converges it (REDUNDANCY.md §4.2's warning
    about differentiating the C^0 methods)."""
    traj = T.TRAJECTORIES["sine_1hz"]
    a, b = _rows(4, traj, 1e-3), _rows(4, traj, 5e-4)
    assert b["cmax_Nm"][3] > 1.5 * a["cmax_Nm"][3]
    assert a["crms_Nm"][3] == pytest.approx(b["crms_Nm"][3], rel=0.02)


@pytest.mark.slow
def test_the_position_level_needs_a_lower_saturation_than_the_velocity_level():
    """§4.7.1: methods 4-6 "need much lower saturation thresholds". On sine_1hz a position-level
    rate clamp of 1 rad/s makes the self-motion's rate jumps (where the gradient turns or two
    singular values cross) a CMAX of motor 4 above its 2.85 N m peak, while the velocity level
    with the same clamp stays below 0.4 N m: the C^1 integrator smooths the rate, the C^0 step
    does not."""
    traj = T.TRAJECTORIES["sine_1hz"]
    c0 = I.indices(S.integrate(4, traj, DT, params=RM.PositionLevelParams(k0=10.0, y_max=1.0)))
    c1 = I.indices(S.integrate(1, traj, DT, params=RM.VelocityLevelParams(k0=10.0, y_max=1.0)))
    assert c0["status"] == c1["status"] == "ok"
    assert c0["cmax_Nm"][3] > I.C_MAX_NM[3]
    assert c1["cmax_Nm"][3] < 0.4


@pytest.mark.slow
def test_48_method_9_with_G1_1_lowers_the_torque_and_settles():
    """§4.8 with G1 = 1 (G3 = G2: the torque branch where the ICT is high): from the start pose
    the base moves towards the holding-torque minimum near 36 deg (tests/test_redundancy.py),
    the ICT falls from 0.704 and, after 7 s, moves by less than 1e-3 to 12 s (the thesis: "settles
    after about 7 s"; here without its oscillation, which the damping D_n removes), and the
    motor-torque norm at the end, 0.109 N m, is more than 7 % below the 0.123 N m that hold the
    start pose (eq. 4.62 at rest, gravity only), as in the loop (tests/test_method9_experiment.py)."""
    mo = S.integrate(9, T.still(P48, 12.0), DT, q0=Q48, params=RM.Method9Params(G1=1.0))
    assert mo.status == "ok"
    ict = I.ict_series(mo.q)
    k7 = int(round(7.0 / DT))
    assert np.all(np.diff(ict[::100]) < 1e-9)
    assert abs(ict[k7] - ict[-1]) < 1e-3
    assert 35.0 < np.degrees(mo.q[-1, 3]) < 40.0
    hold = R.rest_torque_norm(list(Q48), K.jacobian_rows(K.dk(Q48)))
    assert hold == pytest.approx(0.123, abs=1e-3)
    assert _torque_norm(mo)[-1] < 0.93 * hold
    assert np.linalg.norm(mo.P - P48, axis=1).max() < 1e-6
