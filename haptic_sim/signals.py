"""The log schema: every signal a run logs, with its unit, its shape and what it is.

A signal is logged as one column, or one per axis or per index; the column's name is the
signal's template filled in, ending in the signal's SI unit (:data:`UNIT_SUFFIX`):

- a scalar: ``t_s``, ``eq_gap_m``; a dimensionless one has no suffix (``ict``);
- per axis of the frame O, ``{a}`` = x, y, z (:data:`AXES`): ``F_m_x_N``;
- per index, ``{k}`` = 1..n (a motor in actuator order, a Delta chain, a carriage): ``tau_m_1_Nm``.

A teleoperation run logs the slave's plant and controller columns with the prefix
:data:`SLAVE_PREFIX` (``s_P_x_m``) beside the master's and its own (:data:`TELEOP`).

The loop's log (``cosim.plant_columns``), the devices' and the controllers' columns, the
metrics, the recording's entities and panels, report.png, the FMU's variables and the
dm_env observation read their names here. Pure Python that imports nothing: every layer
may read it.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from functools import lru_cache
from typing import NamedTuple

AXES = ("x", "y", "z")
"""The axes of the frame O, in the order of every per-axis signal."""
SLAVE_PREFIX = "s_"
"""The prefix of the slave's columns in a teleoperation run's log."""
UNIT_SUFFIX = {
    "1": "", "s": "_s", "ms": "_ms", "µs": "_us", "m": "_m", "m/s": "_m_s", "rad": "_rad", "rad/s": "_rad_s",
    "rad/s²": "_rad_s2", "N": "_N", "N m": "_Nm", "A": "_A", "V": "_V", "Hz": "_Hz", "J": "_J",
}
"""SI unit -> the suffix of its columns' names ("1": dimensionless, no suffix)."""
_INDEX = {"{a}": "(?P<index>[xyz])", "{k}": "(?P<index>[1-9][0-9]*)"}


@dataclass(frozen=True)
class Signal:
    """One logged signal: its columns' names (``template``), unit, shape and meaning."""

    template: str  #: the column name, with ``{a}`` for the axis or ``{k}`` for the index if it has one
    unit: str  #: SI unit, a key of :data:`UNIT_SUFFIX`
    meaning: str  #: one line
    entity: str  #: its series' path in a run's recording below ``/signals/``, a template as ``template``
    count: int | None = None  #: how many indices k (None: one per motor of the device)

    @property
    def shape(self) -> str:
        """"x, y, z", "k = 1..n" (per motor), "k = 1..<count>" or "scalar"."""
        if "{a}" in self.template:
            return ", ".join(AXES)
        if "{k}" in self.template:
            return f"k = 1..{'n' if self.count is None else self.count}"
        return "scalar"

    @property
    def array_name(self) -> str:
        """The name of the signal as one array (its template without the index), e.g. ``F_op_N``."""
        return re.sub(r"_?\{[ak]\}", "", self.template)

    @property
    def name(self) -> str:
        """The template without the index and the unit, e.g. ``F_op``, ``tau_f``."""
        return self.array_name.removesuffix(UNIT_SUFFIX[self.unit])

    def column(self, index: str | int | None = None) -> str:
        """The column of one axis or index (none for a scalar): ``F_m.column("x")`` is ``F_m_x_N``."""
        return self.template.format(a=index, k=index)

    def indices(self, n: int | None = None) -> tuple:
        """The axes, or the indices 1..n (``n``: the motors, for a signal of no fixed count)."""
        if "{a}" in self.template:
            return AXES
        if "{k}" in self.template:
            n = self.count if n is None else n
            if n is None:
                raise ValueError(f"{self.template}: one column per motor; give the number of motors")
            return tuple(range(1, n + 1))
        return (None,)

    def columns(self, n: int | None = None) -> tuple[str, ...]:
        """Every column of the signal, in order (``n``: as :meth:`indices`)."""
        return tuple(self.column(i) for i in self.indices(n))

    def path(self, index: str | int | None = None) -> str:
        """The entity path of one column's series: ``/signals/force/measured/x``."""
        return "/signals/" + self.entity.format(a=index, k=index)


# ---- the loop: time, the hand, the plant, per sample (cosim.plant_columns) ----------------------
T = Signal("t_s", "s", "time of the sample, k Tc", "t_s")
X_REF = Signal("x_ref_{a}_m", "m", "the operator's hand reference x_ref(t) (§8.1.5)", "hand/reference/{a}")
P = Signal("P_{a}_m", "m", "the knob's (end effector's, platform's) true position", "end_effector/position/{a}")
F_OP = Signal("F_op_{a}_N", "N", "the hand's force on the knob, K_T (x_ref - P) + R_T (v_ref - V) (eq. 8.6)",
              "force/operator/{a}")
F_M = Signal("F_m_{a}_N", "N", "the force sensor's reading, the force on the operator's hand (NaN without one)",
             "force/measured/{a}")
F_D_TRUE = Signal("F_d_true_{a}_N", "N", "the virtual environment's F_d at the plant's true P and V",
                  "force/desired_true/{a}")
