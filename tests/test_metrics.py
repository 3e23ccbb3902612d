"""The force statistics of metrics.json (outputs.metrics._force_stats) on logs whose answer is
known in closed form."""
import math

import numpy as np
import pytest

from haptic_sim.outputs.metrics import _force_stats
from haptic_sim.signals import F_D, F_M
from haptic_sim.outputs.runlog import RunLog


def _log(columns: dict[str, np.ndarray]) -> RunLog:
    n = len(next(iter(columns.values())))
    log = RunLog(list(columns), n, 1)
    for k, v in enumerate(columns.values()):
        log.data[:, k] = v
    log.n = n
    return log


def test_a_constant_force_has_its_components_and_norm_as_peak_and_rms():
    """F = (3, -4, 0) N throughout: |F| = 5 N (the 3-4-5 triangle); peak = RMS = |component|."""
    n = 100
    log = _log({"F_m_x_N": np.full(n, 3.0), "F_m_y_N": np.full(n, -4.0), "F_m_z_N": np.zeros(n)})
    peak, rms = _force_stats(log, F_M)
    for stats in (peak, rms):
        assert stats == pytest.approx({"x": 3.0, "y": 4.0, "z": 0.0, "norm": 5.0}, rel=1e-15)


def test_a_rotating_force_has_rms_amplitude_over_root_two_per_axis_and_a_constant_norm():
    """F = A (cos wt, sin wt, 0) sampled over whole periods: mean(cos²) = mean(sin²) = 1/2
    exactly for N equally spaced samples (N > 2), so each axis' RMS is A/sqrt(2); |F| = A at
    every sample, so its peak and RMS are A."""
    A, n = 2.5, 1000
    phase = 2 * np.pi * 7 * np.arange(n) / n  # 7 whole periods
    log = _log({"F_d_x_N": A * np.cos(phase), "F_d_y_N": A * np.sin(phase), "F_d_z_N": np.zeros(n)})
    peak, rms = _force_stats(log, F_D)
    assert rms["x"] == pytest.approx(A / math.sqrt(2), rel=1e-12)
    assert rms["y"] == pytest.approx(A / math.sqrt(2), rel=1e-12)
    assert rms["norm"] == pytest.approx(A, rel=1e-12)
    assert peak["norm"] == pytest.approx(A, rel=1e-12)
    assert peak["x"] == pytest.approx(A, rel=1e-15)  # cos 0 = 1 is sampled


def test_a_force_that_does_not_exist_has_no_statistics():
    """No such column, or a column NaN throughout (a device without a force sensor): None."""
    n = 10
    nan = np.full(n, np.nan)
    assert _force_stats(_log({"t_s": np.zeros(n)}), F_M) == (None, None)
    assert _force_stats(_log({"F_m_x_N": nan, "F_m_y_N": nan, "F_m_z_N": nan}), F_M) == (None, None)


def test_a_nan_sample_makes_its_axis_and_the_norm_nan():
    """A NaN in one axis (a run stopped as diverged) propagates to that axis and to |F|, not to
    the other axes: the run's status then says diverged (metrics.compute, non-finite metrics)."""
    x = np.array([1.0, np.nan, 1.0])
    peak, rms = _force_stats(_log({"F_m_x_N": x, "F_m_y_N": np.ones(3), "F_m_z_N": np.zeros(3)}), F_M)
    assert math.isnan(peak["x"]) and math.isnan(peak["norm"]) and math.isnan(rms["x"]) and math.isnan(rms["norm"])
    assert peak["y"] == 1.0 and rms["y"] == 1.0 and peak["z"] == 0.0
