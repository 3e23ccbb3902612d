"""The coupling laws of the two architectures and the master -> slave mapping.

Mapping (MappingSpec): a master point x_m (frame O of the haptic interface) is the slave point

    x_s = o + s x_m,   velocities v_s = s v_m,   forces F_m = k_f F_s                (M.1)

with o the offset of the two workspaces (by default slave home minus s times master P0).

Both sides run the same law on what they have, their own estimate (x, v) and the other
side's received (x_r, v_r), all in the slave's coordinates (the master maps before sending):

    F = K (x_r - x) + B (v_r - v) - B_local v                                       (L.1)

(B_local: B_master on the master, B_slave on the slave)
- position-position (PD-PD): L.1 on the master (the force its impedance controller renders
  to the hand, mapped back by M.1) and on the slave (the force on its platform);
- position-force: L.1 on the slave only (its servo to the master's position); the master
  renders the slave's measured contact force, F_d = k_f F_e (F_e: the force the block
  applies on the probe, so that the hand feels what the probe feels).

With the stabiliser (StabiliserSpec type tdpa) the passivity controller of
haptic_sim/teleop/stabiliser.py sits at each port: the master's rendered force and the
PD-PD slave's force are impedance ports (a series damper on the side's velocity); the
position-force slave is an admittance port (its reference velocity is slowed along the
contact force, the reference position integrating the change: the slave may drift from
the master while the controller acts, the price of passivity). With
``drift_correction_per_s`` = c > 0 the port asks for the flow that returns the drift d,

    v_asked = v_m - c d,   d(k+1) = d(k) + Tc (v_out - v_m)                          (L.2)

and its passivity controller lets through what the energy received allows (the drift
compensation of Artigas, Ryu & Preusche 2011, in its simplest form: the correction is an
ordinary output of the port, so S.3 still holds).
"""
from __future__ import annotations

import numpy as np

from .stabiliser import PassivityPort


class Mapping:
    """M.1 with the scenario's MappingSpec and the master's P0 (for the default offset)."""

    def __init__(self, spec, P0_master, home_slave):
        self.s, self.k_f = spec.scale, spec.force_scale
        self.o = (np.asarray(home_slave, float) - self.s * np.asarray(P0_master, float) if spec.offset is None
                  else np.asarray(spec.offset, float))

    def to_slave(self, x_m):
        return self.o + self.s * np.asarray(x_m, float)

    def to_master(self, x_s):
        return (np.asarray(x_s, float) - self.o) / self.s


class MasterCoupling:
    """The master's side, an environment of its impedance controller (desired_force(x, v) is
    called with the controller's own estimate of the knob). ``received`` is set by the loop
    each sample: the slave's packet (x_s, v_s, F_e, E_in) in slave coordinates."""

    def __init__(self, teleop, mapping: Mapping, Tc: float):
        self.arch = teleop.architecture
        c = teleop.coupling
        self.K, self.B, self.B_local = c.K, c.B, c.B_master
        self.map = mapping
        st = teleop.stabiliser
        self.port = PassivityPort(Tc, "impedance", max_gain=st.max_damping) if st.type == "tdpa" else None
        self.x_s = self.v_s = self.F_e = None
        self.E_in_remote = 0.0
        self.x = np.zeros(3)  # the master's own estimate, in master coordinates
        self.v = np.zeros(3)
        self.F = np.zeros(3)  # the force rendered (the controller's F_d)
        self.F_raw = np.zeros(3)  # before the passivity controller

    def receive(self, packet: np.ndarray) -> None:
        self.x_s, self.v_s, self.F_e, self.E_in_remote = packet[0:3], packet[3:6], packet[6:9], float(packet[9])

    def desired_force(self, x, v) -> np.ndarray:
        self.x[:], self.v[:] = x, v
        m = self.map
        if self.arch == "position_force":
            F = m.k_f * self.F_e
        else:  # L.1 in slave coordinates, the force mapped back to the master (power-consistent: F_m = s F_s)
            xs_m, vs_m = m.to_slave(x), m.s * np.asarray(v, float)
            F = m.s * (self.K * (self.x_s - xs_m) + self.B * (self.v_s - vs_m) - self.B_local * vs_m)
        self.F_raw = np.array(F, float)
        if self.port is not None:
            F = self.port.step(F, v, self.E_in_remote)
        self.F = np.array(F, float)
        return self.F

    def packet(self) -> np.ndarray:
        """What the master sends: its position and velocity in slave coordinates, and E_in."""
        m = self.map
        E_in = self.port.E_in if self.port is not None else 0.0
        return np.concatenate((m.to_slave(self.x), m.s * self.v, [E_in]))


class SlaveCoupling:
    """The slave's side. Each sample, :meth:`prepare` turns the master's packet (x_m, v_m, E_in,
    in slave coordinates) and the measured contact force into the reference (x_r, v_r) the
    slave's Cartesian impedance controller (controllers/cartesian_impedance.py, K and B of L.1,
    gravity compensated) tracks; the controller then calls :meth:`desired_force` (this object is
    its environment) with its own estimate (P, P') for the rest of L.1: the local damping
    -B_slave P', the passivity controller's change of the force (position-position) and the
    probe's weight (a known tool load)."""

    def __init__(self, teleop, Tc: float, tool_weight):
        self.arch = teleop.architecture
        c = teleop.coupling
        self.K, self.B, self.B_local = c.K, c.B, c.B_slave
        self.Tc = Tc
        self.tool_weight = np.asarray(tool_weight, float)
        st = teleop.stabiliser
        self.port = None
        if st.type == "tdpa":
            self.port = (PassivityPort(Tc, "admittance", max_gain=st.max_admittance) if self.arch == "position_force"
                         else PassivityPort(Tc, "impedance", max_gain=st.max_damping))
        self.drift = np.zeros(3)  # the admittance controller's shift of the reference [m]
        self.drift_rate = st.drift_correction_per_s  # c of L.2 [1/s]
        self.x_r, self.v_r = np.zeros(3), np.zeros(3)
        self.E_in_remote = 0.0
        self.F = np.zeros(3)  # L.1 on the platform (after the passivity controller)

    def prepare(self, packet, F_e) -> tuple[np.ndarray, np.ndarray]:
        """The reference (x_r, v_r) for this sample."""
        x_m, v_r = np.asarray(packet[0:3], float), np.asarray(packet[3:6], float)
        self.E_in_remote = float(packet[6])
        if self.port is not None and self.arch == "position_force":
            # the port outputs the motion v_r against the effort -F_e it applies on the block;
            # the flow asked of it returns the drift (L.2, c = 0: none)
            v_new = self.port.step(-np.asarray(F_e, float), v_r - self.drift_rate * self.drift, self.E_in_remote)
            self.drift += (v_new - v_r) * self.Tc
            v_r = v_new
        self.x_r, self.v_r = x_m + self.drift, v_r
        return self.x_r, self.v_r

    def desired_force(self, x, v) -> np.ndarray:
        """What the controller adds to K (x_r - x) + B (v_r - v) (module docstring)."""
        v = np.asarray(v, float)
        spring = self.K * (self.x_r - x) + self.B * (self.v_r - v)
        F = spring - self.B_local * v
        if self.port is not None and self.arch == "position_position":
            F = self.port.step(F, v, self.E_in_remote)
        self.F = np.asarray(F, float)
        return self.F - spring + self.tool_weight

    def E_in(self) -> float:
        return self.port.E_in if self.port is not None else 0.0
