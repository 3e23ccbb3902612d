"""Scenario section ``device.overrides.friction``: the friction of the haptic interface.

The thesis models friction at the parallelogram pins only (§8.1.3, Fig. 8.9; the values of
Fig. 8.10 are lost) and names the transmission's friction as the next step; App. D gives the
laws. Every element here is off by default, so a scenario without this section runs the
model as it is (the pins' constant ``frictionloss`` of class ``pin``). What each element is,
the values and their reasons, and the measurements (creep, breakaway, transparency) are in
models/haptic_interface/README.md, "Friction". All torques are on the element's coordinate.
"""
from __future__ import annotations

from typing import Literal

from pydantic import Field, create_model, model_validator

from haptic_sim.config.base import StrictModel


class PinFrictionSpec(StrictModel):
    """Load-dependent journal friction at the twelve parallelogram pins that the model has as
    hinges (pin_ij_a, pin_ij_b at B_i): tau = mu(omega) r |F_radial| (eq. D.2 at the pin
    radius, F_radial the reaction MuJoCo's constraint forces give), added to the pins'
    constant frictionloss. Defaults: a steel pin in a bronze bushing, boundary lubrication."""

    journal: bool = Field(False, description="switch the load-dependent journal friction on")
    mu_kinetic: float = Field(0.15, ge=0, description="sliding friction coefficient (steel on bronze, "
                              "boundary-lubricated: 0.1-0.2)")
    mu_static: float = Field(0.2, ge=0, description="static friction coefficient, >= mu_kinetic (D.3)")
    radius_m: float = Field(0.002, gt=0, description="pin radius, m (the rods are 4 mm tubes in the model; "
                            "the pin is taken as 4 mm in diameter)")
    stribeck_velocity_rad_s: float = Field(0.05, gt=0, description="relative speed at which mu falls from "
                                           "mu_static to mu_kinetic, rad/s (0.1 mm/s at the pin surface)")

    @model_validator(mode="after")
    def _static_above_kinetic(self):
        if self.mu_static < self.mu_kinetic:
            raise ValueError(f"mu_static ({self.mu_static}) must be >= mu_kinetic ({self.mu_kinetic})")
        return self


class StageFrictionSpec(StrictModel):
    """Friction of one transmission stage on its mesh coordinate: Coulomb + viscous with a
    Stribeck breakaway (Fig. D.2). model 'constraint': MuJoCo's friction constraint whose
    limit follows the Stribeck curve every physics step; 'lugre': MuJoCo's dcmotor actuator
    as a passive LuGre element (a bristle state: it sticks without creep); 'none': off."""

    model: Literal["none", "constraint", "lugre"] = Field("none", description="friction law of the stage")
    coulomb_Nm: float = Field(ge=0, description="Coulomb (sliding) torque tau_c, N·m")
    static_Nm: float = Field(ge=0, description="breakaway torque tau_s >= tau_c, N·m")
    stribeck_velocity_rad_s: float = Field(gt=0, description="Stribeck velocity omega_s of the curve "
                                           "tau_c + (tau_s - tau_c) exp(-(omega/omega_s)^2), rad/s")
    viscous_Nms: float = Field(ge=0, description="viscous coefficient (the slope of Fig. D.2), N·m·s/rad")
    lugre_frequency_hz: float = Field(100.0, gt=0, description="LuGre only: natural frequency of the stuck "
                                      "(pre-sliding) motion, sigma_0 = J (2 pi f)^2 with J the coordinate's "
                                      "inertia at the keyframe, Hz; well below the physics rate (the bristle "
                                      "force is explicit in MuJoCo) and a pre-sliding deflection tau_s/sigma_0 "
                                      "below a resolver count")
    lugre_damping_ratio: float = Field(
        0.1, ge=0, description="LuGre only: damping ratio zeta of the pre-sliding motion, sigma_1 = 2 zeta "
        "sqrt(sigma_0 J). LuGre with a constant sigma_1 is passive only for sigma_1 < sigma_2 tau_c/(tau_s - "
        "tau_c) (zeta ~ 1e-4 here): so little lets the stuck bristle ring and drift (the explicit bristle force "
        "needs zeta > pi f dt to stick: 0.079 at f = 100 Hz, dt = 0.25 ms); much more acts as a "
        "viscous sigma_1 omega in every velocity reversal (zeta = 0.5: 7.8 N instead of 1.4 N over 1 s of transparency)")

    @model_validator(mode="after")
    def _static_above_coulomb(self):
        if self.static_Nm < self.coulomb_Nm:
            raise ValueError(f"static_Nm ({self.static_Nm}) must be >= coulomb_Nm ({self.coulomb_Nm})")
        return self


