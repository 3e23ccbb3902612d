"""The 1-DOF reference rig: its model, its loop, and its Z-width against
the sampled-wall theory (haptic_sim/batch/zwidth/theory.py)."""
import numpy as np
import pytest

from haptic_sim.batch.zwidth import theory as th
from haptic_sim.devices.checks import run_model_checks
from haptic_sim.cosim import simulate
from haptic_sim.devices.one_dof.params import DEFAULT as P
from haptic_sim.paths import MODELS_DIR, SCENARIOS_DIR
from haptic_sim.config.scenario import ScenarioError, load_scenario
from haptic_sim.batch.zwidth.search import ZWidthSpec, run_zwidth

WALL = SCENARIOS_DIR / "one_dof" / "wall.yaml"
G = 9.81
#: encoder LSB at the carriage: 2 pi r / 2^16 (16-bit encoder on the motor shaft)
LSB = 2 * np.pi * P.capstan_radius_m / 2**16


def test_model_is_the_machine_of_params_and_of_the_theory():
    """MJCF vs params.py and m x'' + b x' = F (devices/one_dof/checks.py): gear 1/r, armature
    J_rotor/r^2, mass and damping at the handle, exact step response (RK4)."""
    checks = run_model_checks(MODELS_DIR / "one_dof" / "scene.xml")
    assert all(c.passed for c in checks), [c for c in checks if not c.passed]
    assert P.moving_mass_kg == pytest.approx(0.598)


def test_variants_load_and_controller_must_fit_the_device():
    for f in ("wall", "wall_delay", "wall_da_delay", "wall_slow_actuator"):
        scn = load_scenario(SCENARIOS_DIR / "one_dof" / f"{f}.yaml")
        assert scn.device.type == "one_dof" and scn.controller.type == "virtual_wall" and scn.operator is None
    with pytest.raises(ScenarioError, match="controller.type 'impedance' drives the haptic_interface"):
        load_scenario(WALL, ["controller={type: impedance_baseline}"])


def test_sampled_wall_holds_the_carriage_weight_by_hookes_law():
    """At rest on a stable, well-damped wall (K = 3000 N/m, B = 5 N s/m) the carriage sinks to
    x = -m_c g / K and the motor holds m_c g: tau = m_c g r. The controller sees the encoder
    only, so x is right to the encoder's quantisation (2 LSB = 1.9 um), and the force it
    commands is F_k = -K x_k - B (x_k - x_{k-1})/T on its quantised readings, exactly."""
    scn = load_scenario(WALL, ["environment.B=5.0", "duration=2.0"])
    res = simulate(scn)
    log = res.log
    x_eq = -P.carriage_mass_kg * G / 3000.0
    assert res.status == "ok"
    assert abs(log.column("P_z_m")[-1] - x_eq) <= 2 * LSB
    assert log.column("tau_m_1_Nm")[-1] == pytest.approx(P.carriage_mass_kg * G * P.capstan_radius_m,
                                                         abs=2 * LSB * 3000.0 * P.capstan_radius_m)
    x_q, x = log.column("P_est_z_m"), log.column("P_z_m")
    assert np.max(np.abs(x_q - x)) <= LSB / 2 + 1e-12, "the encoder quantises to LSB/2"
    assert np.any(x_q != x), "the controller reads the quantised encoder, not the plant"
    F = log.column("F_d_z_N")
    expected = np.where(x_q < 0, -3000.0 * x_q - 5.0 * np.diff(x_q, prepend=x_q[0]) / scn.rates.Tc, 0.0)
    np.testing.assert_allclose(F, expected, rtol=1e-12, atol=1e-12)


def _zwidth(tmp_path, scenario, B, K_lo, K_hi, points=2, workers=1):
    spec = ZWidthSpec(B=(B,), K_min=K_lo, K_max=K_hi, K_points=points, rel_tol=0.002)
    return run_zwidth(scenario, tmp_path, spec, workers=workers)


