"""Torque disturbance observer against eq. 8.4-8.5 on a plant with a known disturbance."""
import numpy as np
import pytest
from scipy import signal

from controllers.observers import TorqueDisturbanceObserver

M, Tc, T_f = 0.02, 1e-3, 1e-3  # kg m^2, s, s


def _simulate(d, u_star, with_dob):
    """1-DOF inertia M qdd = tau + d with tau = u* + tau_oss held over each sample (ZOH) and
    d held too; the controller sees the velocity at the samples, so its inverse model gives
    tau_d = M (v_k - v_{k-1}) / Tc, the exact torque balance of the last period."""
    dob = TorqueDisturbanceObserver(T_f, Tc, n=1)
    v, x = 0.0, 0.0
    tau_prev, v_prev = 0.0, 0.0
    xs, oss = [], []
    for k in range(len(d)):
        tau_d = M * (v - v_prev) / Tc
        t_oss = float(dob.step(np.array([tau_d]), np.array([tau_prev]))[0]) if with_dob and k > 0 else 0.0
        tau = u_star[k] + t_oss
        oss.append(t_oss)
        a = (tau + d[k]) / M
        v_prev = v
        x += v * Tc + 0.5 * a * Tc**2
        v += a * Tc
        tau_prev = tau
        xs.append(x)
    return np.array(xs), np.array(oss)


def test_estimate_is_minus_Q_of_the_disturbance():
    """eq. 8.5 with P_n = P: tau_oss = -Q(z) d, one sample late (the balance is over the past
    period); Q is 1/(1 + T_f s) discretised by ZOH."""
    rng = np.random.default_rng(0)
    d = np.repeat(rng.normal(size=50), 10) * 0.05  # a piecewise-constant disturbance, N m
    u = np.zeros_like(d)
    _, oss = _simulate(d, u, with_dob=True)
    (num, den, _) = signal.cont2discrete(([1.0], [T_f, 1.0]), Tc, method="zoh")
    # the observer's input at sample k >= 1 is d_{k-1}; num carries the ZOH's one-sample delay
    expected = -signal.lfilter(num.ravel(), den, d[:-1])
    np.testing.assert_allclose(oss[1:], expected, atol=1e-12)


def test_compensation_removes_a_constant_disturbance():
    """y = P (1 - Q) d + P u*: a step of friction torque is rejected (Q(0) = 1). The net torque
    on the inertia, M dv/dt, falls to zero once Q has settled (what motion the transient left
    stays: the observer cancels forces, it does not control position); without the observer
    the disturbance acts in full and the position error grows as d t^2 / 2M."""
    n = 400
    d = np.where(np.arange(n) >= 50, -0.02, 0.0)
    u = np.zeros(n)
    x_dob, _ = _simulate(d, u, with_dob=True)
    x_open, _ = _simulate(d, u, with_dob=False)
    assert abs(x_open[-1]) == pytest.approx(0.02 * ((n - 50) * Tc) ** 2 / (2 * M), rel=0.02)
    v = np.diff(x_dob) / Tc
    net_torque_late = M * (v[-1] - v[-100]) / (99 * Tc)
    assert abs(net_torque_late) < 1e-9 * 0.02


def test_observer_lowers_the_force_felt_in_transparency_with_friction():
    """§8.1.4: with pin friction on (10x the default, 20 mN m per hinge) the observer lowers the
    largest force the operator feels with Z_d = 0 (measured: 1.60 -> 1.17 N)."""
    from haptic_sim import metrics
    from haptic_sim.cosim import simulate
    from haptic_sim.paths import SCENARIOS_DIR
    from haptic_sim.scenario import load_scenario

    felt = {}
    for dob in (False, True):
        scn = load_scenario(SCENARIOS_DIR / "thesis" / "transparency.yaml",
                            ["duration=1.5", "device.overrides.frictionloss=0.02",
                             f"controller.disturbance_observer={str(dob).lower()}"])
        m = metrics.compute(simulate(scn), scn)
        assert m["status"] == "ok"
        felt[dob] = m["force_measured_max_N"]["norm"]
    assert felt[True] < 0.85 * felt[False]
