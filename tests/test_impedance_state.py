"""The impedance controller's state words (controllers/impedance.py state_words): the record,
then the arrays whose shapes follow the scenario, one float64 array the compiled sample takes."""
import numba
import numpy as np
import pytest

from haptic_sim.config.controller import ImpedanceControllerSpec
from haptic_sim.controllers.impedance import (PARTS, RECORD_WORDS, ImpedanceController, ImpedancePID,
                                              InternalMotion, part, state_words)
from haptic_sim.devices.haptic_interface import kinematics as K
from haptic_sim.engine import environments

SHAPES = {"pid_M": (3, 3), "pid_z": (3, 3), "pid_w": (3, 3), "sp_buf": (3, 16), "sp_k": (1,),
          "sp_X": (3, 2, 5), "sp_tw": (2, 5), "sp_f": (5,), "env_par": (11,), "env_state": (0,)}


@numba.njit
def _parts_sum(words, i):
    return part(words, i).sum()


def test_parts_round_trip():
    """Each part's view and the compiled ``part`` are the same words: distinct values written
    through the views are read back by ``part`` (as a sum), the parts fill the words after the
    record without overlap, and writing them leaves the record untouched."""
    words, record, views = state_words(SHAPES)
    assert words.size == RECORD_WORDS + sum(int(np.prod(s)) for s in SHAPES.values())
    record["q"] = [1.0, 2.0, 3.0, 4.0]
    for i, name in enumerate(PARTS):
        assert views[name].shape == SHAPES[name]
        views[name][...] = np.arange(views[name].size).reshape(SHAPES[name]) + 100.0 * i
    covered = np.zeros(words.size, dtype=int)
    covered[:RECORD_WORDS] = 1
    for i, name in enumerate(PARTS):
        assert _parts_sum(words, i) == views[name].sum()
        start = int(record["parts"][i][0])
        covered[start:start + views[name].size] += 1
    assert np.all(covered == 1)
    np.testing.assert_array_equal(record["q"], [1.0, 2.0, 3.0, 4.0])


@pytest.mark.parametrize("full", [False, True])
def test_blocks_keep_their_arrays_in_the_words(full):
    """The PID's, the spectrum's and the environment law's arrays are views of the
    controller's words after binding, with the values they had."""
    spec = ImpedanceControllerSpec(Kp=3.0, Ki=100.0, inverse_dynamics=full, disturbance_observer=full,
                                   internal_motion=full)
    anchor = K.forward(np.array([0.8, 0.82, 0.78, 1.35]))
    env = environments.Spring(800.0, anchor)
    c = ImpedanceController(spec, env, Kt=[0.05] * 4, Tc=1e-3)
    pid = next(b.pid for b in c.blocks if isinstance(b, ImpedancePID))
    owned = [*pid.arrays, *env.arrays]
    if full:
        owned += next(b.im for b in c.blocks if isinstance(b, InternalMotion)).spectrum.arrays
    for a in owned:
        assert a.size == 0 or np.shares_memory(a, c._words)
    np.testing.assert_array_equal(env.anchor, anchor)
    assert env.K == 800.0
