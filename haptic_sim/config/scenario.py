"""Scenario files: YAML validated into typed configuration (pydantic v2).

A scenario names the device, the rates, the actuator and sensor models, the operator
(hand trajectory and contact), the virtual environment, the controller and the logging
of one co-simulation run.  All quantities are SI (m, rad, N, N·m, s, Hz where the field
name says so).  Every model forbids unknown keys.  Points in space are in the fixed
frame O (thesis §2.3, z up); P0 is the end-effector position at t = 0 (the keyframe),
known only once the device model is loaded, hence the ``build(P0)`` methods.

    scenario = load_scenario("scenarios/x.yaml", ["environment.K=300"])
    x_ref = scenario.operator.trajectory.build(P0)
    environment = scenario.environment.build(P0)

Validating a file loads no NumPy (nor anything compiled): the ``build`` methods import NumPy
and the engine's trajectories and environments when a run builds them, so that a file with
an error is answered without them (issue 14: the invalid file's exit in 0.3 s).
"""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Annotated, Iterable, Literal, Union

from pydantic import (AfterValidator, BeforeValidator, Discriminator, Field, Tag,
                      ValidationError, model_validator)

from haptic_sim.config import yaml_io
from haptic_sim.config.base import InputError, StrictModel
from haptic_sim.config.errors import describe_errors
from haptic_sim.config.friction import FrictionSpec
from haptic_sim.config.teleop import TeleopSpec
from haptic_sim.controllers.terms import ADDED_TERMS, BY_NAME
from haptic_sim.engine.motors import TAU_V


class ScenarioError(InputError):
    """An invalid scenario: unreadable file, bad YAML, bad override or failed validation."""


class _Model(StrictModel):
    """Unknown keys refused, immutable, finite floats, int64 integers (config/base.py)."""


def _non_zero(v: tuple[float, float, float]) -> tuple[float, float, float]:
    """A direction (normalised where it is used): its norm must survive squaring, which
    [0, 0, 1e-300] does not (it passed a non-zero test and divided by zero later)."""
    norm = math.hypot(*v)
    if not 1e-9 <= norm <= 1e9:
        raise ValueError(f"must be a direction 3-vector with a norm between 1e-9 and 1e9 (its norm is {norm:.3g}): "
                         "write it with components of order 1, e.g. [0, 0, 1]")
    return v


def _axis_letter(v):
    if not isinstance(v, str):
        return v
    if v not in ("x", "y", "z"):
        raise ValueError('must be "x", "y", "z" or a 3-vector')
    return tuple(float(v == c) for c in "xyz")


Vec3 = tuple[float, float, float]
Direction = Annotated[Vec3, AfterValidator(_non_zero)]
Axis = Annotated[Direction, BeforeValidator(_axis_letter, json_schema_input_type=Union[Literal["x", "y", "z"], Vec3])]


# ----------------------------------------------------------------------------- device
class DeviceOverrides(_Model):
    """Changes to the loaded MJCF model; None keeps the model's own value."""

    frictionloss: float | None = Field(None, ge=0, description="dry friction torque of every passive pin joint, N·m")
    damping: float | None = Field(None, ge=0, description="viscous damping of every passive pin joint, N·m·s/rad")
    payload_mass_kg: float = Field(0.0, ge=0, description="point mass added at the end-effector, kg")
    gravity: bool = Field(True, description="false: no gravity in the plant (e.g. to check eq. 8.6 on the bare "
                          "inertia)")
    friction: FrictionSpec = Field(default_factory=FrictionSpec, description="journal friction at the pins, friction of "
                               "the gear and belt stages (haptic_sim/config/friction.py); all off by default")


class HapticInterfaceSpec(_Model):
    """The redundant haptic interface of the thesis (models/haptic_interface/)."""

    type: Literal["haptic_interface"] = "haptic_interface"
    model: str = Field("models/haptic_interface/scene.xml", description="MJCF scene: relative to the shipped "
                       "data (the repository root in a checkout), or absolute")
    keyframe: str = Field("work", description="MJCF keyframe giving the initial state (and so P0); 'work' is "
                          "P = [0, 0, 0.511] m with theta_m = 77.5 deg")
    overrides: DeviceOverrides = Field(default_factory=DeviceOverrides)


class OneDofOverrides(_Model):
    """Changes to the 1-DOF rig's MJCF (models/one_dof/README.md); None keeps the model's value."""

    carriage_mass_kg: float | None = Field(None, gt=0, description="mass of the carriage and handle, kg (the "
                                           "rotor's reflected inertia J/r^2 comes on top)")
    damping_Ns_per_m: float | None = Field(None, ge=0, description="viscous damping b of the slider, N·s/m")
    gravity: bool = Field(True, description="false: no gravity (the carriage then needs an operator to reach "
                          "a wall)")


class OneDofSpec(_Model):
    """The 1-DOF reference rig: a vertical capstan-driven slider (models/one_dof/)."""

    type: Literal["one_dof"]
    model: str = Field("models/one_dof/scene.xml", description="MJCF scene: relative to the shipped data (the "
                       "repository root in a checkout), or absolute")
    keyframe: str = Field("rest", description="MJCF keyframe giving the initial state; 'rest' is the carriage "
                          "at rest at x = 0")
    overrides: OneDofOverrides = Field(default_factory=OneDofOverrides)


