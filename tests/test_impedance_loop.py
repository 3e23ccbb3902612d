"""The haptic interface's impedance loop linearised (haptic_sim.analysis.impedance_loop)
against the DiscreteLTI blocks it contains, the nonlinear loop it linearises and the
simulated Z-width map."""
from __future__ import annotations

import json

import numpy as np
import pytest

from haptic_sim import mujoco_log
from haptic_sim.analysis import impedance_loop as il
from haptic_sim.analysis.linearize import plant_at
from haptic_sim.analysis.manifold import Manifold
from haptic_sim.analysis.operating_point import operating_point
from haptic_sim.config.scenario import ScenarioError, load_scenario
from haptic_sim.cosim import CoSimulation
from haptic_sim.engine.lti import DiscreteLTI
from haptic_sim.loop_parts import build_controller

SCENARIO = "scenarios/zwidth/haptic_interface_wall.yaml"

#: K_max(B) [N/m] of the simulated map at Tc = 1 ms, dt = Tc/16 (docs/zwidth.md, "Haptic
#: interface", row "Tc = 1 ms"), produced by
#:   haptic-sim zwidth scenarios/zwidth/haptic_interface_wall.yaml --out out/zwidth/hi
#: (bisection brackets of 0.5 %), and its dt-converged value at B = 0, 2 K(Tc/32) - K(Tc/16)
#: (docs/zwidth.md, "The physics step matters here": the Euler lead puts dt = Tc/16 3.9 % high)
MAP_TC1 = {0.0: 13415.0, 20.0: 22745.0}
CONVERGED_B0 = 12897.0
#: K_max(B) [N/m] at Tc = 2 ms with the D/A delay Tc/2, dt-converged: the first-order
#: extrapolation 2 K(Tc/64) - K(Tc/32) of the maps
#:   haptic-sim zwidth scenarios/zwidth/haptic_interface_wall.yaml --out DIR --B 0,5,10,20,50
#:     --K-range 2500,80000 --set rates.Tc=0.002 --set rates.da_delay=true --set rates.dt=DT
#: at DT = Tc/32 and Tc/64 (the order, observed on Tc/8 to Tc/64, is 1.0 to 1.8)
CONVERGED_TC2_DA = {0.0: 3861.0, 50.0: 6404.0}

#: K_max at B = 0 with the full controller (tau_f + tau_d + tau_oss + tau_n), dt-converged:
#: 2 K(Tc/32) - K(Tc/16) = 2 * 4332.68 - 4354.58 of
#:   haptic-sim zwidth scenarios/zwidth/haptic_interface_wall.yaml --out DIR --B 0 --K-range 1000,40000
#:     --K-points 6 --rel-tol 0.002 --set rates.dt=DT --set controller.inverse_dynamics=true
#:     --set controller.disturbance_observer=true --set controller.internal_motion=true
#: at DT = 6.25e-5 (Tc/16) and 3.125e-5 (Tc/32)
CONVERGED_FULL_B0 = 4311.0
FULL = ["controller.inverse_dynamics=true", "controller.disturbance_observer=true", "controller.internal_motion=true"]


@pytest.fixture(scope="module")
def loop():
    op = operating_point(load_scenario(SCENARIO))
    return il.WallLoop(op, plant_at(op))


def test_report_of_the_scenarios_wall(loop, tmp_path):
    """closed_loop.json for the scenario's wall (K = 2000 N/m, B = 0): stable, a margin per
    motor input, its K_max that of the boundary search."""
    line, path = il.write_report(loop.op, plant_at(loop.op), tmp_path)
    doc = json.loads(path.read_text())
    assert doc["controller"] == "impedance" and doc["stable"] is True and doc["K_N_per_m"] == 2000.0
    assert doc["spectral_radius"] == pytest.approx(max(abs(complex(*z)) for z in doc["poles"]))
    assert [m["input"] for m in doc["margins"]] == [f"i_ref_{k}_A" for k in range(1, 5)]
    assert doc["K_max_N_per_m"] == pytest.approx(loop.boundary(0.0), rel=1e-3)
    assert "stable" in line


