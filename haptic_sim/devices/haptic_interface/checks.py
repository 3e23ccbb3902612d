"""Validation-ladder rung 1 for the haptic interface (docs/architecture.md): MJCF vs analytic model.

Every check compares what MuJoCo computes from the compiled MJCF (body and site
positions, constraint rows, Jacobians, simulated motion) with the thesis' analytic model
in ``kinematics``/``transmission``. ``haptic-sim check-model`` prints them; the tests
assert them.
"""
from __future__ import annotations

import mujoco
import numpy as np

from haptic_sim.devices.checks import Check
from . import kinematics as K
from . import transmission as tr
from .joint_map import ARM_JOINTS, CRANK_JOINTS, rot_z
from .params import DEFAULT, HapticInterfaceParams
from .plant import Indices, ee_rotation_angle, equality_violation, set_configuration, velocity_basis

N_CONFIGS = 200
SEED = 20261212
#: soft-constraint bounds the MJCF must meet (equality gap, end-effector rotation)
GAP_MAX = 1e-4
ROT_MAX = 1e-3
#: the gap bound expressed at the joints: 1e-4 m over the 0.185 m arm is 5e-4 rad
MOT_ERR_MAX = 5e-4
#: stiff rotor PD of the standing test, at the motor shaft: omega_n ~ 240 rad/s, zeta ~ 1
HOLD_KP, HOLD_KD = 10.0, 0.08


def random_configurations(n: int = N_CONFIGS, seed: int = SEED, p: HapticInterfaceParams = DEFAULT):
    """q spread through the working volume: theta_m in the working range (capped by the
    joint limit), theta_1i in [0.1, 1.6] rad, keeping only poses that assemble and are
    away from singularities (ICT > 0.05)."""
    rng = np.random.default_rng(seed)
    lo = max(p.theta_m_working[0], p.theta_m_limits[0])
    hi = min(p.theta_m_working[1], p.theta_m_limits[1])
    out = []
    while len(out) < n:
        q = np.r_[rng.uniform(0.1, 1.6, 3), rng.uniform(lo, hi)]
        try:
            if K.ict(K.jacobian(q, p)) > 0.05:
                out.append(q)
        except K.KinematicsError:
            continue
    return out


def _wrap(x):
    return (np.asarray(x) + np.pi) % (2 * np.pi) - np.pi


def _body(model, name):
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)


def _rod_tip(model, data, rod: int) -> np.ndarray:
    """World position of a parallelogram rod's free end (its connect anchor)."""
    anchor = model.eq_data[np.flatnonzero(model.eq_obj1id == rod)[0]][:3]
    return data.xmat[rod].reshape(3, 3) @ anchor + data.xpos[rod]


def plant_geometry(model, data, p: HapticInterfaceParams = DEFAULT) -> dict[str, np.ndarray]:
    """Thesis quantities re-measured from MuJoCo's forward kinematics of the tree (body
    positions), not read back from qpos. ``P_chains`` is P as each of the six rods of the
    Delta reaches it: rod tip minus c i_c_i and the rod's offset along y_i."""
    xpos = data.xpos
    base = xpos[_body(model, "median_base")]
    th2, th3, thm, thn = np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    P_chains = []
    for i, phi in enumerate(p.phi):
        Ri = rot_z(phi)
        for j, sgn in ((1, 1.0), (2, -1.0)):
            tip = _rod_tip(model, data, _body(model, f"rod_{i + 1}{j}"))
            P_chains.append(tip - Ri @ np.array([p.c, sgn * p.w / 2, 0.0]))
        rod = _body(model, f"rod_{i + 1}1")
        j = Ri.T @ (_rod_tip(model, data, rod) - xpos[rod]) / p.b
        th3[i] = np.arccos(j[1])  # eq. 3.24 / 4.16: j_y = cos theta_3
        arm = _body(model, f"arm_{i + 1}")
        B = Ri.T @ (xpos[rod] - xpos[arm])
        th2[i] = np.arctan2(j[2], j[0]) - np.arctan2(B[2], B[0])
        crank, rodn = _body(model, f"crank_{i + 1}"), _body(model, f"rod_n_{i + 1}")
        mn = Ri.T @ (xpos[rodn] - xpos[crank])
        thm[i] = np.arctan2(-mn[0], -mn[2])
        na = Ri.T @ (base + Ri @ np.array([p.r, 0, 0]) - xpos[rodn])
        thn[i] = np.arctan2(-na[0], -na[2]) - thm[i]
    return {"P_chains": np.array(P_chains), "pz_base": base[2], "theta_2": th2, "theta_3": th3,
            "theta_m": thm, "theta_n": thn}


