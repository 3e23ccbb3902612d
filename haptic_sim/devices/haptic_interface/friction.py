"""The friction elements of the haptic interface in MuJoCo (laws: haptic_sim.engine.friction).

Where they act (models/haptic_interface/README.md, "Friction"):

- pins: the twelve hinges pin_ij_a, pin_ij_b of the parallelograms at B_i (§8.1.3, Fig. 8.9).
  Their constant ``frictionloss`` (class ``pin``) stays; journal friction adds
  mu r |F_radial|, F_radial the reaction the rod gets from the arm (MuJoCo's
  ``cfrc_int`` after ``mj_rnePostConstraint``, i.e. its constraint forces) minus its
  component along the pin's axis (a thrust load, not a journal one);
- stage 3->4 of chain i: tendon ``mesh_34_i`` = theta_mot,i - theta_m,i, the pinion's
  rotation relative to its carrier (the crank), the coordinate the mesh slides along
  (eq. 3.32: it is also theta_ing,rel / tau_34);
- stage 5->6 of chain i: tendon ``mesh_56_i`` = theta_ing,i - theta_n,i, wheel 5 relative
  to its carrier rod n (eq. 3.36-3.37);
- belt stage: tendon ``belt`` = theta_mot,4, the losses of both belts and their bearings
  referred to pulley 1 (eq. 3.28 makes the other shafts fixed multiples of it).

A stage is either a friction constraint whose limit follows the Stribeck curve (updated
before every physics step from the coordinate's speed), or a LuGre element (MuJoCo's
``dcmotor`` with ``input`` none and no motor constant: a passive bristle state on the
tendon). Viscous friction is the tendon's ``damping`` in both cases (implicit in MuJoCo's
integrator). This module reads the scenario's ``device.overrides.friction`` by attribute;
it imports nothing from the configuration.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import mujoco
import numpy as np

from haptic_sim.engine import friction as law
from .joint_map import CRANK_JOINTS, MOTOR_JOINTS
from haptic_sim.engine.jit import njit

#: the friction coordinate of each stage: tendon name -> [(joint, coefficient)]
STAGE_TENDONS = {
    "gear_34": {f"mesh_34_{i + 1}": [(MOTOR_JOINTS[i], 1.0), (CRANK_JOINTS[i], -1.0)] for i in range(3)},
    "gear_56": {f"mesh_56_{i + 1}": [(f"ing_{i + 1}", 1.0), (f"theta_n_{i + 1}", -1.0)] for i in range(3)},
    "belt": {"belt": [(MOTOR_JOINTS[3], 1.0)]},
}
PIN_PREFIX = "pin_"


def solref_of(fr, dt: float) -> tuple[float, float]:
    """The friction constraints' solref: the scenario's, or (2 dt, 1)."""
    return tuple(fr.solreffriction) if fr.solreffriction is not None else (2.0 * dt, 1.0)


def needs_spec(fr) -> bool:
    """Whether the model must be rebuilt (stage tendons, LuGre actuators) rather than adjusted."""
    return any(getattr(fr, s).model != "none" for s in STAGE_TENDONS)


def edit_spec(spec: mujoco.MjSpec, fr, dt: float, inertia=None) -> None:
    """Add the tendons of the stages switched on (friction constraint or viscous part), and
    the LuGre actuators when ``inertia`` (tendon name -> J [kg·m²] at the keyframe, from
    :func:`coordinate_inertia` on the model without them) is given."""
    solref = solref_of(fr, dt)
    for stage, tendons in STAGE_TENDONS.items():
        sf = getattr(fr, stage)
        if sf.model == "none":
            continue
        for name, joints in tendons.items():
            t = spec.add_tendon(name=name)
            for joint, coef in joints:
                t.wrap_joint(joint, coef)
            t.damping = [sf.viscous_Nms, 0.0, 0.0]  # (linear, higher-order terms)
            if sf.model == "constraint":
                t.frictionloss = sf.static_Nm  # at rest; the update follows the Stribeck curve
                t.solref_friction = solref
                t.solimp_friction = fr.solimpfriction
            elif inertia is not None:
                s0, s1 = law.lugre_coefficients(inertia[name], sf.lugre_frequency_hz, sf.lugre_damping_ratio)
                a = spec.add_actuator(name=f"lugre_{name}", target=name, trntype=mujoco.mjtTrn.mjTRN_TENDON)
                a.set_to_dcmotor(motorconst=[0.0, 0.0], resistance=1.0,
                                 lugre=[s0, s1, sf.coulomb_Nm, sf.static_Nm, sf.stribeck_velocity_rad_s],
                                 ctrlspec=int(mujoco.mjtCtrlInput.mjINPUT_NONE))


def lugre_tendons(fr) -> list[str]:
    return [n for s, ts in STAGE_TENDONS.items() if getattr(fr, s).model == "lugre" for n in ts]


def coordinate_inertia(model: mujoco.MjModel, data: mujoco.MjData, tendons) -> dict[str, float]:
    """Inertia each fixed tendon's coordinate shows at the current state, with every
    constraint active: a unit generalized force J_t^T on the tendon gives the tendon an
    acceleration 1/J (the difference of two mj_forward calls, so bias forces cancel)."""
    out = {}
    saved = data.qfrc_applied.copy()
    mujoco.mj_forward(model, data)
    qacc0 = data.qacc.copy()
    for name in tendons:
        tid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, name)
        Jt = np.zeros(model.nv)  # a fixed tendon's Jacobian: its joint coefficients
        adr, num = model.tendon_adr[tid], model.tendon_num[tid]
        for w in range(adr, adr + num):
            Jt[model.jnt_dofadr[model.wrap_objid[w]]] = model.wrap_prm[w]
        data.qfrc_applied[:] = saved + Jt
        mujoco.mj_forward(model, data)
        out[name] = 1.0 / float(Jt @ (data.qacc - qacc0))
    data.qfrc_applied[:] = saved
    mujoco.mj_forward(model, data)
    return out


class FrictionUpdate:
    """Called before every physics step: sets the limits of the state-dependent friction
    constraints from the last step's state (one step of lag, O(dt)).

    - stage constraints: limit = Stribeck curve g(omega) of the tendon's speed now;
    - pins with journal friction: limit = constant frictionloss + mu(omega) r |F_radial|,
      F_radial from the reactions of the last solved step (cfrc_int)."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, fr):
        self.m, self.d = model, data
        # stage constraints: tendon ids, their (dof, coef) pairs, the Stribeck parameters
        tids, dofs, coefs, tc, ts, ws = [], [], [], [], [], []
        for stage, tendons in STAGE_TENDONS.items():
            sf = getattr(fr, stage)
            if sf.model != "constraint":
                continue
            for name, joints in tendons.items():
                tids.append(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, name))
                pair = [model.jnt_dofadr[model.joint(j).id] for j, _ in joints] + [0] * (2 - len(joints))
                dofs.append(pair)
                coefs.append([c for _, c in joints] + [0.0] * (2 - len(joints)))
                tc.append(sf.coulomb_Nm), ts.append(sf.static_Nm), ws.append(sf.stribeck_velocity_rad_s)
        self.tids = np.array(tids, dtype=int)
        self.tdofs, self.tcoefs = np.array(dofs, dtype=int).reshape(-1, 2), np.array(coefs).reshape(-1, 2)
        self.tc, self.ts, self.ws = np.array(tc), np.array(ts), np.array(ws)
        # journal friction at the pins
        self.pins = fr.pins if fr.pins.journal else None
        jnts = [j for j in range(model.njnt) if model.joint(j).name.startswith(PIN_PREFIX)]
        self.pin_jnts = np.array(jnts if self.pins else [], dtype=int)
        self.pin_dofs = model.jnt_dofadr[self.pin_jnts]
        self.pin_bodies = model.jnt_bodyid[self.pin_jnts]
        self.pin_load = np.zeros(self.pin_jnts.size)  #: last radial reaction per pin [N]
        if self.pins is not None:
            p = self.pins
            self.journal = Journals(self.pin_bodies, self.pin_jnts, self.pin_dofs,
                                    model.dof_frictionloss[self.pin_dofs].copy(), p.radius_m, p.mu_kinetic,
                                    p.mu_static, p.stribeck_velocity_rad_s)
            model.dof_solref[self.pin_dofs] = solref_of(fr, model.opt.timestep)
            model.dof_solimp[self.pin_dofs] = fr.solimpfriction
        self()

    @property
    def empty(self) -> bool:
        return self.tids.size == 0 and self.pins is None

    def __call__(self) -> None:
        m, d = self.m, self.d
        if self.tids.size:
            _stage_limits(d.qvel, self.tdofs, self.tcoefs, self.tc, self.ts, self.ws, self.tids, m.tendon_frictionloss)
        if self.pins is not None:
            mujoco.mj_rnePostConstraint(m, d)
            _journal_limits(d.cfrc_int, d.xaxis, d.qvel, self.journal, self.pin_load, m.dof_frictionloss)


