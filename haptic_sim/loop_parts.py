"""The parts of a co-simulation run built from its scenario (haptic_sim.cosim): the device in
MuJoCo, the actuators, the controller, each section's bad values reported as bad input
naming it (:func:`built_for`), and the controller's warm-up (:func:`warm_up`: its compiled
kernels load before a run's clock starts)."""
from __future__ import annotations

import numpy as np

from haptic_sim.config.controller import PassiveSpec, SlaveControllerSpec, VirtualWallSpec
from haptic_sim.config.scenario import Scenario, ScenarioError
from haptic_sim.controllers.base import Reading
from haptic_sim.controllers.impedance import ImpedanceController
from haptic_sim.controllers.passive import Passive
from haptic_sim.controllers.slave import build_slave_controller
from haptic_sim.controllers.virtual_wall import VirtualWall
from haptic_sim.devices import simulated_device
from haptic_sim.devices.simulated import DeviceModelError, SimulatedDevice
from haptic_sim.engine import actuators as act


def build_plant(scn: Scenario) -> SimulatedDevice:
    """The scenario's device in MuJoCo, overrides applied, at its keyframe, with what the
    loop reads from it (haptic_sim.devices.simulated); a device section that names no
    usable model is a ScenarioError."""
    try:
        return simulated_device(scn)
    except DeviceModelError as exc:
        raise ScenarioError(str(exc)) from None


def build_actuators(scn: Scenario, pl: SimulatedDevice) -> act.Actuators:
    if not scn.actuators.enabled:
        return act.IdealActuators(pl.motors)
    return act.CurrentLoop(pl.motors, bandwidth_hz=np.array(pl.current_bandwidth_hz),
                           tau_v=scn.actuators.amplifier_time_constant_s,
                           torque_output=scn.actuators.torque_output)


def build_controller(scn: Scenario, environment, pl: SimulatedDevice):
    """The scenario's controller, built from its spec (haptic_sim.config.scenario) and the
    device's motors (torque constants, current clamps) and parameters."""
    c, motors = scn.controller, pl.motors
    if isinstance(c, PassiveSpec):
        return Passive(scn.rates.Tc, n=len(motors))
    if isinstance(c, SlaveControllerSpec):
        return build_slave_controller(scn, environment, pl)
    if isinstance(c, VirtualWallSpec):
        return VirtualWall(environment, Kt=motors[0].Kt, Tc=scn.rates.Tc, i_max=motors[0].i_peak, params=pl.params)
    return ImpedanceController(c, environment, Kt=[m.Kt for m in motors], Tc=scn.rates.Tc,
                               i_max=[m.i_peak for m in motors], params=pl.params)



def built_for(section: str, build, *args, **kwargs):
    """``build(*args)`` for one section of the scenario; a value the schema let through but
    the block's design cannot use (a filter pole that rounds to z = 1, an overflowing gain)
    is bad input naming the section, not a traceback."""
    try:
        return build(*args, **kwargs)
    except (ArithmeticError, ValueError) as exc:
        if isinstance(exc, ScenarioError):
            raise
        raise ScenarioError(f"{section}: cannot be simulated with these values: {type(exc).__name__}: "
                            f"{str(exc)[:200]} (bring the section's values to a physical range)") from None



def warm_up(make, reading: Reading, own=None, key=None) -> None:
    """Reset and step a spare controller ``make()`` once on ``reading``: its compiled (numba)
    kernels load, or compile on a machine's first run, now, before a run's clock starts; the
    run's own controller is left untouched. (A spare from the same factory, not a copy: a
    deep copy can change an array's flags, and numba would compile again for those.) A
    factory that hands back ``own``, the run's controller, gets no warm-up, and neither does
    a ``key`` warmed before in this process (:data:`_WARMED`: a sweep worker's later runs;
    the warm-up changes no number, only when the kernels load)."""
    if key is not None and key in _WARMED:
        return
    try:
        spare = make()
        if spare is own:
            return
        spare.reset(reading)
        spare.step(reading)
    except Exception:  # noqa: BLE001 - a failing first step is the run's to report, not the warm-up's
        return
    if key is not None:
        _WARMED.add(key)


#: the controllers :func:`warm_up` has stepped in this process, by :func:`warm_up_key`
_WARMED: set = set()


def warm_up_key(scn: Scenario, controller) -> tuple:
    """What decides which kernels a controller's step runs: its class, its section's type and
    switches (the blocks of eq. 8.2 on), the environment's type (numbers such as gains run
    the same kernels)."""
    switches = tuple(sorted(k for k, v in scn.controller.model_dump().items() if v is True))
    return type(controller), scn.controller.type, switches, scn.environment.type


