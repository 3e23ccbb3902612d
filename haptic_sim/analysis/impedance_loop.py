"""The haptic interface's impedance controller (controllers/impedance.py, eq. 8.2-8.3)
linearised at the operating point and closed around the sampled plant, with the
operator's hand and the virtual wall.

The controller's state at the operating point is the run's own (its state words): one
sample of it, ``estimator.estimate`` then ``sample_kernel`` from F_d, is a map

    (x_v, x_p, x_e, theta_mot, F_m, F_d) -> (x_v+, x_p+, x_e+, i_ref, P, v)

with x_v the velocity filter's states (eq. 8.30-8.33, 2 per joint), x_p the impedance
PID's (eq. 8.3, one per I or D term and force axis) and x_e those of the other blocks
switched on (the disturbance observer's filters and held torque; tau_d's and tau_n's
acceleration filter lumps into x_v). :mod:`.controller_words` differentiates it by central
differences about the point over every word of the state and picks the states from the
map: exact in the LTI blocks (their rows are the DiscreteLTI matrices, kron'ed over the
channels; tests/test_impedance_loop.py checks it), to the differences' error in the rest
(the kinematics q(theta), P(q), J(q), the gravity torques T^-1 Q_g(q), J(q)^T (PID + F_d),
the null-space PD, the dynamics terms of tau_d, tau_oss and tau_n). The sample is
differentiated with its current clamp switched off, as the plant's clamps are left out: the
velocity filter's states are small numbers that reach i_ref through large gains, so a
difference step would take the perturbed reference to its clamp and clip the derivative (an
operating point at the clamp is refused). The resolver quantisation is left
out (it is not differentiable; its step 2 pi / 2^bits rad is far below the amplitudes of a
wall's oscillation). The environment is a static gain of (P, v): the law's derivatives at
the estimated P, v (a wall: F_d = (-K s - B v_n) n inside it, so dF_d = -n n^T (K dP + B dv)).
The force sensor's discrete filter (engine/sensors.py, DiscreteLTI.lowpass1) sits at the
controller's force input, on F_raw = -F_op.

The hand is part of the continuous plant: F_op = K_T (x_ref - P) + R_T (v_ref - V) (§8.1.5)
acts on every physics step, so about the point F_op = -K_T P - R_T V with V = C_P A x (P has no
feedthrough). The continuous plant's own force-sensor states, if any, are dropped: the loop
reads -F_op through the sensor's discrete filter instead.

The loop: the plant sampled by the loop's ZOH with its D/A and computation delays
(:func:`.closed_loop.sampled_plant`), wired to the controller by python-control's
``interconnect``. Its wall boundary K_max(B) is the first K where the closed loop's
spectral radius reaches 1. Its margins are taken at the plant input, one motor at a time
(:class:`ImpedanceLoop`). Left out with the plant's own omissions (dry friction, the
clamps): the resolver quantisation.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import control
import numpy as np

from haptic_sim import signals as S
from haptic_sim.config.controller import ImpedanceControllerSpec
from haptic_sim.config.scenario import ScenarioError
from haptic_sim.engine.environments import Wall
from haptic_sim.engine.lti import DiscreteLTI
from haptic_sim.signals import AXES

from .closed_loop import sampled_plant
from .controller_words import ControllerMap
from .controller_words import controller_map as over_words
from .linearize import Plant
from .operating_point import OperatingPoint

#: central-difference steps of the environment's law: position [m], velocity [m/s]
H_X, H_V = 1e-7, 1e-6
#: frequencies of the margins' grid
MARGIN_GRID = 4000


def _check(op: OperatingPoint):
    if not isinstance(op.scenario.controller, ImpedanceControllerSpec):
        raise ScenarioError(f"controller: the impedance loop is linearised for the impedance controller "
                            f"(got {op.scenario.controller.type!r})")
    if op.controller is None or op.controller.compiled() is None:
        raise ScenarioError("environment: the impedance loop is linearised for an environment with a compiled "
                            "law (a wall, a spring); choose one of those")


def controller_map(op: OperatingPoint) -> ControllerMap:
    """The controller's sample at the operating point, differentiated over its state words
    (:mod:`.controller_words`)."""
    _check(op)
    return over_words(op)


def environment_gains(law, P, v) -> tuple[np.ndarray, np.ndarray]:
    """(dF_d/dP, dF_d/dv) of the environment's law at (P, v), central differences."""
    G = np.zeros((3, 6))
    for j in range(6):
        e = np.zeros(6)
        e[j] = H_X if j < 3 else H_V
        G[:, j] = (law.desired_force(P + e[:3], v + e[3:]) - law.desired_force(P - e[:3], v - e[3:])) / (2 * e[j])
    return G[:, :3], G[:, 3:]


