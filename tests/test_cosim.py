"""The co-simulation loop: multirate loop, contact, sampling, ZOH, divergence."""
import json

import mujoco
import numpy as np
import pytest
import yaml

from haptic_sim import cosim, loop_kernels
from haptic_sim.controllers.base import Controller
from haptic_sim.paths import REPO_ROOT
from haptic_sim.config.scenario import validate_scenario

BASE = {"name": "t", "duration": 0.3, "operator": {"trajectory": {"type": "hold"}}, "environment": {"type": "none"}}


def scenario(**changes):
    data = json.loads(json.dumps(BASE))
    for path, value in changes.items():
        node = data
        keys = path.split("__")
        for k in keys[:-1]:
            node = node.setdefault(k, {})
        node[keys[-1]] = value
    return validate_scenario(data)


def test_operator_contact_matches_eq_8_6():
    """Controller off, no gravity, no pin friction: the end-effector follows the hand through
    K_T, R_T as X/X_ref = (R_T s + K_T)/(M_eq s^2 + R_T s + K_T) (eq. 8.6). M_eq along x is
    measured on the plant itself (force / acceleration with every constraint active); the
    steady sine response must match |8.6| and its phase to 2 % / 0.03 rad (the mechanism is
    not exactly one mass: J changes over the 1 mm motion, the soft constraints leak)."""
    f, A = 4.0, 1e-3
    scn = scenario(duration=2.0, controller={"type": "passive"},
                   device={"overrides": {"gravity": False, "frictionloss": 0.0, "damping": 0.0}},
                   operator={"K_T": 2000.0, "R_T": 20.0, "trajectory": {"type": "sine", "amplitude": A,
                                                                        "frequency": f, "axis": "x"}})
    pl = cosim.build_plant(scn)
    m, d = pl.model, pl.data
    d.xfrc_applied[pl.knob, :3] = [1.0, 0.0, 0.0]
    mujoco.mj_forward(m, d)
    M_eq = 1.0 / d.qacc[pl.ee_dadr]
    res = cosim.simulate(scn)
    t, x = res.log.column("t_s"), res.log.column("P_x_m") - res.log.column("P_x_m")[0]
    w = 2 * np.pi * f
    keep = t > 1.0  # the free transient (zeta ~0.2) has decayed by e^-7
    basis = np.stack([np.sin(w * t[keep]), np.cos(w * t[keep])], axis=1)
    (a, b), *_ = np.linalg.lstsq(basis, x[keep] - x[keep].mean(), rcond=None)
    H = (1j * w * 20.0 + 2000.0) / (-M_eq * w**2 + 1j * w * 20.0 + 2000.0)
    assert np.hypot(a, b) / A == pytest.approx(abs(H), rel=0.02)
    assert np.arctan2(b, a) == pytest.approx(np.angle(H), abs=0.03)


class _Probe(Controller):
    """A controller that records what it was given and returns a ramp of currents."""

    signal_names = ()

    def __init__(self, plant_data):
        self.d, self.t, self.d_time, self.k = plant_data, [], [], 0

    def reset(self, reading):
        pass

    def step(self, reading):
        self.t.append(reading.t)
        self.d_time.append(self.d.time)
        self.k += 1
        return np.full(4, 0.01 * self.k)

    def signals(self):
        return np.zeros(0)