def test_lti_rows_are_the_blocks_matrices(loop):
    """The differentiated sample's rows of the velocity filter and the PID are kron(Ad, I)
    of their DiscreteLTI matrices: the blocks enter exactly."""
    op, cm = loop.op, loop.cm
    spec = op.scenario.controller
    vf = DiscreteLTI.velocity_filter(spec.velocity_filter_hz, op.Tc, n=4, method="tustin")
    pid = DiscreteLTI.pid(spec.Kp, spec.Ki, spec.Kd, spec.Tf, op.Tc, n=3, method=spec.discretisation)
    v, p = slice(0, cm.n_v), slice(cm.n_v, cm.n_v + cm.n_p)
    assert cm.M[v, v] == pytest.approx(np.kron(vf.Ad, np.eye(4)), abs=1e-8)
    assert cm.M[p, p] == pytest.approx(np.kron(pid.Ad, np.eye(3)), abs=1e-8)


def test_wall_gains_are_the_law_along_the_normal(loop):
    W_P, W_v = il.wall_gains(loop.op, 3000.0, 7.0)
    n = np.asarray(loop.op.environment.normal)
    assert W_P == pytest.approx(-3000.0 * np.outer(n, n), rel=1e-6, abs=1e-6)
    assert W_v == pytest.approx(-7.0 * np.outer(n, n), rel=1e-6, abs=1e-6)


def test_soft_wall_stable_stiff_wall_unstable(loop):
    """The scenario's K = 2000 N/m renders stably, 20 kN/m (above the simulated K_max(0) =
    13.4 kN/m of the map) does not: as the nonlinear simulation's map says."""
    assert loop.loop(2000.0, 0.0).stable
    assert loop.radius(20000.0, 0.0) > 1.0


@pytest.mark.parametrize("B", sorted(MAP_TC1))
def test_boundary_within_5_percent_of_the_map(loop, B):
    assert loop.boundary(B) == pytest.approx(MAP_TC1[B], rel=0.05)


def test_boundary_at_b0_meets_the_dt_converged_map(loop):
    assert loop.boundary(0.0) == pytest.approx(CONVERGED_B0, rel=0.01)


@pytest.mark.parametrize("B", sorted(CONVERGED_TC2_DA))
def test_boundary_with_the_da_delay_at_tc2_meets_the_converged_map(B):
    """The longest loop delay of the Z-width page (Tc = 2 ms, D/A delay Tc/2), where the
    wall's mode and the null-space PD's theta_m mode lie close."""
    op = operating_point(load_scenario(SCENARIO, ["rates.Tc=0.002", "rates.dt=1.25e-4", "rates.da_delay=true"]))
    assert il.WallLoop(op, plant_at(op)).boundary(B) == pytest.approx(CONVERGED_TC2_DA[B], rel=0.05)


#: the loop at Tc = 2 ms with a plant that is linear to the last digits the check reads: no
#: pin friction, 24-bit resolvers
LINEAR_PLANT = ["rates.Tc=0.002", "rates.dt=1.25e-4", "device.overrides.frictionloss=0", "sensors.resolver_bits=24"]
KICK_MOTOR, KICK_RAD_PER_S, KICK_SAMPLES = 3, 0.01, 25


def _loop_run(scn, k0, kick):
    """The nonlinear loop to sample k0, then (kick) motor KICK_MOTOR's shaft speed raised by
    KICK_RAD_PER_S on the constraint manifold, then KICK_SAMPLES samples: the readings
    (theta_mot, F_m), the commands i_ref, the motor angles after each sample's period."""
    with mujoco_log.captured() as warnings:
        sim = CoSimulation(scn, build_controller, warnings=warnings)
        while sim.k < k0:
            assert sim.check()
            sim.control()
            sim.advance()
        mot = sim.pl.motor_joints
        if kick:
            mf = Manifold(sim.pl.model, sim.data, mot.dof_adr)
            dv = np.zeros(len(mf.independent))
            dv[KICK_MOTOR] = KICK_RAD_PER_S
            sim.data.qvel[:] += mf.velocity(sim.data.qpos.copy(), dv)
        rows = []
        for _ in range(KICK_SAMPLES):
            assert sim.check()
            r = sim.sample()
            sim.control()
            rows.append(np.concatenate([r.theta_mot, r.force, sim.i_hold]))
            sim.advance()
            rows[-1] = np.concatenate([rows[-1], mot.scale * sim.data.qpos[mot.qpos_adr]])
    return np.array(rows)


