"""The analytic plant (``device.backend: analytic``, haptic_sim.engine.analytic_plant) against
MuJoCo's, its integrator's order, and the backend's contract in the loop: the same log
columns, the refusals of what the minimal model cannot carry (exit 2, the field named).

What limits the open-loop agreement with MuJoCo (tests/test_hi_dynamics.py's module
docstring): MuJoCo's soft equality constraints, about 1e-5 rad over 0.2 s with RK4 at
0.5 ms (the existing bound there is 3e-5 rad), and the rods' spin about their own axes
that the thesis' lumping leaves out (1e-5 of H). The analytic plant's own integration
error at the loop's dt is far below that (the convergence test: RK4, fourth order).
"""
import json
import mujoco

import numpy as np
import pytest

from haptic_sim import cosim
from haptic_sim.config.scenario import load_scenario
from haptic_sim.devices.haptic_interface import dynamics as D
from haptic_sim.devices.haptic_interface import kinematics as K
from haptic_sim.devices.haptic_interface import transmission as tr
from haptic_sim.devices.haptic_interface.analytic import KNOB, MOT, N_QPOS
from haptic_sim.devices.haptic_interface.plant import Indices, set_configuration, velocity_basis
from haptic_sim.engine import analytic_plant as ap
from haptic_sim.paths import DEFAULT_MODEL, SCENARIOS_DIR

from cli_harness import call

DEFAULT = SCENARIOS_DIR / "default.yaml"
Q_WORK = K.ik([0.0, 0.0, 0.511], np.radians(77.5))
DT, T = 5e-4, 0.2
#: the reference motion whose inverse-dynamics torques drive both plants (no feedback)
AMP, FREQ, PHASE = np.array([0.10, 0.12, -0.08, 0.30]), np.array([3.0, 2.0, 4.0, 2.5]), np.array([0.3, -0.5, 1.0, 0.2])
F_KNOB = np.array([3.0, -2.0, 5.0])


def reference(t):
    w = 2 * np.pi * FREQ
    arg = w * t + PHASE
    return Q_WORK + AMP * (np.sin(arg) - np.sin(PHASE)), AMP * w * np.cos(arg), -AMP * w * w * np.sin(arg)


def torque_sequence() -> np.ndarray:
    """The motor torques of each 0.5 ms step: the inverse dynamics at the step's midpoint."""
    out = []
    for k in range(int(round(T / DT))):
        q, qd, qdd = reference((k + 0.5) * DT)
        out.append(tr.motor_torques(D.inverse_dynamics(q, qd, qdd, F_KNOB), q))
    return np.array(out)


@pytest.fixture(scope="module")
def analytic_hi():
    return cosim.build_plant(load_scenario(DEFAULT, ["device.backend=analytic"])).analytic


def analytic_run(pa, taus, n_int=None, method=None) -> np.ndarray:
    """q after each step of a fresh analytic plant (the device of ``pa``; the shipped method
    and step unless given) from the reference's start, driven by ``taus`` with the knob force F_KNOB."""
    n_int = pa.record.n_int if n_int is None else n_int
    method = pa.record.method if method is None else method
    r = pa.record
    x0 = np.concatenate([reference(0.0)[0], reference(0.0)[1]])
    p = ap.AnalyticPlant(r.device, x0, DT, n_int, method, np.stack([r.lo, r.hi], axis=1), N_QPOS, N_QPOS)
    p.F_knob[:] = F_KNOB
    qs = []
    for tau in taus:
        p.ctrl[:] = tau
        p.step()
        qs.append(p.x[:4].copy())
    return np.array(qs)


