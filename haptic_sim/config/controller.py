"""Scenario section ``controller``: the controller types and their parameters, one spec per
type joined in a discriminated union on ``type``, and the registry of the types
(:data:`CONTROLLERS`: the device each drives, each device's default). The impedance
controller of the thesis (§8.1, eq. 8.2) drives the haptic interface, the virtual wall the
1-DOF rig, three position controllers the S.L.O.T.H.; ``passive`` runs on any device."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Annotated, Literal, Union, get_args

from pydantic import BeforeValidator, Discriminator, Field, Tag, model_validator

from haptic_sim.config.base import StrictModel
from haptic_sim.config.operator import TrajectorySpec
from haptic_sim.controllers.terms import ADDED_TERMS, BY_NAME


#: the impedance controller's type before it was named for what it is; still accepted
IMPEDANCE_ALIAS = "impedance_baseline"


def _impedance_alias(v):
    return "impedance" if v == IMPEDANCE_ALIAS else v


def _switch(term: str, what: str) -> str:
    """The description of the switch of a term of eq. 8.2 (haptic_sim.controllers.terms)."""
    t = BY_NAME[term]
    return f"{t.name} ({t.label}, {t.section}): {what}"


class InternalMotionSpec(StrictModel):
    """Parameters of internal-motion control tau_n (§8.1.6) with method 9 (§4.6, eq. 4.67-4.77);
    ``haptic_sim.controllers.internal_motion`` implements it and says where it departs from the
    thesis. The thesis gives none of these values; the defaults and their reasons are below (the
    one place they are declared), checked on the §4.8 experiment (scenarios/method9_*.yaml)."""

    n_p: int = Field(1024, ge=8, le=65536, multiple_of=2, description="window of end-effector acceleration "
                     "samples (eq. 4.68): 1.024 s at Tc = 1 ms, Delta f = 0.98 Hz, one period of trajectory 1 (1 Hz); "
                     "at most 65536 (65 s at 1 kHz): the sliding DFT costs O(n_p) per sample")
    a_floor: float = Field(0.5, ge=0, description="RMS end-effector acceleration below which a window "
                           "reads as still (centroid weighted by a^2/(a^2 + a_floor^2)), m/s^2: on trajectory 1 "
                           "the axis that does not move reads more than 0.05 m/s^2 of estimation noise centred "
                           "near 100 Hz; the moving axes of the thesis trajectories have RMS 2-7 m/s^2")
    f_cambio: float = Field(10.0, gt=0, description="centroid frequency at which G1 reaches 1 (eq. 4.71), "
                            "Hz: trajectory 1 (1 Hz) reads 2-4 Hz in closed loop (G1 0.1-0.35), trajectory 2 "
                            "(5 Hz) about 5.5 Hz (G1 ~ 0.6)")
    G1: float | None = Field(None, ge=0, le=1, description="fixed G1 (the §4.8 tests impose 0 or 1); null: "
                             "from the spectrum (eq. 4.70-4.72)")
    w4_min: float = Field(0.5, ge=0, lt=1, description="ICT at and below which G2 = 0 (eq. 4.73): "
                          "only the ICT branch acts; with theta_m held at 77.5 deg trajectory 1 reaches 0.45")
    w4_max: float = Field(0.7, gt=0, le=1, description="ICT at and above which G2 = 1 (eq. 4.73)")
    k1: float = Field(1.0, ge=0, description="weight of the high-frequency branch q_ddot_01 (eq. 4.75)")
    k2: float = Field(1.0, ge=0, description="weight of the low-frequency branch q_ddot_02 (eq. 4.75)")
    alpha: float = Field(0.9, ge=0, le=1, description="share of torque minimisation in q_ddot_01 against "
                         "the theta_m spring-damper (eq. 4.76): 0.9 keeps the rest point within 1 deg of the "
                         "holding-torque minimum")
    torque_gradient: Literal["configuration", "acceleration"] = Field(
        "configuration", description="what grad w1 of eq. 4.63 differentiates: 'acceleration' is eq. 4.64 as "
        "printed (d w1/d q_ddot: the acceleration that lowers the torque now; on the self-motion it has no rest "
        "point of its own), 'configuration' the holding torque w.r.t. q (its minimum is a posture that needs "
        "less torque); see controllers/internal_motion.py")
    k01: float = Field(15.0, ge=0, description="gain of -grad w1, torque minimisation (eq. 4.63): rad/s^2 per "
                       "N m/rad ('configuration'; the holding-torque slope is ~0.3 N m/rad at the §4.8 start and "
                       "~0.3 at 77.5 deg), per kg m^2 ('acceleration')")
    k02: float = Field(1.0, ge=0, description="gain of the theta_m spring-damper potential (eq. 4.76)")
    k_molla: float = Field(10.0, ge=0, description="spring of w2 (eq. 4.65), 1/s^2 per unit k02; with "
                           "(1 - alpha) = 0.1 it shifts the rest of the torque branch by ~1 deg from the torque "
                           "minimum")
    r_smorz: float = Field(0.0, ge=0, description="damper of w3 (eq. 4.76), 1/s per unit k02; 0: D_n "
                           "already damps every self-motion")
    theta_m_bar: float = Field(math.radians(77.5), description="rest angle of the spring w2, rad (the mean of "
                               "the 25-130 deg working range, §4.6)")
    k03: float = Field(4.0, ge=0, description="gain of grad w4, ICT maximisation (eq. 4.77). The default "
                       "self-motion is slow, nu ~ s_0/D_n: from the §4.8 start the ICT ascent takes 3.8 s to 95 % (at D_n = 100, "
                       "qdd0_max = 10); "
                       "scenarios/method9_*.yaml take 5x k01, k03, k_molla for the thesis' ~1 s, with which "
                       "trajectory 1 in transparency ratchets the base down (11 N force error by 3 s)")
    D_n: float = Field(300.0, gt=0, description="K_n = D_n H_hat of eq. 8.25: decay rate of the self-motion "
                       "velocity, 1/s (3.3 ms). The task motion of trajectory 1 excites the self-motion, and a "
                       "moving median base raises the inertia the operator feels: measured on transparency with "
                       "the full controller (qdd0_max = 1), max |F_m| 6.2 N at 30 1/s (theta_m 56-81 deg), 0.76 N "
                       "at 300 1/s (77-82 deg), as low as with the theta_m PD instead of tau_n (0.76 N)")
    qdd0_max: float = Field(1.0, gt=0, description="saturation of the null-space acceleration (eq. 4.46), "
                            "rad/s^2: the self-motion never exceeds qdd0_max/D_n = 3.3 mrad/s while the task moves "
                            "(with 10, transparency felt 1.86 N instead of 0.76 N); scenarios/method9_*.yaml, "
                            "where the end-effector is held, take 10 rad/s^2 and D_n = 100 1/s (0.1 rad/s)")
    theta_m_range: tuple[float, float] = Field((math.radians(25.0), math.radians(130.0)),
                                               description="working range of theta_m, rad: §4.6's 25-130 deg, 1 deg "
                                               "inside the crank stops (24, 131 deg; models/haptic_interface/README.md)")
    range_band: float = Field(math.radians(0.5), gt=0, description="band inside either end of theta_m_range over "
                              "which an outward self-motion fades to zero, rad")
    theta_1_range: tuple[float, float] = Field((math.radians(-25.0), math.radians(110.0)),
                                               description="range of the arm angles theta_1i "
                                               "the self-motion keeps to, rad: 5 deg inside the stops at -30 and "
                                               "115 deg")
    theta_1_band: float = Field(math.radians(5.0), gt=0, description="band inside either end of theta_1_range over "
                                "which a self-motion that drives an arm outwards fades to zero, rad")
    k_range: float = Field(2000.0, ge=0, description="spring beyond the ends of theta_m_range, 1/s^2")
    ict_h: float = Field(1e-4, gt=0, description="step of the centred differences along the self-motion "
                         "(eq. 4.44), rad: truncation ~h^2, round-off ~1e-9/h (the closed-form eigenvalues of "
                         "J J^T lose digits where two singular values are equal, as on the z axis)")

    @model_validator(mode="after")
    def _ordered(self):
        if not self.w4_min < self.w4_max:
            raise ValueError(f"need w4_min < w4_max, got {self.w4_min} and {self.w4_max}")
        for name in ("theta_m_range", "theta_1_range"):
            lo, hi = getattr(self, name)
            if not lo < hi:
                raise ValueError(f"{name} must be increasing, got {(lo, hi)}")
        return self


class ImpedanceControllerSpec(StrictModel):
    """Impedance PID on the force error with feedforward and internal-motion control
    (thesis §8.1, Fig. 8.15, eq. 8.7-8.10; §8.1.6).  Further controller types become
    sibling models with their own ``type`` literal, joined in a discriminated union.

    PID(s) = Kp + Ki/s + Kd s / (Tf s + 1) acts on F_d - F_operatore (N in, N out).
    The thesis gives no gains. Defaults, measured on the shipped spring/trajectory-1
    scenario: Kp = 3 and Ki = 100 1/s divide the device's own impedance felt by the
    operator by (1 + PID) (eq. 8.7, 8.10) and remove the static error; the theta_m PD
    (60 N·m/rad, 4 N·m·s/rad) holds the median base at about 3 Hz, zeta ~0.7, on the
    ~0.16 kg·m² reflected at theta_m (rotors through the gear ratios dominate).
    """

    type: Annotated[Literal["impedance"], BeforeValidator(_impedance_alias, json_schema_input_type=Literal[
        "impedance", "impedance_baseline"])] = "impedance"
    Kp: float = Field(3.0, ge=0, description="proportional gain on the force error, 1")
    Ki: float = Field(100.0, ge=0, description="integral gain, 1/s")
    Kd: float = Field(0.0, ge=0, description="derivative gain, s")
    Tf: float = Field(1e-3, gt=0, description="derivative filter time constant, s")
    discretisation: Literal["zoh", "tustin"] = Field("tustin", description="discretisation of the continuous blocks")
    feedforward: bool = Field(True, description="feedforward of F_d in eq. 8.3")
    gravity_compensation: bool = Field(True, description="gravity compensation")
    theta_m_ref: float = Field(math.radians(77.5), ge=math.radians(25.0), le=math.radians(130.0),
                               description="median-base crank angle reference, rad "
                                           "(mean of the 25-130 deg working range)")
    theta_m_Kp: float = Field(60.0, ge=0, description="internal-motion stiffness at theta_m, N·m/rad (about "
                              "3 Hz on the ~0.16 kg·m² reflected at theta_m)")
    theta_m_Kd: float = Field(4.0, ge=0, description="internal-motion damping at theta_m, N·m·s/rad (zeta ~0.7)")
    inverse_dynamics: bool = Field(False, description=_switch("tau_d", "inverse-dynamics feedforward alpha H qdd "
                                   "+ C qd + G "
                                   "on the estimated motion (ch. 5); replaces gravity_compensation when on"))
    inverse_dynamics_inertia: float = Field(
        0.3, ge=0, le=1, description="alpha, the fraction of the device's inertia H qdd that tau_d cancels (not in "
        "the thesis). qdd comes from the eq. 8.30 filter, a few ms late, so cancelling it is positive acceleration "
        "feedback; measured with the full controller at converged physics (docs/results.md, 'Stability margin'): "
        "spring_traj2 goes unstable between alpha = 0.4 and 0.5, so 0.3 keeps a factor of about 1.5")
    force_control: bool = Field(True, description=_switch("tau_f", "the impedance PID with F_d feedforward; "
                                "false: tau_f = 0"))
    disturbance_observer: bool = Field(False, description=_switch("tau_oss", "torque disturbance observer"))
    dob_T_f: float = Field(1e-3, gt=0, description="time constant of the observer's filter Q(s) = 1/(1 + T_f s), s")
    dob_balance: Literal["aligned", "direct"] = Field(
        "aligned", description="how tau_oss balances the model torque of the measured motion against the torque "
        "applied (not in the thesis). 'direct': tau_m of the last sample as it was, the thesis' block diagram; "
        "its inertial part H qdd comes from the eq. 8.30 filter, a few ms late, and the mismatch is fed back: "
        "measured max |F_d - F_m| 37 N on spring_traj2, 40 N on damper_traj4. 'aligned': the applied torque "
        "(minus the model's non-inertial part) passes through the same filter F(s) first: 1.7 and 1.4 N there; "
        "it removes less friction (transparency, 0.05 N·m per pin: 2.23 -> 1.64 N, direct 1.26 N)")
    internal_motion: bool = Field(False, description=_switch("tau_n", "internal-motion control with method 9 "
                                  "(internal_motion_params); false: the theta_m PD above, projected through "
                                  "N = I - J^T (J J^T)^-1 J"))
    internal_motion_params: InternalMotionSpec = Field(default_factory=InternalMotionSpec)
    velocity_filter_hz: float = Field(100.0, gt=0, description="natural frequency of the second-order "
                                      "filter of eq. 8.30 (damping 0.7, Tustin) that estimates dq/dt from the "
                                      "resolvers, Hz (about ten times the control bandwidth, §8.1.8)")


#: the switches of the terms of eq. 8.2 beyond tau_f (Fig. 8.4-8.5), as scenario paths
CONTROLLER_BLOCKS = {t.name: f"controller.{t.switch}" for t in ADDED_TERMS}


def full_controller_overrides() -> list[str]:
    """--set overrides that switch every block of eq. 8.2 on (the thesis' full controller)."""
    return [f"{path}=true" for path in CONTROLLER_BLOCKS.values()]


class PassiveSpec(StrictModel):
    """Controller off: zero current references (the uncontrolled device of eq. 8.6)."""

    type: Literal["passive"]


class VirtualWallSpec(StrictModel):
    """Open-loop impedance display for the 1-DOF rig (controllers/virtual_wall.py): the
    environment's force at the encoder position, velocity by backward difference
    v_k = (x_k - x_{k-1})/Tc, current reference F r / K_t (the textbook sampled wall of
    Colgate and Schenkel 1997 and Gil et al. 2004). No force sensor is used."""

    type: Literal["virtual_wall"]


class SlaveControllerSpec(StrictModel):
    """Fields shared by the S.L.O.T.H. controllers (controllers/slave_base.py): the platform
    reference, the velocity estimate from the encoders. The gains' defaults and their
    reasons: models/sloth/README.md, "Controllers"."""

    reference: TrajectorySpec = Field(description="platform reference P_d(t) from the start pose (home); "
                                      "at run time controller.set_reference() overrides it (teleoperation)")
    velocity_filter_hz: float = Field(200.0, gt=0, description="natural frequency of the eq. 8.30 filter (damping "
                                      "0.7, Tustin) that estimates q' from the encoders, Hz: its 1.1 ms lag is "
                                      "8 % of the 14 ms period of the 12 Hz feedback loop")


class ComputedTorqueSpec(SlaveControllerSpec):
    """Joint-space computed torque (seed 002 §5.1.1): F = M(q) (q''_d + Kd e' + Kp e) + h(q, q'),
    e = q_d - q, with the analytic model of devices/sloth/dynamics.py."""

    type: Literal["computed_torque"]
    Kp: float = Field(11400.0, ge=0, description="omega_n^2 of the error dynamics, 1/s^2 (17 Hz; the sweep "
                      "scenarios/sweeps/sloth_gains_lead.yaml: 0.19 mm of tracking error against 0.30 at 12 Hz)")
    Kd: float = Field(151.0, ge=0, description="2 zeta omega_n, 1/s (zeta = 0.71; zeta = 1 doubles the tracking "
                      "error: Kd times the velocity estimate's 1.1 ms lag reads as an error while the reference "
                      "accelerates)")


class PdGravitySpec(SlaveControllerSpec):
    """PD with gravity compensation (seed 001 §3.4.2, seed 002 §5.2.2): F = Kp e + Kd e' + G(q)."""

    type: Literal["pd_gravity"]
    Kp: float = Field(149000.0, ge=0, description="carriage stiffness, N/m (30 Hz on the 4.2 kg an axis "
                      "feels at home; 12 and 20 Hz leave 38 and 2.5 mm of tracking error on the duty)")
    Kd: float = Field(1580.0, ge=0, description="carriage damping, N·s/m (zeta = 1 on 4.2 kg)")


class CartesianImpedanceSpec(SlaveControllerSpec):
    """Cartesian impedance (the family of eq. 8.2): F = M(q) J^-1 (P''_d - J' q') + h(q, q')
    + J^T [K (P_d - P) + B (P'_d - P') + F_env], P and P' from the encoders through the
    analytic model, F_env the scenario's virtual environment at P."""

    type: Literal["cartesian_impedance"]
    K: float = Field(60000.0, ge=0, description="Cartesian stiffness, N/m: 11 Hz along z on the 12.2 kg the "
                     "platform shows vertically at home, 26 Hz horizontally on 2.2 kg")
    B: float = Field(1200.0, ge=0, description="Cartesian damping, N·s/m (zeta 0.7 along z, 1.7 horizontally)")
    inverse_dynamics: bool = Field(True, description="the M J^-1 (P''_d - J' q') + h feedforward; false: "
                                   "gravity compensation G(q) only")


def _controller_tag(v):
    """The controller's type, the old name of the impedance controller read as its own."""
    tag = v.get("type") if isinstance(v, dict) else getattr(v, "type", None)
    return _impedance_alias(tag)


@dataclass(frozen=True)
class ControllerKind:
    """What the scenario knows of a controller type besides its spec."""

    spec: type[StrictModel]
    #: the device it drives; None: any
    device: str | None = None
    #: the device's default controller: a ``controller:`` block without ``type`` (or none) is it
    default: bool = False
    #: it renders a virtual environment's force F_d (the dm_env action "force" replaces it)
    renders_force: bool = False


def _type_of(spec: type[StrictModel]) -> str:
    """The value of the spec's ``type`` literal: the controller type's one spelling."""
    return get_args(spec.model_fields["type"].annotation)[0]


#: every controller type, by the ``type`` of its spec (the order of the schema's union)
CONTROLLERS = {_type_of(k.spec): k for k in (
    ControllerKind(ImpedanceControllerSpec, "haptic_interface", default=True, renders_force=True),
    ControllerKind(PassiveSpec),
    ControllerKind(VirtualWallSpec, "one_dof", default=True, renders_force=True),
    ControllerKind(ComputedTorqueSpec, "sloth", default=True),
    ControllerKind(PdGravitySpec, "sloth"),
    ControllerKind(CartesianImpedanceSpec, "sloth"))}

ControllerSpec = Annotated[Union[tuple(Annotated[k.spec, Tag(t)] for t, k in CONTROLLERS.items())],
                           Discriminator(_controller_tag)]

#: controller types that need a particular device (the others run on any)
CONTROLLER_DEVICE = {t: k.device for t, k in CONTROLLERS.items() if k.device is not None}
#: each device's default controller type
DEFAULT_CONTROLLER = {k.device: t for t, k in CONTROLLERS.items() if k.default}
#: the controller types that render a virtual environment's force F_d
FORCE_CONTROLLERS = tuple(t for t, k in CONTROLLERS.items() if k.renders_force)
