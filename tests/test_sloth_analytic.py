"""The analytic S.L.O.T.H. plant (haptic_sim/devices/sloth/analytic.py) against the MuJoCo
plant (models/sloth) driven open loop by fixed motor torques, its integrator's convergence
order, and its stops.

Tolerances: the two plants carry the same bodies (check-model holds M, C, G to 1e-9); what
separates them is MuJoCo's soft closures and screws (solref 1 ms, solimp 0.9999), whose
residual along the 4 g duty is 5e-8 m (models/sloth/README.md, "Solver settings"). So the
carriage heights and the platform agree to twice that, POS_TOL, and the speeds to that
residual over the equalities' 1 ms time constant, VEL_TOL.
"""
from __future__ import annotations

from dataclasses import replace
from typing import NamedTuple

import mujoco
import numpy as np
import pytest

from haptic_sim.devices.sloth import analytic as A
from haptic_sim.engine import analytic_plant as ap
from haptic_sim.devices.sloth.params import DEFAULT
from haptic_sim.devices.sloth.plant import Indices
from haptic_sim.paths import MODELS_DIR

DT = 5e-4
POS_TOL = 1e-7  # m
VEL_TOL = 5e-5  # m/s: 5e-8 m / 1 ms


def _mujoco(tau, T, F=None, payload=0.0):
    m = mujoco.MjModel.from_xml_path(str(MODELS_DIR / "sloth" / "scene.xml"))
    idx = Indices(m)
    m.body_mass[idx.platform] += payload
    d = mujoco.MjData(m)
    mujoco.mj_setConst(m, d)  # the inertia of the added mass (devices.simulated.load_plant does the same)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    d.ctrl[:] = tau
    if F is not None:
        d.xfrc_applied[idx.platform, :3] = F
    for _ in range(int(round(T / DT))):
        mujoco.mj_step(m, d)
    return (d.qpos[idx.q].copy(), d.qvel[idx.qd].copy(), d.qpos[idx.P:idx.P + 3].copy(),
            d.qpos[idx.motor_q].copy(), d.qvel[idx.motor_dq].copy())


class _Run(NamedTuple):
    x: np.ndarray
    theta: np.ndarray
    dtheta: np.ndarray
    P: np.ndarray


def _analytic(tau, T, F=None, payload=0.0, method=A.METHOD, dt=DT) -> _Run:
    dev = A.device(payload_kg=payload)
    pl = A.analytic_plant(dev, dt, dev.q_home, method=method)
    pl.ctrl[:] = tau
    if F is not None:
        pl.F_knob[:] = F
    for _ in range(int(round(T / dt))):
        pl.step()
    mot, knob = slice(A.MOT, A.MOT + 3), slice(A.KNOB, A.KNOB + 3)
    return _Run(pl.x.copy(), pl.qpos[mot].copy(), pl.qvel[mot].copy(), pl.qpos[knob].copy())


# (name, torques beyond those that hold the platform at home [N m], duration [s], force on the platform [N], payload [kg])
CASES = [
    ("slow", (0.05, -0.03, 0.0), 0.2, None, 0.0),
    ("duty-like", (1.0, -0.6, -0.2), 0.06, None, 0.0),  # 1.8 m/s after 60 ms, the duty's accelerations
    ("hand force and payload", (0.05, -0.03, 0.0), 0.2, (3.0, -2.0, -5.0), 0.5),
]


@pytest.mark.parametrize("name,dtau,T,F,payload", CASES, ids=[c[0] for c in CASES])
def test_open_loop_matches_the_mujoco_plant(name, dtau, T, F, payload):
    tau = A.hold_torques() + np.array(dtau)
    q, qd, P, theta, dtheta = _mujoco(tau, T, F, payload)
    pl = _analytic(tau, T, F, payload)
    assert np.max(np.abs(pl.x[:3] - A.device().q_home)) > 0.02  # it moved: at least 20 mm on a carriage
    assert np.max(np.abs(pl.x[:3] - q)) < POS_TOL
    assert np.max(np.abs(pl.P - P)) < POS_TOL
    assert np.max(np.abs(pl.x[3:] - qd)) < VEL_TOL
    ratio = DEFAULT.screw_ratio  # the motor angles: MuJoCo's through its soft screw, here exact
    assert np.max(np.abs(pl.theta - theta)) < ratio * POS_TOL
    assert np.max(np.abs(pl.dtheta - dtheta)) < ratio * VEL_TOL


