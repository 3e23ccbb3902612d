"""Master-slave teleoperation: the two plants in lockstep, the couplings, the
contact, the delay-stability finding, the composed scene and the recording.

The runs are the shipped scenarios (scenarios/teleop/), each simulated once per module."""
import json

import mujoco
import numpy as np
import pytest

from haptic_sim.config.scenario import ScenarioError, load_scenario
from haptic_sim.teleop.loop import simulate_teleop as simulate
from haptic_sim.devices.sloth import dynamics as sloth_dyn
from haptic_sim.devices.sloth.kinematics import home_q
from haptic_sim.devices.sloth.params import DEFAULT as SLOTH
from haptic_sim.teleop import metrics as metrics_mod
from haptic_sim.paths import REPO_ROOT

FREE = REPO_ROOT / "scenarios/teleop/free_motion.yaml"
CONTACT = REPO_ROOT / "scenarios/teleop/contact.yaml"


def run(path, *overrides):
    scn = load_scenario(path, list(overrides))
    result = simulate(scn)
    return scn, result, metrics_mod.compute(result, scn)


@pytest.fixture(scope="module")
def free():
    return run(FREE)


@pytest.fixture(scope="module")
def contact():
    return run(CONTACT)


def _col(log, prefix, unit):
    return np.stack([log.column(f"{prefix}_{a}_{unit}") for a in "xyz"], axis=1)


def test_free_space_tracking_within_the_servo_bound(free):
    """Position-force, zero delay, free space. The slave's servo (L.1 with B = 0) lags the
    master by e = (B_slave v + M a) / K at quasi-steady state (its equation of motion with the
    gravity compensated): the bound is that with the hand's largest speed and acceleration and
    the slave's largest Cartesian mass (12.2 kg along z at home). The error must stay below it
    and be of its size (at least half: the lag is the cause, not something else)."""
    scn, result, m = free
    assert m["status"] == "ok", m["reason"]
    P0 = result.log.column("x_ref_x_m")[0], result.log.column("x_ref_y_m")[0], result.log.column("x_ref_z_m")[0]
    hand = scn.operator.trajectory.build(np.array(P0))
    t = np.linspace(0, scn.duration, 3001)
    v_max = np.max(np.linalg.norm(hand.velocity(t), axis=1))
    a_max = np.max(np.linalg.norm(hand.acceleration(t), axis=1))
    T = sloth_dyn.terms(home_q(SLOTH))
    Jinv = np.linalg.inv(T.J)
    M_max = np.max(np.linalg.eigvalsh(Jinv.T @ T.M @ Jinv))
    c = scn.teleop.coupling
    bound = (c.B_slave * v_max + M_max * a_max) / c.K
    e_max = m["position_error_free_m"]["max"]
    assert 0.5 * bound < e_max < bound, (e_max, bound)
    # the master renders F_d = 0 in free space: what the operator feels is the master's own residual
    # impedance under its force loop, well below the contact forces (the thesis' transparency, §8.3.4)
    assert m["felt_force_free_max_N"] < 0.5
    assert m["contact_samples"] == 0


def test_contact_force_reflected_at_zero_delay(contact):
    """Position-force on the block at zero delay: over the whole contact (approach impact
    included) the least-squares ratio of the felt to the contact force is 1 within 5 %, and in
    the hold the operator feels the probe's force within 1 % (the master's force loop tracks
    it). The hold force itself is the series-spring law: the hand reference is 10 mm past the
    block's surface, shared by the grasp K_T and the coupling K in series: F = 10 mm K_T K /
    (K_T + K) = 8.57 N; within 5 % (the slave's own offsets)."""
    scn, result, m = contact
    assert m["status"] == "ok", m["reason"]
    assert m["contact_samples"] > 1500  # about 2 s of the 4.6 s in contact
    assert m["force_ratio_contact"] == pytest.approx(1.0, abs=0.05)
    log = result.log
    t = log.column("t_s")
    hold = (t > 2.3) & (t < 2.9)
    F_h, F_e = -_col(log, "F_op", "N")[hold], _col(log, "F_e", "N")[hold]
    assert np.max(np.linalg.norm(F_h - F_e, axis=1)) < 0.01 * np.mean(np.linalg.norm(F_e, axis=1))
    K, K_T = scn.teleop.coupling.K, scn.operator.K_T
    assert np.mean(F_e[:, 2]) == pytest.approx(0.010 * K_T * K / (K_T + K), rel=0.05)
    # the motors stay within their ratings
    assert max(m["slave_motor_torque_max_Nm"]) < SLOTH.motor.C_nom
    assert m["constraint_violation_max_m"]["slave"] < 1e-5


