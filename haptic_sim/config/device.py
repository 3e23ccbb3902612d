"""Scenario sections ``device``, ``actuators`` and ``sensors``: which plant runs, the changes
to its MJCF model, its current-controlled motors (thesis §8.1.7) and its sensors."""
from __future__ import annotations

from typing import Annotated, Literal, Union

from pydantic import Discriminator, Field, Tag

from haptic_sim.config.base import StrictModel
from haptic_sim.config.friction import FrictionSpec
from haptic_sim.config.vectors import Vec3
from haptic_sim.engine.motors import TAU_V


class DeviceOverrides(StrictModel):
    """Changes to the loaded MJCF model; None keeps the model's own value."""

    frictionloss: float | None = Field(None, ge=0, description="dry friction torque of every passive pin joint, N·m")
    damping: float | None = Field(None, ge=0, description="viscous damping of every passive pin joint, N·m·s/rad")
    payload_mass_kg: float = Field(0.0, ge=0, description="point mass added at the end-effector, kg")
    gravity: bool = Field(True, description="false: no gravity in the plant (e.g. to check eq. 8.6 on the bare "
                          "inertia)")
    friction: FrictionSpec = Field(default_factory=FrictionSpec, description="journal friction at the pins, friction of "
                               "the gear and belt stages (haptic_sim/config/friction.py); all off by default")


#: the plant the loop steps (haptic_sim.cosim): the device's MJCF model in MuJoCo, or its
#: analytic model in minimal coordinates (haptic_sim.engine.analytic_plant; each device's
#: models/*/README.md says what it carries and refuses)
Backend = Literal["mujoco", "analytic"]
_BACKEND = ("the plant the loop steps: 'mujoco' (the MJCF model) or 'analytic' (the device's equations of motion "
            "in minimal coordinates; models/<device>/README.md says which scenarios it refuses)")


class HapticInterfaceSpec(StrictModel):
    """The redundant haptic interface of the thesis (models/haptic_interface/)."""

    type: Literal["haptic_interface"] = "haptic_interface"
    model: str = Field("models/haptic_interface/scene.xml", description="MJCF scene: relative to the shipped "
                       "data (the repository root in a checkout), or absolute")
    keyframe: str = Field("work", description="MJCF keyframe giving the initial state (and so P0); 'work' is "
                          "P = [0, 0, 0.511] m with theta_m = 77.5 deg")
    backend: Backend = Field("mujoco", description=_BACKEND)
    overrides: DeviceOverrides = Field(default_factory=DeviceOverrides)


class OneDofOverrides(StrictModel):
    """Changes to the 1-DOF rig's MJCF (models/one_dof/README.md); None keeps the model's value."""

    carriage_mass_kg: float | None = Field(None, gt=0, description="mass of the carriage and handle, kg (the "
                                           "rotor's reflected inertia J/r^2 comes on top)")
    damping_Ns_per_m: float | None = Field(None, ge=0, description="viscous damping b of the slider, N·s/m")
    gravity: bool = Field(True, description="false: no gravity (the carriage then needs an operator to reach "
                          "a wall)")


class OneDofSpec(StrictModel):
    """The 1-DOF reference rig: a vertical capstan-driven slider (models/one_dof/)."""

    type: Literal["one_dof"]
    model: str = Field("models/one_dof/scene.xml", description="MJCF scene: relative to the shipped data (the "
                       "repository root in a checkout), or absolute")
    keyframe: str = Field("rest", description="MJCF keyframe giving the initial state; 'rest' is the carriage "
                          "at rest at x = 0")
    backend: Backend = Field("mujoco", description=_BACKEND)
    overrides: OneDofOverrides = Field(default_factory=OneDofOverrides)


class SlothOverridesSpec(StrictModel):
    """Changes to the S.L.O.T.H. plant (models/sloth/README.md); None keeps the model's value."""

    payload_mass_kg: float = Field(0.0, ge=0, description="mass added to the platform, kg (the plant's only: "
                                   "the controllers' model does not know it)")
    lead: float | None = Field(None, gt=0, description="ball-screw lead p, m/rev (plant and controller model); "
                               "null: the model's 0.040 m")
    b_carriage: float | None = Field(None, ge=0, description="viscous friction of each axis at the carriage, "
                                     "N·s/m (plant and controller model); null: the model's 5 N·s/m")
    gravity: bool = Field(True, description="false: no gravity in the plant")


class SlothSpec(StrictModel):
    """The S.L.O.T.H. linear Delta, the slave of thesis §2.1 (models/sloth/)."""

    type: Literal["sloth"]
    model: str = Field("models/sloth/scene.xml", description="MJCF scene, relative to the repository root")
    keyframe: str = Field("home", description="MJCF keyframe giving the initial state; 'home' is the platform at "
                          "rest at the centre of the useful workspace, P = [0, 0, 0.38] m")
    backend: Backend = Field("mujoco", description=_BACKEND)
    overrides: SlothOverridesSpec = Field(default_factory=SlothOverridesSpec)


def device_tag(v):
    """Device files written before the 1-DOF rig have no type: they are the haptic interface."""
    if isinstance(v, dict):
        return v.get("type", "haptic_interface")
    return getattr(v, "type", None)


DeviceSpec = Annotated[Union[Annotated[HapticInterfaceSpec, Tag("haptic_interface")],
                             Annotated[OneDofSpec, Tag("one_dof")], Annotated[SlothSpec, Tag("sloth")]],
                       Discriminator(device_tag)]



class MotorOverrides(StrictModel):
    """Overrides of one motor type's data (haptic_sim.engine.actuators.MotorParams); None keeps it."""

    Kt: float | None = Field(None, gt=0, description="torque constant, N·m/A (= back-EMF constant Ke in SI)")
    R: float | None = Field(None, gt=0, description="winding resistance, ohm")
    L: float | None = Field(None, gt=0, description="winding inductance, H")
    v_bus: float | None = Field(None, gt=0, description="amplifier bus voltage (output clamp), V")
    i_peak: float | None = Field(None, gt=0, description="peak current (reference clamp), A")
    current_bandwidth_hz: float | None = Field(None, gt=0, description="closed-loop current bandwidth, Hz")


class Actuators(StrictModel):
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


class ForceSensorSpec(StrictModel):
    noise_std_N: float = Field(0.0, ge=0, description="white-noise standard deviation per axis, N")
    bias_N: Vec3 = Field((0.0, 0.0, 0.0), description="constant offset, N")
    bandwidth_hz: float | None = Field(None, gt=0, description="sensor bandwidth, Hz; null = ideal")


class Sensors(StrictModel):
    resolver_bits: int = Field(16, ge=8, le=24, description="resolver resolution per motor revolution, bits")
    force: ForceSensorSpec = Field(default_factory=ForceSensorSpec)

