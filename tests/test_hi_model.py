"""The MJCF haptic interface against the analytic model (validation rung 1, docs/architecture.md)."""
import json

import mujoco
import numpy as np
import pytest

from haptic_sim.devices.haptic_interface import checks as hic
from haptic_sim.devices.haptic_interface import mjcf
from haptic_sim.devices.haptic_interface.params import DEFAULT as P
from haptic_sim.devices.haptic_interface.plant import Indices
from haptic_sim.paths import DEFAULT_MODEL, MODELS_DIR
from model_text import differences


@pytest.fixture(scope="module")
def results():
    return {c.name: c for c in hic.run_checks(str(DEFAULT_MODEL))}


def test_committed_model_is_the_generated_one():
    """models/haptic_interface/haptic_interface.xml must not drift from params.py/mjcf.py
    (equal to round-off: tests/model_text.py)."""
    committed = (MODELS_DIR / "haptic_interface" / "haptic_interface.xml").read_text()
    assert not differences(committed, mjcf.generate())


def test_contract_names():
    m = mujoco.MjModel.from_xml_path(str(DEFAULT_MODEL))
    for j in ("theta_11", "theta_12", "theta_13", "theta_m", "motor_1", "motor_2", "motor_3", "motor_4"):
        assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j) >= 0, j
    for a in ("motor_1", "motor_2", "motor_3", "motor_4"):
        assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a) >= 0, a
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "ee") >= 0
    assert {m.key(k).name for k in range(m.nkey)} == {"home", "low_ict", "work"}
    home = m.key("home")
    jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "theta_m")
    assert home.qpos[m.jnt_qposadr[jid]] == pytest.approx(np.radians(35), abs=1e-15)


@pytest.mark.parametrize("prefix", ["keyframe", "actuator", "theta_m limits"])
def test_model_structure(results, prefix):
    group = [c for n, c in results.items() if n.startswith(prefix)]
    assert group and all(c.passed for c in group), [c for c in group if not c.passed]


def test_kinematics_agree_at_random_configurations(results):
    """P, p_z', theta_2/3, theta_m/n to 1e-9; closures to 1e-9; J to 1e-6 relative (eq. 3.26, 4.28)."""
    names = ["end-effector P: MJCF vs analytic", "median-base height p_z'", "Delta passive angles theta_2, theta_3",
             "lower angles theta_m, theta_n (3 chains)", "closure gap after initialiser",
             "gear/belt couplings after initialiser", "J vs constraint-consistent finite differences",
             "J vs MuJoCo constraint null space"]
    for n in names:
        assert results[n].passed, results[n]


def test_design_numbers_in_the_plant(results):
    group = [c for n, c in results.items() if n.startswith(("low_ict", "lower dead point", "home"))]
    assert len(group) == 6 and all(c.passed for c in group), group


def test_unpowered_fall_and_standing(results):
    """1 s under gravity at the default dt: finite, gap < 1e-4 m, rotation < 1e-3 rad, no solver
    warnings; the motor shafts follow eq. 3.30/3.35 within the gap bound; rotor PD holds the pose."""
    group = [c for n, c in results.items() if n.startswith(("fall", "stand"))]
    assert len(group) == 12 and all(c.passed for c in group), [c for c in group if not c.passed]


def test_check_model_cli(tmp_path, run_cli):
    """`haptic-sim check-model MODEL --json` exits 0 with every check passed; bad input exits 2."""
    out = run_cli(["check-model", DEFAULT_MODEL, "--json"])
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["passed"] is True
    missing = run_cli(["check-model", tmp_path / "no.xml"])
    assert missing.returncode == 2 and "does not exist" in missing.stderr
    foreign = tmp_path / "box.xml"
    foreign.write_text('<mujoco><worldbody><body><freejoint/><geom size="0.1"/></body></worldbody></mujoco>')
    res = run_cli(["check-model", foreign])
    assert res.returncode == 2 and "haptic_sim.device" in res.stderr


def test_a_broken_model_fails_the_checks():
    """The checks can fail: a model built with a wrong arm length disagrees with the analytic one."""
    wrong = mjcf.build(P.with_(a=P.a * 1.01))
    model = mujoco.MjModel.from_xml_string(mjcf.to_string(wrong))
    res = {c.name: c for c in hic._kinematic_checks(model, mujoco.MjData(model), Indices(model), P)}
    assert not res["end-effector P: MJCF vs analytic"].passed


def test_initialiser_from_P_and_theta_m():
    """§4.1: from P and theta_m every joint is set; MuJoCo's forward kinematics puts the site
    `ee` at P and every constraint holds."""
    from haptic_sim.devices.haptic_interface.plant import equality_violation, set_configuration_from_P

    m = mujoco.MjModel.from_xml_path(str(DEFAULT_MODEL))
    d = mujoco.MjData(m)
    ee = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "ee")
    for P, tm in (([0.0, 0.0, 0.511], 1.0), ([0.05, -0.03, 0.48], 1.4), ([-0.04, 0.06, 0.55], 1.8)):
        set_configuration_from_P(m, d, P, tm)
        assert np.allclose(d.site_xpos[ee], P, atol=1e-12)
        assert max(equality_violation(m, d)) < 1e-12