class SlothOverridesSpec(_Model):
    """Changes to the S.L.O.T.H. plant (models/sloth/README.md); None keeps the model's value."""

    payload_mass_kg: float = Field(0.0, ge=0, description="mass added to the platform, kg (the plant's only: "
                                   "the controllers' model does not know it)")
    lead: float | None = Field(None, gt=0, description="ball-screw lead p, m/rev (plant and controller model); "
                               "null: the model's 0.040 m")
    b_carriage: float | None = Field(None, ge=0, description="viscous friction of each axis at the carriage, "
                                     "N·s/m (plant and controller model); null: the model's 5 N·s/m")
    gravity: bool = Field(True, description="false: no gravity in the plant")


class SlothSpec(_Model):
    """The S.L.O.T.H. linear Delta, the slave of thesis §2.1 (models/sloth/)."""

    type: Literal["sloth"]
    model: str = Field("models/sloth/scene.xml", description="MJCF scene, relative to the repository root")
    keyframe: str = Field("home", description="MJCF keyframe giving the initial state; 'home' is the platform at "
                          "rest at the centre of the useful workspace, P = [0, 0, 0.38] m")
    overrides: SlothOverridesSpec = Field(default_factory=SlothOverridesSpec)


def _device_tag(v):
    """Device files written before the 1-DOF rig have no type: they are the haptic interface."""
    if isinstance(v, dict):
        return v.get("type", "haptic_interface")
    return getattr(v, "type", None)


DeviceSpec = Annotated[Union[Annotated[HapticInterfaceSpec, Tag("haptic_interface")],
                             Annotated[OneDofSpec, Tag("one_dof")], Annotated[SlothSpec, Tag("sloth")]],
                       Discriminator(_device_tag)]


# ----------------------------------------------------------------------------- rates
class Rates(_Model):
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


# ----------------------------------------------------------------------------- actuators
class MotorOverrides(_Model):
    """Overrides of one motor type's data (haptic_sim.engine.actuators.MotorParams); None keeps it."""

    Kt: float | None = Field(None, gt=0, description="torque constant, N·m/A (= back-EMF constant Ke in SI)")
    R: float | None = Field(None, gt=0, description="winding resistance, ohm")
    L: float | None = Field(None, gt=0, description="winding inductance, H")
    v_bus: float | None = Field(None, gt=0, description="amplifier bus voltage (output clamp), V")
    i_peak: float | None = Field(None, gt=0, description="peak current (reference clamp), A")
    current_bandwidth_hz: float | None = Field(None, gt=0, description="closed-loop current bandwidth, Hz")


class Actuators(_Model):
    """Current-controlled motors (thesis §8.1.7, eq. 8.28-8.29, Fig. 8.18)."""

    enabled: bool = Field(True, description="simulate the current loops and motor electrics; "
                                            "False: the commanded torque is applied ideally")
    kollmorgen_1214: MotorOverrides = Field(default_factory=MotorOverrides,
                                            description="the three Delta motors (motors 1-3)")
    kollmorgen_1514: MotorOverrides = Field(default_factory=MotorOverrides,
                                            description="the median-base motor (motor 4)")
    yaskawa_sgm7j_04a: MotorOverrides = Field(default_factory=MotorOverrides,
                                              description="the three S.L.O.T.H. axis motors")
    torque_output: Literal["end", "mean"] = Field(
        "mean", description="what the current loop hands the plant for a physics step: its exact mean over the "
        "step ('mean', the integral row of the loop's matrix exponential: no lead, the default) or the torque at "
        "the end of the step ('end', a dt/2 lead, O(dt); for comparison, e.g. models/sloth/README.md "
        "'Convergence')")
    amplifier_time_constant_s: float = Field(TAU_V, ge=1e-7, le=1.0, description="time constant tau_v of every "
                                             "current amplifier, s (thesis §8.1.7: 250 us; it caps the current-loop "
                                             "bandwidth near 1/(2 pi tau_v)); 0.1 us to 1 s: amplifiers are us to "
                                             "ms, and beyond these the PI design of eq. 8.29 overflows")


# ----------------------------------------------------------------------------- sensors
class ForceSensorSpec(_Model):
    noise_std_N: float = Field(0.0, ge=0, description="white-noise standard deviation per axis, N")
    bias_N: Vec3 = Field((0.0, 0.0, 0.0), description="constant offset, N")
    bandwidth_hz: float | None = Field(None, gt=0, description="sensor bandwidth, Hz; null = ideal")


class Sensors(_Model):
    resolver_bits: int = Field(16, ge=8, le=24, description="resolver resolution per motor revolution, bits")
    force: ForceSensorSpec = Field(default_factory=ForceSensorSpec)


# ----------------------------------------------------------------------------- operator
class _Trajectory(_Model):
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
        from haptic_sim.engine import trajectories

        P0 = np.asarray(P0, dtype=float).reshape(3)
        trajectory = self._build(P0 + np.asarray(self.start_offset))
        if self.ramp_duration:
            trajectory = trajectories.RampIn(trajectory, self.ramp_duration)
        if self.approach_duration:
            return trajectories.ApproachThen(P0, trajectory, self.approach_duration)
        return trajectory

    def _build(self, start: np.ndarray) -> trajectories.Trajectory:
        raise NotImplementedError


class ApproachSpec(_Model):
    """3-4-5 move from P0 to P0 + target_offset in ``duration`` s, then hold (Table 4.1)."""

    type: Literal["approach"]
    target_offset: Vec3 = Field(description="end point minus P0, m")
    duration: float = Field(gt=0, description="s")

    def build(self, P0) -> trajectories.Trajectory:
        import numpy as np
        from haptic_sim.engine import trajectories

        P0 = np.asarray(P0, dtype=float).reshape(3)
        return trajectories.Polynomial345(P0, P0 + np.asarray(self.target_offset), self.duration)


