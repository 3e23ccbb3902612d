"""Builds the S.L.O.T.H. with MuJoCo's model-editing API (``mujoco.MjSpec``) and writes
``models/sloth/sloth.xml``.

:func:`build_spec` returns the robot as an MjSpec, so that a larger scene (the
teleoperation scene: next to the haptic interface) can ``attach`` it; ``sloth.xml`` is
the ``to_xml()`` of :func:`standalone_spec` (that spec with the stages the robot alone does
not use switched off) and ``scene.xml`` includes it. Every body is placed at the home
pose computed by the analytic model (kinematics.ik), so the connect anchors and the screw
couplings hold exactly at qpos0, and joint values read as the model's symbols: the slide
``carriage_i`` is the carriage height q_i [m], the rotor hinge ``motor_i`` is the motor
angle theta_i = (2 pi / p)(q_i - q_i,home) [rad], the rod hinges ``rod_ij_a``/``rod_ij_b``
are the angles of the rod's universal joint (plant.rod_angles).

Run ``python -m haptic_sim.devices.sloth.mjcf`` to regenerate; a test checks that the
committed file equals what this module writes. ``--views`` renders the README's picture.
"""
from __future__ import annotations

import numpy as np
import mujoco

from ...paths import MODELS_DIR, REPO_ROOT
from .kinematics import ik, rod_vectors, travel_limits
from .params import DEFAULT, LIMIT_SOLREF, SlothParams

MODEL_DIR = MODELS_DIR / "sloth"

#: solver and constraint settings; models/sloth/README.md gives the measurements behind them
TIMESTEP = 5e-4
EQ_SOLREF = (1e-3, 1.0)
EQ_SOLIMP = (0.9999, 0.99999, 1e-4, 0.5, 2.0)
#: the rods' axial inertia [kg m^2]: the point-mass lumping (dynamics.py) has none; MuJoCo
#: needs a positive one. 1e-12 keeps the rod spin's share of M below 1e-11 kg
ROD_AXIAL_INERTIA = 1e-12
#: MuJoCo stages the robot alone has no use for, skipped in its file (the trajectory is the
#: same to the bit): collision (no geom collides) and the constraint-island search (the closed
#: chains couple every dof into one island). build_spec keeps them: a scene that adds colliding
#: geoms (the teleoperation slave's probe and block) starts from it
STANDALONE_DISABLED = (mujoco.mjtDisableBit.mjDSBL_CONTACT, mujoco.mjtDisableBit.mjDSBL_ISLAND)
#: masses of parts on fixed axes (dynamically irrelevant: only J_axis about z enters)
ROTOR_MASS = 2.5
#: drawing only
COLUMN_TOP = 1.10
SCREW_RADIUS = 0.010
ROD_RADIUS = 0.006


def _quat_z(phi: float) -> list[float]:
    return [float(np.cos(phi / 2)), 0.0, 0.0, float(np.sin(phi / 2))]


