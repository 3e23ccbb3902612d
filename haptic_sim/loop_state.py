"""The co-simulation loop's declared parameters and state (haptic_sim.cosim): named records,
built once by :class:`~haptic_sim.cosim.CoSimulation`, which owns them, and passed whole
to the compiled kernels (haptic_sim.loop_kernels, haptic_sim.compiled_loop), whichever
path runs a sample, interpreted or many samples per compiled call.

Each record is a ``typing.NamedTuple`` of NumPy arrays and scalars. Why that form: numba
takes a namedtuple as one argument, reads its fields by name in nopython mode and caches
kernels typed on one (the class is pickled by reference, its fields typed as any
argument); the arrays in a record are the buffers themselves, the plant's (MuJoCo's qpos,
ctrl, xfrc_applied, or an analytic plant's own: engine.analytic_plant) and the blocks' own state (the actuators', the monitor's), so a kernel writes
where the bindings and the Python objects read, with no copy in or out. A structured array
cannot hold views of other buffers, and numba caches no kernel that takes a jitclass. The
loop's position, the one state written by compiled code and read back by Python, is a
one-record structured array (:data:`POSITION`), the Python loop's own counters copied in
before and out after each compiled call.

numba's dispatch types a namedtuple argument field by field in Python and hashes the
nested type, on every call, which costs more than the kernels' own work: the interpreted
loop calls its per-sample kernels through :func:`bound`, their compiled entry points for
the records' types, resolved once when the loop is set up (the compiled samples call
them from compiled code, with no dispatch at all).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Rates(NamedTuple):
    """The loop's grid: ``n_samples`` samples of Tc [s], each ``n_sub`` physics steps of dt
    [s]; a log row every ``decimation``-th sample."""

    n_samples: int
    n_sub: int
    decimation: int
    Tc: float
    dt: float


class Contact(NamedTuple):
    """The operator contact of eq. 8.6, F_op = F_hand - K_T P - R_T V, with the knob's P, V
    = knob_s qpos[knob_q], knob_s qvel[knob_v] (devices.simulated.JointSignals)."""

    F_hand: np.ndarray  #: the hand's part K_T x_ref + R_T v_ref on the physics grid (engine.hand.HandOnGrid.F) [N]
    K_T: float  #: [N/m]
    R_T: float  #: [N s/m]
    qpos: np.ndarray  #: the plant's
    qvel: np.ndarray  #: the plant's
    knob_q: np.ndarray  #: the knob's qpos addresses
    knob_v: np.ndarray  #: the knob's dof addresses
    knob_s: np.ndarray  #: the knob's axis scales
    F_knob: np.ndarray  #: the hand's force on the knob, each physics step (MuJoCo: its row of xfrc_applied) [N]
    F_op: np.ndarray  #: F_op of the last checked sample (logged) [N]


class Motors(NamedTuple):
    """The motors as the physics steps and the log see them."""

    q_adr: np.ndarray  #: the motor joints' qpos addresses (what the resolvers read)
    v_adr: np.ndarray  #: their dof addresses
    scale: np.ndarray  #: motor angle per joint coordinate
    omega: np.ndarray  #: the motor speeds of the step [rad/s]
    i_hold: np.ndarray  #: the held current references [A]
    torque: np.ndarray  #: the plant's actuator_force of the motors [N m]
    ctrl: np.ndarray  #: the plant's ctrl, the torques the actuators hand it [N m]


class Drive(NamedTuple):
    """The actuators' kernel state (engine.actuators.Actuators.kernel, the arguments of
    engine.actuators.drive): w (n, 6) holds each motor's current and voltage first."""

    mode: int
    lin: np.ndarray
    w: np.ndarray
    y: np.ndarray
    i_peak: np.ndarray
    gain: np.ndarray


