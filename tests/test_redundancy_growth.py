"""The indices that grow as 1/dt (batch/redundancy/growth.py): the record's reading of the
further halvings, and CMAX of method 4 on sine_1hz, which a rate jump makes grow as 1/dt unless
the gradient's central difference is wide enough for the step to resolve."""
import dataclasses

import numpy as np
import pytest

from haptic_sim.batch.redundancy import indices as I
from haptic_sim.batch.redundancy import study as S
from haptic_sim.batch.redundancy import trajectories as T
from haptic_sim.batch.redundancy.growth import Growth
from haptic_sim.controllers import redundancy_methods as RM

DTS = (1e-3, 5e-4, 2.5e-4, 1.25e-4)


def _growth(values):
    return Growth(4, "sine_1hz", "cmax_Nm", "B", DTS, tuple(values), 3)


def test_an_index_c_plus_k_over_dt_reads_as_growing_as_one_over_dt():
    g = _growth([0.3 + 6e-4 / dt for dt in DTS])
    assert g.ratios == pytest.approx((2.0, 2.0))
    assert g.one_over_dt
    assert g.k == pytest.approx(6e-4)


def test_an_index_that_settles_does_not():
    g = _growth([1.0 + 0.5 * dt / DTS[0] for dt in DTS])  # increases halve: a converging O(dt) error
    assert g.ratios == pytest.approx((0.5, 0.5))
    assert not g.one_over_dt


def _cmax4(dt, **par):
    mo = S.integrate(4, T.TRAJECTORIES["sine_1hz"], dt, params=dataclasses.replace(RM.PositionLevelParams(), **par))
    q, qd, qdd = I.joint_rates(mo.q, dt)
    tau, _ = I.motor_series(q, qd, qdd)
    return float(np.abs(tau[:, 3]).max())


@pytest.mark.slow
def test_cmax_of_method_4_on_sine_1hz_grows_as_one_over_dt():
    """The rate jump of 2 y_max at the singular-value crossing: each halving of dt (1, 0.5,
    0.25 ms) doubles the increase of motor 4's CMAX."""
    c = [_cmax4(dt) for dt in DTS[:3]]
    assert (c[2] - c[1]) / (c[1] - c[0]) == pytest.approx(2.0, abs=0.1)


@pytest.mark.slow
def test_a_wide_central_difference_gives_a_finite_cmax_set_by_delta():
    """delta = 1e-2 rad smooths the ICT's cusp over a band the step resolves below 1 ms: CMAX of
    motor 4 then moves by less than 2 % from 0.5 to 0.25 ms, where delta = 1e-4 rad (the
    default) still doubles its increase."""
    wide = [_cmax4(dt, delta=1e-2) for dt in DTS[1:3]]
    assert wide[1] == pytest.approx(wide[0], rel=0.02)
    assert wide[0] < 0.6 * _cmax4(DTS[2])


def test_the_page_gives_the_step_below_which_cmax_passes_the_peak_torque():
    """c + k/dt reaches motor 4's 2.85 N m peak at dt = k / (2.85 - c)."""
    from haptic_sim.batch.redundancy import page

    (line,) = page._growth_lines([_growth([0.3 + 6e-4 / dt for dt in DTS])])[2:]
    assert line.endswith(f"| {6e-4 / (2.85 - 0.3) * 1e3:.3g} ms |")
