"""The operator's hand on the physics grid (thesis §8.1.5, eq. 8.6), a block of steps at a time.

The contact force of eq. 8.6, F_op = K_T (x_ref - P) + R_T (v_ref - V), has a part that
depends on the hand only, F_hand = K_T x_ref + R_T v_ref. The loop needs it at every
physics step k dt; it is evaluated (vectorised) for a block of steps at a time into a
buffer that keeps its memory (the compiled physics kernel holds it), so that a run holds
one block of the hand, not its whole duration. Every value is the one
an evaluation on the whole grid gives: the trajectories are evaluated elementwise at the
times k dt, the same products of the same integers and dt.
"""
from __future__ import annotations

import numpy as np

#: physics steps per evaluated block: 4096 (2 s at dt = 0.5 ms), 98 kB of F_hand
BLOCK_STEPS = 4096


class HandOnGrid:
    """F_hand = K_T x_ref + R_T v_ref (eq. 8.6) at the physics steps k = 0..n_steps (t = k dt)
    of ``trajectory`` (engine.trajectories; None: nobody holds the knob, F_hand = 0 and
    x_ref is NaN). ``F[k - first]`` is step k's for ``first <= k < stop``; :meth:`cover`
    moves that window. The first block is evaluated here (a trajectory that cannot be
    evaluated fails at construction)."""

    def __init__(self, trajectory, K_T: float, R_T: float, dt: float, n_steps: int, block: int = BLOCK_STEPS):
        self.trajectory, self.K_T, self.R_T, self.dt, self.n_steps = trajectory, K_T, R_T, dt, n_steps
        self.F = np.zeros((max(1, min(block, n_steps + 1)), 3))
        self.first = self.stop = 0
        self.cover(0, 0)

    def cover(self, k0: int, k1: int) -> int:
        """Make steps k0..k1 (0 <= k0 <= k1 <= n_steps, at most ``len(F)`` of them) available
        in F: a new block from k0 when they are not all there. Returns ``first``."""
        if self.first <= k0 and k1 < self.stop:
            return self.first
        if not 0 <= k0 <= k1 <= self.n_steps or k1 - k0 >= len(self.F):
            raise IndexError(f"hand steps {k0}..{k1}: outside 0..{self.n_steps} or more than a block "
                             f"({len(self.F)} steps)")
        stop = min(k0 + len(self.F), self.n_steps + 1)
        if self.trajectory is not None:
            t = np.arange(k0, stop) * self.dt
            F = self.F[: stop - k0]
            np.add(self.K_T * self.trajectory.position(t), self.R_T * self.trajectory.velocity(t), out=F)
        self.first, self.stop = k0, stop
        return k0

    def x_ref(self, k: np.ndarray) -> np.ndarray:
        """x_ref at the physics steps ``k`` (integers), shape (len(k), 3) [m]; NaN without a hand."""
        if self.trajectory is None:
            return np.full((len(k), 3), np.nan)
        return self.trajectory.position(np.asarray(k) * self.dt)
