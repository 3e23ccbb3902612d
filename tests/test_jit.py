"""engine/jit.py's stack_empty: the compiled kernels' scratch arrays, on the stack frame."""
import os
import subprocess
import sys

import numba
import numpy as np

from haptic_sim.engine.jit import stack_empty


@numba.njit
def _shapes():
    a, b, e = stack_empty(5), stack_empty((3, 4)), stack_empty(0)
    for i in range(5):
        a[i] = i
    for r in range(3):
        for k in range(4):
            b[r, k] = 10.0 * r + k
    return a.copy(), b.copy(), e.size, b.strides


def test_stack_empty_is_an_array_of_the_shape():
    """A float64 C-order array of the constant shape, written and read as np.empty's."""
    a, b, n_empty, strides = _shapes()
    np.testing.assert_array_equal(a, np.arange(5.0))
    np.testing.assert_array_equal(b, 10.0 * np.arange(3)[:, None] + np.arange(4))
    assert n_empty == 0 and strides == (32, 8)


@numba.njit
def _in_a_loop(n):
    s = 0.0
    for i in range(n):
        w = stack_empty(1024)  # 8 KiB: taken per iteration, n of them would be 1.6 GB of stack
        w[0], w[1023] = i, 1.0
        s += w[0] + w[1023]
    return s


def test_stack_empty_is_taken_once_per_call_not_per_iteration():
    """The storage is the kernel's frame's (one alloca in its entry block), reused by every
    pass of a loop: 200000 passes of 8 KiB run on a stack of a few MiB."""
    n = 200_000
    assert _in_a_loop(n) == n * (n - 1) / 2 + n


_ALLOCATIONS = """
import numba, numpy as np
from numba.core.runtime import rtsys
from haptic_sim.controllers.base import Reading
from haptic_sim.controllers.impedance import WHOLE, ImpedanceController, sample_kernel
from haptic_sim.config.controller import ImpedanceControllerSpec
from haptic_sim.devices.haptic_interface import kinematics as K, transmission as tr
from haptic_sim.engine import environments

@numba.njit
def samples(n, words, c, theta, force):
    for _ in range(n):
        sample_kernel(WHOLE, words, c, theta, force)

q0 = np.array([0.8, 0.82, 0.78, 1.35])
spec = ImpedanceControllerSpec(inverse_dynamics=True, disturbance_observer=True, internal_motion=True)
c = ImpedanceController(spec, environments.Spring(800.0, K.forward(q0)), Kt=[0.05] * 4, Tc=1e-3)
c.reset(Reading(0.0, tr.motor_angles(q0), np.zeros(3)))
args = (c._words, c._c, tr.motor_angles(q0 + 1e-3), np.array([0.5, -0.2, 1.0]))
samples(1, *args)
counts = []
for n in (10, 20):
    before = rtsys.get_allocation_stats().alloc
    samples(n, *args)
    counts.append(rtsys.get_allocation_stats().alloc - before)
print(counts[0], counts[1])
"""


def test_the_full_controller_sample_allocates_nothing():
    """With every term of eq. 8.2 on, the compiled sample (estimate, F_d, tau_f, tau_d,
    tau_oss, tau_n with the acceleration spectrum) takes no memory from numba's heap: 20
    samples allocate as much as 10 (what is counted is the call's own, its arguments'),
    counted by numba's allocation statistics (NUMBA_NRT_STATS, set before numba starts)."""
    env = {**os.environ, "NUMBA_NRT_STATS": "1"}
    out = subprocess.run([sys.executable, "-c", _ALLOCATIONS], env=env, capture_output=True, text=True, check=True)
    ten, twenty = map(int, out.stdout.split())
    assert ten == twenty