def test_position_position_contact_at_zero_delay():
    scn, result, m = run(CONTACT, "teleop.architecture=position_position")
    assert m["status"] == "ok", m["reason"]
    # the P+d coupling: the slave presses with K (x_m - x_s), the master renders the same spring
    # minus its local damping B_master v_m, which vanishes in the hold
    assert m["force_ratio_contact"] == pytest.approx(1.0, abs=0.1)
    log = result.log
    t = log.column("t_s")
    hold = (t > 2.3) & (t < 2.9)
    F_h, F_e = -_col(log, "F_op", "N")[hold], _col(log, "F_e", "N")[hold]
    assert np.max(np.linalg.norm(F_h - F_e, axis=1)) < 0.05 * np.mean(np.linalg.norm(F_e, axis=1))


def test_a_delay_makes_the_bare_loop_unstable_and_the_stabilised_one_not():
    """Position-force at 10 ms one way: T.2 (haptic_sim/teleop/theory.py) predicts the loss of
    stability near 7.5 ms for the bare master and earlier with the loop's own lags; the detector
    calls it unstable (the probe bounces on the block), while the passivity controller keeps
    it stable, with the force still reflected, and logs the energy it dissipated."""
    _, _, bare = run(CONTACT, "teleop.channel.delay_s=0.01")
    assert bare["status"] == "unstable", bare
    assert "oscillation" in bare["reason"] or "force" in bare["reason"]
    _, result, tdpa = run(CONTACT, "teleop.channel.delay_s=0.01", "teleop.stabiliser.type=tdpa")
    assert tdpa["status"] == "ok", tdpa["reason"]
    assert tdpa["force_ratio_contact"] == pytest.approx(1.0, abs=0.1)
    E = tdpa["stabiliser_energy"]
    assert E["dissipated_J"] > 0
    # the observer (S.3) goes negative only where the capped damper (max_damping) could not
    # take the whole excess: a deficit of at most 1 % of the energy the controller dissipated
    assert E["observer_min_master_J"] > -0.01 * E["dissipated_J"]
    assert np.all(np.diff(result.log.column("E_diss_master_J")) >= 0)  # energy only accumulates


def test_the_channel_delays_what_the_slave_tracks():
    """The slave's reference at t is the master's position at t - T (C.1, T = 20 ms): compared
    with the master's true knob, mapped, within the master's estimate error (resolvers, 0.1 mm)."""
    scn, result, m = run(FREE, "duration=1.0", "teleop.channel.delay_s=0.02", "logging.rrd=false")
    log = result.log
    d = 20
    ref = _col(log, "x_s_ref", "m")[d:]
    x_m = _col(log, "x_m_map", "m")[:-d]
    assert np.max(np.linalg.norm(ref - x_m, axis=1)) < 1e-4
    age = log.column("age_fwd_s")[d + 1:]
    assert np.all(age == pytest.approx(0.020))


def test_contact_is_stiff_and_converged_in_dt():
    """The block's contact (solref 0.01 s, critically damped; solimp 0.99-0.999): the slave
    resting on it under a 20 N push. Its stiffness is over 100 times the coupling's K, so the
    block is rigid for the teleoperator, and it is the same at dt and dt/2 within 2 %."""
    from haptic_sim.config.teleop import SlaveSpec
    from haptic_sim.teleop.slave import SlavePlant

    spec = SlaveSpec()
    top = spec.block.center[2] + spec.block.half_size[2]
    out = []
    for dt in (5e-4, 2.5e-4):
        pl = SlavePlant(spec, dt)
        forces, pens = [], []
        for push in (10.0, 30.0):
            mujoco.mj_resetDataKeyframe(pl.model, pl.data, 0)
            for _ in range(int(1.5 / dt)):
                pl.data.xfrc_applied[pl.idx.platform, 2] = -push
                mujoco.mj_step(pl.model, pl.data)
            forces.append(pl.contact_force()[2])
            pens.append(top - (pl.P()[2] - spec.probe_length_m - spec.probe_radius_m))
        assert forces[1] - forces[0] == pytest.approx(20.0, rel=1e-3)  # static: the push goes through
        out.append((forces[1] - forces[0]) / (pens[1] - pens[0]))
    assert out[0] > 100 * 1500.0
    assert out[1] == pytest.approx(out[0], rel=0.02)


