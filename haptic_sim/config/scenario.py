"""Scenario files: YAML validated into typed configuration (pydantic v2).

A scenario names the device, the rates, the actuator and sensor models, the operator
(hand trajectory and contact), the virtual environment, the controller and the logging
of one co-simulation run.  All quantities are SI (m, rad, N, N·m, s, Hz where the field
name says so).  Every model forbids unknown keys.  Points in space are in the fixed
frame O (thesis §2.3, z up); P0 is the end-effector position at t = 0 (the keyframe),
known only once the device model is loaded, hence the ``build(P0)`` methods.

    scenario = load_scenario("scenarios/x.yaml", ["environment.K=300"])
    x_ref = scenario.operator.trajectory.build(P0)
    environment = scenario.environment.build(P0, scenario.rates.Tc)

Each section is declared in its own module (device, rates, operator, environment,
controller, limits, friction, teleop); this one holds the top level, the overrides and the
loading. Validating a file loads no NumPy (nor anything compiled): the ``build`` methods
import NumPy and the engine when a run builds them, so that a file with an error is
answered without them.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Iterable

from pydantic import Field, ValidationError, model_validator

from haptic_sim.config import yaml_io
from haptic_sim.config.base import InputError, Line, StrictModel, Text
from haptic_sim.config.controller import (CONTROLLER_DEVICE, DEFAULT_CONTROLLER, ControllerSpec,
                                          ImpedanceControllerSpec)
from haptic_sim.config.controller import full_controller_overrides  # noqa: F401  (scripts read it here)
from haptic_sim.config.device import Actuators, DeviceSpec, HapticInterfaceSpec, Sensors, device_tag
from haptic_sim.config.environment import EnvironmentSpec
from haptic_sim.config.errors import describe_errors
from haptic_sim.config.limits import LOG_BYTES_PER_SAMPLE, Divergence, LimitsSpec
from haptic_sim.config.operator import Operator
from haptic_sim.config.rates import Logging, Rates
from haptic_sim.config.teleop import TeleopSpec


class ScenarioError(InputError):
    """An invalid scenario: unreadable file, bad YAML, bad override or failed validation."""


class Scenario(StrictModel):
    """One co-simulation run."""

    name: Line = Field(min_length=1)
    description: Text = ""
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
                kind = device_tag(device) if isinstance(device, dict) else getattr(device, "type", None)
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
        shown = yaml_io.clipped(repr(item), 120)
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
                                    f"('{'.'.join(keys[:depth])}' holds {yaml_io.clipped(repr(node), 80)})")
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
    return validate_scenario(apply_overrides(base, overrides),
                             f"'{path}' with overrides {yaml_io.clipped(repr(overrides), 200)}")
