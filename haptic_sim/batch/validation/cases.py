"""The cross-validation cases of ``haptic-sim validate``: each a scenario that runs on both
plants, the MuJoCo one and the analytic one (``device.backend``), and the headline metrics
compared between them, each with its absolute floor.

A metric agrees when the two values differ by at most REL_TOL of the MuJoCo value or by
its floor, whichever is larger: the floors are for figures that are numerically tiny on
their task (an x/y force error of 1e-3 N on a z-axis task), where a relative difference
measures round-off, not the model. Each floor is stated on the page.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from haptic_sim.config.scenario import full_controller_overrides

#: the agreement asked of every headline metric
REL_TOL = 0.01


@dataclass(frozen=True)
class Metric:
    """A headline metric: its key in metrics.json (a list metric is compared entry by entry,
    named by ``entries``, or motor 1, 2, ... where None), a label, its unit and its absolute
    floor in that unit."""

    key: str
    label: str
    unit: str
    floor: float
    why: str  #: the floor's reason, printed on the page
    entries: tuple[str, ...] | None = None


def _force(key: str, label: str) -> Metric:
    return Metric(key, label, "N", 0.01, "1/4000 of the 40 N the thesis scenarios reach")


def _torque(key: str, label: str) -> Metric:
    return Metric(key, label, "N·m", 1e-4, "1/3000 of the smallest nominal torque, 0.311 N·m")

_HI = (
    _force("force_error_rms_N.norm", "force error RMS"),
    _force("force_error_max_N.norm", "force error max"),
    _force("force_measured_rms_N.norm", "force measured RMS"),
    _torque("motor_torque_rms_Nm", "torque RMS"),
    Metric("ict_min", "ICT min", "", 1e-3, "a thousandth of the index's range 0..1"),
    Metric("theta_m_range_deg", "theta_m range", "deg", 0.01, "the median base's range to a hundredth of a degree",
           ("min", "max")),
)
_SLOTH = (
    Metric("tracking_error_max_m", "tracking error max", "m", 1e-6, "twice the encoder's 0.6 µm at the carriage"),
    Metric("tracking_error_rms_m", "tracking error RMS", "m", 1e-6, "twice the encoder's 0.6 µm at the carriage"),
    Metric("motor_torque_rms_Nm", "torque RMS", "N·m", 1e-3, "1/1000 of the motor's 1.27 N·m continuous rating"),
    Metric("motor_torque_max_Nm", "torque peak", "N·m", 1e-3, "1/1000 of the motor's 1.27 N·m continuous rating"),
    Metric("motor_speed_max_rpm", "speed peak", "rpm", 1.0, "1/6000 of the motor's maximum speed"),
)
_ONE_DOF = (
    _force("force_desired_max_N.norm", "wall force max"),
    _torque("motor_torque_rms_Nm", "torque RMS"),
    _torque("motor_torque_max_Nm", "torque max"),
    Metric("motor_speed_max_rpm", "speed max", "rpm", 0.1, "0.1 rpm"),
)
_TELEOP = (
    Metric("position_error_free_m.max", "master-slave error max", "m", 1e-5, "a hundredth of a millimetre"),
    Metric("position_error_free_m.rms", "master-slave error RMS", "m", 1e-5, "a hundredth of a millimetre"),
    _force("felt_force_free_max_N", "force felt max"),
)
METRICS = {"haptic_interface": _HI, "sloth": _SLOTH, "one_dof": _ONE_DOF, "teleop": _TELEOP}


@dataclass(frozen=True)
class Explanation:
    """Why a case's metrics differ between the plants, as a probe the command runs: the
    case again with ``reference`` overrides on the MuJoCo side (e.g. without what the minimal
    model does not carry) and ``other`` on the analytic side (none: its own run). A row
    outside the tolerance is explained where the probe's two values agree within it;
    ``right`` says which simulator is right."""

    cause: str
    right: str
    reference: tuple[str, ...] = ()
    other: tuple[str, ...] = ()


@dataclass(frozen=True)
class Case:
    """One row group of the page: a scenario file (relative to scenarios/) with overrides,
    its device's metrics, what it is, and the explanation of its differences, if any."""

    name: str
    file: str
    device: str
    what: str
    overrides: tuple[str, ...] = field(default_factory=tuple)
    explanation: Explanation | None = None

    @property
    def metrics(self) -> tuple[Metric, ...]:
        return METRICS[self.device]


