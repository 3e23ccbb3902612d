"""The S.L.O.T.H. in the co-simulation loop: the §2.1 pick-and-place under each controller,
within the motors' ratings, with tracking errors bounded (models/sloth/README.md,
"Controllers", gives the measurements and the reasons for the bounds)."""
import numpy as np
import pytest

from haptic_sim.config.scenario import load_scenario
from haptic_sim.controllers.base import Reading
from haptic_sim.controllers.slave import build_slave_controller
from haptic_sim.cosim import build_plant, simulate
from haptic_sim.devices.sloth import dynamics as Dy
from haptic_sim.devices.sloth import kinematics as K
from haptic_sim.devices.sloth.params import DEFAULT as p
from haptic_sim.engine.trajectories import PickPlace
from haptic_sim.outputs.metrics import compute
from haptic_sim.paths import SCENARIOS_DIR

#: one approach (0.5 s) and two duty cycles
SHORT = ["duration=1.3", "logging.rrd=false"]
#: place tolerance of a small part set into a nest with 1 mm of clearance: +-0.5 mm. The
#: controller may use half of it at the place (and pick) instants, the rest is left to the
#: parts, the fixture and calibration. Measured (5e-4 s, README "Controllers"): 0.09 mm
#: computed torque, 0.17 mm PD + G, 0.24 mm Cartesian impedance.
PAUSE_BOUND_M = 2.5e-4
#: path error while moving: the 1 mm clearance to neighbouring parts the part must keep in
#: transit. Measured: 0.19 mm computed torque, 0.54 mm Cartesian impedance (PD + G, 0.97 mm,
#: is bounded by its own estimate below).
PATH_BOUND_M = 1e-3

def _run(name, overrides=()):
    scn = load_scenario(SCENARIOS_DIR / "sloth" / f"{name}.yaml", [*SHORT, *overrides])
    result = simulate(scn)
    return scn, result, compute(result, scn)


def _pause_error(log, approach=0.5):
    """Largest |P - P_ref| over the last 15 ms of each 25 ms pause (the gripper acts there)."""
    t = log.column("t_s") - approach
    tc = np.mod(t, 0.4)
    at_rest = (t > 0) & (((tc > 0.185) & (tc < 0.2)) | (tc > 0.385))
    return float(np.max(log.column("track_err_m")[at_rest]))


@pytest.fixture(scope="module")
def computed_torque():
    return _run("pick_place")


def test_computed_torque_tracks_the_duty_within_the_ratings(computed_torque):
    scn, result, m = computed_torque
    assert result.status == "ok", result.reason
    assert m["within_ratings"]
    assert m["tracking_error_max_m"] < PATH_BOUND_M
    assert _pause_error(result.log) < PAUSE_BOUND_M
    # the closures stay tight under the 4 g duty (README "Solver settings": 6 um, 1 urad measured)
    assert m["constraint_violation_max_m"] < 2e-5 and m["tilt_max_rad"] < 5e-6


def test_torques_are_the_inverse_dynamics_of_the_duty(computed_torque):
    """With the platform on its reference, the motor torques are those the analytic model
    (D.1) gives for the reference motion: RMS within 3 % (what feedback adds)."""
    scn, result, m = computed_torque
    start = np.asarray(p.home_P) + [-0.1, 0.0, -0.025]
    tr = PickPlace(start)
    t = np.arange(0.0, 0.8, 1e-3)
    tau = []
    for x, v, a in zip(tr.position(t), tr.velocity(t), tr.acceleration(t)):
        q = K.ik(x)
        Ji = np.linalg.inv(K.jacobian(q))
        qd = Ji @ v
        qdd = Ji @ (a - K.motion(q, qd)["Jdot_qd"])
        tau.append(Dy.motor_torques(q, qd, qdd))
    rms_model = np.sqrt(np.mean(np.square(tau), axis=0))
    log = result.log
    s = log.column("t_s") >= 0.5
    rms_run = np.sqrt([np.mean(log.column(f"tau_m_{k}_Nm")[s] ** 2) for k in (1, 2, 3)])
    assert np.allclose(rms_run, rms_model, rtol=0.03)


def test_pd_gravity_error_is_the_uncompensated_inertia_over_its_stiffness():
    """PD + G leaves the inertial and velocity forces to the feedback: the carriage error is
    about (M q''_d + C q'_d)/Kp (the quasi-static estimate; its 30 Hz loop is 12 x the duty's
    fundamental). Measured platform error within a factor 2 of the estimate mapped through J."""
    scn, result, m = _run("pick_place_pd_gravity")
    assert result.status == "ok", result.reason
    assert m["within_ratings"]
    start = np.asarray(p.home_P) + [-0.1, 0.0, -0.025]
    tr = PickPlace(start)
    est = 0.0
    for x, v, a in zip(*(f(np.arange(0.0, 0.4, 1e-3)) for f in (tr.position, tr.velocity, tr.acceleration))):
        q = K.ik(x)
        J = K.jacobian(q)
        qd = np.linalg.solve(J, v)
        qdd = np.linalg.solve(J, a - K.motion(q, qd)["Jdot_qd"])
        t = Dy.terms(q, qd)
        est = max(est, float(np.linalg.norm(J @ ((t.M @ qdd + t.h - t.G) / scn.controller.Kp))))
    assert 0.5 * est < m["tracking_error_max_m"] < 2.0 * est
    assert _pause_error(result.log) < PAUSE_BOUND_M


def test_cartesian_impedance_tracks_the_duty():
    scn, result, m = _run("pick_place_cartesian_impedance")
    assert result.status == "ok", result.reason
    assert m["within_ratings"]
    assert m["tracking_error_max_m"] < PATH_BOUND_M
    assert _pause_error(result.log) < PAUSE_BOUND_M


