"""The operating point of a linearisation: the scenario's loop run to time T (haptic_sim.cosim).

The scenario runs as ``haptic-sim run`` would, with its controller, hand and environment,
up to sample T/Tc; its plant state there (MuJoCo's qpos and qvel, the current loops'
states, the held motor torques, the hand's force F_op on the knob) is the point the plant
is linearised about. The default T, :data:`SETTLE_S`, lies past the start-up transients:
the current loops (time constants of a millisecond or less), the force sensor's filter,
a ``hold`` trajectory's step and the controller's filters (tens of milliseconds).
"""
from __future__ import annotations

import copy
from dataclasses import dataclass

import mujoco
import numpy as np

from haptic_sim import mujoco_log
from haptic_sim.config.scenario import Scenario, ScenarioError
from haptic_sim.cosim import CoSimulation
from haptic_sim.devices.simulated import SimulatedDevice
from haptic_sim.engine.actuators import Actuators
from haptic_sim.loop_parts import build_controller

#: the default operating time [s] (module docstring), or the scenario's duration if shorter
SETTLE_S = 0.2


@dataclass
class OperatingPoint:
    """The plant's state at time t of the scenario."""

    scenario: Scenario
    t: float  #: [s]
    Tc: float  #: the controller period [s]
    plant: SimulatedDevice  #: the device (its model; its data moves on with the loop)
    data: mujoco.MjData  #: a copy of MuJoCo's state at t, ctrl the held motor torques
    actuators: Actuators  #: the current loops (their parameters; state in ``w``)
    F_op: np.ndarray  #: the hand's force on the knob at t [N]
    force_bandwidth_hz: float | None  #: the force sensor's bandwidth (None: unfiltered)
    delay_s: float  #: the loop's delay beyond the ZOH: the D/A and computation delays [s]
    environment: object  #: the run's environment (its law F_d(P, V))
    P: np.ndarray  #: the knob's position at t [m]
    V: np.ndarray  #: and its velocity [m/s]
    controller: object  #: the run's controller at t (its state after the sample at t - Tc)


def operating_point(scn: Scenario, t: float | None = None) -> OperatingPoint:
    """Run ``scn`` to sample round(t/Tc) (t None: min(SETTLE_S, duration)); bad input (a
    teleoperation scenario, t outside [0, duration]) is a ScenarioError naming the field."""
    if scn.teleop is not None:
        raise ScenarioError("teleop: a teleoperation scenario has two plants; linearize runs a single-device "
                            "scenario (set teleop: null, or give the master's or the slave's own scenario)")
    if scn.device.backend != "mujoco":
        raise ScenarioError("device.backend: linearize differentiates MuJoCo's model at the operating point; "
                            "set device.backend: mujoco")
    if t is None:
        t = min(SETTLE_S, scn.duration)
    if not (np.isfinite(t) and 0.0 <= t <= scn.duration):
        raise ScenarioError(f"--at: {t!r} s is outside the scenario's duration [0, {scn.duration:g}] s "
                            "(give a time within it)")
    k_end = int(round(t / scn.rates.Tc))
    with mujoco_log.captured() as warnings:
        sim = CoSimulation(scn, build_controller, warnings=warnings)
        while True:
            if sim.check() and sim.k < k_end:
                sim.control()
            if not sim.ok:
                raise ScenarioError(f"--at: the scenario's run stops before t = {t:g} s ({sim.reason}); "
                                    "give an earlier time")
            if sim.k >= k_end:
                break
            sim.advance()
    data = copy.copy(sim.data)
    return OperatingPoint(scn, k_end * sim.Tc, sim.Tc, sim.pl, data, sim.actuators, sim.F_op.copy(),
                          scn.sensors.force.bandwidth_hz, sim.delay_steps * sim.dt, sim.environment,
                          sim.pl.P().copy(), sim.pl.V().copy(), sim.controller)