TAU_M = Signal("tau_m_{k}_Nm", "N m", "motor k's torque", "motor/torque/{k}")
I_REF = Signal("i_ref_{k}_A", "A", "motor k's current reference, held (ZOH)", "motor/current_ref/{k}")
I_MOT = Signal("i_{k}_A", "A", "motor k's current (the current loop, eq. 8.28-8.29)", "motor/current/{k}")
V_MOT = Signal("v_{k}_V", "V", "motor k's voltage", "motor/voltage/{k}")
OMEGA_MOT = Signal("omega_mot_{k}_rad_s", "rad/s", "motor k's shaft speed", "motor/speed/{k}")
EQ_GAP = Signal("eq_gap_m", "m", "the largest closure gap of the device's constraints", "constraint/eq_gap")
CONTROLLER_STEP = Signal("controller_step_us", "µs", "the wall time of the controller's step",
                         "timing/controller_step")
F_ERR = Signal("F_err_{a}_N", "N", "the force error F_d - F_m, F_d the controller's (after the run)",
               "force/error/{a}")
F_ERR_TRUE = Signal("F_err_true_{a}_N", "N", "the force error F_d_true - F_m (after the run)",
                    "force/error_true/{a}")
# the readings and the state the interfaces give (the FMU's outputs, dm_env's observation), not logged
THETA_MOT = Signal("theta_mot_{k}_rad", "rad", "motor k's resolver reading", "motor/theta/{k}")
V_KNOB = Signal("V_{a}_m_s", "m/s", "the knob's true velocity", "end_effector/velocity/{a}")

# ---- the devices' own columns (devices/<device>/simulated.py) -----------------------------------
THETA_1 = Signal("theta_1{k}_rad", "rad", "the haptic interface's angle θ1k of Delta chain k (its q)",
                 "joint/theta_1{k}", count=3)
THETA_M = Signal("theta_m_rad", "rad", "the haptic interface's median-base angle θm (its redundant joint)",
                 "joint/theta_m")
ICT = Signal("ict", "1", "the inverse condition number of J (eq. 4.34), after the run", "ict")
Q = Signal("q_{k}_m", "m", "the S.L.O.T.H.'s carriage k height", "q/{k}", count=3)
TILT = Signal("tilt_rad", "rad", "the S.L.O.T.H.'s platform tilt", "tilt_rad")
TRACK_ERR = Signal("track_err_m", "m", "the platform's tracking error |P - P_ref|, after the run", "track_err_m")
TRACK_ERR_AXES = Signal("track_err_{a}_m", "m", "the platform's tracking error P - P_ref, after the run",
                        "track_err/{a}")

# ---- the controllers' signals (controllers/) --------------------------------------------------
F_D = Signal("F_d_{a}_N", "N", "the desired force F_d the controller renders (its environment at its estimate)",
             "force/desired/{a}")
P_EST = Signal("P_est_{a}_m", "m", "the controller's estimate of P from the resolvers or encoders",
               "end_effector/estimate/{a}")
TAU_CMD = Signal("tau_cmd_{k}_Nm", "N m", "the controller's torque command to motor k", "motor/torque_cmd/{k}")
TAU_F = Signal("tau_f_{k}_Nm", "N m", "eq. 8.2's force-control term tau_f (eq. 8.3) of motor k", "motor/tau_f/{k}")
TAU_D = Signal("tau_d_{k}_Nm", "N m", "eq. 8.2's dynamics or gravity term tau_d (§8.1.1) of motor k",
               "motor/tau_d/{k}")
TAU_OSS = Signal("tau_oss_{k}_Nm", "N m", "eq. 8.2's observer term tau_oss (§8.1.4) of motor k", "motor/tau_oss/{k}")
TAU_N = Signal("tau_n_{k}_Nm", "N m", "eq. 8.2's internal-motion term tau_n (§8.1.6) of motor k", "motor/tau_n/{k}")
G1 = Signal("G1", "1", "method 9's frequency switch G_1 (eq. 4.71-4.72)", "internal_motion/G1")
G2 = Signal("G2", "1", "method 9's ICT switch G_2 (eq. 4.73)", "internal_motion/G2")
G3 = Signal("G3", "1", "method 9's blend G_3 = G_1 G_2 (eq. 4.74)", "internal_motion/G3")
FBAR = Signal("fbar_{a}_Hz", "Hz", "the centroid frequency f_bar of the end effector's acceleration (eq. 4.71)",
              "internal_motion/fbar/{a}")
ICT_CTRL = Signal("ict_ctrl", "1", "the ICT w_4 as the internal-motion control computes it", "internal_motion/ict")
QDD0_M = Signal("qdd0_m_rad_s2", "rad/s²", "the null-space acceleration reference s_0 (eq. 4.75, saturated)",
                "internal_motion/qdd0_m")
NU_M = Signal("nu_m_rad_s", "rad/s", "the self-motion rate ν of θm", "internal_motion/nu_m")
V_EST = Signal("v_est_m_s", "m/s", "the virtual wall's velocity estimate (backward difference)", "v_est_m_s")
P_REF = Signal("P_ref_{a}_m", "m", "the platform reference of a position controller", "P_ref/{a}")
Q_REF = Signal("q_ref_{k}_m", "m", "the carriage k reference of a position controller", "q_ref/{k}", count=3)

