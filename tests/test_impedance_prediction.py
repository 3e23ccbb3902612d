"""The haptic interface's rendered impedance predicted by the linear loop
(haptic_sim.analysis.impedance_prediction) against the stepped sine's measurement in the
nonlinear simulation, under the full controller and with tau_oss switched off."""
from __future__ import annotations

import numpy as np
import pytest

from haptic_sim.analysis.impedance import Excitation, measure_at
from haptic_sim.analysis.impedance_prediction import predicted_impedance
from haptic_sim.analysis.impedance_report import prediction
from haptic_sim.config.controller import full_controller_overrides
from haptic_sim.config.scenario import load_scenario

SPRING = "scenarios/thesis/spring_traj1.yaml"
DT = 1.25e-4


@pytest.mark.parametrize("extra", [(), ("controller.disturbance_observer=false",)], ids=["full", "without tau_oss"])
def test_prediction_meets_the_measurement_extrapolated_in_dt(extra):
    """At 18.7 and 100 Hz (2 mm, linear there): the prediction within 2 % in |Z| and 2 deg of
    the measurement extrapolated to dt -> 0 from dt and dt/2 (first-order integrator error)."""
    overrides = [*full_controller_overrides(), *extra]
    scn = load_scenario(SPRING, [*overrides, f"rates.dt={DT!r}"])
    fine = load_scenario(SPRING, [*overrides, f"rates.dt={DT / 2!r}"])
    exc = Excitation(amplitude_m=2e-3)
    for f in (18.7, 100.0):
        p, q = measure_at(scn, f, exc), measure_at(fine, f, exc)
        Z = 2.0 * q.Z - p.Z
        Zp = predicted_impedance(scn, [p.frequency_Hz], "z")[0]
        assert abs(Zp) == pytest.approx(abs(Z), rel=0.02)
        assert abs(np.angle(Zp / Z, deg=True)) < 2.0


def test_no_prediction_is_a_note_not_a_failure():
    """A controller with no linearisation (the S.L.O.T.H.'s computed-torque controller) gets no
    prediction, and the note names it."""
    scn = load_scenario("scenarios/sloth/pick_place.yaml", ["controller.reference={type: hold}"])
    Z, note = prediction(scn, [10.0], "z")
    assert Z is None and "computed_torque" in note
