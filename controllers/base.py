"""The contract between the co-simulation loop and a controller."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np


@dataclass
class Reading:
    """What the real device's sensors give at one sample t = k Tc."""

    t: float
    theta_mot: np.ndarray  #: resolver (encoder) angles of the motors, in actuator order [rad]
    force: np.ndarray  #: force-sensor reading [N]: force the knob applies on the operator's hand (NaN: no sensor)


class Controller(Protocol):
    Tc: float
    #: names of the internal signals exposed after each step (logged by the loop)
    signal_names: tuple[str, ...]

    def reset(self, reading: Reading) -> None:
        """Initialise the internal state from the first reading."""

    def step(self, reading: Reading) -> np.ndarray:
        """Motor current references i_ref (one per motor) [A], held (ZOH) until the next sample
        (the loop copies them into its hold: the array may be the controller's own, overwritten
        by its next step)."""

    def signals(self) -> np.ndarray:
        """Values of ``signal_names`` at the last step."""
