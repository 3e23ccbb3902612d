"""Scenario files: validation, human error messages, overrides, schema, round trip."""

import json
import math

import numpy as np
import pytest
import yaml

from haptic_sim.engine import environments, trajectories
from haptic_sim.config.scenario import (Scenario, ScenarioError, apply_overrides, load_scenario, scenario_json_schema,
                                        validate_scenario)

FULL_YAML = """\
name: traj3_obstacle
description: >
  Thesis §8.3.3: trajectory 3 (cycloidal 0.05 m rise in 0.5 s) against a 40 N obstacle.
duration: 2.0
seed: 7
device:
  model: models/haptic_interface/scene.xml
  keyframe: home
  overrides: {frictionloss: 0.002, damping: 0.0005, payload_mass_kg: 0.05}
rates:
  Tc: 1.0e-3
  dt: 2.5e-4
  da_delay: true
  compute_delay: false
actuators:
  enabled: true
  kollmorgen_1214: {v_bus: 48.0, current_bandwidth_hz: 500.0}
  kollmorgen_1514: {Kt: 0.1, R: 0.61, L: 0.73e-3, i_peak: 28.5}
sensors:
  resolver_bits: 16
  force: {noise_std_N: 0.05, bias_N: [0.0, 0.0, 0.1], bandwidth_hz: 1000.0}
operator:
  K_T: 2000.0
  R_T: 20.0
  trajectory:
    type: traj3
    displacement: 0.05
    rise_time: 0.5
    start_offset: [0.0, 0.0, -0.02]
    approach_duration: 0.5
environment:
  type: obstacle
  point: [0.0, 0.0, 0.55]
  normal: [0.0, 0.0, -1.0]
  F_max: 40.0
  stiffness: 2000.0
controller:
  type: impedance_baseline
  Kp: 2.0
  Ki: 50.0
  Kd: 0.001
  Tf: 1.0e-3
  discretisation: tustin
  feedforward: true
  gravity_compensation: true
  theta_m_ref: 1.3526
  theta_m_Kp: 2.0
  theta_m_Kd: 0.05
logging:
  rrd: true
  decimation: 2
"""

MINIMAL = {"name": "m", "duration": 1.0, "operator": {"trajectory": {"type": "hold"}}, "environment": {"type": "none"}}
P0 = np.array([0.0, 0.0, 0.511])


@pytest.fixture
def full_file(tmp_path):
    path = tmp_path / "full.yaml"
    path.write_text(FULL_YAML)
    return path


def with_change(path: str, value):
    return apply_overrides(MINIMAL, [f"{path}={json.dumps(value)}"])


def error_of(data) -> str:
    with pytest.raises(ScenarioError) as info:
        validate_scenario(data)
    return str(info.value)


def test_full_scenario_loads_and_builds(full_file):
    sc = load_scenario(full_file)
    assert sc.rates.substeps == 4 and sc.rates.da_delay
    assert sc.device.overrides.payload_mass_kg == 0.05
    assert sc.actuators.kollmorgen_1514.Kt == 0.1 and sc.actuators.kollmorgen_1214.Kt is None
    x_ref = sc.operator.trajectory.build(P0)
    np.testing.assert_allclose(x_ref.position(0.0), P0, err_msg="approach starts at P0 (Table 4.1)")
    np.testing.assert_allclose(x_ref.position(0.5), P0 - [0, 0, 0.02], err_msg="approach reaches the start point")
    np.testing.assert_allclose(x_ref.position(1.0), P0 + [0, 0, 0.03], err_msg="§8.3 trajectory 3: +0.05 m rise")
    obstacle = sc.environment.build(P0, Tc=1e-3)
    assert isinstance(obstacle, environments.ObstacleTimeRamp)  # §8.3's time ramp is the default law
    # in contact: +stiffness * approach_speed * Tc = 0.2 N per sample, up to F_max after 200 samples
    np.testing.assert_allclose(obstacle.desired_force([0, 0, 0.56], [0, 0, 0]), [0, 0, -0.2])
    for _ in range(250):
        F = obstacle.desired_force([0, 0, 0.56], [0, 0, 0])
    np.testing.assert_allclose(F, [0, 0, -40.0])
    distance = load_scenario(full_file, ["environment.law=distance"]).environment.build(P0, 1e-3)
    np.testing.assert_allclose(distance.desired_force([0, 0, 0.56], [0, 0, 0]), [0, 0, -40.0])


