"""Virtual environments (thesis §7.3.1, §8.3): F_d is the force applied on the hand."""

import numpy as np
import pytest

from haptic_sim.engine import environments as env

rng = np.random.default_rng(0)
X = rng.uniform(-0.2, 0.6, size=(20, 3))
V = rng.uniform(-0.5, 0.5, size=(20, 3))


def test_spring_hookes_law():
    anchor = np.array([0.0, 0.0, 0.5])
    spring = env.Spring(K=300.0, anchor=anchor)
    for x, v in zip(X, V):
        np.testing.assert_allclose(spring.desired_force(x, v), -300.0 * (x - anchor),
                                   err_msg="§8.3 Z_d = K/s with eq. 7.8 sign: F_d = -K (x - anchor)")
    np.testing.assert_array_equal(spring.desired_force(anchor, V[0]), 0.0, err_msg="no force at the anchor")
    assert spring.desired_force(anchor + [0, 0, 0.01], V[0])[2] == pytest.approx(-3.0), "pulls the hand back"


def test_damper():
    damper = env.Damper(B=40.0)
    for x, v in zip(X, V):
        np.testing.assert_allclose(damper.desired_force(x, v), -40.0 * v,
                                   err_msg="§8.3.2 Z_d = B = 40 with eq. 7.8 sign: F_d = -B v")
    np.testing.assert_array_equal(damper.desired_force(X[0], np.zeros(3)), 0.0)


def test_no_environment_is_transparent():
    for x, v in zip(X, V):
        np.testing.assert_array_equal(env.NoEnvironment().desired_force(x, v), 0.0, err_msg="§8.3.4: Z_d = 0, F_d = 0")


# Obstacle surface at z = 0.55 m, free space below (outward normal -z), as for trajectory 3
# rising towards it (§8.3.3).  Signed distance from the surface s = 0.55 - z.
CEILING = env.Obstacle(point=[0.0, 0.0, 0.55], normal=[0.0, 0.0, -1.0], F_max=40.0, stiffness=2000.0)


def force_at(z, obstacle=CEILING):
    return obstacle.desired_force([0.03, -0.02, z], np.zeros(3))


def test_obstacle_zero_before_contact():
    assert CEILING.ramp_width == pytest.approx(0.020), "§8.3: 40 N over 20 mm at 2 N/mm"
    for z in (0.0, 0.4, 0.53):
        np.testing.assert_array_equal(force_at(z), 0.0, err_msg="§8.3: no force farther than 20 mm from the obstacle")


def test_obstacle_slope_2_N_per_mm():
    z = np.linspace(0.5305, 0.5495, 20)
    F = np.array([force_at(zi)[2] for zi in z])
    np.testing.assert_allclose(np.diff(F) / np.diff(z), -2000.0, rtol=1e-9,
                               err_msg="§8.3: obstacle stiffness 2 N/mm = 2000 N/m inside the 20 mm ramp")
    assert force_at(0.54)[2] == pytest.approx(-20.0), "half-way through the ramp: 20 N"


def test_obstacle_saturates_at_40_N():
    for z in (0.55, 0.56, 0.7):
        np.testing.assert_allclose(force_at(z), [0.0, 0.0, -40.0],
                                   err_msg="§8.3.3: F_max = 40 N at the contact point and beyond")


def test_obstacle_force_along_outward_normal():
    n = np.array([1.0, -2.0, 2.0]) / 3.0
    wall = env.Obstacle(point=[0.1, 0.0, 0.5], normal=3 * n, F_max=40.0, stiffness=2000.0)
    tangent = np.cross(n, [0.0, 0.0, 1.0])
    for s in (0.005, 0.015, -0.01):
        x = np.array([0.1, 0.0, 0.5]) + s * n
        F = wall.desired_force(x, V[0])
        np.testing.assert_allclose(F, min(2000.0 * (0.02 - s), 40.0) * n, err_msg="F_d = |F_d| n, pushing out")
        np.testing.assert_allclose(wall.desired_force(x + 0.3 * tangent, V[1]), F,
                                   err_msg="depends on the normal distance only, not on v")


def test_obstacle_rejects_bad_parameters():
    for kwargs in ({"normal": [0, 0, 0]}, {"stiffness": 0.0}, {"F_max": -1.0}):
        with pytest.raises(ValueError):
            env.Obstacle(**{"point": [0, 0, 0], "normal": [0, 0, 1], "F_max": 40.0, "stiffness": 2000.0, **kwargs})