def test_the_slave_renders_a_virtual_spring_like_the_master():
    """Cartesian impedance with K = 0 and the scenario's spring K_e at the platform; the
    operator's hand (contact K_T) moves 20 mm along x and holds: the platform settles where
    the two springs balance, K_T (x_h - P) = K_e (P - P0), i.e. at K_T/(K_T + K_e) of the
    hand's move (to 2 %: the residual oscillation after 1.5 s)."""
    K_e = 2000.0
    scn = load_scenario(SCENARIOS_DIR / "sloth" / "pick_place_cartesian_impedance.yaml", [
        "duration=2.0", "logging.rrd=false", "controller.K=0", "controller.B=100",
        "controller.reference={type: hold}", f"environment={{type: spring, K: {K_e}}}",
        "operator={K_T: 2000.0, R_T: 20.0, trajectory: {type: approach, target_offset: [0.02, 0, 0], duration: 0.5}}"])
    result = simulate(scn)
    assert result.status == "ok", result.reason
    x = result.log.column("P_x_m")
    expected = scn.operator.K_T / (scn.operator.K_T + K_e) * 0.02
    assert x[-1] - x[0] == pytest.approx(expected, rel=0.02)


def test_reference_can_be_set_at_run_time():
    """What the teleoperation issue needs: the controller follows set_reference(P) instead of
    its trajectory, without an operator's hand on the device."""
    scn = load_scenario(SCENARIOS_DIR / "sloth" / "pick_place.yaml", ["controller.reference={type: hold}"])
    pl = build_plant(scn)
    ctl = build_slave_controller(scn, scn.environment.build(pl.P().copy(), scn.rates.Tc), pl)
    ctl.reset(Reading(0.0, pl.motor_q().copy(), np.full(3, np.nan)))
    target = np.asarray(p.home_P) + [0.03, -0.02, 0.01]
    ctl.set_reference(target)
    ctl.step(Reading(1e-3, pl.motor_q().copy(), np.full(3, np.nan)))
    sig = dict(zip(ctl.signal_names, ctl.signals()))
    assert np.allclose([sig[f"q_ref_{k}_m"] for k in (1, 2, 3)], K.ik(target), atol=1e-12)
    ctl.clear_reference()
    ctl.step(Reading(2e-3, pl.motor_q().copy(), np.full(3, np.nan)))
    sig = dict(zip(ctl.signal_names, ctl.signals()))
    assert np.allclose([sig[f"P_ref_{a}_m"] for a in "xyz"], p.home_P, atol=1e-12)


def test_bad_pick_place_is_a_clear_error():
    from haptic_sim.config.scenario import ScenarioError

    with pytest.raises(ScenarioError, match="pause"):
        load_scenario(SCENARIOS_DIR / "sloth" / "pick_place.yaml", ["controller.reference.pause=0.3"])
    with pytest.raises(ScenarioError, match="sloth"):
        load_scenario(SCENARIOS_DIR / "sloth" / "pick_place.yaml", ["device.type=haptic_interface"])


def test_current_loop_mean_torque_is_second_order_in_dt():
    """actuators.torque_output = mean (the default): the torque handed to the plant for a
    step is the exact mean of the current loop's torque over it (the integral row of its
    matrix exponential), so its integral over a current step response is the continuous
    loop's at every dt; the end-of-step torque's converges as dt (a dt/2 lead)."""
    from haptic_sim.engine.actuators import CurrentLoop
    from haptic_sim.engine.motors import YASKAWA_SGM7J_04A

    def impulse(dt, mode, T=4e-3):
        loop = CurrentLoop([YASKAWA_SGM7J_04A], torque_output=mode)
        loop.reset()
        n = round(T / dt)
        return sum(float(loop.step(np.array([2.0]), np.zeros(1), dt)[0]) * dt for _ in range(n))

    exact = impulse(1e-6, "mean")
    err = {mode: [abs(impulse(dt, mode) - exact) for dt in (2e-4, 1e-4)] for mode in ("end", "mean")}
    assert err["end"][0] / err["end"][1] == pytest.approx(2.0, rel=0.15)  # first order
    assert max(err["mean"]) < 1e-9 * abs(exact)  # exact (round-off of the sums only)
    assert err["end"][1] > 1e-4 * abs(exact)


def test_recording_has_the_sloth_in_3d(computed_torque, tmp_path):
    """run.rrd of the pick-and-place: every S.L.O.T.H. body is an animated entity."""
    from rerun.chunk import RrdReader

    from haptic_sim.outputs.recording import body_path, write_rrd

    scn, result, m = computed_torque
    path = write_rrd(tmp_path / "run.rrd", result.model, result.log, recording_name="sloth")
    reader = RrdReader(path)
    (entry,) = reader.recordings()
    temporal = {ch.entity_path for ch in reader.store(store=entry).stream().to_chunks() if not ch.is_static}
    names = ["platform", "carriage_1", "rod_32", "rotor_2"]
    assert {body_path(result.model, result.model.body(n).id) for n in names} <= temporal


def test_run_writes_the_four_outputs(tmp_path):
    """haptic-sim run on the S.L.O.T.H.: metrics.json, timeseries.parquet, run.rrd and the
    tracking report.png, status ok."""
    from haptic_sim.run import run_scenario

    scn = load_scenario(SCENARIOS_DIR / "sloth" / "pick_place.yaml", ["duration=0.6"])
    m = run_scenario(scn, tmp_path)
    assert m["status"] == "ok" and m["within_ratings"]
    for name in ("metrics.json", "timeseries.parquet", "run.rrd", "report.png"):
        assert (tmp_path / name).stat().st_size > 1000, name