def test_defaults():
    sc = validate_scenario(MINIMAL)
    assert sc.rates.Tc == 1e-3 and sc.rates.dt == 5e-4 and sc.rates.substeps == 2
    assert sc.controller.theta_m_ref == pytest.approx(math.radians(77.5)), "mean of the 25-130 deg range"
    assert sc.device.model == "models/haptic_interface/scene.xml" and sc.device.keyframe == "work"
    assert sc.device.overrides.frictionloss is None and sc.sensors.resolver_bits == 16
    assert sc.logging.rrd and sc.logging.decimation == 1 and sc.operator.K_T == 2000.0


def test_spring_anchor_defaults_to_P0():
    spring = validate_scenario(with_change("environment", {"type": "spring", "K": 300.0})).environment.build(P0, 1e-3)
    np.testing.assert_array_equal(spring.desired_force(P0, np.zeros(3)), 0.0, err_msg="anchor = P0")


@pytest.mark.parametrize("kind, make", [("traj1", trajectories.trajectory_1), ("traj2", trajectories.trajectory_2),
                                        ("traj3", trajectories.trajectory_3), ("traj4", trajectories.trajectory_4)])
def test_thesis_trajectory_specs_match_the_factories(kind, make):
    built = validate_scenario(with_change("operator.trajectory", {"type": kind})).operator.trajectory.build(P0)
    t = np.linspace(0.0, 1.5, 301)
    np.testing.assert_allclose(built.position(t), make(P0).position(t), err_msg=f"§8.3 {kind} defaults")


def test_unknown_key_names_the_path():
    msg = error_of(with_change("device.overrides.frictionlos", 0.1))
    assert "device.overrides.frictionlos" in msg and "unknown field" in msg and "frictionloss" in msg, msg


def test_unknown_key_inside_union_member_names_the_path():
    msg = error_of(with_change("environment", {"type": "damper", "B": 1.0, "K": 3.0}))
    assert "environment.K: unknown field (got 3.0); allowed: type, B" in msg, msg


def test_wrong_type_names_the_path_and_value():
    msg = error_of(with_change("rates.Tc", "fast"))
    assert "rates.Tc" in msg and "'fast'" in msg and "valid number" in msg, msg


def test_tc_not_a_multiple_of_dt():
    msg = error_of(apply_overrides(MINIMAL, ["rates.Tc=1.0e-3", "rates.dt=3.0e-4"]))
    assert "rates.Tc = 0.001" in msg and "rates.dt = 0.0003" in msg and "integer multiple" in msg, msg
    assert validate_scenario(apply_overrides(MINIMAL, ["rates.Tc=0.002", "rates.dt=1.0e-4"])).rates.substeps == 20


@pytest.mark.parametrize("path, value, field", [
    ("environment", {"type": "spring", "K": -1.0}, "environment.K"),
    ("environment", {"type": "obstacle", "point": [0, 0, 0], "normal": [0, 0, 1], "stiffness": -2000.0},
     "environment.stiffness"),
    ("operator.K_T", -5.0, "operator.K_T"),
])
def test_negative_stiffness(path, value, field):
    msg = error_of(with_change(path, value))
    assert f"{field}: must be greater than" in msg and "(got -" in msg, msg


def test_every_error_is_listed():
    data = apply_overrides(MINIMAL, ["sensors.resolver_bits=30", "logging.decimation=0", "operator.R_T=-1"])
    msg = error_of(data)
    assert "3 error(s)" in msg
    for line in ("sensors.resolver_bits: must be less than or equal to 24 (got 30)",
                 "logging.decimation: must be greater than or equal to 1 (got 0)",
                 "operator.R_T: must be greater than or equal to 0 (got -1)"):
        assert line in msg, msg


