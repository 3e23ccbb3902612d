"""MuJoCo's warnings, caught in the process instead of printed and appended to
``MUJOCO_LOG.TXT`` in the current folder (MuJoCo's default handler, which wrote outside
``--out``).  MuJoCo reports a bad state (NaN or huge values in qpos, qvel, qacc, ctrl:
``BADCTRL`` zeroes the controls and carries on) by a warning and sometimes a reset of
mjData that clears the warning counters: the text is the record that survives it.

    with captured() as warnings:   # a list of the warning texts, in order
        ...

The list also counts its texts in an array (``warnings.number``), which a loop running in
one compiled call (haptic_sim.compiled_loop) reads after each step as the interpreted loop
reads the list's length.
"""
from __future__ import annotations

import contextlib
import sys

import mujoco
import numpy as np


class WarningTexts(list):
    """MuJoCo's warning texts, in order; ``number[0]`` is how many (``append`` keeps it)."""

    def __init__(self):
        super().__init__()
        self.number = np.zeros(1, dtype=np.int64)

    def append(self, text) -> None:
        super().append(text)
        self.number[0] = len(self)


@contextlib.contextmanager
def captured():
    """Collect MuJoCo's warning texts in a list for the duration (the previous handler back after)."""
    messages = WarningTexts()
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(messages.append)
    try:
        yield messages
    finally:
        mujoco.set_mju_user_warning(previous)


def to_stderr() -> None:
    """Print MuJoCo's warnings on stderr as haptic-sim's own (for the commands that do not
    capture them per run: check-model, bench)."""
    if mujoco.get_mju_user_warning() is None:
        mujoco.set_mju_user_warning(lambda msg: print(f"haptic-sim: MuJoCo warning: {msg}", file=sys.stderr))