class Traj1Spec(_Trajectory):
    """§8.3 trajectory 1: 1 Hz, 0.1 m sine along z."""

    type: Literal["traj1"]

    def _build(self, start):
        from haptic_sim.engine import trajectories

        return trajectories.trajectory_1(start)


class Traj2Spec(_Trajectory):
    """§8.3 trajectory 2: 5 Hz, 0.01 m sine along z (§8.3's 5 Hz, not §4.7's 10 Hz)."""

    type: Literal["traj2"]

    def _build(self, start):
        from haptic_sim.engine import trajectories

        return trajectories.trajectory_2(start)


class Traj3Spec(_Trajectory):
    """§8.3 trajectory 3: cycloidal rise along z, then hold.  The defaults are §8.3's;
    §8.3.3 also runs it at a mean speed of 0.05 m/s (rise_time = 1 s)."""

    type: Literal["traj3"]
    displacement: float = Field(0.05, description="rise along +z (negative: down), m")
    rise_time: float = Field(0.5, gt=0, description="s")

    def _build(self, start):
        from haptic_sim.engine import trajectories

        return trajectories.CycloidalRise(start, self.displacement, self.rise_time)


class Traj4Spec(_Trajectory):
    """§8.3 trajectory 4: spiral about z with radius growing per turn."""

    type: Literal["traj4"]
    turns_per_second: float = Field(2.0, gt=0, description="1/s")
    radius_per_turn: float = Field(0.05, ge=0, description="radius growth per turn, m")
    pitch: float = Field(0.03, description="rise along +z per turn, m")
    turns: float | None = Field(2.0, gt=0, description="turns before holding (§4.7: 2); null: never stop")

    def _build(self, start):
        from haptic_sim.engine import trajectories

        return trajectories.Spiral(start, self.turns_per_second, self.radius_per_turn, self.pitch, self.turns)


class SineSpec(_Trajectory):
    """x = start + u A [sin(2 pi f t + phase) - sin(phase)] along axis u."""

    type: Literal["sine"]
    amplitude: float = Field(description="m")
    frequency: float = Field(gt=0, description="Hz")
    phase: float = Field(0.0, description="rad; pi/2 starts at the +axis peak at rest")
    axis: Axis = Field((0.0, 0.0, 1.0), description='direction: "x", "y", "z" or a 3-vector')

    def _build(self, start):
        from haptic_sim.engine import trajectories

        return trajectories.Sine(start, self.amplitude, self.frequency, self.phase, self.axis)


class HoldSpec(_Trajectory):
    """The hand rests at the start point."""

    type: Literal["hold"]

    def _build(self, start):
        from haptic_sim.engine import trajectories

        return trajectories.Hold(start)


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
        from haptic_sim.engine import trajectories

        return trajectories.Waypoints([start, *(start + np.asarray(self.points))], self.durations)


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
        from haptic_sim.engine import trajectories

        return trajectories.PickPlace(start, self.stroke, self.lift, self.frequency, self.pause, self.axis,
                                      self.cycles)


TrajectorySpec = Annotated[
    Union[ApproachSpec, Traj1Spec, Traj2Spec, Traj3Spec, Traj4Spec, SineSpec, HoldSpec, WaypointsSpec,
          PickPlaceSpec],
    Field(discriminator="type")]


class Operator(_Model):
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


# ----------------------------------------------------------------------------- environment
class SpringSpec(_Model):
    """Z_d = K/s: F_d = -K (x - anchor)."""

    type: Literal["spring"]
    K: float = Field(ge=0, description="N/m")
    anchor: Vec3 | None = Field(None, description="spring rest point in frame O, m; null: P0")

    def build(self, P0, Tc: float = 1e-3) -> environments.Spring:
        from haptic_sim.engine import environments

        return environments.Spring(self.K, P0 if self.anchor is None else self.anchor)


class DamperSpec(_Model):
    """Z_d = B: F_d = -B v."""

    type: Literal["damper"]
    B: float = Field(ge=0, description="N·s/m")

    def build(self, P0, Tc: float = 1e-3) -> environments.Damper:
        from haptic_sim.engine import environments

        return environments.Damper(self.B)


class ObstacleSpec(_Model):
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

    def build(self, P0, Tc: float = 1e-3) -> environments.Obstacle:
        from haptic_sim.engine import environments

        if self.law == "distance":
            return environments.Obstacle(self.point, self.normal, self.F_max, self.stiffness)
        return environments.ObstacleTimeRamp(self.point, self.normal, self.F_max, self.stiffness,
                                             self.approach_speed, Tc)


class WallSpec(_Model):
    """Unilateral spring-damper wall (environments.Wall): F_d = (-K s - B v_n) n inside
    (s = n . (x - point) < 0), zero outside; the virtual wall of the Z-width."""

    type: Literal["wall"]
    K: float = Field(ge=0, description="wall stiffness, N/m")
    B: float = Field(0.0, ge=0, description="wall damping, N·s/m")
    point: Vec3 | None = Field(None, description="a point of the wall surface in frame O, m; null: P0 (the "
                               "device starts on the surface)")
    normal: Axis = Field(description='outward normal (towards free space): "x", "y", "z" or a 3-vector')

    def build(self, P0, Tc: float = 1e-3) -> environments.Wall:
        from haptic_sim.engine import environments

        return environments.Wall(self.K, self.B, P0 if self.point is None else self.point, self.normal)


class NoEnvironmentSpec(_Model):
    """Z_d = 0, F_d = 0: transparency (§8.3.4)."""

    type: Literal["none"]

    def build(self, P0, Tc: float = 1e-3) -> environments.NoEnvironment:
        from haptic_sim.engine import environments

        return environments.NoEnvironment()


