"""engine/jit.py: the kernels' scratch arrays on the stack frame (stack_empty), one signature
per kernel whatever constants its callers pass (Kernel), the controller's sample compiled
with only the blocks of its variant, and the notice of a first compilation
(engine.kernel_cache)."""
import os
import subprocess
import sys

import numba
import numpy as np

from haptic_sim.engine import kernel_cache
from haptic_sim.engine.jit import njit, stack_empty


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
def samples(n, words, c, theta, force, variant):
    for _ in range(n):
        sample_kernel(WHOLE, words, c, theta, force, variant.dynamics, variant.internal_motion)

q0 = np.array([0.8, 0.82, 0.78, 1.35])
spec = ImpedanceControllerSpec(inverse_dynamics=True, disturbance_observer=True, internal_motion=True)
c = ImpedanceController(spec, environments.Spring(800.0, K.forward(q0)), Kt=[0.05] * 4, Tc=1e-3)
c.reset(Reading(0.0, tr.motor_angles(q0), np.zeros(3)))
args = (c._words, c._c, tr.motor_angles(q0 + 1e-3), np.array([0.5, -0.2, 1.0]), c.variant)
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


@njit
def _scaled(x, i):
    return x * i


@njit
def _with_constants(x):
    return _scaled(x, 2) + _scaled(x, 3)


def test_a_kernel_called_with_constants_compiles_once():
    """Callers' constants (numba types them as literals) and a call from Python share one
    signature: the callee is compiled once, not once per constant."""
    assert _with_constants(1.5) == 7.5 and _scaled(1.5, 4) == 6.0
    assert len(_scaled.signatures) == 1


_VARIANTS = """
import numpy as np
from haptic_sim.config.controller import ImpedanceControllerSpec
from haptic_sim.controllers import impedance, internal_motion
from haptic_sim.controllers.base import Reading
from haptic_sim.devices.haptic_interface import dynamics_kernels, kinematics as K, transmission as tr
from haptic_sim.engine import environments

q0 = np.array([0.8, 0.82, 0.78, 1.35])
def step(**switches):
    c = impedance.ImpedanceController(ImpedanceControllerSpec(**switches), environments.Spring(800.0, K.forward(q0)),
                                      Kt=[0.05] * 4, Tc=1e-3)
    c.reset(Reading(0.0, tr.motor_angles(q0), np.zeros(3)))
    c.step(Reading(1e-3, tr.motor_angles(q0 + 1e-3), np.array([0.5, -0.2, 1.0])))
step()
print(len(internal_motion.tau_n.signatures), len(dynamics_kernels.dynamics_terms.signatures))
step(inverse_dynamics=True, disturbance_observer=True, internal_motion=True)
print(len(impedance.sample_kernel.signatures))
"""


def test_the_baseline_sample_leaves_the_dynamics_and_the_internal_motion_out():
    """The baseline controller's sample (no block needs the dynamics terms, tau_n the
    null-space PD) neither calls nor compiles the dynamics terms or the internal motion,
    from a cold cache or a warm one; the full controller's sample is a second signature."""
    out = subprocess.run([sys.executable, "-c", _VARIANTS], capture_output=True, text=True, check=True)
    baseline, full = out.stdout.splitlines()
    assert baseline == "0 0"
    assert full == "2"


def test_the_first_compilation_of_a_process_says_so_once(tmp_path, monkeypatch, capsys):
    """A kernel in no cache prints the notice on stderr before it compiles; later ones do not."""
    monkeypatch.setattr(numba.config, "CACHE_DIR", str(tmp_path))  # an empty cache (numba's locator reads it)
    monkeypatch.setattr(kernel_cache, "_noticed", False)

    def first(x):
        return x + 1.0

    def second(x):
        return x - 1.0

    assert njit(first)(1.0) == 2.0
    assert njit(second)(1.0) == 0.0
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("compiling the simulation kernels once, about ")