def constraint_jacobian(model, data, q, idx: Indices, p: HapticInterfaceParams = DEFAULT) -> np.ndarray:
    """dP/dq from MuJoCo alone: the constraint-consistent velocities (plant.velocity_basis)
    mapped by the site Jacobian of ``ee``."""
    V = velocity_basis(model, data, q, idx, p)
    jacp = np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, data, jacp, None, idx.ee_site)
    return jacp @ V


def _kinematic_checks(model, data, idx, p) -> list[Check]:
    worst = dict(P=0.0, base=0.0, passive=0.0, lower=0.0, gap=0.0, coupling=0.0, J_fd=0.0, J_null=0.0)
    h = 1e-6
    for q in random_configurations(p=p):
        pose = K.dk(q, p)
        set_configuration(model, data, q, p)
        g = plant_geometry(model, data, p)
        gap, ang = equality_violation(model, data)
        worst["P"] = max(worst["P"], np.abs(g["P_chains"] - pose.P).max(),
                         np.abs(data.site_xpos[idx.ee_site] - pose.P).max())
        worst["base"] = max(worst["base"], abs(g["pz_base"] - pose.lower.pz_base))
        worst["passive"] = max(worst["passive"], np.abs(g["theta_2"] - pose.theta_2).max(),
                               np.abs(g["theta_3"] - pose.theta_3).max())
        worst["lower"] = max(worst["lower"], np.abs(_wrap(g["theta_m"] - q[3])).max(),
                             np.abs(_wrap(g["theta_n"] - pose.lower.theta_n)).max())
        worst["gap"] = max(worst["gap"], gap)
        worst["coupling"] = max(worst["coupling"], ang)
        J = K.jacobian(q, p, pose)
        Jfd = np.zeros((3, 4))
        for k in range(4):
            e = np.zeros(4)
            e[k] = h
            set_configuration(model, data, q + e, p)
            Pp = data.site_xpos[idx.ee_site].copy()
            set_configuration(model, data, q - e, p)
            Jfd[:, k] = (Pp - data.site_xpos[idx.ee_site]) / (2 * h)
        scale = np.abs(J).max()
        worst["J_fd"] = max(worst["J_fd"], np.abs(J - Jfd).max() / scale)
        worst["J_null"] = max(worst["J_null"], np.abs(J - constraint_jacobian(model, data, q, idx, p)).max() / scale)
    n = f"{N_CONFIGS} random q"
    return [
        Check.at_most("end-effector P: MJCF vs analytic", worst["P"], 1e-9, "m", f"eq. 3.26 via all 6 rods, {n}"),
        Check.at_most("median-base height p_z'", worst["base"], 1e-9, "m", f"eq. 3.9, {n}"),
        Check.at_most("Delta passive angles theta_2, theta_3", worst["passive"], 1e-9, "rad", f"eq. 3.24-3.25, {n}"),
        Check.at_most("lower angles theta_m, theta_n (3 chains)", worst["lower"], 1e-9, "rad", f"eq. 3.11, {n}"),
        Check.at_most("closure gap after initialiser", worst["gap"], 1e-9, "m", f"eq. 3.4, 3.15, {n}"),
        Check.at_most("gear/belt couplings after initialiser", worst["coupling"], 1e-9, "rad",
                      f"eq. 3.30, 3.35, 3.38 as MJCF equalities, {n}"),
        Check.at_most("J vs constraint-consistent finite differences", worst["J_fd"], 1e-6, "rel",
                      f"eq. 4.28, central FD h=1e-6, {n}"),
        Check.at_most("J vs MuJoCo constraint null space", worst["J_null"], 1e-6, "rel", f"eq. 4.28, {n}"),
    ]


