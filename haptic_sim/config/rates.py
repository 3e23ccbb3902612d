"""Scenario sections ``rates`` and ``logging``: the multirate timing of a run (thesis §8.1.8)
and how often its samples are logged."""
from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from haptic_sim.config.base import StrictModel


class Rates(StrictModel):
    """Multirate timing (thesis §8.1.8): controller period Tc, physics step dt."""

    Tc: float = Field(1e-3, gt=0, description="controller sample period, s")
    dt: float = Field(5e-4, gt=0, description="physics step, s; Tc must be an integer multiple of it. "
                      "Default: the model's timestep (models/haptic_interface/README.md); results are converged "
                      "in dt: halving it moves every headline metric of the thesis scenarios with the full "
                      "controller by < 2 % (haptic-sim converge, tests/test_converge.py)")
    integrator: Literal["model", "Euler", "implicit", "implicitfast", "RK4"] = Field(
        "model", description="MuJoCo plant integrator; 'model': the MJCF's own (models/*/README.md gives the "
        "convergence study behind each)")
    da_delay: bool = Field(False, description="extra Tc/2 D/A conversion delay on the outputs")
    compute_delay: bool = Field(False, description="one-sample (Tc) computation delay on the outputs")

    @model_validator(mode="after")
    def _tc_multiple_of_dt(self):
        ratio = self.Tc / self.dt
        if not ratio <= 1e6:  # also inf: dt = 5e-324 overflowed the division
            raise ValueError(f"rates.Tc / rates.dt = {ratio:.3g}: at most 10^6 physics steps per controller "
                             f"period (Tc = {self.Tc!r} s, dt = {self.dt!r} s)")
        n = round(ratio)
        if n < 1 or abs(self.Tc - n * self.dt) > 1e-9 * self.Tc:
            raise ValueError(f"rates.Tc = {self.Tc!r} s must be an integer multiple of "
                             f"rates.dt = {self.dt!r} s (within 1e-9 relative)")
        if self.da_delay and round(self.Tc / self.dt) % 2:
            raise ValueError(f"da_delay needs Tc/2 to be a multiple of dt: Tc = {self.Tc!r} s is "
                             f"{round(self.Tc / self.dt)} steps of dt = {self.dt!r} s; use an even number")
        return self

    @property
    def substeps(self) -> int:
        """Physics steps per controller period, Tc / dt."""
        return round(self.Tc / self.dt)


class Logging(StrictModel):
    rrd: bool = Field(True, description="write a rerun .rrd recording")
    decimation: int = Field(1, ge=1, description="log every n-th controller sample")