def test_union_tags_and_missing_fields():
    assert "must be one of ['spring', 'damper', 'obstacle', 'wall', 'none']" in error_of(with_change("environment", {}))
    assert "operator.trajectory: unknown type 'traj9', must be one of ['approach', 'traj1'" in error_of(with_change("operator.trajectory.type", "traj9"))
    msg = error_of({k: v for k, v in MINIMAL.items() if k != "duration"})
    assert "duration: required field is missing" in msg, msg


def test_trajectory_start_offset_needs_an_approach():
    msg = error_of(with_change("operator.trajectory.start_offset", [0, 0, 0.01]))
    assert "operator.trajectory: start_offset is non-zero" in msg, msg
    step = validate_scenario(apply_overrides(MINIMAL, ["operator.trajectory.start_offset=[0, 0, 0.01]",
                                                       "operator.trajectory.approach_duration=0"]))
    np.testing.assert_allclose(step.operator.trajectory.build(P0).position(0.0), P0 + [0, 0, 0.01],
                               err_msg="approach_duration 0: the step is asked for")


def test_waypoints_and_axis_validation():
    wp = {"type": "waypoints", "points": [[0.05, 0, 0], [0, 0, 0]], "durations": [0.5]}
    msg = error_of(with_change("operator.trajectory", wp))
    assert "operator.trajectory: durations has 1 entries, points has 2" in msg, msg
    wp["durations"] = [0.5, 0.5]
    x = validate_scenario(with_change("operator.trajectory", wp)).operator.trajectory.build(P0)
    np.testing.assert_allclose(x.position([0.0, 0.5, 1.0]), [P0, P0 + [0.05, 0, 0], P0], atol=1e-15)
    sine = {"type": "sine", "amplitude": 0.01, "frequency": 2.0, "axis": "y"}
    assert validate_scenario(with_change("operator.trajectory", sine)).operator.trajectory.axis == (0.0, 1.0, 0.0)
    sine["axis"] = "w"
    msg = error_of(with_change("operator.trajectory", sine))
    assert 'operator.trajectory.axis: must be "x", "y", "z" or a 3-vector' in msg, msg


def test_overrides_apply(full_file):
    sc = load_scenario(full_file, ["controller.Kp=3.5", "rates.da_delay=false", "sensors.force.bias_N=[1, 2, 3]",
                                   "sensors.force.bias_N.0=0.5", "rates.Tc=2e-3", "description=a=b",
                                   "environment={type: spring, K: 300}"])
    assert sc.controller.Kp == 3.5 and sc.rates.da_delay is False and sc.rates.Tc == 2e-3
    assert sc.sensors.force.bias_N == (0.5, 2.0, 3.0) and sc.description == "a=b"
    assert sc.environment.type == "spring" and sc.environment.K == 300.0


def test_apply_overrides_creates_sections_and_copies():
    out = apply_overrides(MINIMAL, ["rates.dt=1.0e-4"])
    assert out["rates"] == {"dt": 1e-4} and "rates" not in MINIMAL


def test_unknown_override_paths_fail(full_file):
    with pytest.raises(ScenarioError, match=r"controller\.Kpp: unknown field"):
        load_scenario(full_file, ["controller.Kpp=1"])
    with pytest.raises(ScenarioError, match=r"unknown path 'duration\.x'"):
        apply_overrides(MINIMAL, ["duration.x=1"])
    with pytest.raises(ScenarioError, match=r"unknown path 'sensors\.force\.bias_N\.3'"):
        load_scenario(full_file, ["sensors.force.bias_N.3=1"])
    with pytest.raises(ScenarioError, match="expected 'dotted.path=value'"):
        apply_overrides(MINIMAL, ["controller.Kp"])