@pytest.mark.parametrize("da,comp,shift", [(False, False, 0), (True, False, 1), (False, True, 2), (True, True, 3)])
def test_sampling_instants_and_zero_order_hold(monkeypatch, da, comp, shift):
    """Readings at exactly t = k Tc (the plant clock agrees to round-off); each output is held
    over whole periods and starts at the sample (ZOH), Tc/2 later (D/A delay) or Tc later
    (computation delay) — here Tc = 4 dt, so 0, 2, 4 or 6 physics steps late."""
    scn = scenario(duration=0.02, rates={"Tc": 1e-3, "dt": 2.5e-4, "da_delay": da, "compute_delay": comp})
    probes, seen = [], []
    real_build_plant = cosim.build_plant

    def build_plant(s):
        pl = real_build_plant(s)
        probes.append(_Probe(pl.data))
        return pl

    monkeypatch.setattr(cosim, "build_plant", build_plant)
    # a fresh probe per call: the loop builds its controller, then a spare for the warm-up
    # (loop_parts.warm_up); the run's is the first
    controllers = []
    monkeypatch.setattr(cosim, "build_controller",
                        lambda *a: controllers.append(_Probe(probes[-1].d)) or controllers[-1])
    # the held references each physics step of the plant gets: the compiled steps
    # (physics_steps, here one step per call) and the steps taken one at a time
    real_inputs, real_steps = loop_kernels._physics_inputs, loop_kernels.physics_steps

    def physics_inputs(k, contact, motors, drive):
        seen.append(motors.i_hold.copy())
        return real_inputs(k, contact, motors, drive)

    def physics_steps(k, stop, first, mj, contact, motors, drive):
        while k < stop:
            seen.append(motors.i_hold.copy())
            if real_steps(k, k + 1, first, mj, contact, motors, drive) == k:  # a current loop saturated: the caller finishes the step
                return k
            k += 1
        return k

    monkeypatch.setattr(loop_kernels, "_physics_inputs", physics_inputs)
    monkeypatch.setattr(loop_kernels, "physics_steps", physics_steps)
    cosim.simulate(scn)
    probe = controllers[0]
    k = np.arange(len(probe.t))
    assert np.array_equal(probe.t, k * 1e-3)
    np.testing.assert_allclose(probe.d_time, k * 1e-3, atol=1e-12)
    seen = np.array(seen)[:, 0]
    expected = np.array([0.01 * (max(j - shift * 2, 0) // 4 + 1) if j >= shift * 2 else 0.0 for j in range(len(seen))])
    np.testing.assert_allclose(seen, expected, atol=1e-15)


def test_same_scenario_and_seed_give_identical_numbers():
    data = dict(BASE, duration=0.5, seed=3, operator={"trajectory": {"type": "traj2", "ramp_duration": 0.1}},
                environment={"type": "spring", "K": 500.0},
                sensors={"force": {"noise_std_N": 0.05, "bandwidth_hz": 300.0}})
    runs = [cosim.simulate(validate_scenario(data)) for _ in range(2)]
    cols = [c for c in runs[0].log.columns if c != "controller_step_us"]
    for c in cols:
        assert np.array_equal(runs[0].log.column(c), runs[1].log.column(c)), c
    other = cosim.simulate(validate_scenario(dict(data, seed=4)))
    assert not np.array_equal(other.log.column("F_m_z_N"), runs[0].log.column("F_m_z_N"))


def test_controller_holds_the_device_against_gravity():
    """Baseline controller, hand holding still: the end-effector stays within 0.1 mm and the
    force the operator feels stays below 0.1 N, and below 0.01 N once the start-up transient
    is over (gravity compensation, eq. 5.19-5.21). The transient: the current loops start
    from zero current at t = 0 while gravity acts, and reach the holding torque with their
    500 Hz lag (measured peak 0.077 N at 11 ms, 0.006 N at 0.1 s)."""
    res = cosim.simulate(scenario(duration=1.0))
    drift = np.abs(res.log.column("P_z_m") - res.log.column("P_z_m")[0]).max()
    assert res.status == "ok" and drift < 1e-4
    F = np.abs(res.log.column("F_m_z_N"))
    assert F.max() < 0.1
    assert F[res.log.column("t_s") >= 0.1].max() < 0.01


@pytest.mark.parametrize("change,field", [
    ({"operator": {"trajectory": {"type": "hold"}, "stifness": 3}}, "operator.stifness"),
    ({"duration": "long"}, "duration"),
    ({"rates": {"Tc": 1e-3, "dt": 3e-4}}, "rates"),
    ({"environment": {"type": "spring", "K": -5.0}}, "environment.K"),
])
def test_bad_scenarios_exit_2_naming_the_field(tmp_path, run_cli, change, field):
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({**BASE, **change}))
    out = tmp_path / "out"
    res = run_cli(["run", bad, "--out", out], REPO_ROOT)
    assert res.returncode == 2, res.stderr
    assert field in res.stderr
    assert not out.exists(), "no output presented as a result"


def test_forced_divergence_exits_3_and_keeps_the_log(tmp_path, run_cli):
    """An explicit contact spring of 1e8 N/m at dt = 0.5 ms is numerically unstable
    (omega dt >> 2): the run must stop, say why, and keep what it logged."""
    sc = tmp_path / "div.yaml"
    sc.write_text(yaml.safe_dump({**BASE, "operator": {"K_T": 1e8, "trajectory": {"type": "traj2"}}}))
    out = tmp_path / "out"
    res = run_cli(["run", sc, "--out", out, "--no-rrd"], REPO_ROOT)
    assert res.returncode == 3, res.stdout + res.stderr
    m = json.loads((out / "metrics.json").read_text())
    assert m["status"] in ("diverged", "unstable") and m["reason"]
    import pyarrow.parquet as pq

    table = pq.read_table(out / "timeseries.parquet")
    assert table.num_rows == m["samples"] >= 2
    assert (out / "report.png").stat().st_size > 0


@pytest.mark.parametrize("compiled", [True, False], ids=["compiled samples", "interpreted"])
def test_mujoco_reset_on_a_bad_state_stops_the_run_at_once(monkeypatch, compiled):
    """MuJoCo answers a NaN velocity with a warning and a reset of mjData (time back to 0,
    the keyframe lost): the loop must stop at the next sample, not log the reset plant. The
    velocity is spoilt after sample 250's physics steps (where a compiled call pauses:
    compiled_loop.SAMPLES_PER_CALL), so sample 251's steps reset mjData and sample 252 stops."""
    from haptic_sim import compiled_loop

    assert compiled_loop.SAMPLES_PER_CALL == 250
    scn = scenario(duration=0.4)
    real_build_plant = cosim.build_plant
    box = {}

    def build_plant(s):
        box["pl"] = real_build_plant(s)
        return box["pl"]

    def progress(k, n):
        if k == 251:
            box["pl"].data.qvel[0] = np.nan

    monkeypatch.setattr(cosim, "build_plant", build_plant)
    calls = []
    if compiled:
        real_run = compiled_loop.CompiledSamples.run
        monkeypatch.setattr(compiled_loop.CompiledSamples, "run",
                            lambda self, *a: calls.append(real_run(self, *a)) or calls[-1])
    else:
        monkeypatch.setattr(compiled_loop.CompiledSamples, "of", classmethod(lambda cls, sim: None))
    res = cosim.simulate(scn, progress=progress)
    assert calls[-1:] == ([compiled_loop.CHECK_FAILED] if compiled else [])
    assert res.status == "diverged" and "0.2520" in res.reason, res.reason
    t = res.log.column("t_s")
    assert t[-1] == pytest.approx(0.252) and np.all(np.diff(t) > 0)
    assert np.isfinite(res.log.column("P_z_m")[:-1]).all()


def test_run_writes_the_four_outputs(tmp_path, run_cli):
    """From another directory: a shipped scenario is found by its path in the package data."""
    out = tmp_path / "out"
    res = run_cli(["run", "scenarios/default.yaml", "--out", out, "--set", "duration=0.3"], tmp_path)
    assert res.returncode == 0, res.stderr
    for f in ("metrics.json", "timeseries.parquet", "run.rrd", "report.png"):
        assert (out / f).stat().st_size > 0, f
    m = json.loads((out / "metrics.json").read_text())
    for key in ("status", "reason", "sim_time_s", "wall_time_s", "realtime_factor", "force_error_max_N",
                "force_error_rms_N", "motor_torque_rms_Nm", "motor_torque_max_Nm", "motor_speed_max_rpm", "ict_min",
                "ict_mean", "constraint_violation_max_m", "controller_step_us"):
        assert key in m, key
    assert m["status"] == "ok" and m["sim_time_s"] == pytest.approx(0.3)
    schema = run_cli(["schema"])
    assert schema.returncode == 0 and "environment" in json.loads(schema.stdout)["properties"]


def test_results_are_converged_in_dt():
    """docs/architecture.md: halving dt changes the headline metrics by < 1 % (default scenario, 1.5 s,
    dt = 0.5 ms against 0.25 ms)."""
    from haptic_sim.outputs import metrics
    from haptic_sim.config.scenario import load_scenario

    out = []
    for dt in (5e-4, 2.5e-4):
        scn = load_scenario(REPO_ROOT / "scenarios" / "default.yaml", [f"rates.dt={dt!r}", "duration=1.5"])
        out.append(metrics.compute(cosim.simulate(scn), scn))
    a, b = out
    for key in ("force_error_max_N", "force_error_rms_N", "force_measured_max_N"):
        assert a[key]["norm"] == pytest.approx(b[key]["norm"], rel=0.01), key
    np.testing.assert_allclose(a["motor_torque_rms_Nm"], b["motor_torque_rms_Nm"], rtol=0.01)


def test_true_desired_force_is_the_environment_at_the_plant_state():
    """F_d_true (logged) is the environment's force at the plant's true P (eq. of
    environments.Spring, F = -K (P - anchor) with the anchor at P0), and F_err_true =
    F_d_true - F_m; the controller's own F_d is computed from the resolvers, so it differs."""
    res = cosim.simulate(scenario(duration=0.3, operator={"trajectory": {"type": "traj2", "ramp_duration": 0.1}},
                                  environment={"type": "spring", "K": 500.0}))
    log = res.log
    P = np.stack([log.column(f"P_{a}_m") for a in "xyz"], axis=1)
    F_true = np.stack([log.column(f"F_d_true_{a}_N") for a in "xyz"], axis=1)
    np.testing.assert_allclose(F_true, -500.0 * (P - P[0]), rtol=0, atol=1e-9)
    F_m = np.stack([log.column(f"F_m_{a}_N") for a in "xyz"], axis=1)
    np.testing.assert_allclose(np.stack([log.column(f"F_err_true_{a}_N") for a in "xyz"], axis=1), F_true - F_m)
    F_d = np.stack([log.column(f"F_d_{a}_N") for a in "xyz"], axis=1)
    assert 0 < np.abs(F_d - F_true).max() < 0.05  # resolver quantisation and estimation, not a different law


def test_the_warm_up_leaves_a_stateful_environment_untouched():
    """The warm-up steps a spare controller before the clock starts; its environment must be
    its own. An obstacle's time ramp (environments.ObstacleTimeRamp) starting in contact rises
    by stiffness x approach speed x Tc per sample from its first call: the controller's F_d
    and the loop's true F_d (an environment of its own, at the true P) read the same ramp at
    every sample. A shared environment put the controller's one sample ahead (0.2 vs 0.1 N)."""
    from haptic_sim.config.scenario import load_scenario
    from haptic_sim.cosim import simulate

    from haptic_sim.paths import SCENARIOS_DIR

    scn = load_scenario(SCENARIOS_DIR / "thesis" / "obstacle_traj3_v005.yaml",
                        ["duration=0.01", "environment.point=[0.0, 0.0, 0.521]"])  # P0 10 mm inside the ramp
    log = simulate(scn).log
    F_d, F_true = log.column("F_d_z_N"), log.column("F_d_true_z_N")
    rate = 2000.0 * 0.05  # N/s
    assert F_true[0] == pytest.approx(-rate * scn.rates.Tc, rel=1e-12)
    np.testing.assert_array_equal(F_d, F_true)


def test_a_controller_warmed_before_in_the_process_gets_no_spare(monkeypatch):
    """loop_parts.warm_up steps a spare controller so its kernels load before the clock starts;
    a later run of the same controller kind (a sweep worker's next run) skips it, and runs
    to the same numbers."""
    from haptic_sim import loop_parts

    monkeypatch.setattr(loop_parts, "_WARMED", set())
    real, built = cosim.build_controller, []
    monkeypatch.setattr(cosim, "build_controller", lambda *a: built.append(1) or real(*a))
    scn = scenario(duration=0.05, environment={"type": "spring", "K": 300.0})
    first = cosim.simulate(scn)
    n_first = len(built)
    second = cosim.simulate(scn)
    assert (n_first, len(built) - n_first) == (2, 1)  # the run's own and the spare, then the run's own
    for c in first.log.columns:
        if c != "controller_step_us":
            assert np.array_equal(first.log.column(c), second.log.column(c), equal_nan=True), c
