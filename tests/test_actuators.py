"""haptic_sim.engine.actuators: the current loop of §8.1.7 (eq. 8.28-8.29, Fig. 8.18)."""

import numpy as np
import pytest
from scipy import signal

from haptic_sim.engine.actuators import CurrentLoop
from haptic_sim.engine.motors import BANDWIDTH_HZ, KOLLMORGEN_1214, KOLLMORGEN_1514, MotorParams

MOTORS = (KOLLMORGEN_1214, KOLLMORGEN_1514)


def simulate(loop, i_ref, omega, dt):
    """Run loop over the rows of i_ref and omega (shape (steps, n)), one dt per row.
    Returns current, voltage and torque after each step."""
    out = np.empty((3, len(i_ref), loop.n))
    for j, (ir, om) in enumerate(zip(i_ref, omega)):
        out[2, j] = loop.step(ir, om, dt)
        out[0, j], out[1, j] = loop.current, loop.voltage
    return out


def held(values, repeat):
    """ZOH: each row of values held for `repeat` steps."""
    return np.repeat(np.asarray(values, float), repeat, axis=0)


def test_catalogue_has_the_fig_2_10_ratings():
    # Fig. 2.10: C_sta, C_nom, C_max [N·m], RPM, J_m [kg·m²] of the two Kollmorgen motors.
    for m, ratings in ((KOLLMORGEN_1214, (0.469, 0.311, 1.990, 6230, 1.98e-5)),
                       (KOLLMORGEN_1514, (0.808, 0.386, 2.850, 3570, 5.44e-5))):
        assert (m.C_stall, m.C_nom, m.C_max, m.speed_max_rpm, m.J_rotor) == ratings


@pytest.mark.parametrize("m", MOTORS, ids=["1214", "1514"])
def test_catalogue_is_physically_consistent(m: MotorParams):
    assert m.Ke == m.Kt  # SI units: back-EMF constant = torque constant
    assert m.Kt * m.i_peak == pytest.approx(m.C_max, rel=1e-12)  # peak torque at peak current
    assert m.Kt * m.i_cont == pytest.approx(m.C_stall, rel=1e-12)  # continuous stall current
    # eq. 8.28 at steady state, rated speed and rated torque fits in the bus voltage.
    assert m.Ke * m.omega_max + m.R * m.C_nom / m.Kt <= m.v_bus
    assert 0.5e-3 <= m.L / m.R <= 2e-3  # electrical time constant of a small frameless motor


@pytest.mark.parametrize("k", [0, 1], ids=["1214", "1514"])
def test_step_response_is_the_closed_loop_tf(k):
    # Exact integration: at omega = 0, without saturation, i(t) is the step response of
    # i/i_ref = mu_v (Kp s + Ki)/(s (1 + tau_v s)(R + L s) + mu_v (Kp s + Ki)).
    loop = CurrentLoop(MOTORS)
    dt, steps = 1e-5, 500
    i, v, _ = simulate(loop, np.ones((steps, 2)), np.zeros((steps, 2)), dt)
    assert np.abs(v).max() < MOTORS[k].v_bus  # the linear regime
    t = dt * np.arange(steps + 1)
    _, y = signal.step(loop.closed_loop_tf(k), T=t)
    np.testing.assert_allclose(i[:, k], y[1:], rtol=0, atol=1e-9)  # 1e-9 of the 1 A step


def test_gain_override_is_used():
    # Kp, Ki given explicitly (no pole-zero cancellation): still the closed-loop tf.
    loop = CurrentLoop(MOTORS, Kp=[0.5, 2.0], Ki=[3000.0, 500.0])
    dt, steps = 2e-5, 500
    i, _, _ = simulate(loop, np.ones((steps, 2)), np.zeros((steps, 2)), dt)
    t = dt * np.arange(steps + 1)
    for k in range(2):
        _, y = signal.step(loop.closed_loop_tf(k), T=t)
        np.testing.assert_allclose(i[:, k], y[1:], rtol=0, atol=1e-9)


