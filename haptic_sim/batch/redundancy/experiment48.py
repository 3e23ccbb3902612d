"""The §4.8 experiment on the offline study (REDUNDANCY.md §4.3, §8.5): the end-effector held at
its point from q = [1.18, 1.18, 1.18, 0.509] rad (P = [0, 0, 0.5115] m, ICT 0.704), only the
self-motion moves:

- methods 1, 4, 7 and 9 with G1 = 0 should raise the ICT towards 0.92 (the best ICT on that
  self-motion inside the working range, at its theta_m = 25 deg end) within about 1 s, with
  theta_m >= 25 deg;
- method 9 with G1 = 1 should settle in about 7 s;
- the end-effector should drift less than 1e-5 m.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from haptic_sim.controllers import redundancy_methods as RM
from haptic_sim.devices.haptic_interface import kinematics as K

from .indices import ict_series
from .study import integrate
from .trajectories import still

Q48 = np.array([1.18, 1.18, 1.18, 0.509])
#: the ascent's target, "ICT_max = 0.92" (§4.8), and how close counts as reached
ICT_TARGET, ICT_REACHED = 0.92, 0.005
#: how long each run is held, s: the ascent, and method 9 with G1 = 1 (the settling)
ASCENT_S, SETTLE_S = 2.0, 12.0
#: "settled": the ICT stays within this of its final value from then on
SETTLED_WITHIN = 1e-3


@dataclass(frozen=True)
class Run48:
    label: str
    ict_start: float
    ict_end: float
    t_reach_s: float  #: first time the ICT is within ICT_REACHED of ICT_TARGET (NaN: never)
    t_settle_s: float  #: from when the ICT stays within SETTLED_WITHIN of its final value
    theta_m_min_deg: float
    drift_m: float  #: max |P - P_0|


def _run(label, method, duration, dt, params=None) -> Run48:
    P0 = K.forward(Q48)
    mo = integrate(method, still(P0, duration), dt, q0=Q48, params=params)
    if mo.status != "ok":
        raise RuntimeError(f"§4.8 run {label}: {mo.status} ({mo.reason})")
    ict = ict_series(mo.q)
    reach = np.flatnonzero(np.abs(ict - ICT_TARGET) <= ICT_REACHED)
    off = np.flatnonzero(np.abs(ict - ict[-1]) > SETTLED_WITHIN)
    return Run48(label, float(ict[0]), float(ict[-1]), float(mo.t[reach[0]]) if reach.size else float("nan"),
                 float(mo.t[off[-1] + 1]) if off.size else 0.0, float(np.degrees(mo.q[:, 3]).min()),
                 float(np.linalg.norm(mo.P - P0, axis=1).max()))


def experiment(dt: float = 1e-3) -> list[Run48]:
    """The five runs of §4.8 at the step dt."""
    runs = [_run(f"method {m}", m, ASCENT_S, dt) for m in (1, 4, 7)]
    runs.append(_run("method 9, G1 = 0", 9, ASCENT_S, dt, RM.Method9Params(G1=0.0)))
    runs.append(_run("method 9, G1 = 1", 9, SETTLE_S, dt, RM.Method9Params(G1=1.0)))
    return runs