@pytest.fixture(scope="module")
def kicked():
    """(WallLoop, the kicked run minus the unkicked one) at t = 0.2 s of LINEAR_PLANT."""
    scn = load_scenario(SCENARIO, LINEAR_PLANT)
    op = operating_point(scn)
    k0 = int(round(op.t / op.Tc))
    return il.WallLoop(op, plant_at(op)), _loop_run(scn, k0, True) - _loop_run(scn, k0, False)


def test_linear_controller_gives_the_loops_commands(kicked):
    """The linearised controller, fed the readings of the nonlinear loop kicked at the
    operating point, computes the loop's own current references: its map is the derivative
    of the sample (a difference step that reached the current clamp would clip it)."""
    loop, d = kicked
    env = loop.op.environment
    Cd = loop.controller(env.K, env.B)
    x, u = np.zeros(Cd.nstates), []
    for row in d:
        u.append(Cd.C @ x + Cd.D @ row[:7])
        x = Cd.A @ x + Cd.B @ row[:7]
    u_run = d[:, 7:11]
    assert np.max(np.abs(np.array(u) - u_run)) < 5e-3 * np.max(np.abs(u_run))


def test_linear_closed_loop_follows_the_kicked_loop(kicked):
    """The linear closed loop's free response from the kick follows the nonlinear loop's
    motor angles within 2 % of their peak over 50 ms."""
    loop, d = kicked
    env = loop.op.environment
    cl = loop.closed(env.K, env.B)
    x = np.zeros(cl.nstates)
    x[4 + KICK_MOTOR] = KICK_RAD_PER_S  # the plant's states start (q_I, v_I) with the motor shafts
    C = np.hstack([loop.Gd.C[:4], np.zeros((4, cl.nstates - loop.Gd.nstates))])
    theta = []
    for _ in d:
        x = cl.A @ x
        theta.append(C @ x)
    theta_run = d[:, 11:15]
    err = np.max(np.abs(np.array(theta) - theta_run), axis=0) / np.max(np.abs(theta_run), axis=0)
    assert np.all(err < 0.02), err


def test_operating_point_at_the_current_clamp_is_refused():
    """Motor 4's reference held at a low clamp: the sample is not differentiable there, and
    the error names --at."""
    scn = load_scenario(SCENARIO, ["actuators.kollmorgen_1514.i_peak=0.2"])
    op = operating_point(scn, 0.04)
    with pytest.raises(ScenarioError, match="--at: a current reference is at its clamp"):
        il.controller_map(op)


def test_neutral_poles_are_taken_out_one_each():
    """without_neutral drops, per neutral pole, the closest pole within NEUTRAL_TOL only."""
    poles = np.array([1.00005, 0.99, 0.5 + 0.5j, 0.5 - 0.5j])
    assert sorted(np.abs(il.without_neutral(poles, np.array([1.00004])))) == sorted(np.abs(poles[1:]))
    assert il.without_neutral(poles, np.array([1.01])).size == poles.size  # too far: not that pole


@pytest.mark.slow
def test_full_controller_boundary_meets_the_converged_map():
    """With every block on, tau_n (its s_0 saturated) leaves the self-motion one real pole at
    z = 1 that no wall moves: set aside as neutral, the other poles' boundary is the
    simulated map's, dt-converged (CONVERGED_FULL_B0), within the issue's 5 %."""
    op = operating_point(load_scenario(SCENARIO, FULL))
    wl = il.WallLoop(op, plant_at(op))
    assert wl.neutral.size == 1 and abs(wl.neutral[0].imag) < 1e-9 and abs(wl.neutral[0] - 1.0) < il.NEUTRAL_TOL
    assert wl.radius(2000.0, 0.0) < 1.0
    assert wl.boundary(0.0) == pytest.approx(CONVERGED_FULL_B0, rel=0.05)