def test_torques_beyond_the_motor_peak_are_clamped_as_mujoco_clamps_ctrl():
    tau = A.hold_torques() + np.array([0.2, 0.0, 0.0])
    big = tau.copy()
    big[1] = 50.0
    clamped = tau.copy()
    clamped[1] = DEFAULT.motor.C_max
    assert np.array_equal(_analytic(big, 0.01).x, _analytic(clamped, 0.01).x)


@pytest.mark.parametrize("method,order", [(ap.EULER, 1), (ap.MIDPOINT, 2), (ap.RK4, 4)])
def test_integrator_converges_at_its_order(method, order):
    tau = A.hold_torques() + np.array([1.0, -0.6, -0.2])
    T = 0.03
    ref = _analytic(tau, T, method=ap.RK4, dt=DT / 32).x[:3]
    err = [np.max(np.abs(_analytic(tau, T, method=method, dt=dt).x[:3] - ref)) for dt in (1e-3, 5e-4)]
    assert np.log2(err[0] / err[1]) == pytest.approx(order, abs=0.15)


def test_the_loops_integrator_is_converged_far_below_the_mujoco_difference():
    """At the loop's dt the integrator's error along the duty-like push is below a hundredth
    of what separates the two plants (POS_TOL)."""
    tau = A.hold_torques() + np.array([1.0, -0.6, -0.2])
    ref = _analytic(tau, 0.06, method=ap.RK4, dt=DT / 32).x[:3]
    assert np.max(np.abs(_analytic(tau, 0.06).x[:3] - ref)) < POS_TOL / 100


def test_a_carriage_driven_up_comes_to_rest_on_its_stop():
    dev = A.device()
    pl = A.analytic_plant(dev, DT, dev.q_home)
    pl.ctrl[:] = A.hold_torques() + np.array([0.0, 0.3, 0.3])
    peak = -np.inf
    for _ in range(int(0.4 / DT)):
        pl.step()
        peak = max(peak, pl.x[1])
    hi = dev.stops.hi
    assert peak > hi  # it reached the stop
    assert peak - hi < 3e-3  # soft (solref 2 ms), as MuJoCo's: a few mm at 2 m/s
    assert abs(pl.x[4]) < 1e-3 and pl.x[1] - hi < 1e-3  # at rest against it


def test_the_mujoco_plants_payload_is_in_its_inertia_as_in_the_analytic_model():
    """A platform payload changes MuJoCo's mass matrix as well as its gravity (the model's
    derived constants set again: devices.simulated.load_plant), as m_P + payload in (D.2)."""
    from haptic_sim.config.scenario import load_scenario
    from haptic_sim.cosim import build_plant
    from haptic_sim.devices.sloth.checks import projected_dynamics
    from haptic_sim.devices.sloth.dynamics import Terms
    from haptic_sim.paths import SCENARIOS_DIR

    pl = build_plant(load_scenario(SCENARIOS_DIR / "sloth" / "pick_place.yaml",
                                   ["device.overrides.payload_mass_kg=0.5"]))
    dev = A.device(payload_kg=0.5)
    q = dev.q_home + np.array([0.02, -0.01, 0.0])
    M, G, _, _ = projected_dynamics(pl.model, pl.data, q, np.zeros(3), pl.idx)
    t = Terms(replace(DEFAULT, m_platform=DEFAULT.m_platform + 0.5)).update(q, np.zeros(3))  # m_P + payload
    np.testing.assert_allclose(M, t.M, rtol=1e-9)
    np.testing.assert_allclose(G, t.G, rtol=1e-9)


@pytest.mark.parametrize("override,field", [("rates.integrator=RK4", "rates.integrator"),
                                            ("device.model=models/sloth/sloth.xml", "device.model")])
def test_what_the_joint_space_model_cannot_carry_is_refused_naming_the_field(override, field, capsys):
    from haptic_sim.cli import main
    from haptic_sim.paths import SCENARIOS_DIR

    code = main(["run", str(SCENARIOS_DIR / "sloth" / "pick_place.yaml"), "--set", "device.backend=analytic",
                 "--set", override, "--set", "duration=0.01", "--out", "never"])
    err = capsys.readouterr().err
    assert code == 2 and field in err and "device.backend: mujoco" in err