def _keyframe_checks(model, data, p) -> list[Check]:
    out = []
    for k in range(model.nkey):
        mujoco.mj_resetDataKeyframe(model, data, k)
        mujoco.mj_forward(model, data)
        gap, ang = equality_violation(model, data)
        out.append(Check.at_most(f"keyframe '{model.key(k).name}' constraint residual", max(gap, ang), 1e-9,
                                 "m|rad", "every equality row"))
    return out


def _design_numbers(model, data, idx, p) -> list[Check]:
    mujoco.mj_resetDataKeyframe(model, data, model.key("low_ict").id)
    mujoco.mj_forward(model, data)
    P = data.site_xpos[idx.ee_site].copy()
    base = float(data.xpos[idx.base_body][2])
    home = model.key("home").id
    mujoco.mj_resetDataKeyframe(model, data, home)
    mujoco.mj_forward(model, data)
    mot_home = np.abs(data.qpos[idx.motor_q]).max()
    return [
        Check.close("low_ict: P_z", P[2], 0.511, 1e-3, "m", "docs/architecture.md, §4.8 (3 digits)"),
        Check.at_most("low_ict: |P_x|, |P_y|", np.abs(P[:2]).max(), 1e-9, "m", "docs/architecture.md, §4.8"),
        Check.close("low_ict: median-base height", base, 0.1417, 5e-5, "m", "docs/architecture.md (4 digits)"),
        Check.close("lower dead point asin((l-r-n)/m)", np.degrees(p.theta_m_dead_low), 21.62, 5e-3, "deg",
                    "docs/architecture.md, Fig. 5.3"),
        Check.at_most("lower dead point is the direct singularity |J_x,base|", abs(
            K.lower_jacobian_parts(K.dk([p.theta_10] * 3 + [p.theta_m_dead_low + 1e-12], p), p)[0]), 1e-5, "m",
            "eq. 4.25"),
        Check.at_most("home: motor angles are zero", mot_home, 1e-12, "rad", "eq. 3.30, 3.35"),
    ]


def _simulate(model, data, idx, hold: bool, T: float = 1.0):
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    th0 = data.qpos[idx.motor_q].copy()
    lim = model.actuator_ctrlrange[:, 1]
    gap_max = rot_max = mot_err = 0.0
    dw2 = w2 = 0.0
    for _ in range(int(round(T / model.opt.timestep))):
        if hold:
            tau = -HOLD_KP * (data.qpos[idx.motor_q] - th0) - HOLD_KD * data.qvel[idx.motor_dq]
            data.ctrl[:] = np.clip(tau, -lim, lim)
        else:
            data.ctrl[:] = 0.0
        mujoco.mj_step(model, data)
        gap, _ = equality_violation(model, data)
        gap_max = max(gap_max, gap)
        rot_max = max(rot_max, ee_rotation_angle(data, idx.ee_body))
        q, qd = data.qpos[idx.q], data.qvel[idx.dq]
        # motor-angle error seen at the joints (T_v^-1), comparable with the gap bound
        Tv = tr.motor_jacobian(q)
        mot_err = max(mot_err, np.abs(np.linalg.solve(Tv, data.qpos[idx.motor_q] - tr.motor_angles(q))).max())
        wm = Tv @ qd
        dw2 += float(np.sum((data.qvel[idx.motor_dq] - wm) ** 2))
        w2 += float(np.sum(wm**2))
    finite = bool(np.isfinite(data.qpos).all() and np.isfinite(data.qvel).all())
    warnings = int(sum(w.number for w in data.warning))
    vel_err = np.sqrt(dw2 / max(w2, 1e-300))
    return finite, gap_max, rot_max, mot_err, vel_err, warnings, data.qpos[idx.q].copy()


