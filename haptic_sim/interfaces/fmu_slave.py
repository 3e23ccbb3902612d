"""The code inside the FMU of ``haptic-sim export-fmu`` (haptic_sim/interfaces/fmu.py packs
it, as the top-level module ``fmu_slave``, with the haptic_sim package,
the device's MJCF and the scenario in the FMU's resources).

An FMI 2.0 co-simulation slave of the plant: the device in MuJoCo with its current loops,
sensors and operator hand (:class:`haptic_sim.cosim.CoSimulation`); the master is the
controller. One communication step is one or more controller periods Tc (the step size
must be a whole number of them); the inputs are held over it (ZOH, with the scenario's
D/A and computation delays).

Every variable but ``diverged`` is a signal of the log schema (haptic_sim.signals), named
and described by it:

- inputs ``i_ref_<k>_A``: motor current references [A];
- outputs, at the end of each step (the sample t = k Tc; their start values, "exact", are
  those at the scenario's keyframe, before parameters change): ``theta_mot_<k>_rad`` (the
  resolver readings), ``F_m_<x|y|z>_N`` (the force sensor; NaN without one) and the
  monitored signals, named as the columns of ``timeseries.parquet`` (knob position
  ``P_*_m``, operator force ``F_op_*_N``, motor torques ``tau_m_<k>_Nm``, currents, voltages,
  speeds, the device's joint columns, the constraint gap ``eq_gap_m``), and ``diverged``;
- parameters: every numeric field of the scenario, by its dotted path (``operator.K_T``,
  ``sensors.force.bias_N[0]``, ``seed``, ...), applied when initialisation ends. The
  experiment's stop time sets the duration (default: the scenario's).

A divergence (the loop's checks) makes ``doStep`` fail (fmi2Error) with the reason in the
log; ``diverged`` is then true.
"""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Initial, Fmi2Status

SCENARIO_FILE = "scenario.json"
"""The resolved scenario, in the FMU's resources."""
SKIPPED = ("name", "description", "duration", "logging")
"""Scenario fields that are not parameters (text, the experiment's own stop time, output options)."""


def parameter_fields(data: dict, prefix: str = "") -> list[tuple[str, str, object]]:
    """(FMI name, override path, value) of every number and bool in the resolved scenario:
    ``a.b`` for fields, ``a.b[i]`` (override ``a.b.i``) for list entries."""
    out = []
    for key, value in data.items():
        if not prefix and key in SKIPPED:
            continue
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out += parameter_fields(value, name + ".")
        elif isinstance(value, list):
            out += [(f"{name}[{i}]", f"{name}.{i}", v) for i, v in enumerate(value)
                    if isinstance(v, (int, float)) and not isinstance(v, bool)]
        elif isinstance(value, (bool, int, float)):
            out.append((name, name, value))
    return out


