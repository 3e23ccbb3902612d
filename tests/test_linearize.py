"""The linearised plant (haptic_sim.analysis.linearize) against independent references: the
1-DOF rig's closed-form transfer function, and the nonlinear plant's step response."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

from haptic_sim.analysis.linearize import modes, plant_at
from haptic_sim.analysis.operating_point import operating_point
from haptic_sim.config.scenario import ScenarioError, load_scenario
from haptic_sim.devices.one_dof.params import DEFAULT as RIG
from haptic_sim.engine.actuators import design_pi
from haptic_sim.engine.motors import MU_V
from haptic_sim.loop_parts import build_actuators


def _rig_closed_form(s, Kt, Ke, R, L, Kp, Ki, tau_v, m, b, r):
    """x/i_ref of the 1-DOF rig with the current loop (eq. 8.28-8.29 with the PI and the
    amplifier of haptic_sim.engine.actuators): per Laplace transform,
    (L s + R) I = V - Ke s X / r,  V = mu_v (Kp + Ki/s)(I_ref - I)/(1 + tau_v s),
    (m s^2 + b s) X = (Kt / r) I, so with c(s) = mu_v (Kp s + Ki) and
    d(s) = s (1 + tau_v s)(L s + R) + c(s):
    X / I_ref = (Kt/r) c / ((m s^2 + b s) d + (Kt Ke / r^2) s^2 (1 + tau_v s)).
    Without the loop's lag (c/d -> 1) and the back-EMF this is K_t/r / (m s^2 + b s)."""
    c = MU_V * (Kp * s + Ki)
    d = s * (1 + tau_v * s) * (L * s + R) + c
    return (Kt / r) * c / ((m * s**2 + b * s) * d + (Kt * Ke / r**2) * s**2 * (1 + tau_v * s))


@pytest.mark.parametrize("name", ["wall", "wall_slow_actuator"])
def test_one_dof_equals_its_closed_form(name):
    scn = load_scenario(f"scenarios/one_dof/{name}.yaml")
    p = plant_at(operating_point(scn, 0.0))
    assert p.state_names == ("q_x_m", "dq_x_m_per_s", "i_1_A", "v_1_V", "z_1_V")
    assert p.input_names == ("i_ref_1_A", "F_op_z_N") and p.output_names == ("theta_mot_1_rad", "P_z_m")
    mo, ov = RIG.motor, scn.actuators.kollmorgen_1214
    tau_v = scn.actuators.amplifier_time_constant_s
    Kp, Ki = design_pi(mo.R, mo.L, ov.current_bandwidth_hz, MU_V, tau_v)
    f = np.logspace(-1, 2, 61)
    s = 2j * np.pi * f
    want = _rig_closed_form(s, mo.Kt, mo.Ke, mo.R, mo.L, Kp, Ki, tau_v, RIG.moving_mass_kg, RIG.damping_Ns_per_m,
                            RIG.capstan_radius_m)
    got = np.array([(p.C @ np.linalg.solve(si * np.eye(len(p.A)) - p.A, p.B) + p.D)[1, 0] for si in s])
    assert np.max(np.abs(got / want - 1.0)) < 1e-6
    theta = np.array([(p.C @ np.linalg.solve(si * np.eye(len(p.A)) - p.A, p.B))[0, 0] for si in s])
    assert np.max(np.abs(theta * RIG.capstan_radius_m / want - 1.0)) < 1e-6  # theta_mot = x / r
    assert modes(p)[0]["frequency_Hz"] == pytest.approx(0.0, abs=1e-9)  # the free slide's integrator