def _stage(name: str, doc: str, coulomb: float, static: float, omega_s: float, viscous: float):
    """A StageFrictionSpec with this stage's defaults (so a scenario may give only ``model``)."""
    def field(key, value):
        base = StageFrictionSpec.model_fields[key]
        return (float, Field(value, ge=0, description=base.description))

    return create_model(name, __base__=StageFrictionSpec, __doc__=doc, coulomb_Nm=field("coulomb_Nm", coulomb),
                        static_Nm=field("static_Nm", static),
                        stribeck_velocity_rad_s=(float, Field(omega_s, gt=0, description=StageFrictionSpec.model_fields[
                            "stribeck_velocity_rad_s"].description)),
                        viscous_Nms=field("viscous_Nms", viscous))


Gear34FrictionSpec = _stage(
    "Gear34FrictionSpec", "Stage 3->4 of each Delta chain (pinion z3 on the motor against wheel 4 on the crank), "
    "on the pinion's rotation relative to the crank, theta_mot,i - theta_m,i: 2 % of 0.15 N·m.",
    3e-3, 4.5e-3, 0.2, 1e-5)
Gear56FrictionSpec = _stage(
    "Gear56FrictionSpec", "Stage 5->6 of each Delta chain (wheel 5 against sector 6 on the arm), on wheel 5's "
    "rotation relative to rod n (its carrier): 2 % of the 0.45 N·m it carries (z4/z3 = 2.9 times stage 3->4).",
    9e-3, 13.5e-3, 0.2, 3e-5)
BeltFrictionSpec = _stage(
    "BeltFrictionSpec", "Belt stage 1->8, 7->2 of motor 4 (two HTD belts and the pulley bearings), on motor 4's "
    "shaft: 3 % of a 0.27 N·m working torque.",
    8e-3, 12e-3, 0.1, 1e-5)


class FrictionSpec(StrictModel):
    """Friction elements of the haptic interface (models/haptic_interface/README.md, "Friction").
    The defaults of each stage are a 2 % mesh loss at a typical working torque, tau_s/tau_c =
    1.5 (lubricated steel: 1.2-1.5) and a Stribeck speed of about 1 mm/s at the pitch circle (gears of
    module 0.5 mm assumed: pitch radii 4.5-5 mm; HTD 3M pulley 1 with 18 teeth: 8.6 mm)."""

    pins: PinFrictionSpec = Field(default_factory=PinFrictionSpec)
    gear_34: Gear34FrictionSpec = Field(default_factory=Gear34FrictionSpec, description=Gear34FrictionSpec.__doc__)
    gear_56: Gear56FrictionSpec = Field(default_factory=Gear56FrictionSpec, description=Gear56FrictionSpec.__doc__)
    belt: BeltFrictionSpec = Field(default_factory=BeltFrictionSpec, description=BeltFrictionSpec.__doc__)
    solreffriction: tuple[float, float] | None = Field(
        None, description="solref (timeconst s, dampratio) of the friction constraints switched on here "
        "(pins with journal friction, 'constraint' stages); null: (2 rates.dt, 1), the stiffest MuJoCo allows. "
        "The soft constraint creeps under a load below its limit, at tau (1 - d0)/d0 dmax timeconst/(2 J)")
    solimpfriction: tuple[float, float, float, float, float] = Field(
        (0.9999, 0.99999, 1e-4, 0.5, 2.0), description="solimp of those constraints: d0 = 0.9999 makes the "
        "creep 1e-3 of MuJoCo's default (0.9), as the equality constraints do")
    tight_pins: bool = Field(False, description="also give the pins' constant frictionloss these solref/solimp "
                             "(false: the model's, MuJoCo's default 0.02 s / 0.9, which creeps)")

    @property
    def active(self) -> bool:
        """Whether anything here changes the model."""
        return (self.pins.journal or self.tight_pins
                or any(getattr(self, s).model != "none" for s in STAGES))


#: the stage fields of FrictionSpec, in the order the device wires them
STAGES = ("gear_34", "gear_56", "belt")