EnvironmentSpec = Annotated[Union[SpringSpec, DamperSpec, ObstacleSpec, WallSpec, NoEnvironmentSpec],
                            Field(discriminator="type")]


# ----------------------------------------------------------------------------- controller
#: the impedance controller's type before it was named for what it is; still accepted
IMPEDANCE_ALIAS = "impedance_baseline"


def _impedance_alias(v):
    return "impedance" if v == IMPEDANCE_ALIAS else v


def _switch(term: str, what: str) -> str:
    """The description of the switch of a term of eq. 8.2 (haptic_sim.controllers.terms)."""
    t = BY_NAME[term]
    return f"{t.name} ({t.label}, {t.section}): {what}"


class InternalMotionSpec(_Model):
    """Parameters of internal-motion control tau_n (§8.1.6) with method 9 (§4.6, eq. 4.67-4.77);
    ``haptic_sim.controllers.internal_motion`` implements it and says where it departs from the
    thesis. The thesis gives none of these values; the defaults and their reasons are below (the
    one place they are declared), checked on the §4.8 experiment (scenarios/method9_*.yaml)."""

    n_p: int = Field(1024, ge=8, le=65536, multiple_of=2, description="window of end-effector acceleration "
                     "samples (eq. 4.68): 1.024 s at Tc = 1 ms, Delta f = 0.98 Hz, one period of trajectory 1 (1 Hz); "
                     "at most 65536 (65 s at 1 kHz): the sliding DFT costs O(n_p) per sample")
    a_floor: float = Field(0.5, ge=0, description="RMS end-effector acceleration below which a window "
                           "reads as still (centroid weighted by a^2/(a^2 + a_floor^2)), m/s^2: on trajectory 1 "
                           "the axis that does not move reads more than 0.05 m/s^2 of estimation noise centred "
                           "near 100 Hz; the moving axes of the thesis trajectories have RMS 2-7 m/s^2")
    f_cambio: float = Field(10.0, gt=0, description="centroid frequency at which G1 reaches 1 (eq. 4.71), "
                            "Hz: trajectory 1 (1 Hz) reads 2-4 Hz in closed loop (G1 0.1-0.35), trajectory 2 "
                            "(5 Hz) about 5.5 Hz (G1 ~ 0.6)")
    G1: float | None = Field(None, ge=0, le=1, description="fixed G1 (the §4.8 tests impose 0 or 1); null: "
                             "from the spectrum (eq. 4.70-4.72)")
    w4_min: float = Field(0.5, ge=0, lt=1, description="ICT at and below which G2 = 0 (eq. 4.73): "
                          "only the ICT branch acts; with theta_m held at 77.5 deg trajectory 1 reaches 0.45")
    w4_max: float = Field(0.7, gt=0, le=1, description="ICT at and above which G2 = 1 (eq. 4.73)")
    k1: float = Field(1.0, ge=0, description="weight of the high-frequency branch q_ddot_01 (eq. 4.75)")
    k2: float = Field(1.0, ge=0, description="weight of the low-frequency branch q_ddot_02 (eq. 4.75)")
    alpha: float = Field(0.9, ge=0, le=1, description="share of torque minimisation in q_ddot_01 against "
                         "the theta_m spring-damper (eq. 4.76): 0.9 keeps the rest point within 1 deg of the "
                         "holding-torque minimum")
    torque_gradient: Literal["configuration", "acceleration"] = Field(
        "configuration", description="what grad w1 of eq. 4.63 differentiates: 'acceleration' is eq. 4.64 as "
        "printed (d w1/d q_ddot: the acceleration that lowers the torque now; on the self-motion it has no rest "
        "point of its own), 'configuration' the holding torque w.r.t. q (its minimum is a posture that needs "
        "less torque); see controllers/internal_motion.py")
    k01: float = Field(15.0, ge=0, description="gain of -grad w1, torque minimisation (eq. 4.63): rad/s^2 per "
                       "N m/rad ('configuration'; the holding-torque slope is ~0.3 N m/rad at the §4.8 start and "
                       "~0.3 at 77.5 deg), per kg m^2 ('acceleration')")
    k02: float = Field(1.0, ge=0, description="gain of the theta_m spring-damper potential (eq. 4.76)")
    k_molla: float = Field(10.0, ge=0, description="spring of w2 (eq. 4.65), 1/s^2 per unit k02; with "
                           "(1 - alpha) = 0.1 it shifts the rest of the torque branch by ~1 deg from the torque "
                           "minimum")
    r_smorz: float = Field(0.0, ge=0, description="damper of w3 (eq. 4.76), 1/s per unit k02; 0: D_n "
                           "already damps every self-motion")
    theta_m_bar: float = Field(math.radians(77.5), description="rest angle of the spring w2, rad (the mean of "
                               "the 25-130 deg working range, §4.6)")
    k03: float = Field(4.0, ge=0, description="gain of grad w4, ICT maximisation (eq. 4.77). The default "
                       "self-motion is slow, nu ~ s_0/D_n: from the §4.8 start the ICT ascent takes 3.8 s to 95 % (at D_n = 100, "
                       "qdd0_max = 10); "
                       "scenarios/method9_*.yaml take 5x k01, k03, k_molla for the thesis' ~1 s, with which "
                       "trajectory 1 in transparency ratchets the base down (11 N force error by 3 s)")
    D_n: float = Field(300.0, gt=0, description="K_n = D_n H_hat of eq. 8.25: decay rate of the self-motion "
                       "velocity, 1/s (3.3 ms). The task motion of trajectory 1 excites the self-motion, and a "
                       "moving median base raises the inertia the operator feels: measured on transparency with "
                       "the full controller (qdd0_max = 1), max |F_m| 6.2 N at 30 1/s (theta_m 56-81 deg), 0.76 N "
                       "at 300 1/s (77-82 deg), as low as with the theta_m PD instead of tau_n (0.76 N)")
    qdd0_max: float = Field(1.0, gt=0, description="saturation of the null-space acceleration (eq. 4.46), "
                            "rad/s^2: the self-motion never exceeds qdd0_max/D_n = 3.3 mrad/s while the task moves "
                            "(with 10, transparency felt 1.86 N instead of 0.76 N); scenarios/method9_*.yaml, "
                            "where the end-effector is held, take 10 rad/s^2 and D_n = 100 1/s (0.1 rad/s)")
    theta_m_range: tuple[float, float] = Field((math.radians(25.0), math.radians(130.0)),
                                               description="working range of theta_m, rad: §4.6's 25-130 deg, 1 deg "
                                               "inside the crank stops (24, 131 deg; models/haptic_interface/README.md)")
    range_band: float = Field(math.radians(0.5), gt=0, description="band inside either end of theta_m_range over "
                              "which an outward self-motion fades to zero, rad")
    theta_1_range: tuple[float, float] = Field((math.radians(-25.0), math.radians(110.0)),
                                               description="range of the arm angles theta_1i "
                                               "the self-motion keeps to, rad: 5 deg inside the stops at -30 and "
                                               "115 deg")
    theta_1_band: float = Field(math.radians(5.0), gt=0, description="band inside either end of theta_1_range over "
                                "which a self-motion that drives an arm outwards fades to zero, rad")
    k_range: float = Field(2000.0, ge=0, description="spring beyond the ends of theta_m_range, 1/s^2")
    ict_h: float = Field(1e-4, gt=0, description="step of the centred differences along the self-motion "
                         "(eq. 4.44), rad: truncation ~h^2, round-off ~1e-9/h (the closed-form eigenvalues of "
                         "J J^T lose digits where two singular values are equal, as on the z axis)")

    @model_validator(mode="after")
    def _ordered(self):
        if not self.w4_min < self.w4_max:
            raise ValueError(f"need w4_min < w4_max, got {self.w4_min} and {self.w4_max}")
        for name in ("theta_m_range", "theta_1_range"):
            lo, hi = getattr(self, name)
            if not lo < hi:
                raise ValueError(f"{name} must be increasing, got {(lo, hi)}")
        return self