@pytest.mark.slow
def test_textbook_wall_z_width_matches_the_exact_theory(tmp_path):
    """wall.yaml (ZOH only, 20 kHz current loop, Tc = 1 ms): the simulated K_max equals the
    exact boundary of the sampled loop (eigenvalues, Gil et al. 2004) within 1 % at B = 0,
    where it is also Colgate & Schenkel's passivity bound 2 b / T, and at B = 5 N s/m, where
    stability reaches 2 (b + B)/T while passivity allows nothing (B > b).

    The tolerance: the bisection brackets to 0.2 %; the 16-bit encoder quantises x to 1 um
    against millimetre oscillations; RK4 at Tc/10 is exact to ~1e-8. The current loop costs
    1.8 % on its own (exact theory with CurrentLoop.state_space: 3931 N/m at B = 0), and the
    simulation, which applies each physics step's exact mean motor torque, sees it: measured
    3932 N/m at B = 0 (+0.03 % on the theory with the current loop); so the simulated K_max
    must sit within 1 % of the theory with the current loop and below the ideal-actuator one."""
    doc = _zwidth(tmp_path, WALL, 5.0, 3800.0, 14300.0, points=3, workers=2)  # on the sweep's process pool
    theory = {r["B"]: r for r in doc["theory"]["boundary"]}
    for row in doc["boundary"]:
        exact = theory[row["B"]]["K_max_exact_with_current_loop"]
        assert row["K_max"] == pytest.approx(exact, rel=0.01), row
        assert row["K_max"] < theory[row["B"]]["K_max_exact"], row
    assert theory[0.0]["passivity"] == pytest.approx(theory[0.0]["K_max_exact"], rel=1e-3)
    assert theory[5.0]["passivity"] == 0.0 < doc["boundary"][1]["K_max"]
    assert doc["device_mass_kg"] == pytest.approx(P.moving_mass_kg, rel=1e-9)
    assert doc["device_damping_Ns_per_m"] == pytest.approx(P.damping_Ns_per_m, rel=1e-9)


def test_one_sample_of_delay_lowers_the_z_width_to_a_third(tmp_path):
    """wall_delay.yaml: one sample of computation delay. Simulated K_max within 1 % of the
    exact boundary with that delay (1334.6 N/m), about a third of the textbook 2 b / T
    (Gil et al. 2009: b / (T/2 + T)). Measured: +0.05 %."""
    doc = _zwidth(tmp_path, SCENARIOS_DIR / "one_dof" / "wall_delay.yaml", 0.0, 1300.0, 1380.0)
    exact = doc["theory"]["boundary"][0]["K_max_exact"]
    assert doc["delay_s"] == pytest.approx(1e-3)
    assert doc["boundary"][0]["K_max"] == pytest.approx(exact, rel=0.01)
    assert doc["boundary"][0]["K_max"] / (2 * P.damping_Ns_per_m / 1e-3) == pytest.approx(1 / 3, rel=0.01)


@pytest.mark.slow
def test_slow_actuator_z_width_converges_to_the_theory_with_the_current_loop(tmp_path):
    """wall_slow_actuator.yaml (the thesis' 500 Hz loop, tau_v = 250 us): the exact theory of
    the sampled loop with the current loop and its back-EMF (CurrentLoop.state_space) gives
    2211.6 N/m. The co-simulation applies each physics step's exact mean motor torque (the
    end-of-step torque held over the step was a lead of O(dt): 2340 / 2275 / 2242 N/m at
    dt = 100 / 50 / 25 us), so the scenario's dt = 0.1 ms and half of it must both meet the
    theory within 1 % and agree with each other within 1 %."""
    path = SCENARIOS_DIR / "one_dof" / "wall_slow_actuator.yaml"
    spec = ZWidthSpec(B=(0.0,), K_min=2100.0, K_max=2350.0, K_points=2, rel_tol=0.001)
    k = [run_zwidth(path, tmp_path / f"dt{dt}", spec, overrides=[f"rates.dt={dt}"], workers=1)
         for dt in (1e-4, 5e-5)]
    exact = k[0]["theory"]["boundary"][0]["K_max_exact_with_current_loop"]
    coarse, fine = (d["boundary"][0]["K_max"] for d in k)
    assert exact == pytest.approx(2211.6, rel=1e-3)
    assert coarse == pytest.approx(exact, rel=0.01) and fine == pytest.approx(exact, rel=0.01)
    assert fine == pytest.approx(coarse, rel=0.01)


@pytest.mark.slow
def test_semi_implicit_euler_would_inflate_the_z_width(tmp_path, monkeypatch):
    """Why the rig integrates with RK4: semi-implicit Euler (x_{n+1} = x_n + dt v_{n+1})
    answers a force about dt/2 early, a lead that raises K_max by Tc / (Tc - dt): 11 % at
    dt = Tc/10 (4368 N/m from the exact 3931 N/m of the loop with its current loop), within
    1 %. Measured: 4357 N/m."""
    import mujoco

    from haptic_sim import cosim

    real = cosim.build_plant

    def euler(scn):
        pl = real(scn)
        pl.model.opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        return pl

    monkeypatch.setattr(cosim, "build_plant", euler)
    doc = _zwidth(tmp_path, WALL, 0.0, 4300.0, 4600.0)
    exact = doc["theory"]["boundary"][0]["K_max_exact_with_current_loop"]
    assert doc["boundary"][0]["K_max"] == pytest.approx(exact * 1e-3 / (1e-3 - 1e-4), rel=0.01)