class HapticPlant(Fmi2Slave):
    author = "haptic-sim"
    description = "MuJoCo plant of a haptic-sim scenario: device, current loops, sensors, operator hand"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        if self.resources not in sys.path:  # the packages the FMU carries come first
            sys.path.insert(0, self.resources)
        from haptic_sim import signals as S
        from haptic_sim.config.scenario import validate_scenario

        self._data = json.loads((Path(self.resources) / SCENARIO_FILE).read_text())
        self.scn = validate_scenario(self._data, f"the FMU's {SCENARIO_FILE}")
        self.description = f"{self.scn.name}: {self.scn.description}".strip(": ") or self.description
        self._params = {}
        self._stop = None
        self._diverged = False
        self._build(self.scn)
        n = len(self.sim.motors)
        self.i_ref = [0.0] * n
        for k, name in enumerate(S.I_REF.columns(n)):
            self.register_variable(Real(name, causality=Fmi2Causality.input,
                                        variability=Fmi2Variability.continuous, start=0.0,
                                        description=_described(name),
                                        getter=lambda k=k: self.i_ref[k],
                                        setter=lambda v, k=k: self.i_ref.__setitem__(k, float(v))))
        for k, name in enumerate(S.THETA_MOT.columns(n)):
            self.register_variable(Real(name, causality=Fmi2Causality.output,
                                        variability=Fmi2Variability.continuous, initial=Fmi2Initial.exact,
                                        description=_described(name),
                                        getter=lambda k=k: float(self.sim.reading.theta_mot[k])))
        for j, name in enumerate(self._columns):
            signal = S.parse(name).signal
            if signal is S.I_REF or (signal is S.F_M and self.sim.force_sensor is None):
                continue  # the inputs; the readings of a force sensor the device lacks
            self.register_variable(Real(name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                        initial=Fmi2Initial.exact, description=_described(name),
                                        getter=lambda j=j: float(self._values[j])))
        self.register_variable(Boolean("diverged", causality=Fmi2Causality.output,
                                       variability=Fmi2Variability.discrete, initial=Fmi2Initial.exact,
                                       description="the run diverged (the reason is logged)",
                                       getter=lambda: self._diverged))
        for name, path, value in parameter_fields(self._data):
            kind = Boolean if isinstance(value, bool) else Integer if isinstance(value, int) else Real
            self._params[path] = value
            self.register_variable(kind(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                        start=value, description=f"scenario field {name}",
                                        getter=lambda p=path: self._params[p],
                                        setter=lambda v, p=path: self._params.__setitem__(p, v)))

    def _build(self, scn) -> None:
        from haptic_sim import signals as S
        from haptic_sim.cosim import CoSimulation, plant_columns

        self.sim = CoSimulation(scn)
        cols = plant_columns(self.sim.pl)
        block = slice(cols.index(S.P.column("x")), cols.index(S.EQ_GAP.column()) + 1)
        self._columns = cols[block]
        self._values = [math.nan] * len(self._columns)
        self._update()

    def _update(self) -> None:
        """The outputs from the plant at the last sample."""
        self._values = [*self.sim.plant_values().tolist(), self.sim.gap]

    def setup_experiment(self, start_time, stop_time, tolerance):
        self._start = start_time or 0.0
        self._stop = stop_time

    def exit_initialization_mode(self):
        from haptic_sim.config.scenario import apply_overrides, validate_scenario

        changed = [f"{p}={json.dumps(v)}" for p, v in self._params.items()
                   if v != _value_at(self._data, p)]
        if self._stop is not None:
            changed.append(f"duration={self._stop - self._start!r}")
        if changed:
            self.scn = validate_scenario(apply_overrides(self._data, changed), f"the FMU's parameters {changed}")
            self._build(self.scn)
        self.sim.check()
        self._diverged = not self.sim.ok

    def do_step(self, current_time, step_size):
        sim = self.sim
        n = step_size / sim.Tc
        periods = round(n)
        if periods < 1 or abs(n - periods) > 1e-6:
            self.log(f"step size {step_size!r} s is not a whole number of controller periods Tc = {sim.Tc!r} s",
                     Fmi2Status.error)
            return False
        for _ in range(periods):
            if not sim.ok:
                self.log(f"the plant diverged: {sim.reason}", Fmi2Status.error)
                return False
            if sim.k >= sim.n_samples:
                self.log(f"t = {sim.t!r} s is the stop time (scenario duration {sim.scn.duration!r} s)",
                         Fmi2Status.error)
                return False
            sim.command(self.i_ref)
            sim.advance()
            if sim.check():
                sim.sample()
            self._update()
            self._diverged = not sim.ok
        if not sim.ok:
            self.log(f"the plant diverged: {sim.reason}", Fmi2Status.error)
            return False
        return True


def _described(column: str) -> str:
    """The FMU's description of a variable: its signal's meaning and unit (haptic_sim.signals)."""
    from haptic_sim import signals as S

    c = S.parse(column)
    index = "" if c.index is None else f", k = {c.index}" if isinstance(c.index, int) else f", {c.index}"
    return f"{c.signal.meaning}{index} [{c.signal.unit}]"


def _value_at(data: dict, path: str):
    node = data
    for key in path.split("."):
        node = node[int(key)] if isinstance(node, list) else node[key]
    return node
