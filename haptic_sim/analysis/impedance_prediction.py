"""The rendered impedance predicted by the linear sampled-data loop: the plant
(:mod:`.linearize`) and the controller's sample linearised at the point the stepped sine of
:mod:`.impedance` starts from, and the operator's hand. The controller is the haptic
interface's impedance controller (:mod:`.impedance_loop`, :mod:`.controller_words`: every
block of eq. 8.2 switched on or off) or the S.L.O.T.H.'s Cartesian impedance controller
(:mod:`.slave_loop`; it does not read the force sensor: C_F = 0).

The point: the scenario with the hand held at its start (trajectory ``hold``), run to the
excitation's start-up time ``impedance.SETTLE_S``. At each frequency, with z = e^{jωT}, the
references held by the ZOH h = (1 - e^{-jωT})/(jωT) e^{-jωτ} after the loop's delay τ, the
controller C(z) from (theta_mot, -F_op) to i_ref (the environment's law folded in at its
gains there), the plant G(jω) from (i_ref, F_op) to (theta_mot, P) and the hand
F_op = (K_T + jω R_T)(x_ref - P) (§8.1.5) along all three axes:

    i = h (C_θ θ - C_F F),  θ = G_θi i + G_θF F,  P = G_Pi i + G_PF F = Y F,
    Y = G_PF + G_Pi (I - h C_θ G_θi)^-1 h (C_θ G_θF - C_F),
    F = (I + K_h Y)^-1 K_h x_ref,  Z = F_a / (jω P_a) along the excited axis a,

the fundamental of the sampled-data loop (its aliases at k/T ± f come back through the
mass' admittance; as for the 1-DOF rig's prediction, :mod:`.impedance_report`). The loop
must be stable at the point: the plant with the hand, sampled by the loop's ZOH and delays
(:func:`.closed_loop.sampled_plant`), wired to the controller by python-control's
``interconnect``, has no pole that grows faster than 1/MARGINAL_S (:func:`check_stable`).
"""
from __future__ import annotations

import control
import numpy as np

from haptic_sim import signals as S
from haptic_sim.config.controller import CartesianImpedanceSpec
from haptic_sim.config.operator import HoldSpec, Operator
from haptic_sim.config.scenario import Scenario, ScenarioError
from haptic_sim.signals import AXES


#: the growth time [s] below which the linear loop counts as unstable (:func:`check_stable`)
MARGINAL_S = 10.0


def held(scn: Scenario) -> Scenario:
    """The scenario with the operator's hand held at its start point (the stepped sine's
    point before the excitation); the default hand where the scenario has none."""
    hold = HoldSpec(type="hold")
    op = Operator(trajectory=hold) if scn.operator is None else scn.operator.model_copy(update={"trajectory": hold})
    doc = scn.model_dump()
    doc["operator"] = op.model_dump()
    return Scenario.model_validate(doc)


def controller_at(op) -> control.StateSpace:
    """The scenario's discrete controller linearised at the operating point, from
    (theta_mot, and -F_op where it reads the force sensor) to i_ref: the haptic interface's
    impedance controller (:mod:`.impedance_loop`, the environment's law folded in at its gains
    there) or the S.L.O.T.H.'s Cartesian impedance controller (:mod:`.slave_loop`)."""
    if isinstance(op.scenario.controller, CartesianImpedanceSpec):
        from .slave_loop import controller_ss as slave_ss

        return slave_ss(op)
    from .impedance_loop import controller_map, controller_ss, environment_gains

    cm = controller_map(op)
    return controller_ss(op, cm, *environment_gains(op.environment, cm.P0, cm.v0))


def check_stable(op, plant, Cd: control.StateSpace) -> float:
    """The growth rate max ln|z| / Tc [1/s] of the sampled-data loop's poles with the hand (the
    plant sampled by the loop's ZOH and delays, :func:`.closed_loop.sampled_plant`, wired to
    Cd by python-control's interconnect, :func:`.impedance_loop.wire`). A loop growing faster
    than 1/MARGINAL_S has no steady-state impedance: a ScenarioError. Slower is marginal and
    kept (the haptic interface's free self-motion under a saturated tau_n is a real pole a
    few parts per million outside the unit circle): over the stepped sine's run of
    SETTLE_S + WINDOW_S = 0.5 s such a mode grows by 5 % at most."""
    from .closed_loop import sampled_plant
    from .impedance_loop import hand_plant, wire

    Gd = sampled_plant(hand_plant(op, plant), op.delay_s, len(op.plant.motors))
    sigma = float(np.log(np.max(np.abs(np.linalg.eigvals(wire(Gd, Cd).A))))) / op.Tc
    if sigma > 1.0 / MARGINAL_S:
        raise ScenarioError(f"controller: the linear closed loop with the hand is unstable at the operating point "
                            f"(its fastest mode grows at {sigma:.4g} 1/s): no steady-state impedance to predict")
    return sigma


def predicted_impedance(scn: Scenario, freqs, axis: str) -> np.ndarray:
    """Z(jω) [N·s/m] at freqs [Hz] along axis (module docstring) for an impedance-controlled
    haptic interface or S.L.O.T.H.; a point the linearisation refuses, or an unstable linear
    loop, is a ScenarioError naming the field."""
    from .impedance import SETTLE_S
    from .linearize import plant_at
    from .operating_point import operating_point

    hs = held(scn)
    op = operating_point(hs, min(SETTLE_S, hs.duration))
    plant = plant_at(op)
    Cd = controller_at(op)
    check_stable(op, plant, Cd)
    n = len(op.plant.motors)
    ins, outs = list(plant.input_names), list(plant.output_names)
    i_u = [ins.index(S.I_REF.column(k + 1)) for k in range(n)]
    i_F = [ins.index(S.F_OP.column(a)) for a in AXES[:3]]
    o_th = [outs.index(S.THETA_MOT.column(k + 1)) for k in range(n)]
    o_P = [outs.index(S.P.column(a)) for a in AXES[:3]]
    c_th = [Cd.input_labels.index(S.THETA_MOT.column(k + 1)) for k in range(n)]
    c_F = [Cd.input_labels.index(S.F_M.column(a)) for a in AXES[:3] if S.F_M.column(a) in Cd.input_labels]
    K_T, R_T = hs.operator.K_T, hs.operator.R_T
    a = AXES.index(axis)
    T, I3, In = op.Tc, np.eye(3), np.eye(n)
    out = []
    for f in np.asarray(freqs, float):
        w = 2.0 * np.pi * f
        g = plant.C @ np.linalg.solve(1j * w * np.eye(plant.A.shape[0]) - plant.A, plant.B) + plant.D
        c = np.asarray(Cd(np.exp(1j * w * T))).reshape(n, -1)  # i_ref x (theta_mot, -F_op)
        h = (1.0 - np.exp(-1j * w * T)) / (1j * w * T) * np.exp(-1j * w * op.delay_s)
        C_th = c[:, c_th]
        C_F = c[:, c_F] if c_F else np.zeros((n, 3))  # a controller that does not read the force sensor
        G_thi, G_thF, G_Pi, G_PF = (g[np.ix_(r, k)] for r, k in ((o_th, i_u), (o_th, i_F), (o_P, i_u), (o_P, i_F)))
        Y = G_PF + G_Pi @ np.linalg.solve(In - h * C_th @ G_thi, h * (C_th @ G_thF - C_F))
        Kh = (K_T + 1j * w * R_T) * I3
        F = np.linalg.solve(I3 + Kh @ Y, Kh[:, a])
        out.append(F[a] / (1j * w * (Y @ F)[a]))
    return np.array(out)