def test_zoh_input_is_lsim_of_the_closed_loop_tf():
    # A piecewise-constant i_ref at the 1 ms controller period: same as lsim with ZOH input.
    rng = np.random.default_rng(4)
    i_ref = rng.uniform(-2.0, 2.0, (40, 2))
    loop = CurrentLoop(MOTORS)
    i, _, _ = simulate(loop, i_ref, np.zeros_like(i_ref), 1e-3)
    t = 1e-3 * np.arange(41)
    for k in range(2):
        _, y, _ = signal.lsim(loop.closed_loop_tf(k), np.r_[i_ref[:, k], 0.0], t, interp=False)
        np.testing.assert_allclose(i[:, k], y[1:], rtol=0, atol=1e-9 * 2.0)


def test_result_does_not_depend_on_dt():
    # Exactness: with the same held inputs, dt = 1 ms, 0.25 ms and 10 µs agree at 1 ms.
    rng = np.random.default_rng(5)
    i_ref = rng.uniform(-3.0, 3.0, (20, 2))
    omega = rng.uniform(-100.0, 100.0, (20, 2))
    runs = []
    for per_ms in (1, 4, 100):
        loop = CurrentLoop(MOTORS)
        i, _, _ = simulate(loop, held(i_ref, per_ms), held(omega, per_ms), 1e-3 / per_ms)
        runs.append(i[per_ms - 1::per_ms])
    np.testing.assert_allclose(runs[1], runs[0], rtol=0, atol=1e-10)
    np.testing.assert_allclose(runs[2], runs[0], rtol=0, atol=1e-10)


