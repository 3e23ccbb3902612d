"""The scenario's sampled-data closed loop at its operating point: the linear plant
(:mod:`.linearize`) sampled by the loop's ZOH with its delays, the discrete controller
linearised at the same point, wired with python-control.

The sampled plant (Åström & Wittenmark, *Computer-Controlled Systems*, 3rd ed., §2.3,
systems with time delay): the references computed at t = k Tc act from k Tc + tau,
tau = d Tc + alpha Tc (0 <= alpha < 1: the D/A delay Tc/2, the computation delay Tc), so

    x_{k+1} = Phi x_k + Gamma_0 u_{k-d} + Gamma_1 u_{k-d-1},
    Gamma_0 = int_0^{(1-alpha) Tc} e^{A s} ds B,  Gamma_1 = e^{A (1-alpha) Tc} int_0^{alpha Tc} e^{A s} ds B,

with the past inputs as extra states. The loop samples the plant's outputs at k Tc.

Controllers: the 1-DOF rig's virtual wall (controllers/virtual_wall.py), F_k = a . F_d(x_k a,
v_k a) with v_k = (x_k - x_{k-1})/Tc, x_k = r theta_k, i_ref = F_k r / K_t: linear in
(x_k, x_{k-1}) about the operating point, with the environment's stiffness K = -dF/dx and
damping B = -dF/dv there (central differences of its law).
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import control
import numpy as np
from scipy.linalg import expm

from haptic_sim import signals as S
from haptic_sim.batch.zwidth.theory import first_loss_of_stability
from haptic_sim.config.controller import VirtualWallSpec
from haptic_sim.config.scenario import ScenarioError

from .linearize import Plant
from .operating_point import OperatingPoint

#: central-difference steps of the environment's law: position [m], velocity [m/s]
H_X, H_V = 1e-7, 1e-6


def sampled_plant(plant: Plant, delay_s: float, n_inputs: int) -> control.StateSpace:
    """The plant's first ``n_inputs`` inputs (the current references) sampled over Ts by a
    ZOH delayed by delay_s (module docstring); its outputs at the samples."""
    A, B = plant.A, plant.B[:, :n_inputs]
    T, n = plant.Ts, A.shape[0]
    d = int(np.floor(delay_s / T + 1e-9))
    alpha = delay_s / T - d
    alpha = 0.0 if alpha < 1e-9 else alpha

    def flow(t):
        M = np.zeros((n + n_inputs, n + n_inputs))
        M[:n, :n], M[:n, n:] = A, B
        E = expm(M * t)
        return E[:n, :n], E[:n, n:]

    Phi, _ = flow(T)
    Phi_b, G0 = flow((1.0 - alpha) * T)
    G1 = Phi_b @ flow(alpha * T)[1]
    past = d + (1 if alpha else 0)  # inputs kept: u_{k-1} .. u_{k-past}
    N = n + past * n_inputs
    Ad, Bd = np.zeros((N, N)), np.zeros((N, n_inputs))
    Ad[:n, :n] = Phi

    def feed(j, G):  # the input u_{k-j} through G
        if j == 0:
            Bd[:n] += G
        else:
            Ad[:n, n + (j - 1) * n_inputs : n + j * n_inputs] += G

    feed(d, G0)
    if alpha:
        feed(d + 1, G1)
    if past:
        Bd[n : n + n_inputs] = np.eye(n_inputs)
        for j in range(1, past):
            Ad[n + j * n_inputs : n + (j + 1) * n_inputs, n + (j - 1) * n_inputs : n + j * n_inputs] = np.eye(n_inputs)
    C = np.hstack([plant.C, np.zeros((plant.C.shape[0], past * n_inputs))])
    D = plant.D[:, :n_inputs] if not past else np.zeros((plant.C.shape[0], n_inputs))
    return control.ss(Ad, Bd, C, D, T, inputs=list(plant.input_names[:n_inputs]), outputs=list(plant.output_names))


@dataclass(frozen=True)
class WallLaw:
    """The virtual wall's law linearised at the operating point: F = F0 - K dx - B dv."""

    K: float  #: [N/m]
    B: float  #: [N·s/m]


def wall_law(op: OperatingPoint) -> WallLaw:
    """K = -dF/dx, B = -dF/dv of the environment along the rig's axis at (P, V) of the point."""
    axis = np.asarray(op.plant.params.axis, float)
    P, V = op.P, op.V

    def F(dx, dv):
        return float(axis @ op.environment.desired_force(P + dx * axis, V + dv * axis))

    K = 0.0 - (F(H_X, 0.0) - F(-H_X, 0.0)) / (2 * H_X)  # 0.0 -: no -0.0 where the law is flat
    B = 0.0 - (F(0.0, H_V) - F(0.0, -H_V)) / (2 * H_V)
    return WallLaw(K, B)


def virtual_wall(op: OperatingPoint, law: WallLaw) -> control.StateSpace:
    """The virtual wall as a discrete LTI over Tc: input theta_mot_1, output i_ref_1, state
    x_{k-1} = r theta_{k-1}: i_k = (r/K_t) (-(K + B/T) r theta_k + (B/T) x_{k-1})."""
    if not isinstance(op.scenario.controller, VirtualWallSpec):
        raise ScenarioError(f"controller: the closed loop is linearised for the virtual_wall controller "
                            f"(got {op.scenario.controller.type!r}; set controller: {{type: virtual_wall}})")
    r, Kt, T = op.plant.params.capstan_radius_m, float(op.actuators.Kt[0]), op.Tc
    g = r / Kt
    return control.ss([[0.0]], [[r]], [[g * law.B / T]], [[-g * (law.K + law.B / T) * r]], T,
                      inputs=[S.THETA_MOT.column(1)], outputs=[S.I_REF.column(1)])


