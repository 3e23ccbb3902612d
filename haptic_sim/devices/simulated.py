"""What the co-simulation loop (haptic_sim/cosim.py) needs from a device.

A device package provides ``simulated.build(scenario) -> SimulatedDevice``: its MuJoCo
plant for one scenario (overrides applied, at the keyframe, timestep = rates.dt) and the
few device-specific facts the loop uses, listed on :class:`SimulatedDevice`. Everything
else in the loop (operator hand, current loops, sensors, sampling, ZOH, delays, logging,
divergence) is the same for every device; the controller sees only the sampled readings.
"""
from __future__ import annotations

import copy
from dataclasses import replace
from pathlib import Path
from typing import Callable

import mujoco
import numpy as np

from haptic_sim.engine.jit import njit
from haptic_sim.engine.motors import BANDWIDTH_HZ, MotorParams
from haptic_sim.paths import DATA_ROOT


class DeviceModelError(Exception):
    """The scenario's device section names no usable model (missing file, a model of another
    device, an unknown keyframe). The message names the field and the fix; the loop reports
    it as a scenario error (haptic_sim.cosim.build_plant)."""


def device_of(model: mujoco.MjModel) -> str:
    """The device a model is for: its MJCF tag ``<custom><text name="haptic_sim.device" data=.../>``."""
    for i in range(model.ntext):
        if mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_TEXT, i) == "haptic_sim.device":
            adr, size = model.text_adr[i], model.text_size[i]
            return bytes(model.text_data[adr : adr + size - 1]).decode()
    raise ValueError("the model has no <custom><text name=\"haptic_sim.device\"> tag: haptic-sim does not know it")


class SimulatedDevice:
    """A device in the co-simulation loop. Attributes set by each device:

    - ``model``, ``data``: the MuJoCo plant at the scenario's keyframe, after mj_forward;
    - ``motors``: one MotorParams per actuator, in ctrl order (ctrl is the rotor torque);
    - ``current_bandwidth_hz``: the closed current-loop bandwidth per motor [Hz];
    - ``motor_joints``: the motor-shaft angles [rad] (what the resolvers or encoders
      measure) and speeds [rad/s] (the back-EMF) as :class:`JointSignals`, read now by
      :meth:`motor_q`, :meth:`motor_dq`;
    - ``knob_joints``: the point the operator holds (the knob) and its velocity, frame O,
      shape (3,) [m, m/s], as :class:`JointSignals`, read now by :meth:`P`, :meth:`V`;
    - ``knob``: the body the operator's force is applied on (None: it cannot be held);
    - ``force_sensor``: whether the knob carries the force sensor (thesis Fig. 2.12);
    - ``params``: the device's pure-NumPy parameters, for its controllers;
    - ``columns``: names of the device's own log columns (values from :meth:`values`),
      ``post_columns``: those :meth:`finish` computes after the run;
    - ``value_joints``: None, or the :class:`JointSignals` whose positions :meth:`values`
      reads (a compiled loop then reads them itself: haptic_sim.compiled_loop);
    - ``pre_step``: None, or a callable the loop runs before every ``mj_step`` (e.g. the
      state-dependent friction limits of haptic_sim.devices.haptic_interface.friction);
    - ``gap_rows``: the constraint rows (of ``data.efc_pos``, equality rows first) whose
      largest violation is the constraint check :meth:`gap` (none: no closed chains).
    - ``analytic``: None (the loop steps ``model``, ``data``), or the device's analytic
      plant (engine.analytic_plant.AnalyticPlant, ``device.backend: analytic``), which the
      loop steps instead; the JointSignals then address its buffers, and ``model``,
      ``data`` describe the device (joint names, the logged body poses after the run).

    ``data.actuator_force`` starts with the motors, in ctrl order; passive actuators (LuGre
    friction elements) may follow them.
    """

    model: mujoco.MjModel
    data: mujoco.MjData
    motors: list[MotorParams]
    current_bandwidth_hz: list[float]
    motor_joints: JointSignals
    knob_joints: JointSignals
    knob: int | None = None
    force_sensor: bool = False
    params: object = None
    columns: tuple[str, ...] = ()
    post_columns: tuple[str, ...] = ()
    value_joints: JointSignals | None = None
    pre_step: Callable[[], None] | None = None
    gap_rows: np.ndarray = np.zeros(0, dtype=np.int64)
    analytic: object = None

    def motor_q(self) -> np.ndarray:
        return self.motor_joints.position()

    def motor_dq(self) -> np.ndarray:
        return self.motor_joints.velocity()

    def P(self) -> np.ndarray:
        return self.knob_joints.position()

    def V(self) -> np.ndarray:
        return self.knob_joints.velocity()

    def values(self) -> np.ndarray:
        """Values of ``columns`` now."""
        return np.zeros(0)

    def gap(self) -> float:
        """Largest constraint violation [m] of the last computed position: max |efc_pos| over
        ``gap_rows`` (0: none; NaN where one is NaN)."""
        return largest_abs(self.data.efc_pos, self.gap_rows)

    def finish(self, log) -> None:
        """Fill ``post_columns`` of the finished log."""

    def apparent_mass_damping(self, axis) -> tuple[float, float]:
        """(m [kg], b [N·s/m]) the knob shows along ``axis`` now: see :func:`apparent_mass_damping`."""
        return apparent_mass_damping(self.model, self.data, self.knob, axis)


