"""The terms of eq. 8.2, tau_m = tau_f + tau_d + tau_oss + tau_n, each switchable from the
scenario and each logged per motor."""
import numpy as np
import pytest

from haptic_sim.controllers.base import Reading
from haptic_sim.controllers.impedance import ImpedanceController
from haptic_sim.controllers.terms import NAMES as TERMS
from haptic_sim.engine import environments
from haptic_sim.cosim import simulate
from haptic_sim.devices.haptic_interface import kinematics as K
from haptic_sim.devices.haptic_interface import transmission as tr
from haptic_sim.config.controller import ImpedanceControllerSpec
from haptic_sim.config.scenario import validate_scenario

Q0 = np.array([0.8, 0.82, 0.78, 1.35])


def _drive(n=60, env=None, **kw):
    """A controller fed a slow synthetic motion and a force reading; returns its signals.
    ``kw``: fields of its spec (a soft theta_m PD, 2 N m/rad and 0.05 N m s/rad, so that the
    synthetic motion stays far from the clamp); ``env`` its environment (a spring)."""
    env = environments.Spring(800.0, K.forward(Q0)) if env is None else env
    spec = ImpedanceControllerSpec(**{"Kp": 3.0, "Ki": 100.0, "theta_m_Kp": 2.0, "theta_m_Kd": 0.05, **kw})
    c = ImpedanceController(spec, env, Kt=[0.05] * 4, Tc=1e-3)
    th0 = tr.motor_angles(Q0)
    c.reset(Reading(0.0, th0, np.zeros(3)))
    rows = []
    for k in range(1, n + 1):
        q = Q0 + 0.01 * np.sin(0.05 * k) * np.array([1.0, -0.5, 0.3, 2.0])
        c.step(Reading(k * 1e-3, tr.motor_angles(q), np.array([0.5, -0.2, 1.0]) * np.sin(0.03 * k)))
        rows.append(c.signals().copy())
    return c, np.array(rows)


def _columns(c, sig, family):
    return sig[:, [c.signal_names.index(f"{family}_{k}_Nm") for k in range(1, 5)]]


@pytest.mark.parametrize("blocks", [
    {},
    {"disturbance_observer": True},
    {"disturbance_observer": True, "internal_motion": True},
    {"inverse_dynamics": True, "disturbance_observer": True, "internal_motion": True,
     "internal_motion_params": {"G1": 1.0}},
])
def test_the_terms_add_up_to_the_command(blocks):
    """Without the current clamp the logged terms sum to the commanded torque (eq. 8.2), to
    round-off (1e-12 N m), and every term is present as tau_<f>_<k>_Nm for motors 1-4."""
    c, sig = _drive(**blocks)
    total = sum(_columns(c, sig, f) for f in TERMS)
    np.testing.assert_allclose(total, _columns(c, sig, "tau_cmd"), atol=1e-12)
    assert np.abs(_columns(c, sig, "tau_f")).max() > 0
    assert np.abs(_columns(c, sig, "tau_n")).max() > 0
    assert (np.abs(_columns(c, sig, "tau_oss")).max() > 0) == bool(blocks.get("disturbance_observer"))


def test_switches():
    """force_control = False zeroes tau_f; gravity_compensation = False zeroes tau_d (without
    inverse dynamics); internal_motion replaces the theta_m PD placeholder in tau_n and adds
    method 9's signals (G1, G2, G3, f_bar, ICT, s_0, nu)."""
    c, sig = _drive(force_control=False, gravity_compensation=False)
    assert np.all(_columns(c, sig, "tau_f") == 0.0) and np.all(_columns(c, sig, "tau_d") == 0.0)
    assert "G1" not in c.signal_names
    c_pd, sig_pd = _drive()
    c_im, sig_im = _drive(internal_motion=True, internal_motion_params={"G1": 0.0})
    assert {"G1", "G2", "G3", "fbar_z_Hz", "ict_ctrl", "qdd0_m_rad_s2", "nu_m_rad_s"} <= set(c_im.signal_names)
    assert not np.allclose(_columns(c_pd, sig_pd, "tau_n"), _columns(c_im, sig_im, "tau_n"))
    np.testing.assert_allclose(_columns(c_pd, sig_pd, "tau_f"), _columns(c_im, sig_im, "tau_f"), atol=1e-12)


def test_scenario_switch_and_logged_columns():
    """controller.internal_motion in a scenario file builds method 9, and the log carries each
    term per motor (what the rerun recording and report.png show)."""
    base = {"name": "t", "duration": 0.05, "device": {"keyframe": "low_ict"},
            "operator": {"trajectory": {"type": "hold"}}, "environment": {"type": "spring", "K": 2000.0}}
    for on in (False, True):
        scn = validate_scenario({**base, "controller": {"type": "impedance", "internal_motion": on,
                                                        "internal_motion_params": {"G1": 0.0}}})
        log = simulate(scn).log
        for f in TERMS:
            assert all(f"{f}_{k}_Nm" in log.index for k in range(1, 5))
        assert ("G1" in log.index) == on


class _Interpreted:
    """An environment with ``desired_force`` alone (as the teleoperation couplings): the
    controller evaluates it between the compiled estimate and the compiled terms."""

    def __init__(self, env):
        self.env = env

    def desired_force(self, x, v):
        return self.env.desired_force(x, v)


@pytest.mark.parametrize("blocks", [
    {},
    {"inverse_dynamics": True, "disturbance_observer": True, "internal_motion": True,
     "internal_motion_params": {"G1": 1.0}},
    {"disturbance_observer": True, "dob_balance": "direct"},
])
def test_an_environment_without_a_compiled_law_gives_the_same_samples(blocks):
    """The spring's law run compiled inside the controller's sample and run by the object's
    desired_force between the two halves of the sample are the same IEEE operations on the
    same numbers: every signal equal to the bit."""
    anchor = K.forward(Q0) + np.array([0.002, -0.001, 0.003])
    _, compiled = _drive(env=environments.Spring(800.0, anchor), **blocks)
    _, interpreted = _drive(env=_Interpreted(environments.Spring(800.0, anchor)), **blocks)
    assert np.abs(compiled).max() > 0
    np.testing.assert_array_equal(compiled, interpreted)
