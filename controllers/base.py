"""The contract between the co-simulation loop and a controller."""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np


@dataclass
class Reading:
    """What the real device's sensors give at one sample t = k Tc."""

    t: float
    theta_mot: np.ndarray  #: resolver (encoder) angles of the motors, in actuator order [rad]
    force: np.ndarray  #: force-sensor reading [N]: force the knob applies on the operator's hand (NaN: no sensor)


class CompiledSample(NamedTuple):
    """A controller's step as a compiled loop (haptic_sim.compiled_loop) takes it itself: the
    package's compiled sample, ``controllers.impedance.sample_kernel(WHOLE, words, c, theta_mot,
    force, *variant)``, on the controller's state ``words`` and device constants ``c``,
    compiled for ``variant`` (controllers.impedance.Variant); it writes the
    references into ``i_ref`` and the signals into ``signals`` (the array of
    ``Controller.signals``), and returns 0 or a failure code for ``Controller.error``."""

    words: np.ndarray
    c: np.ndarray
    i_ref: np.ndarray
    signals: np.ndarray
    variant: tuple  #: controllers.impedance.Variant (dynamics, internal_motion)


class Controller(Protocol):
    """What the loop calls; a controller class derives from it for the defaults below."""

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

    def compiled(self) -> CompiledSample | None:
        """The step in compiled form (:class:`CompiledSample`), for a loop that runs many
        samples per compiled call, or None (the default): the step needs Python."""
        return None

    def error(self, code: int, reading: Reading) -> Exception:
        """The failure of a compiled step that returned ``code`` on ``reading``."""
        return RuntimeError(f"the controller's compiled step failed with code {code} at t = {reading.t:.4f} s")
