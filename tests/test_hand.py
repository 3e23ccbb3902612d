"""The operator's hand on the physics grid, a block at a time (engine/hand.py, eq. 8.6): every
value is the one an evaluation on the whole grid gives, bit for bit, so that evaluating the
hand by blocks changes no number of a run."""

import numpy as np
import pytest

from haptic_sim.engine import trajectories as tr
from haptic_sim.engine.hand import HandOnGrid

P0 = np.array([0.01, -0.02, 0.511])
DT = 5e-4
N_STEPS = 2 * 4096 + 371  # three blocks of 4096, the last one short
K_T, R_T = 1500.0, 12.0

HANDS = {
    "traj1 ramped": tr.RampIn(tr.trajectory_1(P0), 0.2),
    "traj3 after an approach": tr.ApproachThen(P0, tr.trajectory_3(P0 + [0.0, 0.0, 0.01]), 0.3),
    "traj4 ramped": tr.RampIn(tr.trajectory_4(P0), 0.2),
    "waypoints": tr.Waypoints([P0, P0 + [0.02, 0.0, 0.0], P0 + [0.02, 0.03, -0.01]], [1.1, 2.3]),
    "pick and place": tr.PickPlace(P0, cycles=4),
}


@pytest.mark.parametrize("name", HANDS)
def test_blocks_equal_the_whole_grid(name):
    """F_hand of every step, read through the moving window as the loop reads it (one
    controller period of 2 steps at a time, then the last step alone), and x_ref at any
    steps, are exactly K_T x_ref + R_T v_ref and x_ref of the whole grid t = k dt."""
    traj = HANDS[name]
    t = np.arange(N_STEPS + 1) * DT
    x, F = traj.position(t), K_T * traj.position(t) + R_T * traj.velocity(t)
    hand = HandOnGrid(traj, K_T, R_T, DT, N_STEPS, block=4096)
    got = np.empty_like(F)
    for k in range(0, N_STEPS, 2):
        first = hand.cover(k, k + 1)
        got[k: k + 2] = hand.F[k - first: k + 2 - first]
    got[N_STEPS] = hand.F[N_STEPS - hand.cover(N_STEPS, N_STEPS)]
    assert np.array_equal(got.view(np.int64), F.view(np.int64))
    k = np.array([0, 1, 4095, 4096, 4097, 8000, N_STEPS])
    assert np.array_equal(hand.x_ref(k).view(np.int64), x[k].view(np.int64))
    assert hand.F.shape == (4096, 3)  # one block held, whatever the run's length


def test_no_hand():
    """Nobody holds the knob: no hand force, x_ref not a number."""
    hand = HandOnGrid(None, 0.0, 0.0, DT, N_STEPS, block=4096)
    assert hand.cover(5000, 5001) == 5000
    assert not hand.F.any()
    assert np.isnan(hand.x_ref(np.array([0, 7]))).all()


def test_window_bounds():
    """Steps outside the run, or more than a block at once, are an error, not a wrong read."""
    hand = HandOnGrid(tr.trajectory_1(P0), K_T, R_T, DT, 100, block=16)
    with pytest.raises(IndexError):
        hand.cover(99, 101)
    with pytest.raises(IndexError):
        hand.cover(10, 26)
