"""Scenario section ``operator``: the operator's hand on the knob (thesis §8.1.5) and the
trajectory it follows. Points are in frame O; P0 is the end-effector position at t = 0,
known only once the device model is loaded, hence the ``build(P0)`` methods, which import
NumPy and the engine's trajectories when a run builds them."""
from __future__ import annotations

from typing import Annotated, Literal, Union

from pydantic import Field, model_validator

from haptic_sim.config.base import StrictModel
from haptic_sim.config.vectors import Axis, Vec3



def _trajectories():
    """The engine's trajectories, imported when a run builds one: validating a file loads no NumPy."""
    from haptic_sim.engine import trajectories

    return trajectories


class _Trajectory(StrictModel):
    """Fields shared by the hand trajectories: where the trajectory starts and how the
    hand gets there from P0 (the 3-4-5 positioning segment of §4.7, Table 4.1)."""

    start_offset: Vec3 = Field((0.0, 0.0, 0.0), description="trajectory start point minus P0, m")
    approach_duration: float | None = Field(
        None, ge=0, description="3-4-5 approach from P0 to the start point, s; null: none (start_offset "
                                "must be zero); 0: deliberate step to the start point at t = 0")
    ramp_duration: float | None = Field(
        None, gt=0, description="acceleration segment of §4.7: a cubic law brings the hand from rest to "
                                "the trajectory's cruise speed in this time, s; null: start at full speed")

    @model_validator(mode="after")
    def _continuous_start(self):
        if self.approach_duration is None and any(self.start_offset):
            raise ValueError("start_offset is non-zero: set approach_duration > 0 for a 3-4-5 approach "
                             "from P0, or 0 for a deliberate step at t = 0")
        return self

    def build(self, P0) -> trajectories.Trajectory:
        """The hand reference x_ref(t), starting at P0 at t = 0."""
        import numpy as np

        P0 = np.asarray(P0, dtype=float).reshape(3)
        trajectory = self._build(P0 + np.asarray(self.start_offset))
        if self.ramp_duration:
            trajectory = _trajectories().RampIn(trajectory, self.ramp_duration)
        if self.approach_duration:
            return _trajectories().ApproachThen(P0, trajectory, self.approach_duration)
        return trajectory

    def _build(self, start: np.ndarray) -> trajectories.Trajectory:
        raise NotImplementedError


class ApproachSpec(StrictModel):
    """3-4-5 move from P0 to P0 + target_offset in ``duration`` s, then hold (Table 4.1)."""

    type: Literal["approach"]
    target_offset: Vec3 = Field(description="end point minus P0, m")
    duration: float = Field(gt=0, description="s")

    def build(self, P0) -> trajectories.Trajectory:
        import numpy as np

        P0 = np.asarray(P0, dtype=float).reshape(3)
        return _trajectories().Polynomial345(P0, P0 + np.asarray(self.target_offset), self.duration)


class Traj1Spec(_Trajectory):
    """§8.3 trajectory 1: 1 Hz, 0.1 m sine along z."""

    type: Literal["traj1"]

    def _build(self, start):
        return _trajectories().trajectory_1(start)


class Traj2Spec(_Trajectory):
    """§8.3 trajectory 2: 5 Hz, 0.01 m sine along z (§8.3's 5 Hz, not §4.7's 10 Hz)."""

    type: Literal["traj2"]

    def _build(self, start):
        return _trajectories().trajectory_2(start)


class Traj3Spec(_Trajectory):
    """§8.3 trajectory 3: cycloidal rise along z, then hold.  The defaults are §8.3's;
    §8.3.3 also runs it at a mean speed of 0.05 m/s (rise_time = 1 s)."""

    type: Literal["traj3"]
    displacement: float = Field(0.05, description="rise along +z (negative: down), m")
    rise_time: float = Field(0.5, gt=0, description="s")

    def _build(self, start):
        return _trajectories().CycloidalRise(start, self.displacement, self.rise_time)


class Traj4Spec(_Trajectory):
    """§8.3 trajectory 4: spiral about z with radius growing per turn."""

    type: Literal["traj4"]
    turns_per_second: float = Field(2.0, gt=0, description="1/s")
    radius_per_turn: float = Field(0.05, ge=0, description="radius growth per turn, m")
    pitch: float = Field(0.03, description="rise along +z per turn, m")
    turns: float | None = Field(2.0, gt=0, description="turns before holding (§4.7: 2); null: never stop")

    def _build(self, start):
        return _trajectories().Spiral(start, self.turns_per_second, self.radius_per_turn, self.pitch, self.turns)


