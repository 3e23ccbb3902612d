"""The S.L.O.T.H.'s Cartesian impedance controller linearised (haptic_sim.analysis.slave_loop)
against the DiscreteLTI block it contains, and its loop's predicted output impedance
(haptic_sim.analysis.impedance_prediction) against the stepped sine's measurement in the
nonlinear simulation."""
from __future__ import annotations

import numpy as np
import pytest

from haptic_sim.analysis.impedance import SETTLE_S, Excitation, measure_at
from haptic_sim.analysis.impedance_prediction import held, predicted_impedance
from haptic_sim.analysis.operating_point import operating_point
from haptic_sim.analysis.controller_words import CORNER_MARGIN
from haptic_sim.analysis.slave_loop import CLAMP_FIELD, Sampler, controller_ss
from haptic_sim.config.scenario import ScenarioError, load_scenario

SCENARIO = "scenarios/sloth/pick_place_cartesian_impedance.yaml"
HOLD = "controller.reference={type: hold}"
DT = 1.25e-4
#: the resolvers at 24 bits: the linear model leaves the quantisation out, and at the shipped
#: 16 bits it scatters the measured Z by 0.1-0.5 % from one dt to the next (the extrapolation
#: in dt doubles that); at 24 bits the extrapolated Z moves by at most 0.03 % from
#: (dt, dt/2) to (dt/2, dt/4) at these frequencies
RESOLVER = "sensors.resolver_bits=24"
#: the agreement asked: the prediction meets the extrapolated measurement within 0.22 % and
#: 0.06 deg at 10.7, 57 and 100 Hz on x and z (the residual on x, not explained, is of the
#: size of the haptic interface's 0.2-0.7 %); the bounds leave twice that
TOL_MAG, TOL_DEG = 0.005, 0.2


@pytest.fixture(scope="module")
def op():
    return operating_point(held(load_scenario(SCENARIO, [HOLD])), SETTLE_S)


def test_state_is_the_velocity_filter(op):
    """6 states, the Tustin velocity filter's 2 per carriage; their rows are kron(Ad, I3) and
    kron(Bd, I3) / (2 pi / p) of the DiscreteLTI (the screw maps theta to q): exact."""
    Cd = controller_ss(op)
    f = op.controller.deriv
    assert Cd.nstates == 6 and all(s.startswith("deriv[") for s in Cd.state_labels)
    I3 = np.eye(3)
    np.testing.assert_allclose(Cd.A, np.kron(f.Ad, I3), rtol=1e-8, atol=1e-8 * np.abs(f.Ad).max())
    Bq = np.kron(f.Bd, I3) / op.controller.ratio
    np.testing.assert_allclose(Cd.B, Bq, rtol=1e-8, atol=1e-8 * np.abs(Bq).max())


def test_a_point_at_the_clamp_is_refused(op):
    """With the clamp just above the holding currents the point lies within CORNER_MARGIN of
    it: refused, naming the field; the run's controller keeps its state."""
    sample = Sampler(op)
    i_hold = np.abs(sample(sample.x0, sample.theta0)[-3:]).max()
    z0 = op.controller.deriv.arrays[1].copy()
    i_max = op.controller.i_max
    op.controller.i_max = i_hold * (1.0 + 0.5 * CORNER_MARGIN)
    try:
        with pytest.raises(ScenarioError, match=CLAMP_FIELD):
            controller_ss(op)
    finally:
        op.controller.i_max = i_max
    assert np.array_equal(op.controller.deriv.arrays[1], z0)


@pytest.mark.parametrize("axis", ["x", "z"])
def test_prediction_meets_the_measurement_extrapolated_in_dt(axis):
    """At 10.7 and 100 Hz (2 mm: harmonics below 1e-3 of the fundamental): the prediction within
    TOL_MAG in |Z| and TOL_DEG of the measurement extrapolated to dt -> 0 from dt and dt/2
    (first-order integrator error)."""
    scn = load_scenario(SCENARIO, [HOLD, RESOLVER, f"rates.dt={DT!r}"])
    fine = load_scenario(SCENARIO, [HOLD, RESOLVER, f"rates.dt={DT / 2!r}"])
    exc = Excitation(axis=axis, amplitude_m=2e-3)
    for f in (10.7, 100.0):
        p, q = measure_at(scn, f, exc), measure_at(fine, f, exc)
        Z = 2.0 * q.Z - p.Z
        Zp = predicted_impedance(scn, [p.frequency_Hz], axis)[0]
        assert abs(Zp) == pytest.approx(abs(Z), rel=TOL_MAG)
        assert abs(np.angle(Zp / Z, deg=True)) < TOL_DEG
