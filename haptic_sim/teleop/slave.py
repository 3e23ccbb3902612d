"""The teleoperation slave's plant: the S.L.O.T.H. (haptic_sim/devices/sloth, its MjSpec) with a
probe under the platform, a 3-axis force sensor at the wrist and a rigid block.

Built with MuJoCo's model-editing API on the robot's own spec (``sloth.mjcf.build_spec``):

- body ``probe``, welded to ``platform`` (no joint), origin at the platform site (the wrist);
  a rod and a spherical tip ``probe_tip`` at probe_length below it; the only geom of the
  robot that collides;
- site ``wrist`` at the probe's origin and a MuJoCo ``force`` sensor ``wrist_force`` on it:
  the force the platform applies on the probe (probe frame = world frame: the platform only
  translates), i.e. the contact force on the probe plus the probe's weight and inertia;
- geom ``block`` (a box in the world) with the contact's solref/solimp of the scenario
  (frictionless, condim 1: the comparison of forces is along the normal).

The contact force is what the block applies on the probe, F_e = -(wrist reading) + m_probe g
(+ m_probe a, small), tared at t = 0 by the sensor's reset.
"""
from __future__ import annotations

import mujoco
import numpy as np

from haptic_sim import signals as S
from haptic_sim.devices.simulated import JointSignals, SimulatedDevice
from haptic_sim.devices.sloth import mjcf as sloth_mjcf
from haptic_sim.devices.sloth.params import DEFAULT as SLOTH
from haptic_sim.devices.sloth.plant import Indices, tilt
from haptic_sim.engine.motors import BANDWIDTH_HZ

#: MuJoCo contact settings shared by the probe tip and the block
CONDIM = 1


def build_spec(slave_spec, p=SLOTH) -> mujoco.MjSpec:
    """The S.L.O.T.H. spec with the probe, the wrist sensor and the block (module docstring)."""
    spec = sloth_mjcf.build_spec(p)
    b = slave_spec.block
    platform = spec.body("platform")
    probe = platform.add_body(name="probe", pos=[0, 0, 0])
    L, r = slave_spec.probe_length_m, slave_spec.probe_radius_m
    probe.add_site(name="wrist", pos=[0, 0, 0], size=[0.006, 0, 0])
    probe.add_geom(name="probe_rod", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.004, (L - r) / 2, 0],
                   pos=[0, 0, -(L - r) / 2], rgba=[0.3, 0.3, 0.3, 1], mass=0.0, contype=0, conaffinity=0)
    probe.add_geom(name="probe_tip", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[r, 0, 0], pos=[0, 0, -L],
                   rgba=[0.9, 0.1, 0.1, 1], mass=0.0, contype=1, conaffinity=1, condim=CONDIM,
                   solref=list(b.solref), solimp=list(b.solimp))
    probe.mass = slave_spec.probe_mass_kg
    probe.ipos = [0, 0, -L / 2]
    probe.inertia = [1e-5, 1e-5, 1e-6]
    probe.explicitinertial = True
    spec.worldbody.add_geom(name="block", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(b.half_size), pos=list(b.center),
                            rgba=[0.55, 0.35, 0.2, 1], contype=1, conaffinity=1, condim=CONDIM,
                            solref=list(b.solref), solimp=list(b.solimp))
    spec.add_sensor(name="wrist_force", type=mujoco.mjtSensor.mjSENS_FORCE, objtype=mujoco.mjtObj.mjOBJ_SITE,
                    objname="wrist")
    # the keyframe of the bare robot has the robot's qpos (the block adds no dof)
    return spec


class SlavePlant(SimulatedDevice):
    """The slave as a device of the co-simulation loop (haptic_sim.devices.simulated): the
    S.L.O.T.H.'s motors and encoders (as haptic_sim.devices.sloth.simulated), no knob and no
    knob force sensor (nobody holds the slave); besides, for the teleoperation loop, the wrist
    sensor, the true contact force (for the metrics only) and the probe tip. Log columns: the
    platform tilt. Constraint check: the closure gap of the six rods."""

    columns = (S.TILT.column(),)

    def __init__(self, slave_spec, dt: float, p=SLOTH):
        self.params = self.p = p
        spec = build_spec(slave_spec, p)
        self.model = m = spec.compile()
        m.opt.timestep = dt
        self.data = d = mujoco.MjData(m)
        mujoco.mj_resetDataKeyframe(m, d, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "home"))
        mujoco.mj_forward(m, d)
        self.idx = idx = Indices(m)
        self.motors = [p.motor] * 3
        self.current_bandwidth_hz = [BANDWIDTH_HZ] * 3
        self.motor_joints = JointSignals(d, idx.motor_q, idx.motor_dq)
        self.knob_joints = JointSignals(d, idx.P + np.arange(3), idx.V + np.arange(3))  # the platform
        self.gap_rows = idx.connect_rows  # the six rods' closures
        self.tip_offset = np.array([0.0, 0.0, -slave_spec.probe_length_m])
        sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, "wrist_force")
        adr = int(m.sensor_adr[sid])
        self._wrist = d.sensordata[adr:adr + 3]
        self.block_geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "block")
        self.tip_geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "probe_tip")
        self._cf = np.zeros(6)
        self._tilt = np.zeros(1)

    def values(self) -> np.ndarray:
        self._tilt[0] = tilt(self.data, self.idx)
        return self._tilt

    def settle_readings(self) -> None:
        """Bring the sensors and contacts to the current state (once per sample, before
        :meth:`wrist_force` and :meth:`contact_force`). mj_step leaves ``sensordata`` of the
        state at the *start* of its last step, t - dt (it runs mj_forward, then integrates):
        read as is, the wrist sensor lags the sample by one physics step, a lag that depends
        on dt (at the impact it decides at which sample the contact is first seen, and the
        passivity controller's energies of the contact scenario moved by 30 % between dt =
        0.5 and 0.25 ms). mj_forward recomputes them at t; it writes neither the state nor
        the solver's warm start (qacc_warmstart is set by the integrator), so the trajectory
        is unchanged to the bit."""
        mujoco.mj_forward(self.model, self.data)

    def wrist_force(self) -> np.ndarray:
        """The force the platform applies on the probe [N], world frame (the platform does not
        rotate: its tilt is logged), at the state of the last :meth:`settle_readings`."""
        return self._wrist

    def contact_force(self) -> np.ndarray:
        """The true force the block applies on the probe [N] (sum of the tip's contacts, for the
        metrics; the controller uses the wrist sensor), at the state of the last
        :meth:`settle_readings`."""
        m, d = self.model, self.data
        F = np.zeros(3)
        for i in range(d.ncon):
            c = d.contact[i]
            if {int(c.geom1), int(c.geom2)} != {self.block_geom, self.tip_geom}:
                continue
            mujoco.mj_contactForce(m, d, i, self._cf)
            f = c.frame.reshape(3, 3).T @ self._cf[:3]  # contact frame -> world: force on geom2
            F += f if int(c.geom2) == self.tip_geom else -f
        return F
