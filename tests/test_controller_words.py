"""The impedance controller's sample linearised over its state words
(haptic_sim.analysis.controller_words): against the explicit route over the baseline's
filter and PID states, against its own blocks' DiscreteLTI matrices, and against the
nonlinear sample run on a small sinusoid of the motor angles."""
from __future__ import annotations

import numpy as np
import pytest

from haptic_sim.analysis import controller_words as cw
from haptic_sim.analysis.impedance_prediction import held
from haptic_sim.analysis.operating_point import operating_point
from haptic_sim.config.controller import full_controller_overrides
from haptic_sim.config.scenario import ScenarioError, load_scenario
from haptic_sim.controllers import impedance as imp
from haptic_sim.controllers.estimator import estimate
from haptic_sim.devices.haptic_interface import kernels as kern
from haptic_sim.engine.lti import DiscreteLTI

WALL = "scenarios/zwidth/haptic_interface_wall.yaml"
SPRING = "scenarios/thesis/spring_traj1.yaml"


def explicit_baseline_map(op) -> np.ndarray:
    """The baseline's map differentiated over the velocity filter's and the PID's states
    named explicitly: rows (x_v+, x_p+, i_ref, P, v), columns (x_v, x_p, theta_mot, F_m, F_d);
    the current clamp, not reached at the point, lifted (a step of a velocity-filter state
    moves q_dot by tens of rad/s and would drive i_ref onto it)."""
    cs = op.controller.compiled()
    words0, c = cs.words.copy(), cs.c
    rec0 = words0[:imp.RECORD_WORDS].view(imp.STATE)[0]
    assert np.all(np.abs(rec0["i_ref"]) < rec0["i_max"])
    rec0["clamp"] = 0.0
    ns_v, ns_p = rec0["deriv_z"].shape[0] - 1, imp.part(words0, imp.PID_Z)[0].shape[0] - 1
    theta0 = np.asarray(op.data.qpos[op.plant.motor_joints.qpos_adr] * op.plant.motor_joints.scale, float)

    def f(x):
        xv, xp, th, fm, fd = np.split(x, np.cumsum([4 * ns_v, 3 * ns_p, 4, 3]))
        w = words0.copy()
        s = w[:imp.RECORD_WORDS].view(imp.STATE)[0]
        s["deriv_z"][:ns_v] = xv.reshape(ns_v, -1)
        imp.part(w, imp.PID_Z)[0][:ns_p] = xp.reshape(ns_p, -1)
        assert estimate(s, c, th, cs.variant[0]) == kern.OK
        s["F_d"] = fd
        assert imp.sample_kernel(imp.TERMS_ONLY, w, c, th, fm, *cs.variant) == kern.OK
        return np.concatenate([s["deriv_z"][:ns_v].ravel(), imp.part(w, imp.PID_Z)[0][:ns_p].ravel(),
                               s["i_ref"], s["P"], s["v"]])

    w = words0.copy()
    s = w[:imp.RECORD_WORDS].view(imp.STATE)[0]
    estimate(s, c, theta0, cs.variant[0])
    F_d0 = op.environment.desired_force(s["P"].copy(), s["v"].copy())
    x0 = np.concatenate([rec0["deriv_z"][:ns_v].ravel(), imp.part(words0, imp.PID_Z)[0][:ns_p].ravel(), theta0,
                         -np.asarray(op.F_op, float), F_d0])
    M = np.empty((f(x0).size, x0.size))
    for j in range(x0.size):
        e = np.zeros_like(x0)
        e[j] = 1e-6 * max(1.0, abs(x0[j]))
        M[:, j] = (f(x0 + e) - f(x0 - e)) / (2 * e[j])
    return M


@pytest.fixture(scope="module")
def full_op():
    return operating_point(held(load_scenario(SPRING, full_controller_overrides())), 0.4)


@pytest.fixture(scope="module")
def full_map(full_op):
    return cw.controller_map(full_op)


def test_baseline_map_equals_the_explicit_route():
    """With the blocks beyond tau_f, gravity compensation and the null-space PD switched off,
    the states found in the words are the velocity filter's and the PID's, and the map is the
    explicit one to the differences' error."""
    op = operating_point(load_scenario(WALL))
    cm = cw.controller_map(op)
    assert (cm.n_v, cm.n_p, cm.n_e) == (8, 3, 0)
    ref = explicit_baseline_map(op)
    assert cm.M == pytest.approx(ref, rel=1e-6, abs=1e-6 * np.abs(ref).max())