_FULL = tuple(full_controller_overrides())

#: the MJCF's pin friction (models/haptic_interface/README.md), which the minimal model does not carry
PIN_FRICTION = Explanation(
    "the MJCF's pin friction (frictionloss 0.002 N·m and damping 0.0005 N·m·s/rad at every passive pin), which "
    "the minimal model of ch. 5 does not carry",
    "MuJoCo, for the device with its pins: the end-effector is held, so the friction is a visible share of "
    "the small torques and forces of self-motion",
    ("device.overrides.frictionloss=0", "device.overrides.damping=0"))
_THESIS = ("spring_traj1", "spring_traj2", "damper_traj4", "obstacle_traj3_v005", "obstacle_traj3_v010", "transparency")

#: a maximum set by the resolvers' quantisation, not by the plant
QUANTISATION = Explanation(
    "the maximum sits on a sample-to-sample ripple of a few hundredths of a newton that the 16-bit resolvers' "
    "quantisation puts on the force error, whose phase the two plants' round-off moves",
    "neither: the two agree on the ripple's envelope, and without the quantisation on its maximum",
    ("sensors.resolver_bits=24",), ("sensors.resolver_bits=24",))
_THESIS_EXPLANATIONS = {"damper_traj4": QUANTISATION}

CASES: tuple[Case, ...] = (
    *(Case(n, f"thesis/{n}.yaml", "haptic_interface", "thesis §8.3, full controller", _FULL,
           _THESIS_EXPLANATIONS.get(n)) for n in _THESIS),
    Case("method9_ict", "method9_ict.yaml", "haptic_interface", "§4.8 with the end-effector held, G1 = 0",
         explanation=PIN_FRICTION),
    Case("method9_torque", "method9_torque.yaml", "haptic_interface", "§4.8 with the end-effector held, G1 = 1",
         explanation=PIN_FRICTION),
    Case("spring_traj1 K = 660", "thesis/spring_traj1.yaml", "haptic_interface",
         "held-out: twice the spring's stiffness", (*_FULL, "environment.K=660.0")),
    Case("spring_traj2 K_T = 1000", "thesis/spring_traj2.yaml", "haptic_interface",
         "held-out: half the hand's contact stiffness", (*_FULL, "operator.K_T=1000.0")),
    Case("transparency + 50 g", "thesis/transparency.yaml", "haptic_interface",
         "held-out: a 50 g payload the controller does not know", (*_FULL, "device.overrides.payload_mass_kg=0.05")),
    Case("sloth_pick_place", "sloth/pick_place.yaml", "sloth", "§2.1 duty, computed torque"),
    Case("sloth_pick_place + 0.5 kg", "sloth/pick_place.yaml", "sloth",
         "held-out: a 0.5 kg payload the controller does not know", ("device.overrides.payload_mass_kg=0.5",)),
    Case("sloth_pick_place lead 50 mm", "sloth/pick_place.yaml", "sloth", "held-out: another screw lead",
         ("device.overrides.lead=0.05",)),
    Case("sloth_pick_place_cartesian_impedance", "sloth/pick_place_cartesian_impedance.yaml", "sloth",
         "the duty under Cartesian impedance"),
    Case("one_dof_wall", "one_dof/wall.yaml", "one_dof", "sampled virtual wall, 3000 N/m"),
    Case("teleop_free_motion", "teleop/free_motion.yaml", "teleop",
         "teleoperation in free motion: the master on either plant, the slave in MuJoCo"),
)

#: the two plants compared: (label, the overrides that select it; none: the default, device.backend: mujoco)
SIDES = (("MuJoCo", ()), ("analytic", ("device.backend=analytic",)))



def select(names) -> tuple[Case, ...]:
    """The cases of ``names`` (all: None); an unknown name is a ValueError naming the known ones."""
    if not names:
        return CASES
    known = {c.name: c for c in CASES}
    bad = [n for n in names if n not in known]
    if bad:
        raise ValueError(f"--case: unknown {', '.join(map(repr, bad))}; known: {', '.join(known)}")
    return tuple(known[n] for n in names)
