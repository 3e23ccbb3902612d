"""The FMU of the plant: built by haptic-sim export-fmu, checked by
fmpy's validation, and driven by the scenario's controller at Tc through fmpy's FMI 2.0
co-simulation API: the same run as haptic-sim run.

Tolerance: the FMU runs the same loop code on the same inputs (doubles pass through the
FMI API unchanged), so the round trip is exact; asserted to 1e-12 (N, N m, m) so that a
platform's libm or a different BLAS may differ by round-off. Measured: 0.0."""
import shutil
import subprocess
import sys

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from haptic_sim.controllers.base import Reading  # noqa: E402
from haptic_sim.config.scenario import load_scenario  # noqa: E402
from haptic_sim.cosim import build_controller, build_plant, simulate  # noqa: E402
from haptic_sim.outputs import metrics  # noqa: E402
from haptic_sim.paths import REPO_ROOT, SCENARIOS_DIR  # noqa: E402

SCENARIO = SCENARIOS_DIR / "default.yaml"
OVERRIDES = ["duration=0.25", "sensors.force.noise_std_N=0.05"]  # noise: the seeded sensor is in the FMU too
TOL = 1e-12


def export(out, overrides):
    cmd = [sys.executable, "-m", "haptic_sim.cli", "export-fmu", str(SCENARIO), "--out", str(out),
           *(a for o in overrides for a in ("--set", o))]
    res = subprocess.run(cmd, cwd=REPO_ROOT, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    return out


@pytest.fixture(scope="module")
def fmu_file(tmp_path_factory):
    return export(tmp_path_factory.mktemp("fmu") / "plant.fmu", OVERRIDES)


def test_fmu_passes_fmpys_validation(fmu_file):
    assert validate_fmu(str(fmu_file)) == []
    md = read_model_description(str(fmu_file))
    assert md.fmiVersion == "2.0" and md.coSimulation is not None
    by = {v.name: v for v in md.modelVariables}
    assert [n for n, v in by.items() if v.causality == "input"] == [f"i_ref_{k}_A" for k in range(1, 5)]
    for name in ("theta_mot_1_rad", "F_m_z_N", "P_x_m", "tau_m_4_Nm", "eq_gap_m", "diverged"):
        assert by[name].causality == "output", name
    assert by["operator.K_T"].causality == "parameter" and float(by["operator.K_T"].start) == \
        load_scenario(SCENARIO).operator.K_T


class Plant:
    """The FMU through fmpy's FMI 2.0 co-simulation API."""

    def __init__(self, path, stop_time, parameters=None):
        self.md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.dir = extract(str(path))
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName="plant")
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0, stopTime=stop_time)
        self.fmu.enterInitializationMode()
        for name, value in (parameters or {}).items():
            self.fmu.setReal([self.vr[name]], [value])
        self.fmu.exitInitializationMode()

    def get(self, names) -> np.ndarray:
        return np.array(self.fmu.getReal([self.vr[n] for n in names]))

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


def closed_loop(path, scn, parameters=None):
    """The scenario's controller stepping the FMU at Tc: per sample, the readings in, i_ref
    out; returns the sampled outputs {name: (n + 1,)} and F_d."""
    plant = Plant(path, scn.duration, parameters)
    pl = build_plant(scn)  # the controller's side: the environment at P0 and the device parameters
    ctrl = build_controller(scn, scn.environment.build(pl.P().copy(), scn.rates.Tc), pl)
    theta = [f"theta_mot_{k}_rad" for k in range(1, 5)]
    force = [f"F_m_{a}_N" for a in "xyz"]
    names = [f"P_{a}_m" for a in "xyz"] + force + [f"tau_m_{k}_Nm" for k in range(1, 5)] + \
            [f"omega_mot_{k}_rad_s" for k in range(1, 5)] + ["theta_m_rad", "eq_gap_m"]
    Tc, n = scn.rates.Tc, round(scn.duration / scn.rates.Tc)
    reading = Reading(0.0, plant.get(theta), plant.get(force))
    ctrl.reset(reading)
    rows, F_d = [], []
    try:
        for k in range(n + 1):
            i_ref = ctrl.step(reading)
            F_d.append(ctrl.signals()[:3].copy())
            rows.append(plant.get(names))
            if k == n:
                break
            plant.fmu.setReal([plant.vr[f"i_ref_{j}_A"] for j in range(1, 5)], list(i_ref))
            plant.fmu.doStep(currentCommunicationPoint=k * Tc, communicationStepSize=Tc)
            reading = Reading((k + 1) * Tc, plant.get(theta), plant.get(force))
    finally:
        plant.close()
    rows = np.array(rows)
    return {c: rows[:, j] for j, c in enumerate(names)}, np.array(F_d)


