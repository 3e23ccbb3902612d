"""The S.L.O.T.H. (thesis §2.1): analytic model, MjSpec-built MJCF and their agreement."""
import numpy as np
import pytest

from haptic_sim.devices.checks import run_model_checks
from haptic_sim.devices.sloth import dynamics as Dy
from haptic_sim.devices.sloth import kinematics as K
from haptic_sim.devices.sloth import mjcf
from haptic_sim.devices.sloth.checks import random_configurations
from haptic_sim.devices.sloth.params import DEFAULT as p
from haptic_sim.engine.trajectories import PickPlace
from haptic_sim.paths import MODELS_DIR
from model_text import differences

SCENE = MODELS_DIR / "sloth" / "scene.xml"


def test_committed_model_is_what_the_generator_writes():
    """Equal to round-off (tests/model_text.py)."""
    assert not differences((MODELS_DIR / "sloth" / "sloth.xml").read_text(), mjcf.xml_text())


def test_check_model_passes():
    checks = run_model_checks(SCENE)
    failed = [c for c in checks if not c.passed]
    assert not failed, failed


def test_dk_inverts_ik_through_the_workspace():
    for q in random_configurations(40):
        assert np.allclose(K.ik(K.dk(q)), q, atol=1e-12, rtol=0)


def test_jacobian_and_its_derivative_against_central_differences():
    """K.4, K.5: J = dP/dq and J' q' = d/dt(J) q' by central differences (step 1e-6 m: error ~1e-11)."""
    rng = np.random.default_rng(3)
    for q in random_configurations(10):
        qd = rng.uniform(-2, 2, 3)
        h = 1e-6
        J_fd = np.stack([(K.dk(q + h * e) - K.dk(q - h * e)) / (2 * h) for e in np.eye(3)], axis=1)
        assert np.allclose(K.jacobian(q), J_fd, atol=1e-8)
        Jd_fd = (K.jacobian(q + h * qd) - K.jacobian(q - h * qd)) / (2 * h) @ qd
        assert np.allclose(K.motion(q, qd)["Jdot_qd"], Jd_fd, atol=1e-6)


def test_coriolis_is_the_christoffel_form_of_the_mass_matrix():
    """D.3 follows from D.2 (Lagrange): c_i = sum_jk Gamma_ijk q'_j q'_k, dM/dq by central differences."""
    rng = np.random.default_rng(4)
    for q in random_configurations(5):
        qd = rng.uniform(-2, 2, 3)
        h = 1e-6
        dM = [(Dy.mass_matrix(q + h * e) - Dy.mass_matrix(q - h * e)) / (2 * h) for e in np.eye(3)]
        c = np.array([sum(0.5 * (dM[k][i, j] + dM[j][i, k] - dM[i][j, k]) * qd[j] * qd[k]
                          for j in range(3) for k in range(3)) for i in range(3)])
        assert np.allclose(Dy.coriolis(q, qd), c, atol=1e-7)


def test_singularities_are_where_the_docstring_says():
    """A rod horizontal (d_iz -> 0) makes J singular: cond(J) grows without bound."""
    # platform towards column 1's opposite side until rod 1 nearly horizontal
    x = -(np.sqrt(p.L**2 - 1e-4) - p.R)
    q = K.ik([x, 0.0, 0.4])
    dz, _ = K.singularity_measures(q)
    assert dz < 0.03
    assert K.condition_number(q) > 30


def test_workspace_is_well_conditioned():
    w = K.workspace_conditioning(p)
    assert w["cond_max"] <= 3.3 and w["rod_angle_max_deg"] < 60.0


@pytest.mark.parametrize("t0", [0.0, 0.1, 0.2, 0.31])
def test_pick_place_derivatives_are_consistent(t0):
    tr = PickPlace(np.zeros(3))
    t = t0 + np.linspace(0, 0.05, 501)
    x, v, a = tr.position(t), tr.velocity(t), tr.acceleration(t)
    dt = t[1] - t[0]
    assert np.allclose(np.gradient(x, dt, axis=0)[1:-1], v[1:-1], atol=2e-4)
    assert np.allclose(np.gradient(v, dt, axis=0)[1:-1], a[1:-1], atol=0.2)


def test_pick_place_is_the_thesis_duty():
    """§2.1: 2.5 Hz, 200 mm along x, 50 mm along z, 25 ms pauses at mid-cycle and at the end."""
    tr = PickPlace(np.zeros(3))
    t = np.linspace(0, 0.4, 4001)
    x = tr.position(t)
    assert x[:, 0].max() == pytest.approx(0.2) and x[:, 2].max() == pytest.approx(0.05)
    pause = (t >= 0.175) & (t < 0.2)
    assert np.allclose(x[pause], [0.2, 0, 0]) and np.allclose(tr.velocity(t[pause]), 0)
    assert np.allclose(tr.position(0.4), 0) and np.allclose(tr.position(0.38), 0)


def test_spec_attaches_next_to_the_haptic_interface():
    """What the teleoperation issue does: MjSpec.attach the slave beside the master; the
    slave keeps its contract names under the prefix and its closures hold at qpos0."""
    import warnings

    import mujoco

    hi = mujoco.MjSpec.from_file(str(MODELS_DIR / "haptic_interface" / "scene.xml"))
    frame = hi.worldbody.add_frame(pos=[1.5, 0.0, 0.0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the child's integrator (RK4) yields to the parent's
        hi.attach(mjcf.build_spec(), prefix="slave_", frame=frame)
    m = hi.compile()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    assert [m.actuator(i).name for i in range(m.nu)][-3:] == ["slave_motor_1", "slave_motor_2", "slave_motor_3"]
    assert np.allclose(d.site("slave_platform").xpos, np.asarray(p.home_P) + [1.5, 0, 0], atol=1e-12)
    rows = [i for i in range(m.neq) if m.eq(i).name.startswith("slave_")]
    assert len(rows) == 9