def test_analytic_hi_follows_mujoco_open_loop(analytic_hi):
    """Both plants driven by the same motor torques for 0.2 s (MuJoCo with RK4 at 0.5 ms, pin
    friction off, the hand's force on the knob body as the loop applies it; the analytic
    plant as shipped, at J^T F on P): q(t) agree within 3e-5 rad (module docstring; the
    shipped midpoint step's own error is 7e-6 rad here, RK4's 1e-11), on excursions of
    0.3 rad; the torques are within the motors' ranges (nothing clamped)."""
    taus = torque_sequence()
    assert np.all(np.abs(taus) < analytic_hi.record.hi)
    m = mujoco.MjModel.from_xml_path(str(DEFAULT_MODEL))
    m.dof_frictionloss[:] = 0.0
    m.dof_damping[:] = 0.0
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    d, idx = mujoco.MjData(m), Indices(m)
    d.qvel[:] = velocity_basis(m, d, Q_WORK, idx) @ reference(0.0)[1]  # (it sets q = Q_WORK)
    d.xfrc_applied[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "knob"), :3] = F_KNOB
    q_mj = []
    for tau in taus:
        d.ctrl[:] = tau
        mujoco.mj_step(m, d)
        q_mj.append(d.qpos[idx.q].copy())
    q_an = analytic_run(analytic_hi, taus)
    err = np.abs(q_an - np.array(q_mj)).max()
    moved = np.abs(q_an - Q_WORK).max()
    print(f"\nopen loop 0.2 s: max |q_analytic - q_mujoco| = {err:.2e} rad over excursions of {moved:.2f} rad")
    assert moved > 0.2
    assert err < 3e-5


def test_analytic_outputs_are_the_transmission_and_kinematics(analytic_hi):
    """The loop-facing buffers: motor angles by eq. 3.30/3.35, P by the direct kinematics, V = J q_dot."""
    p = analytic_hi
    x_saved = p.x.copy()
    q, qd = reference(0.05)[:2]
    p.x[:] = np.concatenate([q, qd])
    p.refresh()
    try:
        assert np.allclose(p.qpos[MOT:MOT + 4], tr.motor_angles(q), atol=1e-14)
        assert np.allclose(p.qvel[MOT:MOT + 4], tr.motor_jacobian(q) @ qd, atol=1e-13)
        assert np.allclose(p.qpos[KNOB:KNOB + 3], K.forward(q), atol=1e-14)
        assert np.allclose(p.qvel[KNOB:KNOB + 3], K.jacobian(q) @ qd, atol=1e-13)
    finally:
        p.x[:] = x_saved
        p.refresh()


def test_the_memo_changes_no_step_and_serves_only_its_own_state(analytic_hi):
    """The step's first stage reads the terms the previous step's outputs kept (the device's
    memo): a run with the memo emptied before every step gives the same q to the bit; after
    the state is set from outside (a reset), the step is that of a fresh plant from it."""
    taus = torque_sequence()[:100]
    r = analytic_hi.record
    x0 = np.concatenate([reference(0.0)[0], reference(0.0)[1]])

    def run(forget_each_step):
        p = ap.AnalyticPlant(r.device, x0, DT, 1, ap.MIDPOINT, np.stack([r.lo, r.hi], axis=1), N_QPOS, N_QPOS)
        p.F_knob[:] = F_KNOB
        for tau in taus:
            if forget_each_step:
                p.memo[:] = np.nan
            p.ctrl[:] = tau
            p.step()
        return p

    kept, forgotten = run(False), run(True)
    assert np.array_equal(kept.x, forgotten.x) and np.array_equal(kept.qvel, forgotten.qvel)
    kept.x[:] = x0  # set from outside: the memo is of the last step's end state, not of x0
    kept.step()
    fresh = ap.AnalyticPlant(r.device, x0, DT, 1, ap.MIDPOINT, np.stack([r.lo, r.hi], axis=1), N_QPOS, N_QPOS)
    fresh.ctrl[:], fresh.F_knob[:] = kept.ctrl, kept.F_knob
    fresh.step()
    assert np.array_equal(kept.x, fresh.x)


