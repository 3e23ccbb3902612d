"""The ``teleop`` section of a scenario: the master (the scenario's device, operator
and controller) drives the S.L.O.T.H. slave over a delayed channel. docs/teleop.md explains
each choice; the defaults below give their reasons.

The master is the scenario's haptic interface with its impedance controller; its virtual
environment must be ``none``: the force it renders comes from the coupling.
"""
from __future__ import annotations

from typing import Literal

from pydantic import Field

from haptic_sim.config.base import StrictModel
from haptic_sim.config.vectors import Vec3


class ChannelSpec(StrictModel):
    """Both directions of the channel (haptic_sim/teleop/channel.py, eq. C.1), sampled at the
    controllers' rate Tc: each direction has its own seeded random stream."""

    delay_s: float = Field(0.0, ge=0, le=5.0, description="constant one-way delay T of each direction, s "
                           "(rounded to whole controller periods)")
    delay_back_s: float | None = Field(None, ge=0, le=5.0, description="slave -> master one-way delay, s; "
                                       "null: delay_s (a symmetric channel)")
    jitter_s: float = Field(0.0, ge=0, le=1.0, description="jitter added to each packet's delay, s (uniform: "
                            "U[0, jitter_s]; exponential: mean jitter_s); a packet overtaken is dropped")
    jitter: Literal["uniform", "exponential"] = Field("uniform", description="distribution of the jitter")
    loss: float = Field(0.0, ge=0, lt=1, description="probability that a packet is lost (the receiver holds "
                        "the last packet it got)")


class MappingSpec(StrictModel):
    """Master -> slave coordinates: x_s = offset + scale x_m (frame O of each device, m); the
    slave's forces reach the master multiplied by force_scale."""

    scale: float = Field(1.0, gt=0, description="slave displacement per master displacement (1:1, the "
                         "thesis' design, §2.2)")
    offset: Vec3 | None = Field(None, description="slave point for the master's origin, m; null: the "
                                "offset of the two workspaces' centres, slave home (0, 0, 0.380) m minus scale "
                                "x master P0 (0, 0, 0.511) m at the 'work' keyframe = (0, 0, -0.131) m")
    force_scale: float = Field(1.0, gt=0, description="master force per slave force (position-force)")


class CouplingSpec(StrictModel):
    """Gains of the coupling law L.1 (haptic_sim/teleop/coupling.py),
    F = K (x_r - x) + B (v_r - v) - B_local v, with (x_r, v_r) the other side's received
    position and velocity and B_local = B_master or B_slave. Position-position: both sides
    (PD-PD, the P+d form of Nuno et al. 2008 with B = 0); position-force: the slave's servo to
    the master's position (B_master unused).

    K = 1500 N/m is below the operator's grasp stiffness K_T = 2000 N/m, so that the
    position-force contact loop (hand -> master -> slave servo -> block -> master) has a loop
    gain below 1 at low frequency; with the slave's 2.2 kg (x, y) and 12.2 kg (z) at the
    platform it gives 4.2 Hz and 1.8 Hz. B_slave = 150 N s/m damps the slave's z at zeta = 0.55
    on its own velocity: in contact the slave stands still, so the operator does not feel it
    (measured, docs/teleop.md: damping on the velocity error B (v_r - v) is felt at the master
    through the loop's few ms of lag as a negative mass, B tau; B = 50 N s/m already makes the
    position-force contact bounce at zero delay). B_master = 20 N s/m: Nuno et al.'s bound for the
    position-position coupling, 4 B_master B_slave > 2 T^2 K^2, is then T < sqrt(2 B_master
    B_slave) / K = 52 ms one way."""

    K: float = Field(1500.0, ge=0, description="coupling stiffness, N/m")
    B: float = Field(0.0, ge=0, description="damping on the velocity difference v_r - v, N s/m")
    B_master: float = Field(20.0, ge=0, description="damping on the master's own velocity (position-position), N s/m")
    B_slave: float = Field(150.0, ge=0, description="damping on the slave's own velocity, N s/m")