def test_stable_at_dt_1ms():
    # dt = 1 ms is longer than every time constant of the loop: exact integration is stable.
    steps = 2000
    i_ref = np.where((np.arange(steps) // 100 % 2 == 0)[:, None], 5.0, -5.0) * np.ones((1, 2))
    loop = CurrentLoop(MOTORS)
    i, _, _ = simulate(loop, i_ref, np.zeros_like(i_ref), 1e-3)
    assert np.all(np.isfinite(i))
    np.testing.assert_allclose(i[-1], i_ref[-1], rtol=0, atol=1e-9)


def test_back_emf_is_rejected_by_the_integrator():
    # eq. 8.28 at steady state with i_ref = 0: i = 0 and the amplifier supplies v = Ke omega.
    loop = CurrentLoop(MOTORS)
    omega = 0.8 * np.array([m.omega_max for m in MOTORS])
    steps = 500
    i, v, _ = simulate(loop, np.zeros((steps, 2)), np.tile(omega, (steps, 1)), 1e-4)
    np.testing.assert_allclose(i[-1], 0.0, rtol=0, atol=1e-9)
    np.testing.assert_allclose(v[-1], loop.Ke * omega, rtol=1e-9)


def test_reset_is_a_steady_state():
    # reset(i0, omega0): i = i0, v = R i0 + Ke omega0, z = v/mu_v is an equilibrium.
    loop = CurrentLoop(MOTORS)
    i0, omega0 = np.array([3.0, -2.0]), np.array([200.0, -150.0])
    loop.reset(i0, omega0)
    v0 = loop.voltage
    for _ in range(10):
        loop.step(i0, omega0, 1e-3)
    np.testing.assert_allclose(loop.current, i0, rtol=1e-12)
    np.testing.assert_allclose(loop.voltage, v0, rtol=1e-12)


@pytest.mark.parametrize("amplitude", [3.0, 40.0], ids=["linear", "saturating"])
def test_torque_is_the_step_mean_of_Kt_i(amplitude):
    # The torque of a step is Kt (1/dt) int i dt over it (the impulse of the continuous
    # loop), checked against the trapezoidal mean of the current sampled 400 times per step
    # by the same loop at dt/400 (quadrature error ~ (dt/400)^2 i'' / 12: below 1e-4 A here).
    # The 40 A references and 500 rad/s speeds drive the loops into current and voltage
    # saturation, so the sub-stepped path is covered too.
    rng = np.random.default_rng(6)
    i_ref, omega = rng.uniform(-amplitude, amplitude, (50, 2)), rng.uniform(-500, 500, (50, 2))
    dt, fine = 2e-4, 400
    _, _, tau = simulate(CurrentLoop(MOTORS), i_ref, omega, dt)
    i_fine = simulate(CurrentLoop(MOTORS), held(i_ref, fine), held(omega, fine), dt / fine)[0]
    i_all = np.vstack([np.zeros((1, 2)), i_fine])  # i at t = 0, dt/fine, ..., 50 dt
    means = np.array([np.trapezoid(i_all[j * fine:(j + 1) * fine + 1], axis=0) / fine for j in range(50)])
    Kt = np.array([m.Kt for m in MOTORS])
    np.testing.assert_allclose(tau, Kt * means, rtol=0, atol=Kt.max() * 1e-4)
    # and not the end-of-step value (the current moves within a step)
    assert np.abs(tau - Kt * i_all[fine::fine]).max() > 100 * Kt.max() * 1e-4


def test_huge_reference_is_clamped_to_i_peak():
    # Current saturation: i_ref is clamped to +-i_peak, so i settles at i_peak and overshoots
    # it by no more than the linear loop's step overshoot; the voltage stays within v_bus.
    loop = CurrentLoop(MOTORS)
    steps, dt = 1000, 2e-5  # 20 ms: the slowest closed-loop pole decays as exp(-2000 t)
    i, v, _ = simulate(loop, np.full((steps, 2), 1e6), np.zeros((steps, 2)), dt)
    np.testing.assert_allclose(i[-1], loop.i_peak, rtol=1e-9)
    assert np.all(np.abs(v) <= loop.v_bus)
    for k in range(2):
        _, y = signal.step(loop.closed_loop_tf(k), T=np.linspace(0.0, 5e-3, 50001))
        assert i[:, k].max() <= loop.i_peak[k] * y.max() * (1 + 1e-9)


def test_voltage_saturation_at_speed():
    # At rated speed the back-EMF leaves too little voltage for i_peak: the amplifier sits
    # at v_bus and eq. 8.28 at steady state gives i = (v_bus - Ke omega)/R.
    loop = CurrentLoop(MOTORS)
    omega = np.array([m.omega_max for m in MOTORS])
    steps = 500  # 50 ms: > 40 electrical time constants L/R
    i, v, _ = simulate(loop, np.full((steps, 2), 1e6), np.tile(omega, (steps, 1)), 1e-4)
    assert np.all(np.abs(v) <= loop.v_bus)
    np.testing.assert_allclose(v[-1], loop.v_bus, rtol=1e-12)
    np.testing.assert_allclose(i[-1], (loop.v_bus - loop.Ke * omega) / loop.R, rtol=1e-9)


@pytest.mark.parametrize("omega_factor", [0.0, 1.0], ids=["stall", "rated-speed"])
def test_saturated_response_converges(omega_factor):
    # Piecewise-exact integration with located switches: a full-scale step through voltage
    # saturation at dt = 1 ms matches a 1 µs reference to 1e-5 of i_peak.
    omega = omega_factor * np.array([m.omega_max for m in MOTORS])
    runs = []
    for per_ms in (1, 1000):
        loop = CurrentLoop(MOTORS)
        steps = 5 * per_ms
        i, _, _ = simulate(loop, np.full((steps, 2), 1e6), np.tile(omega, (steps, 1)),
                           1e-3 / per_ms)
        runs.append(i[per_ms - 1::per_ms])
    np.testing.assert_allclose(runs[0], runs[1], rtol=0, atol=1e-5 * MOTORS[1].i_peak)


def test_anti_windup_recovers_at_once():
    # 50 ms with i_ref out of reach (back-EMF above v_bus - R i_ref at 1.15 omega_max), then a
    # reachable 2 A.  With back-calculation the loop is back within 5 % in 3 ms; with
    # T_t = inf (plain integrator, wound up by Ki (i_ref - i) for 50 ms) it is not.
    omega = 1.15 * np.array([m.omega_max for m in MOTORS])
    i_ref = np.r_[np.full((500, 2), 10.0), np.full((30, 2), 2.0)]
    omegas = np.tile(omega, (530, 1))
    results = {}
    for T_t in (None, np.inf):
        loop = CurrentLoop(MOTORS, T_t=T_t)
        i, v, _ = simulate(loop, i_ref, omegas, 1e-4)
        assert np.all(np.abs(v) <= loop.v_bus)
        np.testing.assert_array_less(i[499], 10.0 * 0.9)  # really saturated
        results[T_t] = i[-1]
    np.testing.assert_allclose(results[None], 2.0, rtol=0.05)
    assert np.all(np.abs(results[np.inf] - 2.0) > 0.5)


def test_designed_bandwidth():
    # -3 dB frequency of the closed-loop tf (full third-order model) equals the design value,
    # and the simulated loop driven by a sine at that frequency has gain 1/sqrt(2) (2 %).
    for f_bw in (BANDWIDTH_HZ, 300.0):
        loop = CurrentLoop(MOTORS, bandwidth_hz=f_bw)
        for k in range(2):
            f = np.linspace(0.5 * f_bw, 1.5 * f_bw, 100001)
            _, h = signal.freqs(*loop.closed_loop_tf(k), worN=2 * np.pi * f)
            assert f[np.argmin(np.abs(np.abs(h) - 2**-0.5))] == pytest.approx(f_bw, rel=1e-3)
    loop = CurrentLoop(MOTORS)
    dt, steps = 2e-6, 20000
    t_mid = dt * (np.arange(steps) + 0.5)  # ZOH on a 2 µs grid: delay dt/2, gain error ~1e-5
    i, _, _ = simulate(loop, np.sin(2 * np.pi * BANDWIDTH_HZ * t_mid)[:, None] * np.ones(2),
                       np.zeros((steps, 2)), dt)
    t = dt * np.arange(1, steps + 1)
    late = t > 0.02  # after the transient (time constants < 1 ms)
    phase = 2 * np.pi * BANDWIDTH_HZ * t[late]
    X = np.c_[np.sin(phase), np.cos(phase)]
    coef = np.linalg.lstsq(X, i[late], rcond=None)[0]
    np.testing.assert_allclose(np.hypot(*coef), 2**-0.5, rtol=0.02)


def test_blocks_of_the_same_motors_and_step_share_their_propagators_not_their_state():
    """The propagators (matrix exponentials) are a function of the motors, the loop design
    and dt only: a second block gets the first one's arrays (a sweep worker's later runs pay
    no expm), its own state w and scratch y, and steps to the same numbers; another dt or
    other motors get their own."""
    a, b = CurrentLoop(MOTORS), CurrentLoop(MOTORS)
    ka, kb = a.kernel(5e-4), b.kernel(5e-4)
    assert ka[1] is kb[1] and ka[5] is kb[5]  # lin, gain
    assert ka[2] is not kb[2] and ka[3] is not kb[3]  # w, y
    assert a.kernel(2.5e-4)[1] is not ka[1]
    assert CurrentLoop(MOTORS[::-1]).kernel(5e-4)[1] is not ka[1]
    i_ref, omega = np.array([3.0, -40.0]), np.array([10.0, -5.0])  # the second saturates
    for _ in range(20):
        ta, tb = a.step(i_ref, omega, 5e-4).copy(), b.step(i_ref, omega, 5e-4).copy()
        assert np.array_equal(ta, tb) and np.array_equal(a.w, b.w)