def test_full_controller_states_per_block(full_map):
    """The full controller's states: the velocity filter (2 per joint; the acceleration filter,
    which carries the same states, lumped into it), the PID's integrators, the observer's
    filter Q (1 per motor), its aligned balance F(s) (2 per motor) and its held torque."""
    blocks = [cw.block_of(n) for n in full_map.state_names]
    assert {b: blocks.count(b) for b in set(blocks)} == {
        "velocity filter (eq. 8.30)": 8, "impedance PID (eq. 8.3)": 3, "observer filter Q (eq. 8.4-8.5)": 4,
        "observer's aligned balance F(s)": 8, "observer's held torque": 4}
    assert (full_map.n_v, full_map.n_p, full_map.n_e) == (8, 3, 16)


def test_observer_rows_are_its_blocks_matrices(full_op, full_map):
    spec, Tc = full_op.scenario.controller, full_op.Tc
    Q = DiscreteLTI.lowpass1(spec.dob_T_f, Tc, 4, "zoh")
    F = DiscreteLTI.velocity_filter(spec.velocity_filter_hz, Tc, n=4, method="tustin", derivative=0)
    names = list(full_map.state_names)
    q = [names.index(f"dob_z[0,{k}]") for k in range(4)]
    a = [names.index(f"align_z[{r},{k}]") for r in range(2) for k in range(4)]
    assert full_map.M[np.ix_(q, q)] == pytest.approx(np.kron(Q.Ad, np.eye(4)), abs=1e-8)
    assert full_map.M[np.ix_(a, a)] == pytest.approx(np.kron(F.Ad, np.eye(4)), abs=1e-8)


def test_linear_map_follows_the_sample_on_a_small_sinusoid(full_op, full_map):
    """Motor 1's angle moved by 1e-5 rad at 20 Hz for 0.2 s about the point's own motion (the
    motors at their speeds there: the self-motion drifts at tau_n's saturated rate; within
    0.2 s the spectrum's window keeps G1 and s_0 where they are), F_m and F_d held: the
    fundamental of every current reference's deviation from the unmoved run, by the
    nonlinear sample repeated and by the linear map iterated, agree within 0.1 % of the
    largest."""
    sample, w0, theta0, F_m0, F_d0 = cw.sampler(full_op)
    mj = full_op.plant.motor_joints
    speed = np.asarray(full_op.data.qvel[mj.dof_adr] * mj.scale, float)
    i_ref = imp.STATE.fields["i_ref"][1] // 8
    T, f, N, d = full_op.Tc, 20.0, 200, 1e-5
    u = d * np.sin(2 * np.pi * f * T * np.arange(N))

    def run(amplitude):
        w, out = w0.copy(), []
        for k in range(N):
            th = theta0 + speed * k * T
            th[0] += amplitude * u[k] / d
            w = sample(w, th, F_m0, F_d0)  # F_d held: the map takes it as an input
            out.append(w[i_ref:i_ref + 4].copy())
        return np.array(out)

    nonlinear = run(d) - run(0.0)
    M, nx = full_map.M, full_map.n_v + full_map.n_p + full_map.n_e
    x, linear = np.zeros(nx), []
    for k in range(N):
        y = M[:, :nx] @ x + M[:, nx] * u[k]
        x = y[:nx]
        linear.append(y[nx:nx + 4])
    e = np.exp(-2j * np.pi * f * T * np.arange(N))
    a, b = e @ nonlinear, e @ np.array(linear)
    assert np.abs(a - b).max() <= 1e-3 * np.abs(a).max()


def test_refused_at_the_corner_of_s0s_saturation(full_op):
    """tau_n's s_0 held exactly at its saturation: the linearisation is refused, naming the field."""
    s_free = cw.free_s0(full_op)
    rec = full_op.controller.compiled().words[:imp.RECORD_WORDS].view(imp.STATE)[0]
    keep = float(rec["im_gv"][cw.GAIN_INDEX["qdd0_max"]])
    rec["im_gv"][cw.GAIN_INDEX["qdd0_max"]] = abs(s_free)
    try:
        with pytest.raises(ScenarioError, match="internal_motion_params.qdd0_max"):
            cw.controller_map(full_op)
    finally:
        rec["im_gv"][cw.GAIN_INDEX["qdd0_max"]] = keep


def test_refused_where_the_spectrum_schedules_tau_n():
    """At 0.3 s the spectrum's window still holds the start-up: s_0 is below its saturation and
    G1 follows the centroid, so the spectrum's circular window reaches i_ref; refused, naming G1."""
    op = operating_point(held(load_scenario(SPRING, full_controller_overrides())), 0.3)
    with pytest.raises(ScenarioError, match="internal_motion_params.G1"):
        cw.controller_map(op)
