"""docs/impedance.md's builder (haptic_sim.analysis.impedance_page) on one short case: the
1-DOF rig's spring at two frequencies, whose Z is linear and converged in dt (the rig is
LTI, and tests/test_impedance.py holds it to its closed form)."""
from __future__ import annotations

import numpy as np

from haptic_sim.analysis import impedance_page as ip
from haptic_sim.analysis.impedance import Excitation
from haptic_sim.cli import main
from haptic_sim.paths import REPO_ROOT

SPRING = REPO_ROOT / "scenarios" / "one_dof" / "spring.yaml"


def test_page_has_its_sections_figure_and_checks(tmp_path):
    case = ip.Case(SPRING, "virtual wall", ())
    exc = Excitation(amplitude_m=5e-4, settle_s=0.2, window_s=0.1)
    res = ip.measure_case(case, [10.0, 50.0], exc, 1e-4)
    assert [r.linear and r.converged for r in res.rows] == [True, True]
    assert res.doc is not None and res.doc["frequency_Hz"] == [r.frequency_Hz for r in res.rows]
    # the rig's mass m jω against the spring's K/jω: the phase at 50 Hz near +90°
    assert 80.0 < np.angle(res.rows[1].Z, deg=True) < 100.0

    page = ip.write_page(tmp_path, [case], [10.0, 50.0], exc, 1e-4, log=lambda msg: None)
    text = page.read_text()
    for section in ("# Rendered impedance", "## How far the figures hold", "## Cases",
                    f"### {case.label}", "dt = 100 µs", "dt = 50 µs", "passive:"):
        assert section in text
    png = tmp_path / ip.FIGURES_DIR / f"{case.slug}.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert f"]({ip.FIGURES_DIR}/{case.slug}.png)" in text


def test_thesis_cases_switch_the_blocks():
    cases = {c.label: set(c.overrides) for c in ip.thesis_cases()}
    assert len(cases) == len(ip.SCENARIOS) * len(ip.CONFIG_NAMES)
    full, wo_d = cases["transparency, full"], cases["transparency, without tau_d"]
    assert "controller.inverse_dynamics=true" in full and "controller.inverse_dynamics=false" in wo_d
    assert "controller.disturbance_observer=true" in wo_d
    assert all(o.endswith("=false") for o in cases["spring_traj1, baseline"])


def test_docs_refuses_a_scenario(capsys):
    assert main(["impedance", str(SPRING), "--docs"]) == 2
    assert "--docs" in capsys.readouterr().err


def test_sloth_target_is_the_controllers_impedance():
    from haptic_sim.config.scenario import load_scenario

    case = ip.sloth_cases()[0]
    scn = load_scenario(case.scenario, case.overrides)
    K, B = scn.controller.K, scn.controller.B
    Zd = ip.target(scn, [10.0])[0]
    assert abs(Zd - (B + K / (2j * np.pi * 10.0))) < 1e-9 * abs(Zd)
    assert scn.controller.reference.type == "hold"