class StabiliserSpec(StrictModel):
    """The stabiliser of the delayed channel (haptic_sim/teleop/stabiliser.py): the time-domain
    passivity observer and controller (Ryu, Artigas & Preusche 2010) at both ports."""

    type: Literal["none", "tdpa"] = Field("none", description="none: the bare coupling; tdpa: passivity "
                                          "observer and controller at the master and slave ports")
    max_damping: float = Field(2000.0, gt=0, description="cap of the controller's series damper alpha at an "
                               "impedance port (the master; the slave in position-position), N s/m: "
                               "a 1 mm/s hand speed then meets at most 2 N more")
    max_admittance: float = Field(0.01, gt=0, description="cap of the controller's parallel admittance beta at "
                                  "the admittance port (the position-force slave), m/(N s): 10 N at the wrist "
                                  "slow the slave's reference by at most 0.1 m/s")
    drift_correction_per_s: float = Field(0.0, ge=0, le=100.0, description="position-force: the rate at which the "
                                          "admittance port asks its reference's drift back, 1/s (the flow asked of "
                                          "the passivity controller is v_m - rate x drift, and what it lets through "
                                          "is what the energy received allows; Artigas et al. 2011); 0: off")


class BlockSpec(StrictModel):
    """The rigid block the slave's probe touches (MuJoCo box geom, frictionless contact)."""

    center: Vec3 = Field((0.0, 0.0, 0.242), description="centre of the box, slave frame O, m")
    half_size: Vec3 = Field((0.08, 0.08, 0.03), description="half sizes, m (top at 0.272 m: 30 mm below "
                            "the probe tip, 0.302 m, at home)")
    solref: tuple[float, float] = Field((0.01, 1.0), description="contact solref (time constant s, damping "
                                        "ratio): critically damped; 0.01 s gives about 2e5 N/m on the slave's 12 kg (docs/teleop.md measures "
                                        "the stiffness it gives")
    solimp: tuple[float, float, float, float, float] = Field(
        (0.99, 0.999, 0.001, 0.5, 2.0), description="contact solimp: impedance 0.99 -> 0.999 over 1 mm of "
        "penetration (a stiff contact)")


class SlaveSpec(StrictModel):
    """The S.L.O.T.H. with a probe under its platform, a force sensor at the wrist (where the probe
    meets the platform) and the block (haptic_sim/teleop/slave.py)."""

    probe_length_m: float = Field(0.070, gt=0, le=0.3, description="wrist to probe tip, m")
    probe_radius_m: float = Field(0.008, gt=0, description="radius of the probe's spherical tip, m")
    probe_mass_kg: float = Field(0.050, gt=0, description="probe mass (below the wrist sensor), kg")
    block: BlockSpec = Field(default_factory=BlockSpec)
    encoder_bits: int = Field(16, ge=8, le=24, description="motor encoder resolution per revolution, bits")
    force_noise_std_N: float = Field(0.0, ge=0, description="wrist force sensor white noise per axis, N")
    force_bandwidth_hz: float | None = Field(None, gt=0, description="wrist force sensor bandwidth, Hz; null: ideal")
    velocity_filter_hz: float = Field(100.0, gt=0, description="the slave's velocity estimate: the second-order "
                                      "filter of eq. 8.30 (damping 0.7) on its encoder positions, Hz (the master's value, so "
                                      "that both sides estimate velocity with the same lag)")


class TeleopSpec(StrictModel):
    """Master-slave teleoperation: the scenario's device is the master, this section the rest."""

    architecture: Literal["position_force", "position_position"] = Field(
        "position_force", description="position_force: the slave's servo tracks the master, the master renders "
        "the slave's measured contact force; position_position: PD-PD coupling on both sides")
    mapping: MappingSpec = Field(default_factory=MappingSpec)
    channel: ChannelSpec = Field(default_factory=ChannelSpec)
    coupling: CouplingSpec = Field(default_factory=CouplingSpec)
    stabiliser: StabiliserSpec = Field(default_factory=StabiliserSpec)
    slave: SlaveSpec = Field(default_factory=SlaveSpec)
    contact_threshold_N: float = Field(1.0, gt=0, description="|F_contact| above this counts as in contact "
                                       "(the metrics' contact phase), N")
