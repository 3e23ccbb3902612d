"""The plant of a scenario linearised at an operating point (``haptic-sim linearize``).

The plant is what lies between the controller's current references and the sensors
(haptic_sim.cosim): the current loops (thesis §8.1.7, eq. 8.28-8.29, with the back-EMF),
the transmission and the multibody model in MuJoCo (:mod:`.manifold`: minimal
coordinates on the closed chains' constraint manifold), the force sensor (§8.1.8). Its
state, per device with n_m mechanical degrees of freedom and n motors:

- q_I, v_I (2 n_m): the independent coordinates and their speeds (the motor shafts);
- i, v, z per motor (3 n, with ``actuators.enabled``): the winding current, the
  amplifier's output voltage and the PI's integral term of the current loop;
- f per axis (3, with a force sensor of finite ``bandwidth_hz``): its low-pass filter.

Inputs ``i_ref_<k>_A`` and ``F_op_<axis>_N`` (the hand's force on the knob, at its centre of
mass); outputs ``theta_mot_<k>_rad`` (the encoders, unquantised), ``F_m_<axis>_N`` (the force
sensor, where the device has one: -F_op low-passed) and ``P_<axis>_m`` (the knob: the
1-DOF rig's handle, the S.L.O.T.H.'s platform), on the axes the knob moves along. The
operator's hand is not part of the plant: F_op is its input. Left out, as not
linearisable or not linear: dry friction (Coulomb, frictionloss), the current and voltage
clamps, the encoders' quantisation, the sensor's noise and bias.

The discrete model is the ZOH equivalent over Ts = Tc (python-control's ``sample``). The
force sensor's own filter is discretised by the Tustin rule in the loop
(haptic_sim.engine.sensors), so its discrete rows approximate it there.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import control
import mujoco
import numpy as np
import scipy.io

from haptic_sim import signals as S
from haptic_sim.engine.actuators import CurrentLoop
from haptic_sim.signals import AXES

from .manifold import Manifold, linearise
from .operating_point import OperatingPoint

#: states whose weight in a mode's eigenvector is at least this share of the largest are its dominant ones
DOMINANT_SHARE = 0.3


@dataclass(frozen=True)
class Plant:
    """A linear plant x' = A x + B u, y = C x + D u and its ZOH equivalent over Ts."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    Ad: np.ndarray
    Bd: np.ndarray
    Cd: np.ndarray
    Dd: np.ndarray
    Ts: float
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]
    t_s: float  #: the operating point's time in the scenario


def _unit(model, dof) -> str:
    """The unit of a dof's coordinate: m for a slide joint, else rad."""
    return "m" if model.jnt_type[model.dof_jntid[dof]] == mujoco.mjtJoint.mjJNT_SLIDE else "rad"


def plant_at(op: OperatingPoint) -> Plant:
    """The linear plant at the operating point (module docstring)."""
    pl = op.plant
    mot, knob = pl.motor_joints, pl.knob_joints
    n = len(pl.motors)
    mf = Manifold(pl.model, op.data, mot.dof_adr)

    def positions(qpos):
        return np.concatenate([mot.scale * qpos[mot.qpos_adr], knob.scale * qpos[knob.qpos_adr]])

    mech = linearise(mf, op.data.ctrl[:n], op.F_op, pl.knob, positions)
    n_m = len(mech.independent)
    C_pos = mech.C
    axes = [a for a in range(3) if np.max(np.abs(C_pos[n + a])) > 1e-9 * np.max(np.abs(C_pos[n:]))]
    units = [_unit(mf.m, i) for i in mech.independent]
    states = [f"q_{c}_{u}" for c, u in zip(mech.coordinate_names, units)]
    states += [f"dq_{c}_{u}_per_s" for c, u in zip(mech.coordinate_names, units)]
    # the motor speeds as functions of v_I at the operating point (the back-EMF's omega)
    Omega = mot.scale[:, None] * mf.tangent(mf.q0)[mot.dof_adr]
    A, B_i, electrical = _with_actuators(mech.A, mech.B_tau, op.actuators, Omega)
    states += electrical
    B_F = np.zeros((len(A), len(axes)))
    B_F[: 2 * n_m] = mech.B_F[:, axes]
    B = np.hstack([B_i, B_F])
    n_plant = len(A)
    outputs = [S.THETA_MOT.column(k + 1) for k in range(n)]
    blocks = [(np.pad(C_pos[:n], ((0, 0), (0, n_plant - 2 * n_m))), np.zeros((n, B.shape[1])))]
    if pl.force_sensor:
        A, B, C_f, D_f = _force_sensor(A, B, op.force_bandwidth_hz, n, len(axes))
        states += [] if op.force_bandwidth_hz is None else [f"f_{AXES[a]}_N" for a in axes]
        outputs += [S.F_M.column(AXES[a]) for a in axes]
        blocks.append((C_f, D_f))
    blocks.append((np.pad(C_pos[[n + a for a in axes]], ((0, 0), (0, n_plant - 2 * n_m))),
                   np.zeros((len(axes), B.shape[1]))))
    outputs += [S.P.column(AXES[a]) for a in axes]
    C = np.vstack([np.pad(c, ((0, 0), (0, len(A) - c.shape[1]))) for c, _ in blocks])
    D = np.vstack([d for _, d in blocks])
    inputs = [S.I_REF.column(k + 1) for k in range(n)] + [S.F_OP.column(AXES[a]) for a in axes]
    sysd = control.sample_system(control.ss(A, B, C, D), op.Tc, method="zoh")
    return Plant(A, B, C, D, sysd.A, sysd.B, sysd.C, sysd.D, op.Tc, tuple(states), tuple(inputs),
                 tuple(outputs), op.t)