_COMPILED: dict = {}
"""Compiled scenes of this process: {path: (key, MjModel)} (:func:`compiled_scene`)."""


def compiled_scene(path: Path) -> mujoco.MjModel:
    """A fresh copy of the MJCF scene at ``path`` as MuJoCo compiles it. The compiled model
    is kept per process (a sweep worker runs the same scene many times: parsing and compiling
    the XML costs several times a copy), keyed by the modification times and sizes
    of the scene's folder's XML files, so an edited scene or include is compiled again."""
    path = path.resolve()
    key = tuple((f.name, f.stat().st_mtime_ns, f.stat().st_size) for f in sorted(path.parent.glob("*.xml")))
    hit = _COMPILED.get(path)
    if hit is None or hit[0] != key:
        hit = _COMPILED[path] = (key, mujoco.MjModel.from_xml_path(str(path)))
    return copy.copy(hit[1])


def load_plant(scn, adjust: Callable[[mujoco.MjModel], None] | None = None,
               build: Callable[..., mujoco.MjModel] | None = None) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """The scenario's MJCF scene with timestep rates.dt, ``adjust(model)`` applied (the
    device's overrides; a changed body mass sets the model's derived constants again, mj_setConst),
    data reset to device.keyframe and mj_forward run. ``build(path)``,
    if given, compiles the scene instead of MuJoCo's XML loader (e.g. from an edited MjSpec)."""
    path = DATA_ROOT / scn.device.model
    try:
        exists = path.is_file()
    except (OSError, ValueError):  # a name too long for the file system, a NUL byte
        exists = False
    if not exists:
        raise DeviceModelError(f"device.model: {scn.device.model!r} does not exist (a path relative to the "
                               f"shipped data, e.g. models/{scn.device.type}/scene.xml, or an absolute path)")
    try:
        model = compiled_scene(path) if build is None else build(path)
    except ValueError as exc:  # MuJoCo's compiler: not XML, malformed, an include it cannot use...
        first = " ".join(str(exc).split())
        raise DeviceModelError(f"device.model: MuJoCo cannot load {scn.device.model!r}: "
                               f"{first[:200] + ('...' if len(first) > 200 else '')} (give an MJCF scene such as "
                               f"models/{scn.device.type}/scene.xml)") from None
    try:
        tag = device_of(model)
    except ValueError:
        tag = None
    if tag != scn.device.type:
        raise DeviceModelError(f"device.model: {scn.device.model!r} is a {tag or 'unknown'} model, not a "
                               f"{scn.device.type} model (set device.type: {tag} or pick a {scn.device.type} scene)")
    model.opt.timestep = scn.rates.dt
    if scn.rates.integrator != "model":
        model.opt.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{scn.rates.integrator.upper()}")
    mass0 = model.body_mass.copy()
    if adjust is not None:
        adjust(model)
    data = mujoco.MjData(model)
    if not np.array_equal(model.body_mass, mass0):  # MuJoCo's inertia (dof_M0) is set from the masses it compiled
        mujoco.mj_setConst(model, data)
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, scn.device.keyframe)
    if key < 0:
        names = [model.key(k).name for k in range(model.nkey)]
        raise DeviceModelError(f"device.keyframe: {scn.device.keyframe!r} is not a keyframe of {scn.device.model}; "
                               f"allowed: {', '.join(names)}")
    mujoco.mj_resetDataKeyframe(model, data, key)
    mujoco.mj_forward(model, data)
    return model, data


def contacts_possible(model: mujoco.MjModel) -> bool:
    """Whether MuJoCo can make a contact in this model: a pair, a flex, or two geoms whose
    contype and conaffinity match (mj_collision's filter), contacts not disabled."""
    if model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT:
        return False
    if model.npair or model.nflex:
        return True
    ct, ca = model.geom_contype, model.geom_conaffinity
    return bool(np.any((ct[:, None] & ca[None, :]) | (ca[:, None] & ct[None, :])))


def analytic_refusal(field: str, why: str, fix: str) -> DeviceModelError:
    """The error of a scenario the device's analytic plant cannot carry (``device.backend:
    analytic``): names the field, why, and the fix (or device.backend: mujoco)."""
    return DeviceModelError(f"device.backend: analytic cannot simulate {field}: {why}; {fix}, or set "
                            f"device.backend: mujoco")


