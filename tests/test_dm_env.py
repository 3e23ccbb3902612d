"""The dm_env environment of a scenario: dm_env's own conformance
mixin on each device and action mode, and the same run as ``haptic-sim run`` when it is
stepped by the scenario's controller."""
import math

import dm_env
import numpy as np
import pytest
from absl.testing import absltest
from dm_env import test_utils

from haptic_sim.config.controller import full_controller_overrides
from haptic_sim.config.scenario import load_scenario
from haptic_sim.cosim import simulate
from haptic_sim.interfaces.dm_env import ControllerPolicy, HapticSimEnv
from haptic_sim.outputs import metrics
from haptic_sim.paths import SCENARIOS_DIR

DEFAULT = SCENARIOS_DIR / "default.yaml"
WALL = SCENARIOS_DIR / "one_dof" / "wall.yaml"
SLOTH = SCENARIOS_DIR / "sloth" / "pick_place.yaml"
#: what differs between two runs of the same scenario: the wall clock
TIMING = {"wall_time_s", "realtime_factor", "controller_step_us"}


# ---- dm_env conformance (the mixin's tests run on each environment below) ----------------------
# 15 ms episodes: the mixin's 20-step sequence reaches the end of an episode and the reset after it
class TestHapticInterfaceCurrents(test_utils.EnvironmentTestMixin, absltest.TestCase):
    def make_object_under_test(self):
        return HapticSimEnv(load_scenario(DEFAULT, ["duration=0.015"]))


class TestHapticInterfaceForce(test_utils.EnvironmentTestMixin, absltest.TestCase):
    def make_object_under_test(self):
        return HapticSimEnv(load_scenario(DEFAULT, ["duration=0.015"]), action="force")

    def make_action(self):
        return np.random.default_rng(0).uniform(-2.0, 2.0, 3)  # N: the spec is unbounded


class TestOneDofCurrents(test_utils.EnvironmentTestMixin, absltest.TestCase):
    def make_object_under_test(self):
        return HapticSimEnv(load_scenario(WALL, ["duration=0.015"]))


class TestSlothCurrents(test_utils.EnvironmentTestMixin, absltest.TestCase):
    def make_object_under_test(self):
        return HapticSimEnv(load_scenario(SLOTH, ["duration=0.015"]))


# ---- the same run as haptic-sim run ----------------------------------------------------------------
def run_episode(env, policy):
    ts, steps, rewards = env.reset(), 0, []
    while not ts.last():
        ts = env.step(policy(ts))
        steps += 1
        rewards.append(ts.reward)
    return ts, steps, np.array(rewards)


def same(a, b) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) and math.isnan(a):
        return isinstance(b, float) and math.isnan(b)
    return a == b


@pytest.mark.parametrize("path,overrides", [
    (DEFAULT, ["duration=0.3"]),
    (DEFAULT, ["duration=0.2", "rates.da_delay=true", "rates.compute_delay=true", "logging.decimation=3",
               *full_controller_overrides()]),
    (WALL, ["duration=0.3"]),
    (SLOTH, ["duration=0.3"]),
], ids=["haptic_interface", "full_controller_delays_decimated", "one_dof_wall", "sloth_pick_place"])
def test_stepped_by_the_scenarios_controller_it_is_haptic_sim_run(path, overrides):
    """Bit for bit: the same log (every column but the controller's timing) and the same
    metrics.json figures but the wall-clock ones, as simulate()."""
    scn = load_scenario(path, overrides)
    ref = simulate(scn)
    env = HapticSimEnv(scn)
    ts, steps, rewards = run_episode(env, ControllerPolicy(env))
    res = env.result(ref.wall_time_s)
    assert ts.step_type == dm_env.StepType.LAST and ts.discount == 1.0, "truncated by the duration"
    assert steps == round(scn.duration / scn.rates.Tc) + 1, "one action per sample, the last one's included"
    assert res.log.columns == ref.log.columns and res.log.n == ref.log.n
    for c in ref.log.columns:
        if c != "controller_step_us":
            np.testing.assert_array_equal(res.log.column(c), ref.log.column(c), err_msg=c)
    np.testing.assert_array_equal(res.log.body_xpos[: res.log.n], ref.log.body_xpos[: ref.log.n])
    got, want = metrics.compute(res, scn), metrics.compute(ref, scn)
    assert all(same(got[k], want[k]) for k in got if k not in TIMING)
    assert np.all(rewards <= 0) and np.isfinite(rewards).all()