def wall_gains(op: OperatingPoint, K: float, B: float) -> tuple[np.ndarray, np.ndarray]:
    """The scenario's wall with stiffness K and damping B: its gains at the estimated point
    (which lies inside it: the linear law holds there)."""
    env = op.environment
    if not isinstance(env, Wall):
        raise ScenarioError("environment: the wall boundary is predicted for a wall (set environment: {type: wall})")
    cm_P = op.P
    if env.penetration(cm_P) >= 0.0:
        raise ScenarioError("--at: the knob is outside the wall at the operating point; the wall's law is not "
                            "linear there (give a time when it presses the wall)")
    return environment_gains(Wall(K, B, env.point, env.normal), cm_P, op.V)


def controller_ss(op: OperatingPoint, cm: ControllerMap, W_P, W_v) -> control.StateSpace:
    """The discrete controller over Tc: inputs theta_mot and F_raw = -F_op (named as F_m:
    the sensor's filter is inside), output i_ref; states (sensor filter, x_v, x_p)."""
    n_v, n_p, n = cm.n_v, cm.n_p + cm.n_e, cm.n_mot  # x_p and the other blocks' states after x_v
    M = cm.M
    r = np.cumsum([0, n_v, n_p, n, 3, 3])
    c = np.cumsum([0, n_v, n_p, n, 3, 3])
    cols = lambda j: slice(c[j], c[j + 1])
    # F_d = W_P P + W_v v, P and v = (x, theta) rows without F_d or F_m: fold the wall in
    W = np.hstack([W_P, W_v])
    Pv = M[r[3]:r[5]]
    M2 = M[:r[3], :c[4]] + M[:r[3], cols(4)] @ W @ Pv[:, :c[4]]
    nx = n_v + n_p
    A, B_th, B_f = M2[:nx, :nx], M2[:nx, nx:nx + n], M2[:nx, nx + n:]
    C, D_th, D_f = M2[nx:, :nx], M2[nx:, nx:nx + n], M2[nx:, nx + n:]
    if op.force_bandwidth_hz is None:
        As, Bs, Cs, Ds = np.zeros((0, 0)), np.zeros((0, 3)), np.zeros((3, 0)), np.eye(3)
    else:
        lp = DiscreteLTI.lowpass1(1.0 / (2 * np.pi * op.force_bandwidth_hz), op.Tc, 3, "tustin")
        As, Bs, Cs, Ds = (np.kron(np.eye(3), m) for m in (lp.Ad, lp.Bd, lp.Cd, lp.Dd))
    ns = As.shape[0]
    Ac = np.block([[As, np.zeros((ns, nx))], [B_f @ Cs, A]])
    Bc = np.block([[np.zeros((ns, n)), Bs], [B_th, B_f @ Ds]])
    Cc = np.hstack([D_f @ Cs, C])
    Dc = np.hstack([D_th, D_f @ Ds])
    axes = AXES[:3]
    return control.ss(Ac, Bc, Cc, Dc, op.Tc, inputs=[S.THETA_MOT.column(k + 1) for k in range(n)]
                      + [S.F_M.column(a) for a in axes], outputs=[S.I_REF.column(k + 1) for k in range(n)])


def hand_plant(op: OperatingPoint, plant: Plant) -> Plant:
    """The plant with the hand's spring-damper closed on the knob (module docstring): inputs
    i_ref, outputs theta_mot and F_raw = -F_op (named F_m_<axis>_N), the continuous
    force-sensor states dropped."""
    if op.scenario.operator is None:
        raise ScenarioError("operator: the impedance loop is closed through the hand; give an operator")
    K_T, R_T = op.scenario.operator.K_T, op.scenario.operator.R_T
    n = len(op.plant.motors)
    keep = [i for i, s in enumerate(plant.state_names) if not s.startswith("f_")]
    A, B, Cfull = plant.A[np.ix_(keep, keep)], plant.B[keep], plant.C[:, keep]
    p_rows = [plant.output_names.index(S.P.column(a)) for a in AXES[:3]]
    f_cols = [plant.input_names.index(S.F_OP.column(a)) for a in AXES[:3]]
    C_P = Cfull[p_rows]
    C_V = C_P @ A
    F_op = -(K_T * C_P + R_T * C_V)
    A_h = A + B[:, f_cols] @ F_op
    C = np.vstack([Cfull[:n], -F_op])
    names = tuple(S.THETA_MOT.column(k + 1) for k in range(n)) + tuple(S.F_M.column(a) for a in AXES[:3])
    return dataclasses.replace(plant, A=A_h, B=B[:, :n], C=C, D=np.zeros((C.shape[0], n)),
                               state_names=tuple(plant.state_names[i] for i in keep),
                               input_names=plant.input_names[:n], output_names=names)