class ImpedanceControllerSpec(_Model):
    """Impedance PID on the force error with feedforward and internal-motion control
    (thesis §8.1, Fig. 8.15, eq. 8.7-8.10; §8.1.6).  Further controller types become
    sibling models with their own ``type`` literal, joined in a discriminated union.

    PID(s) = Kp + Ki/s + Kd s / (Tf s + 1) acts on F_d - F_operatore (N in, N out).
    The thesis gives no gains. Defaults, measured on the shipped spring/trajectory-1
    scenario: Kp = 3 and Ki = 100 1/s divide the device's own impedance felt by the
    operator by (1 + PID) (eq. 8.7, 8.10) and remove the static error; the theta_m PD
    (60 N·m/rad, 4 N·m·s/rad) holds the median base at about 3 Hz, zeta ~0.7, on the
    ~0.16 kg·m² reflected at theta_m (rotors through the gear ratios dominate).
    """

    type: Annotated[Literal["impedance"], BeforeValidator(_impedance_alias, json_schema_input_type=Literal[
        "impedance", "impedance_baseline"])] = "impedance"
    Kp: float = Field(3.0, ge=0, description="proportional gain on the force error, 1")
    Ki: float = Field(100.0, ge=0, description="integral gain, 1/s")
    Kd: float = Field(0.0, ge=0, description="derivative gain, s")
    Tf: float = Field(1e-3, gt=0, description="derivative filter time constant, s")
    discretisation: Literal["zoh", "tustin"] = Field("tustin", description="discretisation of the continuous blocks")
    feedforward: bool = Field(True, description="feedforward of F_d in eq. 8.3")
    gravity_compensation: bool = Field(True, description="gravity compensation")
    theta_m_ref: float = Field(math.radians(77.5), ge=math.radians(25.0), le=math.radians(130.0),
                               description="median-base crank angle reference, rad "
                                           "(mean of the 25-130 deg working range)")
    theta_m_Kp: float = Field(60.0, ge=0, description="internal-motion stiffness at theta_m, N·m/rad (about "
                              "3 Hz on the ~0.16 kg·m² reflected at theta_m)")
    theta_m_Kd: float = Field(4.0, ge=0, description="internal-motion damping at theta_m, N·m·s/rad (zeta ~0.7)")
    inverse_dynamics: bool = Field(False, description=_switch("tau_d", "inverse-dynamics feedforward alpha H qdd "
                                   "+ C qd + G "
                                   "on the estimated motion (ch. 5); replaces gravity_compensation when on"))
    inverse_dynamics_inertia: float = Field(
        0.3, ge=0, le=1, description="alpha, the fraction of the device's inertia H qdd that tau_d cancels (not in "
        "the thesis). qdd comes from the eq. 8.30 filter, a few ms late, so cancelling it is positive acceleration "
        "feedback; measured with the full controller at converged physics (docs/results.md, 'Stability margin'): "
        "spring_traj2 goes unstable between alpha = 0.4 and 0.5, so 0.3 keeps a factor of about 1.5")
    force_control: bool = Field(True, description=_switch("tau_f", "the impedance PID with F_d feedforward; "
                                "false: tau_f = 0"))
    disturbance_observer: bool = Field(False, description=_switch("tau_oss", "torque disturbance observer"))
    dob_T_f: float = Field(1e-3, gt=0, description="time constant of the observer's filter Q(s) = 1/(1 + T_f s), s")
    dob_balance: Literal["aligned", "direct"] = Field(
        "aligned", description="how tau_oss balances the model torque of the measured motion against the torque "
        "applied (not in the thesis). 'direct': tau_m of the last sample as it was, the thesis' block diagram; "
        "its inertial part H qdd comes from the eq. 8.30 filter, a few ms late, and the mismatch is fed back: "
        "measured max |F_d - F_m| 37 N on spring_traj2, 40 N on damper_traj4. 'aligned': the applied torque "
        "(minus the model's non-inertial part) passes through the same filter F(s) first: 1.7 and 1.4 N there; "
        "it removes less friction (transparency, 0.05 N·m per pin: 2.23 -> 1.64 N, direct 1.26 N)")
    internal_motion: bool = Field(False, description=_switch("tau_n", "internal-motion control with method 9 "
                                  "(internal_motion_params); false: the theta_m PD above, projected through "
                                  "N = I - J^T (J J^T)^-1 J"))
    internal_motion_params: InternalMotionSpec = Field(default_factory=InternalMotionSpec)
    velocity_filter_hz: float = Field(100.0, gt=0, description="natural frequency of the second-order "
                                      "filter of eq. 8.30 (damping 0.7, Tustin) that estimates dq/dt from the "
                                      "resolvers, Hz (about ten times the control bandwidth, §8.1.8)")