@pytest.mark.parametrize("method, order", [(ap.EULER, 1), (ap.MIDPOINT, 2), (ap.RK4, 4)])
def test_integrator_order_of_convergence(analytic_hi, method, order):
    """Halving the integration step (1, 2, 4 steps per 0.5 ms physics step, the torques held
    over it) shrinks the error of q after 0.2 s against 64 RK4 steps per physics step by
    2^order: the observed order is the method's within 0.5."""
    taus = torque_sequence()
    ref = analytic_run(analytic_hi, taus, 64, ap.RK4)[-1]
    errs = [np.abs(analytic_run(analytic_hi, taus, n, method)[-1] - ref).max() for n in (1, 2, 4)]
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    print(f"\nmethod {method}: errors {errs}, orders {orders}")
    assert np.all(np.abs(orders - order) < 0.5)


def _metrics_and_columns(sets):
    scn = load_scenario(DEFAULT, ["duration=0.3", *sets])
    res = cosim.simulate(scn)
    return res, tuple(res.log.columns)


@pytest.mark.slow
def test_analytic_run_logs_the_mujoco_runs_columns_and_moves_the_bodies():
    """The same log schema on either backend, and the logged body poses follow the analytic
    plant's q (the knob's body at the logged P, not at its start)."""
    mj, cols_mj = _metrics_and_columns([])
    an, cols_an = _metrics_and_columns(["device.backend=analytic"])
    assert mj.status == an.status == "ok"
    assert cols_an == cols_mj
    knob = mujoco.mj_name2id(an.model, mujoco.mjtObj.mjOBJ_BODY, "end_effector")
    P = np.stack([an.log.column(f"P_{a}_m") for a in "xyz"], axis=1)
    assert np.abs(an.log.body_xpos[: an.log.n, knob] - P).max() < 1e-12
    assert np.ptp(P[:, 2]) > 1e-3
    # the two simulators of the same device: the knob's path within 0.1 mm over the 0.3 s
    P_mj = np.stack([mj.log.column(f"P_{a}_m") for a in "xyz"], axis=1)
    assert np.abs(P - P_mj).max() < 1e-4


def test_cli_run_on_the_analytic_backend_exits_0(tmp_path):
    ans = call(["run", str(DEFAULT), "--set", "duration=0.2", "--set", "device.backend=analytic", "--no-rrd",
                "--no-report", "--out", str(tmp_path / "out")], tmp_path)
    assert ans.rc == 0, ans.out + ans.err


@pytest.mark.parametrize("sets, field", [
    (["device.backend=analytic", "device.overrides.friction.tight_pins=true"], "device.overrides.friction"),
    (["device.backend=analytic", "device.overrides.frictionloss=0.01"], "device.overrides.frictionloss"),
    (["device.backend=analytic", "rates.integrator=RK4"], "rates.integrator"),
    (["device.backend=mujo"], "device.backend"),
], ids=["friction model", "pin friction", "MuJoCo integrator", "unknown backend"])
def test_what_the_analytic_plant_cannot_carry_is_refused(tmp_path, sets, field):
    argv = ["run", str(DEFAULT), "--no-rrd", "--no-report", "--out", str(tmp_path / "out")]
    for s in sets:
        argv += ["--set", s]
    ans = call(argv, tmp_path)
    assert ans.rc == 2 and ans.exc is None
    text = ans.out + ans.err
    assert field in text and "device.backend" in text


@pytest.mark.slow
def test_teleoperation_runs_its_master_on_the_analytic_plant(tmp_path):
    """device.backend is the master's (the scenario's device): free motion on the analytic
    master follows the same slave as on MuJoCo's, the master-slave error within 1 % (no
    contact: the probe's contact with the block is the slave's, in MuJoCo either way)."""
    out = {}
    for backend in ("mujoco", "analytic"):
        ans = call(["run", str(SCENARIOS_DIR / "teleop" / "free_motion.yaml"), "--set", f"device.backend={backend}",
                    "--set", "duration=1.0", "--no-rrd", "--no-report", "--out", str(tmp_path / backend)], tmp_path)
        assert ans.rc == 0, ans.out + ans.err
        out[backend] = json.loads((tmp_path / backend / "metrics.json").read_text())
    assert out["analytic"]["constraint_violation_max_m"]["master"] == 0.0
    for k in ("max", "rms"):
        a, m = out["analytic"]["position_error_free_m"][k], out["mujoco"]["position_error_free_m"][k]
        assert a == pytest.approx(m, rel=0.01)