def poses_from_qpos(log, model: mujoco.MjModel, data: mujoco.MjData, qpos_of_row: Callable[[int], np.ndarray]) -> None:
    """The logged body poses (log.body_xpos, body_xquat) of a run whose plant was not
    ``model``: each logged row's MuJoCo configuration ``qpos_of_row(n)`` (nv-independent:
    positions only), its forward kinematics (mj_kinematics), the bodies' poses."""
    for n in range(log.n):
        data.qpos[:] = qpos_of_row(n)
        mujoco.mj_kinematics(model, data)
        log.body_xpos[n] = data.xpos
        log.body_xquat[n] = data.xquat


@njit
def largest_abs(x, rows):
    """max |x[rows]|, compiled: 0 for no rows, NaN where one is NaN (as numpy's max)."""
    m = 0.0
    for r in rows:
        a = abs(x[r])
        if not a <= m:  # larger, or NaN
            m = a
            if m != m:
                return m
    return m


class JointSignals:
    """Signals of a device that are scaled joint coordinates of its plant (the knob's point,
    the motor shafts): ``position()[i] = scale[i] qpos[qpos_adr[i]]`` and
    ``velocity()[i] = scale[i] qvel[dof_adr[i]]``. The loop's compiled kernels read them from
    ``qpos``, ``qvel`` by these addresses and scales (haptic_sim.cosim); the readers here are
    for everyone else: a view of MuJoCo's buffer where the addresses are contiguous and the
    scales one (qpos and qvel keep their memory), else an array the next call overwrites."""

    def __init__(self, data: mujoco.MjData, qpos_adr, dof_adr=None, scale=1.0):
        self.qpos_adr = np.asarray(qpos_adr, dtype=np.int64).reshape(-1)
        self.dof_adr = np.asarray(self.qpos_adr if dof_adr is None else dof_adr, dtype=np.int64).reshape(-1)
        self.scale = np.ascontiguousarray(np.broadcast_to(np.asarray(scale, dtype=float), self.qpos_adr.shape))
        self.position = _reader(data.qpos, self.qpos_adr, self.scale)
        self.velocity = _reader(data.qvel, self.dof_adr, self.scale)


def _reader(arr: np.ndarray, index: np.ndarray, scale: np.ndarray) -> Callable[[], np.ndarray]:
    """A cheap reader of scale * arr[index] (see JointSignals)."""
    if np.all(scale == 1.0):
        if index.size and np.all(np.diff(index) == 1):
            v = arr[index[0] : index[-1] + 1]
            return lambda: v
        return lambda: arr[index]
    out = np.zeros(index.size)
    return lambda: np.multiply(arr[index], scale, out=out)


def motor_with_overrides(base: MotorParams, ov) -> MotorParams:
    """``base`` with the scenario's MotorOverrides applied (Ke follows Kt: equal in SI units
    for a loss-free machine)."""
    kw = {k: v for k, v in (("Kt", ov.Kt), ("R", ov.R), ("L", ov.L), ("v_bus", ov.v_bus), ("i_peak", ov.i_peak))
          if v is not None}
    if "Kt" in kw:
        kw["Ke"] = kw["Kt"]
    return replace(base, **kw)


def bandwidth_of(ov) -> float:
    """The closed current-loop bandwidth of a MotorOverrides [Hz] (default BANDWIDTH_HZ)."""
    return BANDWIDTH_HZ if ov.current_bandwidth_hz is None else ov.current_bandwidth_hz


def apparent_mass_damping(model: mujoco.MjModel, data: mujoco.MjData, body: int, axis) -> tuple[float, float]:
    """Mass and viscous damping that ``body`` shows along the unit ``axis`` at the current state.

    A unit force f n on the body changes the constrained accelerations by a = M_c^-1 J^T n
    (MuJoCo's forward dynamics with every constraint active, the difference of two
    mj_forward calls, so gravity and bias forces cancel); the body accelerates along n by
    n . J a = 1/m. The velocity field that a push along n starts is qdot = a / (n . J a)
    (unit speed along n), and the joints' viscous damping D dissipates qdot^T D qdot per
    unit speed squared: b. For a single slide joint this is the joint's mass and damping.
    """
    n = np.asarray(axis, float) / np.linalg.norm(axis)
    saved = data.xfrc_applied[body].copy()
    mujoco.mj_forward(model, data)
    qacc0 = data.qacc.copy()
    data.xfrc_applied[body, :3] += n
    mujoco.mj_forward(model, data)
    a = data.qacc - qacc0
    data.xfrc_applied[body] = saved
    mujoco.mj_forward(model, data)
    jac = np.zeros((3, model.nv))
    mujoco.mj_jacBodyCom(model, data, jac, None, body)
    a_n = float(n @ jac @ a)
    qdot = a / a_n
    return 1.0 / a_n, float(np.sum(model.dof_damping * qdot**2))