def test_observation_is_the_readings_and_a_separate_true_state():
    """The keys a controller gets (t, resolvers, force sensor) and true_state apart; the
    resolver angles are the true motor angles quantised to the resolver's LSB (2 pi / 2^bits),
    the force reading is -F_op (no noise in the default scenario) filtered; the true state
    is MuJoCo's (the same memory as env.physics, dm_control's named view)."""
    scn = load_scenario(DEFAULT, ["duration=0.05"])
    env = HapticSimEnv(scn)
    ts = env.reset()
    policy = ControllerPolicy(env)
    for _ in range(20):
        ts = env.step(policy(ts))
    obs = ts.observation
    assert set(obs) == {"t", "theta_mot", "force", "true_state"}
    assert obs["t"] == pytest.approx(20 * scn.rates.Tc, abs=1e-15)
    lsb = 2 * np.pi / 2 ** scn.sensors.resolver_bits
    true_motor = env.sim.pl.motor_q()
    assert np.all(np.abs(obs["theta_mot"] - true_motor) <= lsb / 2 + 1e-12)
    assert not np.array_equal(obs["theta_mot"], true_motor), "quantised, not the true angles"
    phys = env.physics
    np.testing.assert_array_equal(phys.named.data.qpos[:], obs["true_state"]["qpos"])
    np.testing.assert_array_equal(phys.data.qpos, env.sim.data.qpos)
    assert phys.data.ptr is env.sim.data, "dm_control's Physics wraps the loop's own MjData"
    np.testing.assert_allclose(obs["force"], -obs["true_state"]["F_op"], atol=0.5)


def test_force_action_is_rendered_by_the_impedance_controller():
    """action='force': the agent's F_d replaces the virtual environment of the impedance
    controller (eq. 8.3): logged as F_d, and with the operator's hand holding still the
    measured force settles on it (PID with integral action: no steady-state error;
    2 % of 3 N after 0.6 s)."""
    scn = load_scenario(DEFAULT, ["duration=0.6", "operator.trajectory={type: hold}", "environment={type: none}"])
    env = HapticSimEnv(scn, action="force")
    F = np.array([1.0, -1.5, 3.0])
    ts, steps, _ = run_episode(env, lambda ts: F)
    res = env.result()
    np.testing.assert_array_equal(res.log.column("F_d_z_N")[1:], F[2])
    F_m = np.array([res.log.column(f"F_m_{a}_N")[-50:].mean() for a in "xyz"])
    np.testing.assert_allclose(F_m, F, atol=0.02 * 3.0)


def test_force_action_needs_a_controller_that_renders_a_force():
    from haptic_sim.config.scenario import ScenarioError

    with pytest.raises(ScenarioError, match="computed_torque"):
        HapticSimEnv(load_scenario(SLOTH, ["duration=0.01"]), action="force")


def test_divergence_terminates_with_discount_zero():
    scn = load_scenario(DEFAULT, ["duration=0.05", "divergence.max_constraint_violation_m=1e-12"])
    env = HapticSimEnv(scn)
    ts = env.reset()
    ts = env.step(np.zeros(4))
    assert ts.last() and ts.discount == 0.0
    assert env.result().status == "diverged" and "constraint violation" in env.result().reason
    assert env.step(np.zeros(4)).first(), "the next step starts a new episode"


def test_dm_control_viewer_runtime_steps_it():
    """dm_control.viewer's runtime (the viewer without its window) runs an episode of the
    environment with the controller as policy, to the end."""
    from dm_control.viewer import runtime

    env = HapticSimEnv(load_scenario(DEFAULT, ["duration=0.02"]))
    rt = runtime.Runtime(env, ControllerPolicy(env))
    for _ in range(100):
        rt.tick(0.005, False)
        if rt.state == runtime.State.STOPPED:
            break
    assert rt.state == runtime.State.STOPPED and env.sim.k == 20
    assert env.result().status == "ok"
