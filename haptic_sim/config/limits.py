"""Scenario sections ``limits`` and ``divergence``: the largest run a scenario may ask for,
and when a running one is stopped as diverged or unstable."""
from __future__ import annotations

import math

from pydantic import Field

from haptic_sim.config.base import StrictModel

#: bytes per logged sample: the log row (up to 100 columns) and the body poses (up to 40
#: bodies x 7), float64, held once; nothing is held per physics step
LOG_BYTES_PER_SAMPLE = 8 * (100 + 40 * 7)


class LimitsSpec(StrictModel):
    """Bounds on the size of one run, checked when the scenario is validated, before
    anything is allocated (a typo such as rates.dt: 1e-300 would ask for 10^297 steps).
    Raise them for a long run that the machine can hold."""

    max_steps: int = Field(10_000_000, ge=1, description="most physics steps (duration / rates.dt) of a run: "
                           "5000 s at the default dt, hours of wall time")
    max_memory_MB: float = Field(4000.0, gt=0, description="most memory the run's log may take, MB (estimated: "
                                 f"{LOG_BYTES_PER_SAMPLE / 1000:.3g} kB per logged sample)")


class Divergence(StrictModel):
    """When a run is stopped and reported as diverged (the plant's numbers broke down) or
    unstable (haptic_sim/engine/stability.py: the closed loop went unstable). The defaults
    are passed with margin by the default and the six thesis scenarios (docs/results.md)."""

    max_constraint_violation_m: float = Field(1e-3, gt=0, description="closure gap that counts as an "
                                              "exploding constraint violation, m (normal runs stay near 1e-5)")
    saturation_max_s: float = Field(0.05, gt=0, description="longest time a motor's current reference may sit at "
                                    "its clamp +-i_peak, s (the thesis tasks need a few tenths of the peak)")
    stop_penetration_max_rad: float = Field(math.radians(1.0), gt=0, description="how far a limited joint may go "
                                            "beyond its stop, rad (soft stops, solref 2 ms: an unpowered fall sinks "
                                            "a few tenths of a degree)")
    force_max_N: float = Field(150.0, gt=0, description="largest hand-knob contact force |F_op|, N (the thesis "
                               "tasks ask for at most 40 N, §8.3)")
    oscillation_window_s: float = Field(0.05, gt=0, description="window of the growing-oscillation check, s")
    oscillation_growth: float = Field(1.5, gt=1, description="growth per window of the envelope of the contact "
                                      "force's second difference that counts as growing oscillation")
    oscillation_windows: int = Field(3, ge=1, description="consecutive growing windows that end the run")
    oscillation_floor_N: float = Field(2.0, gt=0, description="envelope of the second difference (N per Tc^2 "
                                       "step) below which growth is ignored (a 40 N task at 5 Hz has 0.04 N)")
    # the signals of a loop that joins plants (engine/stability.py SignalMonitor: the
    # teleoperation); chosen so that its shipped scenarios pass at zero delay with margin
    position_error_max_m: float = Field(0.08, gt=0, description="largest master-slave position error of a "
                                        "teleoperation run, m")
    trend_window_s: float = Field(0.25, gt=0, description="window of the oscillation-about-trend check of a "
                                  "coupled signal (contact force, operator force, position error), s")
    trend_floor: float = Field(1.0, gt=0, description="RMS about the window's trend line (N for forces, mm for "
                               "positions) below which an oscillation counts neither as growing nor as sustained")
    trend_growth: float = Field(2.0, gt=1, description="growing oscillation: the RMS about the trend exceeds "
                                "this factor times the previous window's")
    trend_growing_windows: int = Field(3, ge=1, description="consecutive growing windows that end the run")
    trend_sustained_windows: int = Field(4, ge=2, description="sustained oscillation (forces): the RMS about "
                                         "the trend stays above trend_floor this many windows in a row (a limit "
                                         "cycle, e.g. the probe bouncing on the block)")