def test_wrist_sensor_reads_the_state_of_the_sample():
    """The wrist reading the slave's coupling uses (SlavePlant.settle_readings, then
    wrist_force) is of the state at the sample, not of the start of the last physics step:
    the probe's Newton equation at that state, F_c = m_p a + m_p g z - F_wrist (F_c the block
    on the probe, a the platform's acceleration: the probe is welded to it), holds to round-off
    through the slave's fall onto the block, impact included. Without settle_readings the
    reading lags by one step dt: at the impact the contact force is 20-30 N while the sensor
    still reads the free probe."""
    from haptic_sim.config.teleop import SlaveSpec
    from haptic_sim.teleop.slave import SlavePlant

    spec = SlaveSpec()
    pl = SlavePlant(spec, 5e-4)
    m, d = pl.model, pl.data
    m_p, g = spec.probe_mass_kg, -m.opt.gravity[2]
    worst, seen = 0.0, 0.0
    for k in range(600):  # 0.3 s: the unpowered slave falls 30 mm onto the block
        mujoco.mj_step(m, d)
        pl.settle_readings()
        F_c = pl.contact_force()
        a = d.qacc[pl.idx.V:pl.idx.V + 3]
        worst = max(worst, float(np.max(np.abs(F_c - (m_p * a + [0.0, 0.0, m_p * g] - pl.wrist_force())))))
        seen = max(seen, float(F_c[2]))
    assert seen > 20.0  # the impact happened
    assert worst < 1e-6 * seen


def test_scene_file_composes_both_robots():
    from haptic_sim.teleop.scene import SCENE_FILE, xml_text

    assert SCENE_FILE.read_text() == xml_text(), "regenerate: python -m haptic_sim.teleop.scene"
    model = mujoco.MjModel.from_xml_path(str(SCENE_FILE))
    names = [model.body(b).name for b in range(model.nbody)]
    assert "master/knob" in names and "slave/platform" in names and "slave/probe" in names
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "slave/block") >= 0


def test_recording_has_both_robots_and_the_force_comparison(tmp_path):
    from rerun.chunk import RrdReader

    from haptic_sim.outputs.run_files import OUTPUTS
    from haptic_sim.run import run_scenario

    scn = load_scenario(CONTACT, ["duration=0.1"])
    m = run_scenario(scn, tmp_path)
    assert m["outputs"] == list(OUTPUTS) and {p.name for p in tmp_path.iterdir()} == set(OUTPUTS)
    assert json.loads((tmp_path / "metrics.json").read_text())["status"] == "ok"
    reader = RrdReader(tmp_path / "run.rrd")
    (rec,) = reader.recordings()
    paths = {ch.entity_path for ch in reader.store(store=rec).stream().to_chunks()}
    for p in ("/master/end_effector", "/master/knob", "/slave/platform", "/slave/probe", "/scene/fixed",
              "/slave/forces/contact", "/master/forces/felt", "/signals/compare/felt_N/z",
              "/signals/compare/contact_N/z", "/signals/channel/age_fwd_s", "/signals/stabiliser/E_diss_master_J"):
        assert p in paths, p
    (bp,) = reader.blueprints()
    names = set()
    for ch in reader.store(store=bp).stream().to_chunks():
        batch = ch.to_record_batch()
        if "ViewBlueprint:display_name" in batch.schema.names:
            names.add(batch.column("ViewBlueprint:display_name").to_pylist()[-1][0])
    assert "master (left) and slave (right)" in names
    assert "force z: felt at the master vs contact at the slave [N]" in names


def test_bad_teleop_input_names_the_field(run_cli):
    with pytest.raises(ScenarioError, match="environment.type"):
        load_scenario(CONTACT, ["environment={type: spring, K: 100}"])
    with pytest.raises(ScenarioError, match="teleop.channel.loss"):
        load_scenario(CONTACT, ["teleop.channel.loss=1.5"])
    p = run_cli(["run", CONTACT, "--set", "teleop.architecture=force_force", "--out", "/nonexistent/x"], REPO_ROOT)
    assert p.returncode == 2 and "teleop.architecture" in p.stderr and "Traceback" not in p.stderr
