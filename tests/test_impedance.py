"""The rendered impedance measured in simulation (haptic_sim.analysis.impedance) against
the 1-DOF rig's closed form, an independent model of the same sampled-data loop: the
spring force -K x computed from the sampled position, held by the ZOH, through the
current loop (with its back-EMF) onto the mass m and damping b,

    Z(jω) = m jω + b + K (1 - e^{-jωT})/(jωT) H_i(jω) / (jω) - (K_t / r²) H_ω(jω),

H_i = i/i_ref and H_ω = i/ω the current loop's responses (engine.actuators.CurrentLoop's
equations); aliases neglected (O(K/(m (2π/T)²)) of the spring's term)."""
from __future__ import annotations

import json

import numpy as np
import pytest

from haptic_sim.analysis import impedance as imp
from haptic_sim.analysis.impedance_report import bandwidth, fit_mbk, predicted
from haptic_sim.analysis.operating_point import operating_point
from haptic_sim.cli import main
from haptic_sim.config.scenario import load_scenario

SPRING = "scenarios/one_dof/spring.yaml"


def closed_form(scn, freqs):
    op = operating_point(scn, 0.0)
    par = op.plant.params
    m, b, r, K, T = par.moving_mass_kg, par.damping_Ns_per_m, par.capstan_radius_m, scn.environment.K, scn.rates.Tc
    A, B, C = op.actuators.state_space(0)
    Kt = float(op.actuators.Kt[0])
    out = []
    for f in freqs:
        s = 2j * np.pi * f
        H = (C @ np.linalg.solve(s * np.eye(3) - A, B)).ravel()  # i per i_ref, per omega
        zoh = (1 - np.exp(-s * T)) / (s * T)
        out.append(m * s + b + K * zoh * H[0] / s - Kt / r**2 * H[1])
    return np.array(out)


def _check(Z, Zc):
    assert np.abs(Z) == pytest.approx(np.abs(Zc), rel=0.02)
    assert np.max(np.abs(np.angle(Z / Zc, deg=True))) < 2.0


def test_spring_impedance_agrees_with_the_closed_form():
    scn = load_scenario(SPRING)
    freqs = [imp.grid_frequency(f, scn.rates.Tc, imp.WINDOW_S)[0] for f in (2.0, 20.0, 100.0)]
    pts = [imp.measure_at(scn, f, imp.Excitation()) for f in freqs]
    Z = np.array([p.Z for p in pts])
    _check(Z, closed_form(scn, freqs))
    _check(Z, predicted(scn, freqs, "z"))  # the linearised plant's loop: the same within the tolerance
    assert max(p.harmonic_ratio for p in pts) < 1e-3  # linear: no harmonics of F_op


@pytest.mark.slow
def test_spring_impedance_full_band_and_converged_in_dt():
    scn = load_scenario(SPRING)
    freqs = imp.frequencies(1.0, 100.0, 12, scn.rates.Tc)
    pts, lin = imp.measure(scn, freqs, imp.Excitation())
    Z = np.array([p.Z for p in pts])
    _check(Z, closed_form(scn, freqs))
    assert lin.relative_difference < 1e-3
    half = load_scenario(SPRING, [f"rates.dt={scn.rates.dt / 2}"])
    Z2 = np.array([imp.measure_at(half, f, imp.Excitation()).Z for f in freqs])
    assert np.abs(Z2) == pytest.approx(np.abs(Z), rel=0.02)


def test_fit_recovers_mass_damping_stiffness():
    f = np.geomspace(1, 100, 8)
    s = 2j * np.pi * f
    got = fit_mbk(f, 0.3 * s + 4.0 + 50.0 / s)
    assert got == pytest.approx({"m_kg": 0.3, "b_Ns_per_m": 4.0, "k_N_per_m": 50.0})


def test_bandwidth_is_where_the_ratio_leaves_the_band():
    f = np.array([1.0, 10.0, 100.0])
    Zd = np.array([10.0, 10.0, 10.0], complex)
    assert bandwidth(f, np.array([10.0, 10.0 * 10 ** (3.5 / 20), 10.0]), Zd) == 10.0
    assert bandwidth(f, Zd * np.exp(1j * np.radians([0, 10, 31])), Zd) == 100.0
    assert bandwidth(f, Zd, Zd) is None and bandwidth(f, Zd, np.zeros(3)) is None


def test_cli_writes_the_fields_and_rejects_bad_input(tmp_path, capsys):
    assert main(["impedance", SPRING, "--f-range", "5,50", "--points", "2", "--out", str(tmp_path)]) == 0
    doc = json.loads((tmp_path / "impedance.json").read_text())
    for key in ("frequency_Hz", "Z_mag_Ns_per_m", "Z_phase_deg", "Zd_mag_Ns_per_m", "Zd_phase_deg",
                "predicted_mag_Ns_per_m", "predicted_phase_deg", "transparency_bandwidth_Hz",
                "min_real_Ns_per_m", "passive"):
        assert key in doc
    assert doc["passive"] is True and (tmp_path / "impedance.png").stat().st_size > 0
    for argv, field in ((["--axis", "w"], "--axis"), (["--f-range", "1,900"], "--f-range"),
                        (["--f-range", "x"], "--f-range"), (["--amplitude", "-1"], "--amplitude")):
        assert main(["impedance", SPRING, "--out", str(tmp_path), *argv]) == 2
        assert field in capsys.readouterr().err