@dataclass(frozen=True)
class ImpedanceLoop:
    """The closed loop at one wall: its poles (z plane) and, per motor, the gain margin
    (ratio) and phase margin [deg] of the loop broken at that motor's current reference
    with the other motors' loops closed (loop-at-a-time margins at the plant input)."""

    poles: np.ndarray
    gain_margins: tuple[float, ...]
    phase_margins_deg: tuple[float, ...]
    open_loop_unstable: tuple[int, ...]  #: L_k's poles outside the unit circle

    @property
    def stable(self) -> bool:
        return bool(np.max(np.abs(self.poles)) < 1.0)


def wire(Gd: control.StateSpace, Cd: control.StateSpace) -> control.StateSpace:
    """The closed loop: Cd's outputs drive Gd's inputs of the same names, Gd's outputs feed Cd
    (Cd carries its own sign), by python-control's interconnect."""
    return control.interconnect([Gd.copy(name="plant"), Cd.copy(name="controller")],
                                inplist=[], outlist=list(Cd.output_labels), check_unused=False)


def _margins(Gd, Cd):
    """Loop-at-a-time margins at the plant input (:class:`ImpedanceLoop`): the return ratio
    L_k of motor k with the other motors' loops closed, on a log grid of frequencies up to
    Nyquist; the gain margin 1/|L_k| where its phase crosses -180 deg (the smallest), the
    phase margin 180 deg + arg L_k where |L_k| crosses 1 (the smallest); and L_k's poles
    outside the unit circle (with any, the margins are read against the Nyquist count)."""
    G = Gd[list(Cd.input_labels), list(Cd.output_labels)]
    Hs = Cd * G  # u -> the controller's next u (D = 0: the sampled plant is strictly proper)
    A, B, C, T = Hs.A, Hs.B, Hs.C, Gd.dt
    f = np.geomspace(1e-2, 0.5 / T, MARGIN_GRID)
    z = np.exp(2j * np.pi * f * T)
    out = []
    for k in range(B.shape[1]):
        o = [j for j in range(B.shape[1]) if j != k]
        Ak = A + B[:, o] @ C[o]
        Lk = np.array([-(C[k] @ np.linalg.solve(zi * np.eye(len(Ak)) - Ak, B[:, k])) for zi in z])
        mag, ph = np.abs(Lk), np.unwrap(np.angle(Lk))
        gm = [1.0 / mag[i] for i in _crossings(np.mod(ph + np.pi, 2 * np.pi) - np.pi, wrap=True)]
        pm = [np.degrees(np.mod(ph[i], 2 * np.pi) - np.pi) for i in _crossings(np.log(mag))]
        n_unstable = int(np.sum(np.abs(np.linalg.eigvals(Ak)) > 1.0))
        out.append((min(gm, default=np.inf), min(pm, key=abs, default=np.inf), n_unstable))
    return tuple(zip(*out))


def _crossings(x, wrap=False):
    """Indices where x changes sign (a phase wrapped to (-pi, pi]: its jumps across pi)."""
    s = np.sign(x)
    i = np.nonzero(s[:-1] * s[1:] < 0)[0]
    if wrap:  # a jump of the wrapped phase through +-pi, not through 0
        i = i[np.abs(x[i] - x[i + 1]) > np.pi]
    return i


#: a pole of the loop at the softest wall this close to the unit circle, or outside it, is
#: the wall's neutral mode when it stays within this distance of itself at the wall asked:
#: the self-motion that tau_n, with its s_0 saturated, damps but does not hold (a real pole
#: at z = 1 for every wall, gravity's gradient along the null space moving it by ~1e-5)
NEUTRAL_TOL = 1e-4


def without_neutral(poles: np.ndarray, neutral: np.ndarray) -> np.ndarray:
    """``poles`` less, for each of the ``neutral`` poles, the closest one within NEUTRAL_TOL."""
    rest = list(poles)
    for z in neutral:
        if rest:
            i = int(np.argmin(np.abs(np.asarray(rest) - z)))
            if abs(rest[i] - z) < NEUTRAL_TOL:
                rest.pop(i)
    return np.asarray(rest)