@dataclass(frozen=True)
class ClosedLoop:
    """The sampled-data loop: its poles (z plane), the gain margin (ratio) and phase margin
    [deg] at the plant input, their crossover frequencies [Hz]."""

    poles: np.ndarray
    gain_margin: float
    phase_margin_deg: float
    phase_crossover_Hz: float
    gain_crossover_Hz: float

    @property
    def stable(self) -> bool:
        return bool(np.max(np.abs(self.poles)) < 1.0)


def _loop(Gd: control.StateSpace, Cd: control.StateSpace):
    """(closed loop, return ratio at the plant input): Cd's outputs drive Gd's inputs of the
    same names, Gd's outputs named as Cd's inputs feed Cd (positive feedback: Cd carries
    its own sign); the return ratio -Cd G in the negative-feedback convention."""
    G = Gd[list(Cd.input_labels), list(Cd.output_labels)]
    return control.feedback(G, Cd, sign=+1), -(Cd * G)


def close(Gd: control.StateSpace, Cd: control.StateSpace) -> ClosedLoop:
    """Controller Cd on the sampled plant Gd: the poles, and the margins of the loop broken
    at the plant input (python-control's stability_margins on its frequency response)."""
    cl, L = _loop(Gd, Cd)
    gm, pm, _, w_pc, w_gc, _ = control.stability_margins(L, method="frd")
    to_hz = 1.0 / (2.0 * np.pi)
    return ClosedLoop(np.asarray(cl.poles()), float(gm), float(pm), float(w_pc) * to_hz, float(w_gc) * to_hz)


def wall_boundary(op: OperatingPoint, plant: Plant, B: float, rel_tol: float = 1e-9) -> float:
    """K_max [N/m] at wall damping B: the largest K of the stable range of the linear loop
    (theory.first_loss_of_stability, scanned from the rig's mass and damping). The sampled
    plant is strictly proper and the wall's matrices affine in K, so the closed loop's
    matrix is A_0 + K A_1, wired once (at K = 0 and 1) and scanned by its eigenvalues."""
    Gd = sampled_plant(plant, op.delay_s, len(op.plant.motors))
    if np.any(Gd.D):
        raise ValueError("the sampled plant has a direct feedthrough: the loop is not affine in K")
    A0, A1 = (_loop(Gd, virtual_wall(op, WallLaw(K, B)))[0].A for K in (0.0, 1.0))
    A1 = A1 - A0
    m, b = op.plant.apparent_mass_damping(op.plant.params.axis)
    T = op.Tc

    def radius(K):
        return float(np.max(np.abs(np.linalg.eigvals(A0 + K * A1))))

    return first_loss_of_stability(radius, (b + abs(B) + m / T) / T, rel_tol)


def report(op: OperatingPoint, plant: Plant) -> dict:
    """The closed loop of a virtual-wall scenario at its operating point: the wall's linearised
    law, the loop's poles (z plane, as [re, im]), its margins and the predicted K_max at the
    law's B (JSON-ready)."""
    law = wall_law(op)
    loop = close(sampled_plant(plant, op.delay_s, len(op.plant.motors)), virtual_wall(op, law))
    def finite(x):  # an infinite or undefined margin: none
        return x if np.isfinite(x) else None

    return {"t_s": op.t, "K_N_per_m": law.K, "B_Ns_per_m": law.B, "stable": loop.stable,
            "poles": [[float(z.real), float(z.imag)] for z in loop.poles],
            "gain_margin": finite(loop.gain_margin), "phase_margin_deg": finite(loop.phase_margin_deg),
            "phase_crossover_Hz": finite(loop.phase_crossover_Hz), "gain_crossover_Hz": finite(loop.gain_crossover_Hz),
            "K_max_N_per_m": wall_boundary(op, plant, law.B, rel_tol=1e-6)}


def write_report(op: OperatingPoint, plant: Plant, out: Path) -> tuple[str, Path] | None:
    """DIR/closed_loop.json (:func:`report`) and its summary line, for a virtual-wall
    scenario; None for another controller."""
    if not isinstance(op.scenario.controller, VirtualWallSpec):
        return None
    doc = report(op, plant)
    (out / "closed_loop.json").write_text(json.dumps(doc, indent=2) + "\n")
    return format_report(doc), out / "closed_loop.json"


def format_report(doc: dict) -> str:
    gm = "-" if doc["gain_margin"] is None else f"{doc['gain_margin']:.4g}"
    pm = "-" if doc["phase_margin_deg"] is None else f"{doc['phase_margin_deg']:.4g} deg"
    r = max(np.hypot(*z) for z in doc["poles"])
    return (f"closed loop (wall K = {doc['K_N_per_m']:.6g} N/m, B = {doc['B_Ns_per_m']:.6g} N s/m): "
            f"{'stable' if doc['stable'] else 'unstable'}, spectral radius {r:.6f}; gain margin {gm}, "
            f"phase margin {pm} at the plant input; K_max = {doc['K_max_N_per_m']:.6g} N/m at this B")