def _step_errors(path, overrides, di=0.05, horizon=0.05):
    """Largest |nonlinear - linear| over the horizon per output, relative to its peak, the
    peaks and the linear plant: the
    plant alone (controller off) from the operating point, i_ref of motor 1 stepped by di
    [A], the nonlinear response the difference of the stepped and the unstepped runs."""
    scn = load_scenario(path, overrides)
    op = operating_point(scn, 0.01)
    p = plant_at(op)
    pl, n = op.plant, len(op.plant.motors)
    mot, knob = pl.motor_joints, pl.knob_joints
    dt = scn.rates.dt
    steps = int(round(horizon / dt))
    axes = [{"x": 0, "y": 1, "z": 2}[c[2]] for c in p.output_names if c.startswith("P_")]
    import mujoco

    def run(i_ref):
        d = mujoco.MjData(pl.model)
        d.qpos[:], d.qvel[:], d.xfrc_applied[:] = op.data.qpos, op.data.qvel, op.data.xfrc_applied
        act = build_actuators(scn, pl)
        act.w[:] = op.actuators.w
        y = np.empty((steps, n + len(axes)))
        for j in range(steps):
            act.step(i_ref, mot.scale * d.qvel[mot.dof_adr], dt, out=d.ctrl[:n])
            mujoco.mj_step(pl.model, d)
            y[j] = np.concatenate([mot.scale * d.qpos[mot.qpos_adr], (knob.scale * d.qpos[knob.qpos_adr])[axes]])
        return y

    i0 = op.actuators.w[:, 3].copy()  # the held references
    du = np.zeros(p.B.shape[1])
    du[0] = di
    y_nl = run(i0 + du[:n]) - run(i0)
    # the linear plant's exact response at the physics steps (ZOH of a constant input)
    nx = len(p.A)
    M = np.zeros((nx + 1, nx + 1))
    M[:nx, :nx], M[:nx, nx] = p.A * dt, p.B @ du * dt
    E = expm(M)
    x, y_lin = np.zeros(nx + 1), []
    x[nx] = 1.0
    rows = [i for i, c in enumerate(p.output_names) if not c.startswith("F_m")]
    for _ in range(steps):
        x = E @ x
        y_lin.append(p.C[rows] @ x[:nx])
    y_lin = np.array(y_lin)
    peak = np.max(np.abs(y_nl), axis=0)
    # an output that stays at zero by symmetry (the haptic interface's P_y under motor 1)
    # is held to 1e-6 of its group's largest peak (the motor angles, the knob's axes)
    group = np.array([c.split("_")[0] for i, c in enumerate(p.output_names) if i in rows])
    floor = np.array([1e-6 * peak[group == g].max() for g in group])
    return np.max(np.abs(y_nl - y_lin), axis=0) / np.maximum(peak, floor), peak, p


def test_haptic_interface_step_matches_the_nonlinear_plant():
    err, peak, p = _step_errors("scenarios/zwidth/haptic_interface_wall.yaml",
                                ["controller={type: passive}", "operator=null", "environment={type: none}",
                                 "device.overrides.gravity=false", "device.overrides.frictionloss=0"])
    assert np.all(peak > 0) and np.all(err < 0.01), err
    # 4 degrees of freedom (the Delta's 3 and the median base) and 4 current loops: 2 x 4 + 3 x 4
    assert len(p.state_names) == 20 and p.state_names[:4] == tuple(f"q_motor_{k}_rad" for k in range(1, 5))
    # the unfiltered force sensor reads the knob's force on the hand: F_m = -F_op
    rows = [p.output_names.index(f"F_m_{a}_N") for a in "xyz"]
    assert np.array_equal(p.D[rows][:, 4:], -np.eye(3)) and not np.any(p.C[rows])


def test_sloth_step_matches_the_nonlinear_plant():
    err, peak, p = _step_errors("scenarios/sloth/pick_place.yaml",
                                ["controller={type: passive}", "device.overrides.gravity=false"])
    assert np.all(peak > 0) and np.all(err < 0.01), err
    assert len(p.state_names) == 15  # 3 degrees of freedom (the motor shafts), 3 current loops


def test_bad_time_and_teleop_name_the_field():
    scn = load_scenario("scenarios/one_dof/wall.yaml")
    with pytest.raises(ScenarioError, match="--at"):
        operating_point(scn, scn.duration + 1.0)
    with pytest.raises(ScenarioError, match="teleop"):
        operating_point(load_scenario("scenarios/teleop/free_motion.yaml"))


def test_cli_writes_the_plant_and_its_modes(tmp_path, capsys):
    import json

    import scipy.io

    from haptic_sim.cli import main

    assert main(["linearize", "scenarios/one_dof/wall.yaml", "--at", "0.05", "--out", str(tmp_path)]) == 0
    mat = scipy.io.loadmat(tmp_path / "plant.mat")
    npz = np.load(tmp_path / "plant.npz")
    A, B, Ts = npz["A"], npz["B"], float(npz["Ts"])
    assert Ts == 0.001 and np.array_equal(mat["A"], A) and tuple(npz["state_names"])[0] == "q_x_m"
    # the discrete model is the ZOH equivalent of the continuous one over Ts
    n, m = B.shape
    E = expm(np.block([[A, B], [np.zeros((m, n + m))]]) * Ts)
    assert np.allclose(npz["Ad"], E[:n, :n], rtol=1e-9, atol=1e-12) and np.allclose(npz["Bd"], E[:n, n:], rtol=1e-9,
                                                                                      atol=1e-15)
    doc = json.loads((tmp_path / "modes.json").read_text())
    assert len(doc["modes"]) == 5 and doc["modes"][1]["frequency_Hz"] == pytest.approx(
        RIG.damping_Ns_per_m / RIG.moving_mass_kg / (2 * np.pi), rel=1e-2)  # the slide's b/m pole
    assert "q_x_m" in capsys.readouterr().out


def test_cli_bad_time_exits_2(tmp_path):
    from haptic_sim.cli import main

    assert main(["linearize", "scenarios/one_dof/wall.yaml", "--at", "-1", "--out", str(tmp_path / "x")]) == 2
    assert not (tmp_path / "x").exists()
