"""The S.L.O.T.H.'s controllers by scenario type (their common part: slave_base.py)."""
from __future__ import annotations

from .cartesian_impedance import CartesianImpedance
from .computed_torque import ComputedTorque
from .pd_gravity import PdGravity


def build_slave_controller(scn, environment, pl):
    """The scenario's S.L.O.T.H. controller (controller.type computed_torque, pd_gravity or
    cartesian_impedance) on the device's parameters."""
    c = scn.controller
    common = dict(reference=c.reference, Tc=scn.rates.Tc, velocity_filter_hz=c.velocity_filter_hz,
                  environment=environment, params=pl.params)
    if c.type == "computed_torque":
        return ComputedTorque(Kp=c.Kp, Kd=c.Kd, **common)
    if c.type == "pd_gravity":
        return PdGravity(Kp=c.Kp, Kd=c.Kd, **common)
    return CartesianImpedance(K=c.K, B=c.B, inverse_dynamics=c.inverse_dynamics, **common)