#: the switches of the terms of eq. 8.2 beyond tau_f (Fig. 8.4-8.5), as scenario paths
CONTROLLER_BLOCKS = {t.name: f"controller.{t.switch}" for t in ADDED_TERMS}


def full_controller_overrides() -> list[str]:
    """--set overrides that switch every block of eq. 8.2 on (the thesis' full controller)."""
    return [f"{path}=true" for path in CONTROLLER_BLOCKS.values()]


# ----------------------------------------------------------------------------- top level
class Divergence(_Model):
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
    # the signals of a loop that joins plants (engine/stability.py SignalMonitor: the teleoperation
    # of issue 11); chosen so that its shipped scenarios pass at zero delay with margin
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


#: bytes per logged sample: the log row (up to 100 columns) and the body poses (up to 40
#: bodies x 7), float64, held once (the report.png and run.rrd writers read the log where it
#: is, timeseries.parquet is written a row group at a time; the hand reference is evaluated
#: a block of physics steps at a time: nothing is held per physics step; issue 14, item 4);
#: the haptic interface's default run logs 75 columns and 34 bodies, 2504 B. ``haptic-sim
#: run`` holds them in a file of its output folder mapped into memory (outputs.logstore):
#: disk space and page cache the kernel may drop, memory only where the log falls back to it
LOG_BYTES_PER_SAMPLE = 8 * (100 + 40 * 7)


class LimitsSpec(_Model):
    """Bounds on the size of one run, checked when the scenario is validated, before
    anything is allocated (a typo such as rates.dt: 1e-300 would ask for 10^297 steps).
    Raise them for a long run that the machine can hold."""

    max_steps: int = Field(10_000_000, ge=1, description="most physics steps (duration / rates.dt) of a run: "
                           "5000 s at the default dt, hours of wall time")
    max_memory_MB: float = Field(4000.0, gt=0, description="most memory the run's log may take, MB (estimated: "
                                 "3.04 kB per logged sample)")


class PassiveSpec(_Model):
    """Controller off: zero current references (the uncontrolled device of eq. 8.6)."""

    type: Literal["passive"]


class VirtualWallSpec(_Model):
    """Open-loop impedance display for the 1-DOF rig (controllers/virtual_wall.py): the
    environment's force at the encoder position, velocity by backward difference
    v_k = (x_k - x_{k-1})/Tc, current reference F r / K_t (the textbook sampled wall of
    Colgate and Schenkel 1997 and Gil et al. 2004). No force sensor is used."""

    type: Literal["virtual_wall"]


class _SlaveController(_Model):
    """Fields shared by the S.L.O.T.H. controllers (controllers/slave_base.py): the platform
    reference, the velocity estimate from the encoders. The gains' defaults and their
    reasons: models/sloth/README.md, "Controllers"."""

    reference: TrajectorySpec = Field(description="platform reference P_d(t) from the start pose (home); "
                                      "at run time controller.set_reference() overrides it (teleoperation)")
    velocity_filter_hz: float = Field(200.0, gt=0, description="natural frequency of the eq. 8.30 filter (damping "
                                      "0.7, Tustin) that estimates q' from the encoders, Hz: its 1.1 ms lag is "
                                      "8 % of the 14 ms period of the 12 Hz feedback loop")


class ComputedTorqueSpec(_SlaveController):
    """Joint-space computed torque (seed 002 §5.1.1): F = M(q) (q''_d + Kd e' + Kp e) + h(q, q'),
    e = q_d - q, with the analytic model of devices/sloth/dynamics.py."""

    type: Literal["computed_torque"]
    Kp: float = Field(11400.0, ge=0, description="omega_n^2 of the error dynamics, 1/s^2 (17 Hz; the sweep "
                      "scenarios/sweeps/sloth_gains_lead.yaml: 0.19 mm of tracking error against 0.30 at 12 Hz)")
    Kd: float = Field(151.0, ge=0, description="2 zeta omega_n, 1/s (zeta = 0.71; zeta = 1 doubles the tracking "
                      "error: Kd times the velocity estimate's 1.1 ms lag reads as an error while the reference "
                      "accelerates)")