class Truth(NamedTuple):
    """The true F_d: the environment's compiled law (engine.environments) at the plant's
    true P, V, on an instance of its own, stepped once per sample."""

    par: np.ndarray
    state: np.ndarray
    P: np.ndarray  #: [m]
    V: np.ndarray  #: [m/s]
    F_d: np.ndarray  #: [N]


class Monitor(NamedTuple):
    """The stability monitor's state and limits (engine.stability.StabilityMonitor.kernel,
    the arguments of engine.stability.instability_check besides the plant's)."""

    i_clamp: np.ndarray
    sat_since: np.ndarray
    j_adr: np.ndarray
    j_lo: np.ndarray
    j_hi: np.ndarray
    hist: np.ndarray
    lim: np.ndarray
    out: np.ndarray


class Divergence(NamedTuple):
    """What the plant's divergence check compares (loop_kernels.plant_check)."""

    bound: float  #: the largest constraint gap allowed [m]
    number: np.ndarray  #: MuJoCo's warning counters (mjData.warning.number)
    number0: np.ndarray  #: their values at the start
    n_texts0: int  #: MuJoCo's warning texts at the start (those of loading the model)


class MuJoCo(NamedTuple):
    """MuJoCo's plant record (haptic_sim.mujoco_plant): the addresses of the C mj_step, the
    bindings' mjModel and mjData (haptic_sim.mujoco_c). An analytic plant's record is
    engine.analytic_plant.Analytic; the kernels step either through engine.plant."""

    step: int
    model: int
    data: int


class LogTargets(NamedTuple):
    """Where a log row goes (outputs.runlog.RunLog's arrays) and what it copies the poses from."""

    rows: np.ndarray
    body_xpos: np.ndarray
    body_xquat: np.ndarray
    xpos: np.ndarray  #: MuJoCo's body positions (an analytic plant's device fills the log's after the run)
    xquat: np.ndarray  #: MuJoCo's body orientations
    start: int  #: the first column of the plant's block (P_x_m)
    i_gap: int  #: the column of the constraint gap
    i_us: int  #: the column of the controller's step time
    n_plant: int  #: the first column of the controller's signals


class Loop(NamedTuple):
    """The loop's parameters and state, whole."""

    rates: Rates
    contact: Contact
    motors: Motors
    drive: Drive
    truth: Truth
    monitor: Monitor
    divergence: Divergence
    plant: tuple  #: the plant's record: MuJoCo, or an analytic plant's (engine.analytic_plant.Analytic)
    log: LogTargets


#: the loop's position, written by a compiled call of samples (haptic_sim.compiled_loop): the
#: sample k, the physics step, the last checked sample, the log rows, what a failure returned
#: (code, which), the constraint gap of the last check [m], the last step time [us]
POSITION = np.dtype([("k", np.int64), ("k_phys", np.int64), ("k_checked", np.int64), ("log_n", np.int64),
                     ("code", np.int64), ("which", np.int64), ("gap", np.float64), ("step_us", np.float64)])


def bound(kernel, *args):
    """``kernel``'s compiled entry point for arguments of the types of ``args`` (loaded from
    numba's cache, or compiled, now): a call skips numba's dispatch on the argument types,
    so it must only get arguments of exactly these types (the loop's records, fixed when it
    is set up; plain float64 vectors; Python ints, floats and bools where ``args`` has
    them). A kernel that is not a numba dispatcher (a test's wrapper) is returned as it is."""
    typeof = getattr(kernel, "typeof_pyval", None)
    if typeof is None:
        return kernel
    return kernel.compile(tuple(typeof(a) for a in args))


_F64 = np.dtype(np.float64)


def vector(a) -> np.ndarray:
    """``a`` as a plain float64 vector (C-contiguous, 1-D), the type a :func:`bound` kernel's
    vector arguments are bound to; ``a`` itself where it is one."""
    if type(a) is np.ndarray and a.dtype is _F64 and a.ndim == 1 and a.flags.c_contiguous:
        return a
    return np.ascontiguousarray(a, dtype=np.float64).reshape(-1)