def test_logged_poses_come_from_the_initialisers_configuration():
    """plant.qpos_along (the logged body poses of an analytic run) is plant.qpos_for, row by row."""
    from haptic_sim.devices.haptic_interface.checks import random_configurations
    from haptic_sim.devices.haptic_interface.plant import qpos_along, qpos_for

    m = mujoco.MjModel.from_xml_path(str(DEFAULT_MODEL))
    Q = np.array(random_configurations(20, seed=5))
    assert np.abs(qpos_along(m, Q) - np.array([qpos_for(m, q) for q in Q])).max() < 1e-12


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["mujoco", "analytic"])
def test_bench_prints_the_physics_cost_for_either_backend(backend):
    """haptic-sim bench: us per simulated ms of the loop and of the bare plant, their ratio and
    the realtime factor, on either backend (figures printed, not asserted)."""
    from haptic_sim import bench

    res = bench.bench_scenario(DEFAULT, repeats=1, overrides=["duration=0.2", f"device.backend={backend}"])
    assert res["backend"] == backend
    us = res["us_per_sim_ms"]
    assert us["loop"] > 0 and us["bare"] > 0 and res["loop_over_bare_physics"] > 0 and res["realtime_factor"] > 0
    text = bench.format_scenario(res)
    assert "us per sim. ms" in text and "loop / bare" in text and "realtime x" in text


@pytest.mark.slow
def test_one_dof_analytic_plant_is_mujocos_slide():
    """The 1-DOF rig's wall on both backends: the same linear equation (m x'' + b x' = F, RK4 at
    dt, the MJCF's numbers), so the same knob path to round-off, and the same columns."""
    runs = [cosim.simulate(load_scenario(SCENARIOS_DIR / "one_dof" / "wall.yaml", ["duration=0.3", f"device.backend={b}"]))
            for b in ("mujoco", "analytic")]
    mj, an = runs
    assert mj.status == an.status == "ok" and mj.log.columns == an.log.columns
    z_mj, z_an = mj.log.column("P_z_m"), an.log.column("P_z_m")
    assert np.ptp(z_mj) > 1e-4
    assert np.abs(z_an - z_mj).max() < 1e-12


@pytest.mark.slow
@pytest.mark.parametrize("override", ["device.overrides.payload_mass_kg=0.3", "device.overrides.gravity=false"])
def test_payload_and_gravity_off_are_carried(override):
    """The default scenario with a payload at P, or without gravity: the analytic plant's
    largest force error is MuJoCo's with RK4 and the pins' friction off (the difference with
    MuJoCo's shipped implicitfast, about 1 %, is that integrator's first-order error), within
    0.3 %; and the override changes it (it is not ignored)."""
    from haptic_sim.outputs import metrics as metrics_mod

    def err(*sets):
        scn = load_scenario(DEFAULT, ["duration=1.0", override, *sets])
        return metrics_mod.compute(cosim.simulate(scn), scn)["force_error_max_N"]["norm"]

    mj = err("device.overrides.frictionloss=0", "device.overrides.damping=0", "rates.integrator=RK4")
    an = err("device.backend=analytic")
    plain = metrics_mod.compute(cosim.simulate(s := load_scenario(DEFAULT, ["duration=1.0", "device.backend=analytic"])),
                                s)["force_error_max_N"]["norm"]
    assert abs(an - mj) < 3e-3 * mj
    assert abs(an - plain) > 0.1 * plain