class PdGravitySpec(_SlaveController):
    """PD with gravity compensation (seed 001 §3.4.2, seed 002 §5.2.2): F = Kp e + Kd e' + G(q)."""

    type: Literal["pd_gravity"]
    Kp: float = Field(149000.0, ge=0, description="carriage stiffness, N/m (30 Hz on the 4.2 kg an axis "
                      "feels at home; 12 and 20 Hz leave 38 and 2.5 mm of tracking error on the duty)")
    Kd: float = Field(1580.0, ge=0, description="carriage damping, N·s/m (zeta = 1 on 4.2 kg)")


class CartesianImpedanceSpec(_SlaveController):
    """Cartesian impedance (the family of eq. 8.2): F = M(q) J^-1 (P''_d - J' q') + h(q, q')
    + J^T [K (P_d - P) + B (P'_d - P') + F_env], P and P' from the encoders through the
    analytic model, F_env the scenario's virtual environment at P."""

    type: Literal["cartesian_impedance"]
    K: float = Field(60000.0, ge=0, description="Cartesian stiffness, N/m: 11 Hz along z on the 12.2 kg the "
                     "platform shows vertically at home, 26 Hz horizontally on 2.2 kg")
    B: float = Field(1200.0, ge=0, description="Cartesian damping, N·s/m (zeta 0.7 along z, 1.7 horizontally)")
    inverse_dynamics: bool = Field(True, description="the M J^-1 (P''_d - J' q') + h feedforward; false: "
                                   "gravity compensation G(q) only")


def _controller_tag(v):
    """The controller's type, the old name of the impedance controller read as its own."""
    tag = v.get("type") if isinstance(v, dict) else getattr(v, "type", None)
    return _impedance_alias(tag)


ControllerSpec = Annotated[Union[Annotated[ImpedanceControllerSpec, Tag("impedance")],
                                 Annotated[PassiveSpec, Tag("passive")],
                                 Annotated[VirtualWallSpec, Tag("virtual_wall")],
                                 Annotated[ComputedTorqueSpec, Tag("computed_torque")],
                                 Annotated[PdGravitySpec, Tag("pd_gravity")],
                                 Annotated[CartesianImpedanceSpec, Tag("cartesian_impedance")]],
                           Discriminator(_controller_tag)]

#: controller types that need a particular device (passive runs on any)
CONTROLLER_DEVICE = {"impedance": "haptic_interface", "virtual_wall": "one_dof",
                     "computed_torque": "sloth", "pd_gravity": "sloth", "cartesian_impedance": "sloth"}
#: each device's default controller: a ``controller:`` block without ``type`` (or none) is it
DEFAULT_CONTROLLER = {"haptic_interface": "impedance", "one_dof": "virtual_wall", "sloth": "computed_torque"}


class Logging(_Model):
    rrd: bool = Field(True, description="write a rerun .rrd recording")
    decimation: int = Field(1, ge=1, description="log every n-th controller sample")


