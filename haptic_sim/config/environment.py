"""Scenario section ``environment``: the virtual environment Z_d the controller renders
(thesis §8.3 "Ambienti virtuali"); ``build(P0, Tc)`` makes the engine's law
(haptic_sim/engine/environments.py), which takes every parameter from here."""
from __future__ import annotations

from typing import Annotated, Literal, Union

from pydantic import Field

from haptic_sim.config.base import StrictModel
from haptic_sim.config.vectors import Axis, Direction, Vec3


def _environments():
    """The engine's environments, imported when a run builds one: validating a file loads no NumPy."""
    from haptic_sim.engine import environments

    return environments


class SpringSpec(StrictModel):
    """Z_d = K/s: F_d = -K (x - anchor)."""

    type: Literal["spring"]
    K: float = Field(ge=0, description="N/m")
    anchor: Vec3 | None = Field(None, description="spring rest point in frame O, m; null: P0")

    def build(self, P0, Tc: float) -> environments.Spring:
        return _environments().Spring(self.K, P0 if self.anchor is None else self.anchor)


class DamperSpec(StrictModel):
    """Z_d = B: F_d = -B v."""

    type: Literal["damper"]
    B: float = Field(ge=0, description="N·s/m")

    def build(self, P0, Tc: float) -> environments.Damper:
        return _environments().Damper(self.B)


class ObstacleSpec(StrictModel):
    """Plane obstacle of §8.3 "Ambiente ostacolo" / §8.3.3 along ``normal``, surface through
    ``point``. law "time" (the thesis' method): from the instant the end-effector comes
    within F_max/stiffness of the surface, F_d rises in time at stiffness * approach_speed
    to F_max, and falls back at the same rate once it is out (environments.ObstacleTimeRamp).
    law "distance" (the thesis' first method, which it says can go unstable): F_d rises at
    ``stiffness`` with the distance over F_max/stiffness before the surface and stays at
    F_max beyond it (environments.Obstacle)."""

    type: Literal["obstacle"]
    point: Vec3 = Field(description="a point of the obstacle surface in frame O, m")
    normal: Direction = Field(description="outward normal (towards free space)")
    F_max: float = Field(40.0, gt=0, description="N (design specification)")
    stiffness: float = Field(2000.0, gt=0, description="N/m (thesis: 2 N/mm)")
    law: Literal["time", "distance"] = Field("time", description="'time': F_d ramps in time from the contact "
                                             "instant (§8.3, the thesis' choice); 'distance': F_d a function of "
                                             "the distance")
    approach_speed: float = Field(0.1, gt=0, description="law 'time': the nominal approach speed, m/s; the "
                                  "ramp rate is stiffness * approach_speed (0 -> F_max in F_max / (stiffness * "
                                  "approach_speed) s)")

    def build(self, P0, Tc: float) -> environments.Obstacle:
        if self.law == "distance":
            return _environments().Obstacle(self.point, self.normal, self.F_max, self.stiffness)
        return _environments().ObstacleTimeRamp(self.point, self.normal, self.F_max, self.stiffness,
                                                self.approach_speed, Tc)


class WallSpec(StrictModel):
    """Unilateral spring-damper wall (environments.Wall): F_d = (-K s - B v_n) n inside
    (s = n . (x - point) < 0), zero outside; the virtual wall of the Z-width."""

    type: Literal["wall"]
    K: float = Field(ge=0, description="wall stiffness, N/m")
    B: float = Field(0.0, ge=0, description="wall damping, N·s/m")
    point: Vec3 | None = Field(None, description="a point of the wall surface in frame O, m; null: P0 (the "
                               "device starts on the surface)")
    normal: Axis = Field(description='outward normal (towards free space): "x", "y", "z" or a 3-vector')

    def build(self, P0, Tc: float) -> environments.Wall:
        return _environments().Wall(self.K, self.B, P0 if self.point is None else self.point, self.normal)


class NoEnvironmentSpec(StrictModel):
    """Z_d = 0, F_d = 0: transparency (§8.3.4)."""

    type: Literal["none"]

    def build(self, P0, Tc: float) -> environments.NoEnvironment:
        return _environments().NoEnvironment()


EnvironmentSpec = Annotated[Union[SpringSpec, DamperSpec, ObstacleSpec, WallSpec, NoEnvironmentSpec],
                            Field(discriminator="type")]