def _simulation_checks(model, data, idx, p) -> list[Check]:
    dt = model.opt.timestep
    fin, gap, rot, mot, vel, warn, qend = _simulate(model, data, idx, hold=False)
    hfin, hgap, hrot, _, _, hwarn, hq = _simulate(model, data, idx, hold=True)
    ref = f"dt={dt:g} s, 1 s"
    q_home = np.array([p.theta_10] * 3 + [p.theta_m0])
    return [
        Check.at_most("fall, zero torque: non-finite state", 0.0 if fin else 1.0, 0.0, "", ref),
        Check.at_most("fall, zero torque: equality gap", gap, GAP_MAX, "m", ref),
        Check.at_most("fall, zero torque: end-effector rotation", rot, ROT_MAX, "rad", ref),
        Check.at_most("fall, zero torque: solver warnings", warn, 0, "", ref),
        Check.at_most("fall: motor angles vs eq. 3.30/3.35 on plant q (at joints)", mot, MOT_ERR_MAX, "rad", ref),
        Check.at_most("fall: motor speeds vs eq. 3.33/3.37/3.42 on plant dq", vel, 1e-2, "rms rel", ref),
        Check.at_most("fall: arms reached their stops (it did fall)", float(-(q_home[0] - qend[:3]).max() + 0.5),
                      0.0, "rad", "theta_1i dropped by > 0.5 rad"),
        Check.at_most("stand, rotor PD: non-finite state", 0.0 if hfin else 1.0, 0.0, "", ref),
        Check.at_most("stand, rotor PD: equality gap", hgap, GAP_MAX, "m", ref),
        Check.at_most("stand, rotor PD: end-effector rotation", hrot, ROT_MAX, "rad", ref),
        Check.at_most("stand, rotor PD: drift of q", np.abs(hq - q_home).max(), 0.05, "rad", ref),
        Check.at_most("stand, rotor PD: solver warnings", hwarn, 0, "", ref),
    ]


def _actuator_checks(model, p) -> list[Check]:
    out = []
    for k in range(4):
        name = f"motor_{k + 1}"
        aid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
        ok = aid >= 0 and abs(model.actuator_ctrlrange[aid, 1] - p.C_max[k]) < 1e-12
        out.append(Check.at_most(f"actuator {name} range = C_max", 0.0 if ok else 1.0, 0.0, "", "Fig. 2.10"))
    for name in (*ARM_JOINTS, "theta_m", *CRANK_JOINTS[1:]):
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name) < 0:
            raise ValueError(f"the model has no joint {name!r}: not a haptic-interface model of mjcf.py")
    jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "theta_m")
    lo, hi = model.jnt_range[jid]
    out.append(Check.at_most("theta_m limits inside the dead points",
                             float(lo < p.theta_m_dead_low or hi >= p.theta_m_alignment), 0.0, "", "Fig. 5.3"))
    out.append(Check.at_most("theta_m limits outside the working range",
                             float(lo > p.theta_m_working[0] or hi < p.theta_m_working[1]), 0.0, "", "§4.6"))
    return out


def run_checks(model_path: str, p: HapticInterfaceParams = DEFAULT) -> list[Check]:
    model = mujoco.MjModel.from_xml_path(model_path)
    data = mujoco.MjData(model)
    idx = Indices(model)
    return (
        _actuator_checks(model, p)
        + _keyframe_checks(model, data, p)
        + _design_numbers(model, data, idx, p)
        + _kinematic_checks(model, data, idx, p)
        + _simulation_checks(model, data, idx, p)
    )