TERMS = {s.name: s for s in (TAU_F, TAU_D, TAU_OSS, TAU_N)}
"""The terms of eq. 8.2 (controllers.terms names them) -> their signal."""

# ---- a teleoperation run's own columns (teleop/loop.py); entity: its group and column ----------
F_E = Signal("F_e_{a}_N", "N", "the block's contact force on the probe (MuJoCo's, true)", "slave/F_e_{a}_N")
F_E_MEAS = Signal("F_e_meas_{a}_N", "N", "the wrist sensor's contact force, the probe's weight tared",
                  "slave/F_e_meas_{a}_N")
X_S_REF = Signal("x_s_ref_{a}_m", "m", "the slave's reference x_r (eq. L.2)", "slave/x_s_ref_{a}_m")
X_M_MAP = Signal("x_m_map_{a}_m", "m", "the master's knob in slave coordinates, x_m' = M.1(P)", "slave/x_m_map_{a}_m")
F_S_CMD = Signal("F_s_cmd_{a}_N", "N", "the slave coupling's force on the platform (eq. L.1)", "slave/F_s_cmd_{a}_N")
AGE_FWD = Signal("age_ms_fwd_s", "ms", "the age of the packet the slave holds (master to slave)",
                 "channel/age_ms_fwd_s")
AGE_BACK = Signal("age_ms_back_s", "ms", "the age of the packet the master holds (slave to master)",
                  "channel/age_ms_back_s")
F_MASTER_RAW = Signal("F_master_raw_{a}_N", "N", "the master coupling's force before the passivity controller",
                      "stabiliser/F_master_raw_{a}_N")
E_IN_MASTER = Signal("E_in_master_J", "J", "the energy into the master's port (eq. S.2)", "stabiliser/E_in_master_J")
E_OUT_MASTER = Signal("E_out_master_J", "J", "the energy out of the master's port (eq. S.2)",
                      "stabiliser/E_out_master_J")
E_DISS_MASTER = Signal("E_diss_master_J", "J", "the energy the master's passivity controller kept",
                       "stabiliser/E_diss_master_J")
W_MASTER = Signal("W_master_J", "J", "the master port's energy observer W (eq. S.3)", "stabiliser/W_master_J")
E_IN_SLAVE = Signal("E_in_slave_J", "J", "the energy into the slave's port (eq. S.2)", "stabiliser/E_in_slave_J")
E_OUT_SLAVE = Signal("E_out_slave_J", "J", "the energy out of the slave's port (eq. S.2)", "stabiliser/E_out_slave_J")
E_DISS_SLAVE = Signal("E_diss_slave_J", "J", "the energy the slave's passivity controller kept",
                      "stabiliser/E_diss_slave_J")
W_SLAVE = Signal("W_slave_J", "J", "the slave port's energy observer W (eq. S.3)", "stabiliser/W_slave_J")
DRIFT_S = Signal("drift_s_{a}_m", "m", "the slave's admittance shift of its reference (eq. L.2)",
                 "slave/drift_s_{a}_m")

TELEOP = (F_E, F_E_MEAS, X_S_REF, X_M_MAP, F_S_CMD, AGE_FWD, AGE_BACK, F_MASTER_RAW,
          E_IN_MASTER, E_OUT_MASTER, E_DISS_MASTER, W_MASTER, E_IN_SLAVE, E_OUT_SLAVE, E_DISS_SLAVE, W_SLAVE, DRIFT_S)
"""A teleoperation run's own signals, in the order of its columns."""

SIGNALS = tuple(v for v in globals().values() if isinstance(v, Signal))
"""Every signal, in the order above."""


class Column(NamedTuple):
    """A column of a log, parsed: its signal, its axis or index (None: a scalar) and
    whether it is the slave's (:data:`SLAVE_PREFIX`) in a teleoperation run."""

    signal: Signal
    index: str | int | None
    slave: bool = False


def _pattern(template: str) -> re.Pattern:
    parts = re.split(r"(\{[ak]\})", template)
    return re.compile("".join(_INDEX.get(p, re.escape(p)) for p in parts) + r"\Z")


_PATTERNS = tuple((_pattern(s.template), s) for s in SIGNALS)


@lru_cache(maxsize=4096)
def parse(column: str) -> Column | None:
    """The declared signal of ``column`` (None: not declared)."""
    for pattern, sig in _PATTERNS:
        m = pattern.match(column)
        if m is not None:
            index = m.groupdict().get("index")
            return Column(sig, int(index) if index is not None and index.isdigit() else index)
    if column.startswith(SLAVE_PREFIX):
        own = parse(column[len(SLAVE_PREFIX):])
        if own is not None:
            return own._replace(slave=True)
    return None


def slave_column(column: str) -> str:
    """The name of the slave's ``column`` in a teleoperation run's log."""
    return SLAVE_PREFIX + column