class WallLoop:
    """The sampled plant with the hand and the controller's map at the operating point,
    closed through a wall of any (K, B). ``neutral``: the loop's poles on or outside the unit
    circle at the softest wall (1e-6 of the 1 MN/m scale) that the wall does not move
    (NEUTRAL_TOL): the stability of the wall is that of the other poles."""

    def __init__(self, op: OperatingPoint, plant: Plant):
        self.op = op
        self.cm = controller_map(op)
        self.Gd = sampled_plant(hand_plant(op, plant), op.delay_s, len(op.plant.motors))
        if np.any(self.Gd.D):
            raise ValueError("the sampled plant has a direct feedthrough")
        soft = np.linalg.eigvals(self.closed(1.0, 0.0).A)
        self.neutral = soft[np.abs(soft) > 1.0 - NEUTRAL_TOL]

    def controller(self, K: float, B: float) -> control.StateSpace:
        return controller_ss(self.op, self.cm, *wall_gains(self.op, K, B))

    def closed(self, K: float, B: float) -> control.StateSpace:
        return wire(self.Gd, self.controller(K, B))

    def radius(self, K: float, B: float) -> float:
        """The spectral radius of the loop's poles but the neutral ones (0 if none is left)."""
        rest = without_neutral(np.linalg.eigvals(self.closed(K, B).A), self.neutral)
        return float(np.max(np.abs(rest))) if rest.size else 0.0

    def loop(self, K: float, B: float) -> ImpedanceLoop:
        Cd = self.controller(K, B)
        return ImpedanceLoop(np.asarray(wire(self.Gd, Cd).poles()), *_margins(self.Gd, Cd))

    def boundary(self, B: float, rel_tol: float = 1e-4) -> float:
        """K_max [N/m] at damping B: the first loss of stability going up in K (theory's scan
        and bisection on the spectral radius), from 1e-6 of a 1 MN/m scale."""
        from haptic_sim.batch.zwidth.theory import first_loss_of_stability
        return first_loss_of_stability(lambda K: self.radius(K, B), 1e6, rel_tol)


def report(op: OperatingPoint, plant: Plant) -> dict:
    """The impedance loop at the scenario's own wall (JSON-ready): the wall's K, B, the poles
    ([re, im]), the margins per motor, and the predicted K_max at the wall's B."""
    wl = WallLoop(op, plant)
    env = op.environment
    K, B = env.K, env.B
    loop = wl.loop(K, B)

    def finite(x):
        return float(x) if np.isfinite(x) else None

    return {"t_s": op.t, "controller": "impedance", "K_N_per_m": K, "B_Ns_per_m": B, "stable": loop.stable,
            "spectral_radius": float(np.max(np.abs(loop.poles))),
            "poles": [[float(z.real), float(z.imag)] for z in loop.poles],
            "margins": [{"input": S.I_REF.column(k + 1), "gain_margin": finite(g), "phase_margin_deg": finite(p),
                         "open_loop_unstable_poles": u}
                        for k, (g, p, u) in enumerate(zip(loop.gain_margins, loop.phase_margins_deg,
                                                          loop.open_loop_unstable))],
            "margins_note": "loop at a time: motor k's reference broken, the other motors' loops closed",
            "neutral_poles": [[float(z.real), float(z.imag)] for z in wl.neutral],
            "spectral_radius_without_neutral": wl.radius(K, B),
            "neutral_note": "poles on or outside the unit circle that the wall does not move (the self-motion "
                            "tau_n damps but does not hold); K_max is the stability of the other poles",
            "K_max_N_per_m": wl.boundary(B, rel_tol=1e-6),
            "left_out": "the resolver quantisation, the current clamps"}


def write_report(op: OperatingPoint, plant: Plant, out) -> tuple[str, object] | None:
    """DIR/closed_loop.json (:func:`report`) and its summary line for an impedance-controlled
    scenario with a wall (the line alone, and no file, where the knob is outside the wall at
    the operating point); None for another controller or environment."""
    import json

    if not isinstance(op.scenario.controller, ImpedanceControllerSpec) or not isinstance(op.environment, Wall):
        return None
    if op.environment.penetration(op.P) >= 0.0:
        return (f"closed loop: not linearised, the knob is outside the wall at t = {op.t:g} s (give --at a time "
                "when it presses the wall)", None)
    doc = report(op, plant)
    (out / "closed_loop.json").write_text(json.dumps(doc, indent=2) + "\n")
    m = ", ".join(f"{d['gain_margin']:.4g} / {d['phase_margin_deg']:.4g} deg" if d["gain_margin"] and
                  d["phase_margin_deg"] else "-" for d in doc["margins"])
    line = (f"closed loop (impedance controller, wall K = {doc['K_N_per_m']:.6g} N/m, B = {doc['B_Ns_per_m']:.6g} "
            f"N s/m): {'stable' if doc['stable'] else 'unstable'}, spectral radius {doc['spectral_radius']:.6f}"
            + (f" ({len(doc['neutral_poles'])} neutral pole(s) the wall does not move; the others' radius "
               f"{doc['spectral_radius_without_neutral']:.6f})" if doc["neutral_poles"] else "") + "; "
            f"gain / phase margins per motor input {m}; K_max = {doc['K_max_N_per_m']:.6g} N/m at this B")
    return line, out / "closed_loop.json"