class SineSpec(_Trajectory):
    """x = start + u A [sin(2 pi f t + phase) - sin(phase)] along axis u."""

    type: Literal["sine"]
    amplitude: float = Field(description="m")
    frequency: float = Field(gt=0, description="Hz")
    phase: float = Field(0.0, description="rad; pi/2 starts at the +axis peak at rest")
    axis: Axis = Field((0.0, 0.0, 1.0), description='direction: "x", "y", "z" or a 3-vector')

    def _build(self, start):
        return _trajectories().Sine(start, self.amplitude, self.frequency, self.phase, self.axis)


class HoldSpec(_Trajectory):
    """The hand rests at the start point."""

    type: Literal["hold"]

    def _build(self, start):
        return _trajectories().Hold(start)


class WaypointsSpec(_Trajectory):
    """Rest-to-rest 3-4-5 segments from the start point through ``points`` in turn."""

    type: Literal["waypoints"]
    points: list[Vec3] = Field(min_length=1, description="waypoints minus the start point, m")
    durations: list[Annotated[float, Field(gt=0)]] = Field(description="one per segment (per point), s")

    @model_validator(mode="after")
    def _one_duration_per_point(self):
        if len(self.durations) != len(self.points):
            raise ValueError(f"durations has {len(self.durations)} entries, points has {len(self.points)}: "
                             "need one duration per point (the first segment starts at the start point)")
        return self

    def _build(self, start):
        import numpy as np

        return _trajectories().Waypoints([start, *(start + np.asarray(self.points))], self.durations)


class PickPlaceSpec(_Trajectory):
    """The S.L.O.T.H. design duty of §2.1 (engine.trajectories.PickPlace): out and back along
    ``axis`` with a lift along z, a pause at each end, ``frequency`` cycles per second."""

    type: Literal["pick_place"]
    stroke: float = Field(0.2, gt=0, description="travel along axis, m (§2.1: 200 mm along x)")
    lift: float = Field(0.05, ge=0, description="height of the arch along +z at mid-move, m (§2.1: 50 mm)")
    frequency: float = Field(2.5, gt=0, description="cycles per second, Hz (§2.1: 2.5 Hz)")
    pause: float = Field(0.025, ge=0, description="rest at each end of the stroke, s (§2.1: 25 ms)")
    axis: Axis = Field((1.0, 0.0, 0.0), description='stroke direction: "x", "y", "z" or a 3-vector')
    cycles: float | None = Field(None, gt=0, description="cycles before resting at the start; null: never stop")

    @model_validator(mode="after")
    def _time_to_move(self):
        if self.pause >= 0.5 / self.frequency:
            raise ValueError(f"pause = {self.pause} s leaves no time to move in half a cycle of "
                             f"{0.5 / self.frequency} s: shorten the pause or lower the frequency")
        return self

    def _build(self, start):
        return _trajectories().PickPlace(start, self.stroke, self.lift, self.frequency, self.pause, self.axis,
                                         self.cycles)


TrajectorySpec = Annotated[
    Union[ApproachSpec, Traj1Spec, Traj2Spec, Traj3Spec, Traj4Spec, SineSpec, HoldSpec, WaypointsSpec,
          PickPlaceSpec],
    Field(discriminator="type")]


class Operator(StrictModel):
    """Operator hand and its contact with the knob (thesis §8.1.5, Fig. 8.14, eq. 8.6).

    K_T, R_T are not given in the thesis.  The thesis assumes a firm grasp with the
    tissue compression transient over; a firmly grasping hand-arm has an endpoint
    stiffness of order 10^3 N/m (the force sensor and structure are far stiffer and
    in series), so K_T = 2000 N/m; it equals the 2 N/mm virtual obstacle stiffness of
    §8.3.3.  R_T = 20 N·s/m gives a contact damping ratio R_T / (2 sqrt(K_T M_eq))
    of about 0.2 for a moving mass M_eq of about 1 kg.
    """

    K_T: float = Field(2000.0, gt=0, description="hand-knob contact stiffness, N/m")
    R_T: float = Field(20.0, ge=0, description="hand-knob contact damping, N·s/m")
    trajectory: TrajectorySpec