def test_file_errors_name_the_file(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nrates: {Tc: [1, 2}\n")
    with pytest.raises(ScenarioError, match="bad.yaml' is not valid YAML"):
        load_scenario(bad)
    with pytest.raises(ScenarioError, match="nothere.yaml"):
        load_scenario(tmp_path / "nothere.yaml")
    bad.write_text("- 1\n- 2\n")
    with pytest.raises(ScenarioError, match="bad.yaml': the top level must be a mapping"):
        load_scenario(bad)
    bad.write_text("name: x\nduration: -1\noperator: {trajectory: {type: hold}}\nenvironment: {type: none}\n")
    with pytest.raises(ScenarioError, match=r"(?s)bad.yaml.*duration: must be greater than 0 \(got -1\)"):
        load_scenario(bad)


def test_json_schema_has_the_sections(full_file):
    schema = scenario_json_schema()
    json.dumps(schema)
    assert schema["type"] == "object" and schema["additionalProperties"] is False
    assert set(schema["properties"]) == {"name", "description", "duration", "seed", "device", "rates", "actuators",
                                         "sensors", "operator", "environment", "controller", "logging", "divergence",
                                         "limits", "teleop"}
    assert set(schema["required"]) == {"name", "duration", "operator", "environment"}
    import jsonschema  # a test dependency (pyproject [test])
    jsonschema.Draft202012Validator.check_schema(schema)
    jsonschema.validate(yaml.safe_load(FULL_YAML), schema)
    jsonschema.validate(load_scenario(full_file).resolved_dict(), schema)


def test_resolved_dict_round_trip(full_file):
    for sc in (load_scenario(full_file), validate_scenario(MINIMAL)):
        resolved = sc.resolved_dict()
        assert json.loads(json.dumps(resolved)) == resolved, "plain JSON-able data"
        assert Scenario.model_validate(resolved).resolved_dict() == resolved
        assert validate_scenario(resolved) == sc
    assert validate_scenario(MINIMAL).resolved_dict()["controller"]["Ki"] == 100.0, "defaults filled in"


def test_override_of_a_section_the_file_leaves_to_its_defaults(tmp_path):
    """--set controller.Kp=5 on a file with no controller section keeps the default type."""
    f = tmp_path / "m.yaml"
    f.write_text(yaml.safe_dump(MINIMAL))
    sc = load_scenario(f, ["controller.Kp=5", "rates.Tc=0.002"])
    assert sc.controller.type == "impedance" and sc.controller.Kp == 5.0 and sc.rates.Tc == 0.002
    with pytest.raises(ScenarioError, match="controller.Kpp"):
        load_scenario(f, ["controller.Kpp=5"])


def test_controller_block_without_type_is_the_devices_default_controller():
    """A controller block with only gains (no type) is the default controller, for each device."""
    sc = validate_scenario({**MINIMAL, "controller": {"Kp": 4.0}})
    assert sc.controller.type == "impedance" and sc.controller.Kp == 4.0
    one_dof = {**MINIMAL, "device": {"type": "one_dof"}, "environment": {"type": "none"}}
    assert validate_scenario({**one_dof, "controller": {}}).controller.type == "virtual_wall"
    assert validate_scenario(one_dof).controller.type == "virtual_wall"
    with pytest.raises(ScenarioError, match=r"controller\.Kpp: unknown field"):
        validate_scenario({**MINIMAL, "controller": {"Kpp": 4.0}})


def test_the_impedance_controllers_old_name_still_loads():
    """type: impedance_baseline (its name before it ran all four terms of eq. 8.2) reads as
    type: impedance, with the same fields; a wrong type names both."""
    old = validate_scenario({**MINIMAL, "controller": {"type": "impedance_baseline", "Kp": 2.0}})
    new = validate_scenario({**MINIMAL, "controller": {"type": "impedance", "Kp": 2.0}})
    assert old == new and old.controller.type == "impedance"
    with pytest.raises(ScenarioError, match=r"controller: .*'impedance'"):
        validate_scenario({**MINIMAL, "controller": {"type": "impedance_base"}})


@pytest.mark.parametrize("key, value", [("name", "a\nb"), ("name", "\ud800"), ("name", "\x1b[0m"),
                                        ("description", "\x00"), ("description", "\ud800")])
def test_text_that_reaches_an_output_holds_no_control_character(key, value):
    with pytest.raises(ScenarioError, match=f"- {key}: must be"):
        validate_scenario({**MINIMAL, key: value})
    assert validate_scenario({**MINIMAL, "description": "two\nlines\tand a tab"}).description.count("\n") == 1