def build_spec(p: SlothParams = DEFAULT) -> mujoco.MjSpec:
    """The S.L.O.T.H. as an MjSpec (contract names of models/sloth/README.md)."""
    spec = mujoco.MjSpec()
    spec.modelname = "sloth"
    spec.compiler.degree = False  # angles (joint ref) in radians, as the analytic model
    spec.option.timestep = TIMESTEP
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_RK4
    spec.option.solver = mujoco.mjtSolver.mjSOL_NEWTON
    spec.option.gravity = [0.0, 0.0, -p.gravity]
    spec.add_text(name="haptic_sim.device", data="sloth")
    spec.default.geom.contype = 0
    spec.default.geom.conaffinity = 0

    for name, rgba in (("frame", [0.55, 0.55, 0.6, 1]), ("carriage", [0.2, 0.4, 0.8, 1]),
                       ("rod", [0.85, 0.85, 0.88, 1]), ("platform", [0.9, 0.5, 0.1, 1]),
                       ("motor", [0.15, 0.15, 0.15, 1]), ("screw", [0.7, 0.7, 0.3, 1])):
        spec.add_material(name=name, rgba=rgba)

    P = np.asarray(p.home_P, float)
    q = ik(P, p)
    D = rod_vectors(P, q, p)
    lo, hi = travel_limits(p)
    world = spec.worldbody
    G = mujoco.mjtGeom
    # base plate (drawing)
    world.add_geom(name="base", type=G.mjGEOM_CYLINDER, size=[p.R_c + 0.08, 0.01, 0], pos=[0, 0, 0.01],
                   material="frame")
    platform = world.add_body(name="platform", pos=P.tolist())
    platform.add_freejoint(name="platform_free")
    r_plat = p.r_p + 0.02
    platform.add_geom(name="platform", type=G.mjGEOM_CYLINDER, size=[r_plat, 0.008, 0], material="platform",
                      mass=p.m_platform)
    platform.add_geom(name="tool", type=G.mjGEOM_CYLINDER, size=[0.012, 0.02, 0], pos=[0, 0, -0.028],
                      material="platform", mass=0.0)
    platform.add_site(name="platform", pos=[0, 0, 0], size=[0.008, 0, 0])

    m_rod, L = p.m_rod, p.L
    I_t = m_rod * L**2 / 4.0  # two point masses m/2 at the ends, about the centre
    for i in range(3):
        k = i + 1
        phi = float(p.phi[i])
        u, t = p.u[i], p.t[i]
        # column and screw (drawing), motor on top
        col = (p.R_c + 0.04) * u
        world.add_geom(name=f"column_{k}", type=G.mjGEOM_BOX, size=[0.015, 0.03, COLUMN_TOP / 2],
                       pos=[col[0], col[1], COLUMN_TOP / 2], quat=_quat_z(phi), material="frame")
        rotor = world.add_body(name=f"rotor_{k}", pos=[*(p.R_c * u)[:2], COLUMN_TOP], quat=_quat_z(phi))
        rotor.add_joint(name=f"motor_{k}", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1])
        rotor.add_geom(name=f"motor_{k}", type=G.mjGEOM_CYLINDER, size=[0.03, 0.06, 0], pos=[0, 0, 0.06],
                       material="motor", mass=0.0)
        half = (COLUMN_TOP - 0.05) / 2
        rotor.add_geom(name=f"screw_{k}", type=G.mjGEOM_CYLINDER, size=[SCREW_RADIUS, half, 0], pos=[0, 0, -half],
                       material="screw", mass=0.0)
        rotor.add_geom(name=f"flag_{k}", type=G.mjGEOM_BOX, size=[0.025, 0.004, 0.004], pos=[0.02, 0, 0.125],
                       material="carriage", mass=0.0)  # shows the rotor turning
        rotor.mass = ROTOR_MASS
        rotor.ipos = [0, 0, 0]
        rotor.inertia = [p.J_axis, p.J_axis, p.J_axis]
        rotor.explicitinertial = True

        carriage = world.add_body(name=f"carriage_{k}", pos=[*(p.R_c * u)[:2], float(q[i])], quat=_quat_z(phi))
        carriage.add_joint(name=f"carriage_{k}", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 0, 1], ref=float(q[i]),
                           range=[lo, hi], limited=mujoco.mjtLimited.mjLIMITED_TRUE, damping=p.b_carriage,
                           solref_limit=list(LIMIT_SOLREF))
        carriage.add_geom(name=f"carriage_{k}", type=G.mjGEOM_BOX, size=[0.03, p.w / 2 + 0.015, 0.03],
                          pos=[0.02, 0, 0], material="carriage", mass=0.0)
        carriage.mass = p.m_carriage
        carriage.ipos = [0, 0, 0]
        carriage.inertia = [1e-3, 1e-3, 1e-3]
        carriage.explicitinertial = True
        # rod angles at home in the carriage frame (x radial, y tangent, z up): plant.rod_angles
        d = D[i]
        th1 = float(np.arctan2(-(d @ u), -d[2]))
        th2 = float(np.arcsin(np.clip((d @ t) / L, -1, 1)))
        for j, side in ((1, -1.0), (2, 1.0)):
            rod = carriage.add_body(name=f"rod_{k}{j}", pos=[0, side * p.w / 2, 0], quat=_uj_quat(th1, th2))
            # universal joint: about the carriage's y (tangent), then about the rod frame's x
            rod.add_joint(name=f"rod_{k}{j}_a", type=mujoco.mjtJoint.mjJNT_HINGE,
                          axis=_rot_x(th2).T @ np.array([0.0, 1.0, 0.0]), ref=th1)
            rod.add_joint(name=f"rod_{k}{j}_b", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[1, 0, 0], ref=th2)
            rod.add_geom(name=f"rod_{k}{j}", type=G.mjGEOM_CAPSULE, size=[ROD_RADIUS, 0, 0],
                         fromto=[0, 0, 0, 0, 0, -L], material="rod", mass=0.0)
            rod.mass = m_rod
            rod.ipos = [0, 0, -L / 2]
            rod.inertia = [I_t, I_t, ROD_AXIAL_INERTIA]
            rod.explicitinertial = True
            spec.add_equality(name=f"close_{k}{j}", type=mujoco.mjtEq.mjEQ_CONNECT, objtype=mujoco.mjtObj.mjOBJ_BODY,
                              name1=f"rod_{k}{j}", name2="platform", data=[0, 0, -L] + [0.0] * 9,
                              solref=list(EQ_SOLREF), solimp=list(EQ_SOLIMP))
        # the ball screw and the ideal, rigid Oldham coupling: theta - 0 = (2 pi/p)(q - q_home)
        spec.add_equality(name=f"screw_{k}", type=mujoco.mjtEq.mjEQ_JOINT, objtype=mujoco.mjtObj.mjOBJ_JOINT,
                          name1=f"motor_{k}", name2=f"carriage_{k}", data=[0.0, p.screw_ratio, 0, 0, 0] + [0.0] * 7,
                          solref=list(EQ_SOLREF), solimp=list(EQ_SOLIMP))
        spec.add_actuator(name=f"motor_{k}", target=f"motor_{k}", trntype=mujoco.mjtTrn.mjTRN_JOINT,
                          gear=[1, 0, 0, 0, 0, 0], ctrlrange=[-p.motor.C_max, p.motor.C_max],
                          ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE)
    model = spec.compile()
    spec.add_key(name="home", qpos=model.qpos0.tolist())
    return spec