def test_closed_loop_through_the_fmu_is_haptic_sim_run(fmu_file):
    """The controller closing the loop on the FMU at Tc gives haptic-sim run's samples and
    metrics: force error (max, rms), measured force, motor torques (rms, max), speeds,
    theta_m range, constraint gap, to TOL."""
    same_run_through_the_fmu(fmu_file, OVERRIDES)


@pytest.mark.slow
def test_the_fmu_of_the_analytic_plant_is_haptic_sim_run(tmp_path):
    """The FMU takes device.backend from its scenario: the analytic plant's FMU, driven by the
    controller at Tc, gives that plant's haptic-sim run to TOL."""
    overrides = [*OVERRIDES, "device.backend=analytic"]
    same_run_through_the_fmu(export(tmp_path / "analytic.fmu", overrides), overrides)


def same_run_through_the_fmu(fmu_file, overrides):
    """The checks of test_closed_loop_through_the_fmu_is_haptic_sim_run on ``fmu_file``."""
    scn = load_scenario(SCENARIO, overrides)
    ref = simulate(scn)
    want = metrics.compute(ref, scn)
    out, F_d = closed_loop(fmu_file, scn)
    for c, v in out.items():
        np.testing.assert_allclose(v, ref.log.column(c), rtol=0, atol=TOL, err_msg=c)
    F_m = np.column_stack([out[f"F_m_{a}_N"] for a in "xyz"])
    err = np.linalg.norm(F_d - F_m, axis=1)
    tau = np.column_stack([out[f"tau_m_{k}_Nm"] for k in range(1, 5)])
    assert err.max() == pytest.approx(want["force_error_max_N"]["norm"], abs=TOL)
    assert np.sqrt(np.mean(err**2)) == pytest.approx(want["force_error_rms_N"]["norm"], abs=TOL)
    assert np.abs(F_m[:, 2]).max() == pytest.approx(want["force_measured_max_N"]["z"], abs=TOL)
    np.testing.assert_allclose(np.sqrt(np.mean(tau**2, axis=0)), want["motor_torque_rms_Nm"], atol=TOL)
    np.testing.assert_allclose(np.abs(tau).max(axis=0), want["motor_torque_max_Nm"], atol=TOL)
    rpm = np.abs(np.column_stack([out[f"omega_mot_{k}_rad_s"] for k in range(1, 5)])).max(axis=0) * 60 / (2 * np.pi)
    np.testing.assert_allclose(rpm, want["motor_speed_max_rpm"], atol=1e-9)
    np.testing.assert_allclose(np.degrees([out["theta_m_rad"].min(), out["theta_m_rad"].max()]),
                               want["theta_m_range_deg"], atol=1e-9)
    assert out["eq_gap_m"].max() == pytest.approx(want["constraint_violation_max_m"], abs=TOL)


def test_parameters_are_the_scenarios_fields(fmu_file):
    """A parameter set before initialisation is the scenario field: operator.K_T = 800 N/m
    through the FMU gives the run with --set operator.K_T=800."""
    scn = load_scenario(SCENARIO, OVERRIDES + ["operator.K_T=800", "duration=0.05"])
    ref = simulate(scn)
    out, _ = closed_loop(fmu_file, scn, parameters={"operator.K_T": 800.0})
    np.testing.assert_allclose(out["F_m_z_N"], ref.log.column("F_m_z_N"), rtol=0, atol=TOL)
    default = load_scenario(SCENARIO, OVERRIDES + ["duration=0.05"])
    assert not np.allclose(simulate(default).log.column("F_m_z_N"), out["F_m_z_N"], atol=1e-3), "K_T matters"


def test_export_fmu_bad_input_exits_2_without_a_file(tmp_path):
    res = subprocess.run([sys.executable, "-m", "haptic_sim.cli", "export-fmu", str(SCENARIO), "--out",
                          str(tmp_path / "plant.zip")], cwd=REPO_ROOT, capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and "ends in .fmu" in res.stderr and "Traceback" not in res.stderr
    assert not list(tmp_path.iterdir())
