"""The terms of the impedance controller's law, eq. 8.2 (thesis §8.1, Fig. 8.4-8.5):

    tau_m = tau_f + tau_d + tau_oss + tau_n

One row per term: its name (the controller logs it per motor as ``<name>_<k>_Nm``), the
label the figures and the results page give it, the section of the thesis it comes from,
and the switch of ``controller`` in a scenario file that turns it on (a field of
``haptic_sim.config.controller.ImpedanceControllerSpec``). The controller, the scenario
schema, the recording, report.png and ``haptic-sim report`` all read this table. Pure
Python: importing it loads nothing else.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Term:
    name: str  #: tau_f, tau_d, tau_oss or tau_n
    label: str  #: what it does, in a few words
    section: str  #: where the thesis defines it
    switch: str  #: the field of the controller's spec that switches it on


TERMS = (
    Term("tau_f", "force control", "§8.1, eq. 8.3", "force_control"),
    Term("tau_d", "dynamics / gravity", "§8.1.1", "inverse_dynamics"),
    Term("tau_oss", "observer", "§8.1.4", "disturbance_observer"),
    Term("tau_n", "internal motions", "§8.1.6", "internal_motion"),
)
"""The terms of eq. 8.2, in the order of the equation."""

NAMES = tuple(t.name for t in TERMS)
BY_NAME = {t.name: t for t in TERMS}

ADDED_TERMS = TERMS[1:]
"""The terms the thesis' full controller adds to the impedance PID tau_f (the ablations of
``haptic-sim report`` switch each off in turn; its 'baseline' keeps tau_f alone)."""