def _rot_x(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _rot_y(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _uj_quat(th1: float, th2: float) -> list[float]:
    """Quaternion of Ry(th1) Rx(th2): the rod frame in the carriage frame (rod along -z)."""
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, (_rot_y(th1) @ _rot_x(th2)).ravel())
    return q.tolist()


def _fmt(values) -> str:
    return " ".join(repr(float(v)) for v in np.atleast_1d(values))


def full_precision(xml: str, spec: mujoco.MjSpec) -> str:
    """``xml`` (MjSpec.to_xml, which prints 6 significant digits) with every number that the
    analytic model must meet to 1e-9 rewritten at full precision from ``spec``: body poses
    and inertials, joint refs, ranges and axes, equality anchors and polycoefs, actuator
    ranges and the keyframe."""
    import xml.etree.ElementTree as ET

    root = ET.fromstring(xml)
    for el in root.find("worldbody").iter("body"):
        b = spec.body(el.get("name"))
        el.set("pos", _fmt(b.pos))
        if el.get("quat") is not None:
            el.set("quat", _fmt(b.quat))
        inertial = el.find("inertial")
        if inertial is not None:
            inertial.set("pos", _fmt(b.ipos))
            inertial.set("mass", _fmt(b.mass))
            inertial.set("diaginertia", _fmt(b.inertia))
    for el in root.find("worldbody").iter("joint"):
        j = spec.joint(el.get("name"))
        for attr, value in (("ref", j.ref), ("range", j.range), ("axis", j.axis)):
            if el.get(attr) is not None:
                el.set(attr, _fmt(value))
    eq = {e.name: e for e in spec.equalities}
    for el in root.iter("connect"):
        el.set("anchor", _fmt(eq[el.get("name")].data[:3]))
    for el in root.find("equality").iter("joint"):
        el.set("polycoef", _fmt(eq[el.get("name")].data[:5]))
    act = {a.name: a for a in spec.actuators}
    for el in root.iter("general"):
        el.set("ctrlrange", _fmt(act[el.get("name")].ctrlrange))
    for el in root.iter("key"):
        el.set("qpos", _fmt(spec.key(el.get("name")).qpos))
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode") + "\n"


def standalone_spec(p: SlothParams = DEFAULT) -> mujoco.MjSpec:
    """:func:`build_spec` with the STANDALONE_DISABLED stages off: the robot's own file."""
    spec = build_spec(p)
    for bit in STANDALONE_DISABLED:
        spec.option.disableflags |= int(bit)
    return spec


def xml_text(p: SlothParams = DEFAULT) -> str:
    """The MJCF text of :func:`standalone_spec` (full precision) with a header."""
    spec = standalone_spec(p)
    body = full_precision(spec.to_xml(), spec)
    header = ("<!-- GENERATED by haptic_sim/devices/sloth/mjcf.py from params.py (MjSpec.to_xml): do not edit; "
              "regenerate with python -m haptic_sim.devices.sloth.mjcf -->\n")
    return header + body


def write(path=MODEL_DIR / "sloth.xml", p: SlothParams = DEFAULT) -> None:
    path.write_text(xml_text(p))


#: platform offsets from home [m] of the README's views: home, the pick point, the place point
VIEW_POSES = ((0.0, 0.0, 0.0), (-0.1, 0.0, -0.025), (0.1, 0.0, -0.025))


def render_views(path=REPO_ROOT / "docs" / "sloth_views.png", height: int = 480, width: int = 400) -> None:
    """docs/sloth_views.png for models/sloth/README.md: the scene at VIEW_POSES, set by the
    analytic model (plant.set_configuration), offscreen (MUJOCO_GL=egl)."""
    from PIL import Image

    from .plant import set_configuration

    model = mujoco.MjModel.from_xml_path(str(MODEL_DIR / "scene.xml"))
    data = mujoco.MjData(model)
    renderer = mujoco.Renderer(model, height, width)
    frames = []
    for off in VIEW_POSES:
        set_configuration(model, data, ik(np.asarray(DEFAULT.home_P) + off))
        renderer.update_scene(data, camera="front")
        frames.append(renderer.render())
    Image.fromarray(np.concatenate(frames, axis=1)).save(path)


if __name__ == "__main__":
    import sys

    if "--views" in sys.argv:  # MUJOCO_GL=egl python -m haptic_sim.devices.sloth.mjcf --views
        render_views()
        print("wrote docs/sloth_views.png")
    else:
        write()
        print(f"wrote {MODEL_DIR / 'sloth.xml'}")