def test_wall_is_a_unilateral_spring_damper():
    """Virtual wall of Colgate & Schenkel (1997) / Gil et al. (2004): F_d = (-K s - B v_n) n
    inside (s = n . (x - point) < 0), zero in free space, along the outward normal."""
    wall = env.Wall(K=4000.0, B=5.0, point=[0.0, 0.0, 0.5], normal=[0.0, 0.0, 2.0])
    np.testing.assert_allclose(wall.normal, [0.0, 0.0, 1.0])
    for z, vz in ((0.51, -0.3), (0.5, -0.3), (0.6, 0.2)):
        np.testing.assert_array_equal(wall.desired_force([0.1, 0.2, z], [0.0, 0.0, vz]), 0.0,
                                      err_msg="no force on or outside the surface")
    F = wall.desired_force([0.1, -0.2, 0.499], [0.3, 0.1, -0.2])
    np.testing.assert_allclose(F, [0.0, 0.0, 4000.0 * 0.001 + 5.0 * 0.2], rtol=1e-12,
                               err_msg="spring on the penetration, damper on the normal speed only")
    assert wall.desired_force([0, 0, 0.499], [0, 0, 1.0])[2] == pytest.approx(4.0 - 5.0), \
        "linear inside: the damper may pull while the point moves out"
    with pytest.raises(ValueError):
        env.Wall(K=-1.0, B=0.0, point=[0, 0, 0], normal=[0, 0, 1])


def test_obstacle_time_ramp_rises_holds_and_falls_at_stiffness_times_speed():
    """§8.3 "Ambiente ostacolo", second method: from the contact instant (s < F_max/stiffness
    = 20 mm) |F_d| rises in time at stiffness * approach_speed (2000 N/m * 0.1 m/s = 200 N/s:
    0.2 N per 1 ms sample, 40 N after 200 samples) whatever the position inside, holds at
    F_max, and falls back at the same rate once out."""
    ob = env.ObstacleTimeRamp(point=[0, 0, 0.5], normal=[0, 0, -1], F_max=40.0, stiffness=2000.0,
                              approach_speed=0.1, Tc=1e-3)
    out, deep = [0, 0, 0.47], [0, 0, 0.49]  # s = 30 mm (free) and 10 mm (in contact)
    assert np.array_equal(ob.desired_force(out, np.zeros(3)), np.zeros(3))
    F = [ob.desired_force(deep, np.zeros(3))[2] for _ in range(250)]
    np.testing.assert_allclose(F[:200], -0.2 * np.arange(1, 201), rtol=1e-12)
    assert F[-1] == -40.0
    F = [ob.desired_force(out, np.zeros(3))[2] for _ in range(250)]
    np.testing.assert_allclose(F[:200], -40.0 + 0.2 * np.arange(1, 201), atol=1e-9)
    assert F[-1] == 0.0
    # the rate does not depend on how fast the end-effector moves (unlike the distance law)
    ob.reset()
    assert ob.desired_force([0, 0, 0.6], np.array([0, 0, 10.0]))[2] == pytest.approx(-0.2)


def test_the_compiled_laws_are_the_interpreted_ones():
    """environments.force_into compiled (as the impedance controller runs it) and interpreted
    (desired_force) are the same IEEE operations: equal to the bit at random (x, v) for
    every kind, the time ramp's state stepped alike."""
    from haptic_sim.engine.environments import environment_force

    rng = np.random.default_rng(11)
    n = np.array([0.2, -0.3, 1.0])
    made = [env.NoEnvironment(), env.Spring(300.0, [0.01, -0.02, 0.5]), env.Damper(40.0),
            env.Obstacle([0.0, 0.0, 0.5], n, 40.0, 2000.0), env.Wall(2000.0, 5.0, [0.0, 0.0, 0.5], n)]
    for e in made:
        for _ in range(200):
            x, v = np.array([0.0, 0.0, 0.5]) + 0.03 * rng.normal(size=3), rng.normal(size=3)
            out = np.empty(3)
            environment_force(e.par, e.state, x, v, out)
            np.testing.assert_array_equal(out, e.desired_force(x, v), err_msg=type(e).__name__)
    a, b = (env.ObstacleTimeRamp([0.0, 0.0, 0.5], n, 40.0, 2000.0, 0.1, 1e-3) for _ in range(2))
    for k in range(400):
        x = np.array([0.0, 0.0, 0.53 - 0.02 * np.sin(0.01 * k)])
        out = np.empty(3)
        environment_force(a.par, a.state, x, np.zeros(3), out)
        np.testing.assert_array_equal(out, b.desired_force(x, np.zeros(3)))
    assert a.magnitude == b.magnitude > 0