class Scenario(_Model):
    """One co-simulation run."""

    name: str = Field(min_length=1)
    description: str = ""
    duration: float = Field(gt=0, description="simulated time, s")
    seed: int = Field(0, ge=0, description="seed of every random generator (sensor noise)")
    device: DeviceSpec = Field(default_factory=HapticInterfaceSpec)
    rates: Rates = Field(default_factory=Rates)
    actuators: Actuators = Field(default_factory=Actuators)
    sensors: Sensors = Field(default_factory=Sensors)
    operator: Operator | None = Field(description="the operator's hand on the knob; null: nobody touches "
                                      "the device")
    environment: EnvironmentSpec
    controller: ControllerSpec = Field(default_factory=ImpedanceControllerSpec)
    logging: Logging = Field(default_factory=Logging)
    divergence: Divergence = Field(default_factory=Divergence)
    limits: LimitsSpec = Field(default_factory=LimitsSpec)

    def size_estimate(self) -> tuple[float, float]:
        """(physics steps, memory in MB) the run will need (see LimitsSpec)."""
        steps = self.duration / self.rates.dt
        samples = self.duration / self.rates.Tc / self.logging.decimation
        return steps, samples * LOG_BYTES_PER_SAMPLE / 1e6

    @model_validator(mode="after")
    def _size_within_limits(self):
        steps, mb = self.size_estimate()
        if steps > self.limits.max_steps:
            raise ValueError(f"duration / rates.dt = {self.duration:g} s / {self.rates.dt:g} s = {steps:.3g} physics "
                             f"steps, more than limits.max_steps = {self.limits.max_steps}: shorten duration, "
                             "lengthen rates.dt or raise limits.max_steps")
        if mb > self.limits.max_memory_MB:
            raise ValueError(f"the run would hold about {mb:.3g} MB (duration {self.duration:g} s logged every "
                             f"{self.rates.Tc * self.logging.decimation:g} s), more than limits.max_memory_MB = "
                             f"{self.limits.max_memory_MB:g}: shorten duration, raise logging.decimation or "
                             "raise limits.max_memory_MB")
        return self

    teleop: TeleopSpec | None = Field(None, description="master-slave teleoperation (docs/teleop.md): the "
                                      "device is the master and drives the S.L.O.T.H. over a delayed channel; "
                                      "null: a single-device run")

    @model_validator(mode="after")
    def _teleop_master(self):
        if self.teleop is None:
            return self
        need = (("device.type", self.device.type, "haptic_interface"), ("controller.type", self.controller.type,
                "impedance"), ("environment.type", self.environment.type, "none"))
        for path, got, want in need:
            if got != want:
                raise ValueError(f"teleop: the master is the haptic interface with its impedance controller and no "
                                 f"virtual environment (the coupling gives its force): {path} is {got!r}, set "
                                 f"{path}: {want}")
        if self.operator is None:
            raise ValueError("teleop: the master needs the operator's hand on its knob; set operator")
        return self

    @model_validator(mode="before")
    @classmethod
    def _default_controller(cls, data):
        """A ``controller:`` block without ``type`` (or no block) is the device's default
        controller (DEFAULT_CONTROLLER)."""
        if isinstance(data, dict):
            ctrl = data.get("controller", {})
            if isinstance(ctrl, dict) and "type" not in ctrl:
                device = data.get("device", {})
                kind = _device_tag(device) if isinstance(device, dict) else getattr(device, "type", None)
                if kind in DEFAULT_CONTROLLER:
                    data = {**data, "controller": {"type": DEFAULT_CONTROLLER[kind], **ctrl}}
        return data

    @model_validator(mode="after")
    def _sampled_filters(self):
        """The discrete filters run at Tc: a pole at f Tc < 1e-6 lies within 1e-11 of z = 1 (an
        integrator in float64: its steady state cannot be solved), a velocity filter above
        the Nyquist frequency 1/(2 Tc) estimates nothing."""
        Tc = self.rates.Tc
        f = getattr(self.controller, "velocity_filter_hz", None)
        if f is not None and not 1e-6 <= f * Tc <= 0.5:
            raise ValueError(f"controller.velocity_filter_hz = {f:g} Hz at rates.Tc = {Tc:g} s: give "
                             f"{1e-6 / Tc:.3g} Hz to the Nyquist frequency {0.5 / Tc:.3g} Hz")
        f = self.sensors.force.bandwidth_hz
        if f is not None and f * Tc < 1e-6:
            raise ValueError(f"sensors.force.bandwidth_hz = {f:g} Hz at rates.Tc = {Tc:g} s: give at least "
                             f"{1e-6 / Tc:.3g} Hz (or null: an ideal sensor)")
        return self

    @model_validator(mode="after")
    def _controller_fits_device(self):
        need = CONTROLLER_DEVICE.get(self.controller.type)
        if need is not None and need != self.device.type:
            fits = [c for c, d in CONTROLLER_DEVICE.items() if d == self.device.type] + ["passive"]
            raise ValueError(f"controller.type {self.controller.type!r} drives the {need} device, but device.type "
                             f"is {self.device.type!r}: use one of {fits} (or set device.type: {need})")
        return self

    def resolved_dict(self) -> dict:
        """The full configuration, defaults filled in, as plain JSON-able data."""
        return self.model_dump(mode="json")


# ----------------------------------------------------------------------------- functions
def scenario_json_schema() -> dict:
    """JSON Schema (draft 2020-12) of a scenario file."""
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", **Scenario.model_json_schema()}


def apply_overrides(data: dict, overrides: Iterable[str]) -> dict:
    """Deep copy of ``data`` with each "dotted.path=value" set; the value is parsed as YAML.

    Missing sections are created; list entries are addressed by index ("a.b.0=1").
    Whether a path names a real field is checked when the result is validated.
    """
    out = copy.deepcopy(data)
    for item in overrides:
        path, sep, text = item.partition("=")
        keys = path.strip().split(".")
        shown = yaml_io._short(repr(item), 120)
        if not sep or not all(keys):
            raise ScenarioError(f"override {shown}: expected 'dotted.path=value'")
        if len(keys) > yaml_io.MAX_DEPTH or len(path) > 1000:
            raise ScenarioError(f"override {shown}: the path is longer than any scenario field's")
        try:
            value = yaml_io.load_text(text, f"override {shown}: the value")
        except yaml_io.YamlInputError as exc:
            raise ScenarioError(str(exc)) from None
        node = out
        for depth, key in enumerate(keys):
            here = ".".join(keys[:depth + 1])
            last = depth == len(keys) - 1
            if isinstance(node, dict):
                if last:
                    node[key] = value
                else:
                    node = node.setdefault(key, {})
            elif isinstance(node, list) and key.isdigit() and int(key) < len(node):
                if last:
                    node[int(key)] = value
                else:
                    node = node[int(key)]
            else:
                raise ScenarioError(f"override {shown}: unknown path '{here}' "
                                    f"('{'.'.join(keys[:depth])}' holds {yaml_io._short(repr(node), 80)})")
    return out


def validate_scenario(data, source: str = "<data>") -> Scenario:
    """Validate plain data into a Scenario; failures raise ScenarioError."""
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        raise ScenarioError(describe_errors(exc, source, Scenario, "scenario")) from None


def load_scenario(path, overrides: Iterable[str] = ()) -> Scenario:
    """Read a YAML scenario file, apply "dotted.path=value" overrides, validate."""
    path = Path(path)
    try:
        data = yaml_io.load_file(path, "scenario file")
    except yaml_io.YamlInputError as exc:
        raise ScenarioError(str(exc)) from None
    if not isinstance(data, dict):
        raise ScenarioError(f"scenario file '{path}': the top level must be a mapping of sections")
    overrides = list(overrides)
    if not overrides:
        return validate_scenario(data, f"'{path}'")
    # overrides apply to the file with its defaults filled in, so that e.g. controller.Kp=5
    # works on a file without a controller section (the section's type is then known)
    base = validate_scenario(data, f"'{path}'").resolved_dict()
    return validate_scenario(apply_overrides(base, overrides), f"'{path}' with overrides {yaml_io._short(repr(overrides), 200)}")
