"""The six §8.3 scenarios run to the end with the baseline controller, within the motor
ratings of Fig. 2.10. (The force-error floors of ch. 8 belong to the full controller.)"""
import numpy as np
import pytest

from haptic_sim.outputs import metrics
from haptic_sim.cosim import simulate
from haptic_sim.paths import SCENARIOS_DIR
from haptic_sim.config.scenario import load_scenario

THESIS = sorted((SCENARIOS_DIR / "thesis").glob("*.yaml"))


def test_the_six_scenarios_are_shipped():
    assert {p.stem for p in THESIS} == {"spring_traj1", "spring_traj2", "damper_traj4", "obstacle_traj3_v005",
                                        "obstacle_traj3_v010", "transparency"}


@pytest.mark.parametrize("path", THESIS, ids=lambda p: p.stem)
def test_thesis_scenario_runs_ok_within_ratings(path):
    scn = load_scenario(path)
    res = simulate(scn)
    m = metrics.compute(res, scn)
    assert m["status"] == "ok", m["reason"]
    assert m["sim_time_s"] == pytest.approx(scn.duration)
    assert np.all(np.array(m["motor_torque_max_Nm"]) <= np.array(m["motor_torque_peak_Nm"]))
    assert np.all(np.array(m["motor_speed_max_rpm"]) <= np.array(m["motor_speed_rated_rpm"]))
    assert m["constraint_violation_max_m"] < 1e-4


@pytest.mark.slow
@pytest.mark.parametrize("path", THESIS, ids=lambda p: p.stem)
def test_thesis_scenario_with_internal_motion_control_meets_the_floors(path):
    """tau_n of method 9 (controller.internal_motion, default parameters) in place of the theta_m
    PD keeps the project's floors on every §8.3 scenario: max |F_d - F_m| <= 2 N, and
    max |F_m| <= 2 N in transparency (measured 0.96, 1.63, 1.45, 0.92, 1.90 and 1.40 N)."""
    scn = load_scenario(path, ["controller.internal_motion=true"])
    m = metrics.compute(simulate(scn), scn)
    assert m["status"] == "ok", m["reason"]
    assert m["force_error_max_N"]["norm"] <= 2.0
    if path.stem == "transparency":
        assert m["force_measured_max_N"]["norm"] <= 2.0
    assert np.all(np.array(m["motor_torque_max_Nm"]) <= np.array(m["motor_torque_peak_Nm"]))
