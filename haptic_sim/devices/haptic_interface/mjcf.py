"""Writes ``models/haptic_interface/haptic_interface.xml`` from the parameters.

The model is generated, not hand-edited, because MuJoCo's equality constraints take
their reference from the model's initial configuration: every body is placed at the
pose ``HOME_Q`` computed by the analytic model (joint ``ref`` = the thesis angle there),
so connect anchors, tendon and joint couplings hold exactly at qpos0, and joint values
read directly as the thesis' symbols (theta_1i, theta_m, theta_n, p_z').

Run ``python -m haptic_sim.devices.haptic_interface.mjcf`` to regenerate; a test checks
that the committed file equals what this module writes.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
import numpy as np

from .joint_map import (
    ARM_JOINTS,
    CRANK_JOINTS,
    MOTOR_JOINTS,
    Y,
    home_q,
    pin_axis_b,
    rod_direction_local,
    rot_z,
)
from haptic_sim.paths import MODELS_DIR
from .kinematics import dk, ik
from .lumped import theta_v0
from .params import DEFAULT, HapticInterfaceParams

MODEL_DIR = MODELS_DIR / "haptic_interface"

#: solver and constraint settings; the model README gives the measurements behind them
TIMESTEP = 5e-4
EQ_SOLREF = (1e-3, 1.0)
EQ_SOLIMP = (0.9999, 0.99999, 1e-4, 0.5, 2)
#: joint stops: MuJoCo's default limit (solref 20 ms) lets a falling crank sink 2.4 deg
#: into its stop and through the dead point; 2 ms keeps it within a few tenths of a degree
LIMIT_SOLREF = (2e-3, 1.0)
LIMIT_SOLIMP = (0.95, 0.99, 1e-3, 0.5, 2)
#: MuJoCo stages the model has no use for, skipped (the trajectory is the same to the bit):
#: collision (no geom collides: contype = conaffinity = 0) and the constraint-island search
#: (the closed chains couple every dof into one island)
DISABLED = ("contact", "island")
#: pin friction defaults (§8.1.3; Fig. 8.10 with the thesis' values is lost): a
#: miniature ball-bearing pin, Coulomb 2 mN m and viscous 0.5 mN m s/rad per hinge
PIN_FRICTIONLOSS = 2e-3
PIN_DAMPING = 5e-4
#: masses the thesis does not give (dynamically irrelevant where said in the README)
ROTOR_MASS = (0.25, 0.25, 0.25, 0.40)
PULLEY_2_MASS = 0.14
KNOB_MASS = 0.03  #: part of m_c, above the force sensor
EE_HEIGHT = 0.03


def f(x) -> str:
    """Full-precision number list for MJCF attributes."""
    return " ".join(repr(float(v)) for v in np.atleast_1d(x))


def quat_z(phi: float) -> np.ndarray:
    return np.array([np.cos(phi / 2), 0.0, 0.0, np.sin(phi / 2)])


def _sub(parent, tag, **attrs):
    return ET.SubElement(parent, tag, {k: v for k, v in attrs.items() if v is not None})


def _inertial(body, pos, mass, I):
    """I: 3x3 inertia about the centre of mass, in the body frame."""
    I = np.asarray(I, dtype=float)
    _sub(
        body,
        "inertial",
        pos=f(pos),
        mass=f(mass),
        fullinertia=f([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]),
    )


def _rod_inertia(mass, length, direction, axial):
    """Two point masses at the ends (the lumping of §5.1): transverse m L^2/4."""
    d = np.asarray(direction) / np.linalg.norm(direction)
    It = mass * length**2 / 4
    return It * (np.eye(3) - np.outer(d, d)) + axial * np.outer(d, d)


def build(p: HapticInterfaceParams = DEFAULT) -> ET.ElementTree:
    qh = home_q(p)
    pose = dk(qh, p)
    lo = pose.lower
    root = ET.Element("mujoco", model="haptic_interface")
    _sub(root, "compiler", angle="radian", autolimits="true")
    custom = _sub(root, "custom")
    _sub(custom, "text", name="haptic_sim.device", data="haptic_interface")
    option = _sub(
        root,
        "option",
        timestep=f(TIMESTEP),
        integrator="implicitfast",
        solver="Newton",
        iterations="50",
        tolerance="1e-10",
    )
    _sub(option, "flag", **{name: "disable" for name in DISABLED})
    default = _sub(root, "default")
    _sub(default, "equality", solref=f(EQ_SOLREF), solimp=f(EQ_SOLIMP))
    _sub(default, "geom", contype="0", conaffinity="0", group="2", density="0")
    for name, attrs in {
        "pin": dict(frictionloss=f(PIN_FRICTIONLOSS), damping=f(PIN_DAMPING)),
        "motor": dict(),
        "link": dict(solreflimit=f(LIMIT_SOLREF), solimplimit=f(LIMIT_SOLIMP)),
    }.items():
        d = _sub(default, "default", **{"class": name})
        _sub(d, "joint", type="hinge", **attrs)
    for name, rgba in {
        "frame": "0.45 0.45 0.5 1",
        "crank": "0.2 0.55 0.3 1",
        "rod": "0.2 0.35 0.8 1",
        "arm": "0.85 0.55 0.15 1",
        "parallelogram": "0.7 0.7 0.72 1",
        "ee": "0.8 0.15 0.15 1",
        "rotor": "0.15 0.15 0.15 1",
        "wheel": "0.9 0.8 0.3 1",
    }.items():
        d = _sub(default, "default", **{"class": name})
        _sub(d, "geom", rgba=rgba)

    wb = _sub(root, "worldbody")
    # ---- fixed frame, motors, belt stage -------------------------------------------
    _sub(wb, "geom", name="fixed_platform", type="cylinder", size=f([p.l + 0.02, 0.005]),
         pos=f([0, 0, 0.005]), **{"class": "frame"})
    for i, phi in enumerate(p.phi):
        Ri = rot_z(phi)
        M = Ri @ np.array([p.l, 0.0, p.d])
        _sub(wb, "geom", type="capsule", size="0.008", fromto=f(np.r_[Ri @ [p.l, 0, 0.005], M]),
             **{"class": "frame"})
        rotor = _sub(wb, "body", name=f"rotor_{i + 1}", pos=f(M), quat=f(quat_z(phi)))
        J = p.J_mot[i]
        _inertial(rotor, [0, 0, 0], ROTOR_MASS[i], np.diag([J / 2, J, J / 2]))
        _sub(rotor, "joint", name=MOTOR_JOINTS[i], axis="0 1 0", **{"class": "motor"})
        _sub(rotor, "geom", type="cylinder", size="0.03 0.012", pos="0 0.03 0", quat=f([np.sqrt(0.5), np.sqrt(0.5), 0, 0]),
             **{"class": "rotor"})
    R1 = rot_z(p.phi[0])
    M1 = R1 @ np.array([p.l, 0.0, p.d])
    r4 = _sub(wb, "body", name="rotor_4", pos=f(M1 + R1 @ [0.05, 0.07, -0.09]), quat=f(quat_z(p.phi[0])))
    J4 = p.J_mot[3]
    _inertial(r4, [0, 0, 0], ROTOR_MASS[3], np.diag([J4 / 2, J4, J4 / 2]))
    _sub(r4, "joint", name=MOTOR_JOINTS[3], axis="0 1 0", **{"class": "motor"})
    _sub(r4, "geom", type="cylinder", size="0.035 0.015", quat=f([np.sqrt(0.5), np.sqrt(0.5), 0, 0]), **{"class": "rotor"})
    st = _sub(wb, "body", name="stage_78", pos=f(M1 + R1 @ [0.02, 0.07, -0.03]), quat=f(quat_z(p.phi[0])))
    Js = p.J_stadio
    _inertial(st, [0, 0, 0], 0.07, np.diag([Js / 2, Js, Js / 2]))
    _sub(st, "joint", name="stage_78", axis="0 1 0", **{"class": "motor"})
    _sub(st, "geom", type="cylinder", size="0.027 0.005", quat=f([np.sqrt(0.5), np.sqrt(0.5), 0, 0]), **{"class": "wheel"})

    # ---- median base: p_z' on a slide (the three crank-rod chains allow only this) --
    base = _sub(wb, "body", name="median_base", pos=f([0, 0, lo.pz_base]))
    _inertial(base, [0, 0, 0], p.m_r, np.diag([1.0, 1.0, 2.0]) * p.m_r * p.r**2 / 4)
    _sub(base, "joint", name="base_z", type="slide", axis="0 0 1", ref=f(lo.pz_base))
    _sub(base, "geom", type="cylinder", size=f([p.r, 0.006]), **{"class": "frame"})
    _sub(base, "site", name="median_base", size="0.004")
    for i, phi in enumerate(p.phi):
        Ri = rot_z(phi)
        th = qh[i]
        arm = _sub(base, "body", name=f"arm_{i + 1}", pos=f(Ri @ [p.r, 0, 0]), quat=f(quat_z(phi)))
        ua = np.array([np.cos(th), 0.0, np.sin(th)])
        _inertial(arm, p.a / 2 * ua, p.m_a, np.eye(3) * p.J_aa)
        _sub(arm, "joint", name=ARM_JOINTS[i], axis="0 -1 0", ref=f(th), range=f(p.theta_1_limits),
             **{"class": "link"})
        _sub(arm, "geom", type="capsule", size="0.008", fromto=f(np.r_[[0, 0, 0], p.a * ua]), **{"class": "arm"})
        shaft = _sub(arm, "body", name=f"shaft_h_{i + 1}")
        _inertial(shaft, [0, 0, 0], p.m_h, np.eye(3) * p.J_h)
        sector = _sub(arm, "body", name=f"sector_{i + 1}")
        tv0 = theta_v0(p)
        _inertial(sector, p.v * np.array([np.cos(tv0), 0, -np.sin(tv0)]), p.m_v, np.eye(3) * p.J_v)
        _sub(sector, "geom", type="cylinder", size="0.04 0.004", quat=f([np.sqrt(0.5), np.sqrt(0.5), 0, 0]),
             **{"class": "wheel"})
        B = p.a * ua
        d0 = rod_direction_local(qh, i, p)
        for j, sgn in ((1, 1.0), (2, -1.0)):
            rod = _sub(arm, "body", name=f"rod_{i + 1}{j}", pos=f(B + sgn * p.w / 2 * Y))
            _inertial(rod, p.b / 2 * d0, p.m_b / 2, _rod_inertia(p.m_b / 2, p.b, d0, p.J_rod_axial))
            _sub(rod, "joint", name=f"pin_{i + 1}{j}_a", axis=f(Y), **{"class": "pin"})
            _sub(rod, "joint", name=f"pin_{i + 1}{j}_b", axis=f(pin_axis_b(d0)), **{"class": "pin"})
            _sub(rod, "geom", type="capsule", size="0.004", fromto=f(np.r_[[0, 0, 0], p.b * d0]),
                 **{"class": "parallelogram"})
    # ---- crank-rod chains with wheels 4-5 ----------------------------------------
    um = np.array([-np.sin(p.theta_m0), 0.0, -np.cos(p.theta_m0)])
    fi = lo.theta_m + lo.theta_n
    un = np.array([-np.sin(fi), 0.0, -np.cos(fi)])
    for i, phi in enumerate(p.phi):
        Ri = rot_z(phi)
        crank = _sub(wb, "body", name=f"crank_{i + 1}", pos=f(Ri @ [p.l, 0, p.d]), quat=f(quat_z(phi)))
        I_c = p.J_mm - p.m_m * (p.m / 2) ** 2  # J_mm is about M (5.7)
        _inertial(crank, p.m / 2 * um, p.m_m, np.eye(3) * I_c)
        _sub(crank, "joint", name=CRANK_JOINTS[i], axis="0 1 0", ref=f(p.theta_m0), range=f(p.theta_m_limits),
             **{"class": "link"})
        _sub(crank, "geom", type="capsule", size="0.01", fromto=f(np.r_[[0, 0, 0], p.m * um]), **{"class": "crank"})
        if i == 0:
            pul = _sub(crank, "body", name="pulley_2")
            _inertial(pul, [0, 0, 0], PULLEY_2_MASS, np.eye(3) * p.J_pul)
            _sub(pul, "geom", type="cylinder", size="0.041 0.005", pos="0 -0.03 0",
                 quat=f([np.sqrt(0.5), np.sqrt(0.5), 0, 0]), **{"class": "wheel"})
        ing = _sub(crank, "body", name=f"ing_{i + 1}", pos=f(p.m * um))
        _inertial(ing, [0, 0, 0], p.m_ing, np.eye(3) * p.J_ing)
        _sub(ing, "joint", name=f"ing_{i + 1}", axis="0 1 0", **{"class": "link"})
        _sub(ing, "geom", type="cylinder", size="0.012 0.01", pos="0 0.02 0", quat=f([np.sqrt(0.5), np.sqrt(0.5), 0, 0]),
             **{"class": "wheel"})
        rodn = _sub(crank, "body", name=f"rod_n_{i + 1}", pos=f(p.m * um))
        _inertial(rodn, p.n / 2 * un, p.m_n, _rod_inertia(p.m_n, p.n, un, 1e-6))
        _sub(rodn, "joint", name=f"theta_n_{i + 1}", axis="0 1 0", ref=f(lo.theta_n), **{"class": "link"})
        _sub(rodn, "geom", type="capsule", size="0.008", fromto=f(np.r_[[0, 0, 0], p.n * un]), **{"class": "rod"})

    # ---- end-effector: free body held by the parallelograms -------------------------
    ee = _sub(wb, "body", name="end_effector", pos=f(pose.P))
    _sub(ee, "freejoint", name="ee_free")
    m_ee = p.m_c - KNOB_MASS
    Ixx = m_ee * (3 * p.c**2 + EE_HEIGHT**2) / 12
    _inertial(ee, [0, 0, 0], m_ee, np.diag([Ixx, Ixx, m_ee * p.c**2 / 2]))
    _sub(ee, "geom", type="cylinder", size=f([p.c, EE_HEIGHT / 2]), **{"class": "ee"})
    _sub(ee, "site", name="ee", size="0.005")
    knob = _sub(ee, "body", name="knob", pos=f([0, 0, EE_HEIGHT / 2 + 0.03]))
    _inertial(knob, [0, 0, 0], KNOB_MASS, np.eye(3) * 2 * KNOB_MASS * 0.015**2 / 5)
    _sub(knob, "geom", type="sphere", size="0.015", **{"class": "ee"})
    _sub(knob, "site", name="force_sensor", pos=f([0, 0, -0.03]), size="0.004")

    # ---- closures and gear stages ------------------------------------------------
    tendon = _sub(root, "tendon")
    eq = _sub(root, "equality")
    for i in range(3):
        _sub(eq, "connect", name=f"close_A_{i + 1}", body1=f"rod_n_{i + 1}", body2="median_base",
             anchor=f(p.n * un))
        d0 = rod_direction_local(qh, i, p)
        for j in (1, 2):
            _sub(eq, "connect", name=f"close_C_{i + 1}{j}", body1=f"rod_{i + 1}{j}", body2="end_effector",
                 anchor=f(p.b * d0))
    for i in range(3):
        # stage 3->4 (Willis, eq. 3.32-3.33): w_mot - w_m = (1/tau_34) w_ing,rel
        t1 = _sub(tendon, "fixed", name=f"stage_34_{i + 1}")
        for jn, c in ((MOTOR_JOINTS[i], 1.0), (CRANK_JOINTS[i], -1.0), (f"ing_{i + 1}", -1.0 / p.tau_34)):
            _sub(t1, "joint", joint=jn, coef=f(c))
        # stage 5->6 (eq. 3.36-3.37): w_ing,rel = w_1i/tau_56 + w_n (1 + 1/tau_56) + w_m/tau_56
        t2 = _sub(tendon, "fixed", name=f"stage_56_{i + 1}")
        for jn, c in (
            (f"ing_{i + 1}", 1.0),
            (ARM_JOINTS[i], -1.0 / p.tau_56),
            (f"theta_n_{i + 1}", -(1.0 + 1.0 / p.tau_56)),
            (CRANK_JOINTS[i], -1.0 / p.tau_56),
        ):
            _sub(t2, "joint", joint=jn, coef=f(c))
    for i in range(3):
        _sub(eq, "tendon", name=f"stage_34_{i + 1}", tendon1=f"stage_34_{i + 1}")
        _sub(eq, "tendon", name=f"stage_56_{i + 1}", tendon1=f"stage_56_{i + 1}")
    # belt stage (eq. 3.28): pulley 1 -> 8, then 7 -> 2 on crank 1
    _sub(eq, "joint", name="belt_18", joint1="stage_78", joint2="motor_4", polycoef=f([0, p.tau_18, 0, 0, 0]))
    _sub(eq, "joint", name="belt_72", joint1="theta_m", joint2="stage_78", polycoef=f([0, p.tau_72, 0, 0, 0]))

    act = _sub(root, "actuator")
    for k in range(4):
        _sub(act, "motor", name=MOTOR_JOINTS[k], joint=MOTOR_JOINTS[k], gear="1",
             ctrlrange=f([-p.C_max[k], p.C_max[k]]))
    return ET.ElementTree(root)


def work_q(p: HapticInterfaceParams = DEFAULT) -> np.ndarray:
    """Start pose of the scenarios: P = [0, 0, 0.511] m (the point of §4.8) with theta_m at
    77.5 deg, the middle of the working range 25-130 deg (§4.6)."""
    return ik([0.0, 0.0, 0.511], np.radians(77.5), p)


def add_keyframes(tree: ET.ElementTree, keyframes: dict[str, np.ndarray]) -> None:
    key = ET.SubElement(tree.getroot(), "keyframe")
    for name, qpos in keyframes.items():
        ET.SubElement(key, "key", name=name, qpos=f(qpos))


def to_string(tree: ET.ElementTree) -> str:
    ET.indent(tree, space="  ")
    header = (
        "<!-- Generated by haptic_sim.devices.haptic_interface.mjcf from the thesis' Table A.1;\n"
        "     do not edit by hand: change params.py / mjcf.py and regenerate. -->\n"
    )
    return header + ET.tostring(tree.getroot(), encoding="unicode") + "\n"


def generate(p: HapticInterfaceParams = DEFAULT) -> str:
    """The robot file with its keyframes (home and low_ict), as text."""
    from .plant import qpos_for  # MuJoCo is needed only to lay out qpos

    tree = build(p)
    keys = {
        "home": qpos_for(to_string(build(p)), home_q(p), p),
        "low_ict": qpos_for(to_string(build(p)), np.array([1.18, 1.18, 1.18, 0.509]), p),
        "work": qpos_for(to_string(build(p)), work_q(p), p),
    }
    add_keyframes(tree, keys)
    return to_string(tree)


def main() -> None:
    out = MODEL_DIR / "haptic_interface.xml"
    out.write_text(generate())
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
