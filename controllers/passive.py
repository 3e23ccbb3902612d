"""Controller off: the motors get no current (the uncontrolled device of eq. 8.6)."""
from __future__ import annotations

import numpy as np

from .base import Controller, Reading


class Passive(Controller):
    signal_names: tuple[str, ...] = ()

    def __init__(self, Tc: float, n: int = 4):
        self.Tc = Tc
        self._zero = np.zeros(n)

    def reset(self, reading: Reading) -> None:
        pass

    def step(self, reading: Reading) -> np.ndarray:
        return self._zero

    def signals(self) -> np.ndarray:
        return np.zeros(0)