def _with_actuators(A_m, B_tau, act, Omega):
    """(A, B_i, state names): the mechanics x' = A_m x + B_tau tau driven by the actuators
    from i_ref. A current loop per motor (CurrentLoop.state_space: x_e = (i, v, z), inputs
    i_ref and the shaft speed omega = Omega v_I, the back-EMF) gives tau = K_t i; ideal
    actuators tau = K_t i_ref, no states."""
    Kt = np.asarray(act.Kt, float)
    if not isinstance(act, CurrentLoop):
        return A_m, B_tau * Kt, []
    n_m2, n = A_m.shape[0], len(Kt)
    A = np.zeros((n_m2 + 3 * n, n_m2 + 3 * n))
    A[:n_m2, :n_m2] = A_m
    B_i = np.zeros((len(A), n))
    names = []
    for k in range(n):
        Ae, Be, _ = act.state_space(k)
        e = n_m2 + 3 * k
        A[e : e + 3, e : e + 3] = Ae
        A[e : e + 3, n_m2 // 2 : n_m2] = np.outer(Be[:, 1], Omega[k])
        A[:n_m2, e] = B_tau[:, k] * Kt[k]
        B_i[e : e + 3, k] = Be[:, 0]
        names += [f"i_{k + 1}_A", f"v_{k + 1}_V", f"z_{k + 1}_V"]
    return A, B_i, names


def _force_sensor(A, B, bandwidth_hz, n, n_axes):
    """(A, B, C, D) with the force sensor: F_m = -F_op, through 1/(1 + s/w_c) where it has a
    finite bandwidth (states f, f' = w_c (-F_op - f), F_m = f)."""
    n_x = A.shape[0]
    if bandwidth_hz is None:
        D = np.zeros((n_axes, B.shape[1]))
        D[:, n:] = -np.eye(n_axes)
        return A, B, np.zeros((n_axes, n_x)), D
    wc = 2.0 * np.pi * bandwidth_hz
    A2 = np.zeros((n_x + n_axes, n_x + n_axes))
    A2[:n_x, :n_x] = A
    A2[n_x:, n_x:] = -wc * np.eye(n_axes)
    B2 = np.vstack([B, np.zeros((n_axes, B.shape[1]))])
    B2[n_x:, n:] = -wc * np.eye(n_axes)
    C = np.zeros((n_axes, n_x + n_axes))
    C[:, n_x:] = np.eye(n_axes)
    return A2, B2, C, np.zeros((n_axes, B.shape[1]))


def modes(plant: Plant) -> list[dict]:
    """The plant's modes, by frequency: per eigenvalue lambda (one of each complex pair) its
    frequency |lambda|/2pi [Hz], damping ratio -Re lambda/|lambda| (None at lambda = 0) and
    dominant states: those whose participation factor |w_i v_i| (left and right
    eigenvectors, w V = I: independent of the states' units, summing to 1) is at least
    DOMINANT_SHARE of the largest."""
    lam, V = np.linalg.eig(plant.A)
    W = np.linalg.inv(V)
    out = []
    for j in np.argsort(np.abs(lam)):
        l = lam[j]
        if l.imag < 0:
            continue
        p = np.abs(W[j] * V[:, j])
        dom = [plant.state_names[i] for i in np.argsort(-p) if p[i] >= DOMINANT_SHARE * p.max()]
        mag = abs(l)
        out.append({"eigenvalue": [float(l.real), float(l.imag)], "frequency_Hz": float(mag / (2 * np.pi)),
                    "damping_ratio": float(-l.real / mag) if mag > 0 else None, "dominant": dom})
    return out


def format_modes(plant: Plant, table: list[dict]) -> str:
    lines = [f"plant at t = {plant.t_s:g} s: {len(plant.state_names)} states, {len(plant.input_names)} inputs, "
             f"{len(plant.output_names)} outputs; Ts = {plant.Ts:g} s",
             f"{'frequency [Hz]':>15} {'damping':>9}  dominant states"]
    for m in table:
        z = "-" if m["damping_ratio"] is None else f"{m['damping_ratio']:.4f}"
        lines.append(f"{m['frequency_Hz']:15.4g} {z:>9}  {', '.join(m['dominant'])}")
    return "\n".join(lines)


def write(plant: Plant, table: list[dict], out: Path) -> list[Path]:
    """DIR/plant.mat, DIR/plant.npz (the matrices, Ts, the names), DIR/modes.json."""
    out.mkdir(parents=True, exist_ok=True)
    arrays = {k: getattr(plant, k) for k in ("A", "B", "C", "D", "Ad", "Bd", "Cd", "Dd")}
    names = {k: np.array(getattr(plant, k), dtype=object) for k in ("state_names", "input_names", "output_names")}
    scipy.io.savemat(out / "plant.mat", {**arrays, "Ts": plant.Ts, "t_s": plant.t_s, **names})
    np.savez(out / "plant.npz", **arrays, Ts=plant.Ts, t_s=plant.t_s,
             **{k: np.array(getattr(plant, k)) for k in names})
    (out / "modes.json").write_text(json.dumps({"t_s": plant.t_s, "states": list(plant.state_names),
                                                "modes": table}, indent=2) + "\n")
    return [out / "plant.mat", out / "plant.npz", out / "modes.json"]