@njit
def _stage_limits(qvel, dofs, coefs, tc, ts, ws, tids, out):
    """out[tid] = Stribeck curve of the tendon's speed (engine.friction.stribeck_limit)."""
    for k in range(tids.size):
        v = qvel[dofs[k, 0]] * coefs[k, 0] + qvel[dofs[k, 1]] * coefs[k, 1]
        x = v / ws[k]
        out[tids[k]] = tc[k] + (ts[k] - tc[k]) * math.exp(-x * x)


class Journals(NamedTuple):
    """The pins with journal friction, as :func:`_journal_limits` reads them (a record: numba
    takes it as one argument, haptic_sim.loop_state)."""

    bodies: np.ndarray  #: the rods' body ids (their cfrc_int rows)
    jnts: np.ndarray  #: the pins' joint ids (their xaxis rows)
    dofs: np.ndarray  #: the pins' dof addresses
    base: np.ndarray  #: the constant frictionloss of each pin [N m]
    radius: float  #: the journal radius r [m]
    mu_k: float  #: kinetic friction coefficient
    mu_s: float  #: static friction coefficient
    omega_s: float  #: Stribeck speed [rad/s]


@njit
def _journal_limits(cfrc_int, xaxis, qvel, pins, load, out):
    """load = |radial part of the force on the rod from its parent| (cfrc_int[:, 3:], minus its
    component along the hinge axis); out[dof] = base + mu(omega) r load
    (engine.friction.journal_limit), for the pins of the :class:`Journals` record."""
    bodies, jnts, dofs, base = pins.bodies, pins.jnts, pins.dofs, pins.base
    radius, mu_k, mu_s, omega_s = pins.radius, pins.mu_k, pins.mu_s, pins.omega_s
    for k in range(jnts.size):
        f0, f1, f2 = cfrc_int[bodies[k], 3], cfrc_int[bodies[k], 4], cfrc_int[bodies[k], 5]
        a0, a1, a2 = xaxis[jnts[k], 0], xaxis[jnts[k], 1], xaxis[jnts[k], 2]
        fa = f0 * a0 + f1 * a1 + f2 * a2
        r0, r1, r2 = f0 - fa * a0, f1 - fa * a1, f2 - fa * a2
        load[k] = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
        x = qvel[dofs[k]] / omega_s
        out[dofs[k]] = base[k] + radius * load[k] * (mu_k + (mu_s - mu_k) * math.exp(-x * x))


def build_model(path, fr, dt: float, keyframe: str) -> mujoco.MjModel:
    """The device model with the stages' tendons and LuGre elements, compiled from an
    MjSpec of ``path``. The LuGre stiffness needs the coordinate's inertia, measured on the
    model without the LuGre elements at ``keyframe`` (before the scenario's overrides, e.g.
    without a payload), so the model is compiled twice when a stage is LuGre."""
    def compiled(inertia):
        spec = mujoco.MjSpec.from_file(str(path))
        edit_spec(spec, fr, dt, inertia)
        model = spec.compile()
        model.opt.timestep = dt
        return model

    model = compiled(None)
    names = lugre_tendons(fr)
    if not names:
        return model
    data = mujoco.MjData(model)
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, keyframe)
    if key >= 0:
        mujoco.mj_resetDataKeyframe(model, data, key)
    return compiled(coordinate_inertia(model, data, names))
