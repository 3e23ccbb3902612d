"""Friction of the haptic interface (models/haptic_interface/README.md, "Friction").

Physical facts checked: MuJoCo's soft friction constraint creeps at the rate its equations
give (a lone hinge), so the device's constraints are made tight; the Stribeck-limited
constraint holds a sub-breakaway torque and lets go at tau_s; the LuGre element sticks
without creep; the journal friction follows the pin's reaction (Newton's law on the rod);
and a scenario without a friction section runs the model exactly as before.
"""
import mujoco
import numpy as np
import pytest

from haptic_sim.config.friction import FrictionSpec
from haptic_sim.config.scenario import ScenarioError, load_scenario
from haptic_sim.devices import simulated_device
from haptic_sim.devices.haptic_interface import friction as hi_friction
from haptic_sim.devices.haptic_interface import friction_rig as rig
from haptic_sim.engine import friction as law

F = "device.overrides.friction"
TRANSPARENCY = "scenarios/thesis/transparency.yaml"
BELT = FrictionSpec().belt  # the defaults of the belt element
RESOLVER_COUNT = 2 * np.pi / 2**16  # rad


def _bench(*overrides, dt=5e-4):
    """The passive device without gravity or operator (the friction bench of friction_rig)."""
    return simulated_device(load_scenario(TRANSPARENCY, ["device.overrides.gravity=false", "operator=null",
                                                         f"rates.dt={dt}", *overrides]))


def test_stribeck_curve_and_journal_law():
    """D.3: tau_s at rest, tau_c when sliding fast; D.2 at the pin: mu r |F|."""
    g = law.stribeck_limit(np.array([0.0, 1e3, -1e3]), 3e-3, 4.5e-3, 0.2)
    assert g == pytest.approx([4.5e-3, 3e-3, 3e-3], rel=1e-12)
    assert law.stribeck_limit(0.2, 3e-3, 4.5e-3, 0.2) == pytest.approx(3e-3 + 1.5e-3 / np.e, rel=1e-12)
    assert law.journal_limit(-5.0, 0.002, 0.15, 0.2, 0.0, 0.05) == pytest.approx(0.2 * 0.002 * 5.0, rel=1e-12)


@pytest.mark.parametrize("solref, solimp", [((0.02, 1.0), (0.9, 0.95)), ((1e-3, 1.0), (0.9999, 0.99999))])
def test_soft_friction_creeps_at_the_rate_of_its_equations(solref, solimp):
    """A lone hinge (J = 1e-4 kg m^2) held by frictionloss 4.5 mN m under half of it creeps at
    v = tau w (1 - d0)/d0 dmax timeconst/2 (w = 1/J): MuJoCo's soft-constraint equations, an
    independent derivation (haptic_sim.engine.friction.soft_friction_creep)."""
    J, limit, tau, dt = 1e-4, 4.5e-3, 2.25e-3, 5e-4
    xml = f"""<mujoco><option timestep="{dt}" integrator="implicitfast"/><worldbody><body>
      <joint name="j" type="hinge" frictionloss="{limit}" solreffriction="{solref[0]} {solref[1]}"
             solimpfriction="{solimp[0]} {solimp[1]} 0.001 0.5 2"/>
      <inertial pos="0 0 0" mass="1" diaginertia="{J} {J} {J}"/></body></worldbody>
      <actuator><motor joint="j"/></actuator></mujoco>"""
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    d.ctrl[0] = tau
    for _ in range(int(0.5 / dt)):
        mujoco.mj_step(m, d)
    q0 = d.qpos[0]
    for _ in range(int(0.5 / dt)):
        mujoco.mj_step(m, d)
    creep = (d.qpos[0] - q0) / 0.5
    assert creep == pytest.approx(law.soft_friction_creep(tau, m.dof_invweight0[0], solref, solimp, dt), rel=1e-6)


def test_stribeck_constraint_holds_below_and_breaks_away_at_tau_s():
    """The belt element (friction constraint, limit = Stribeck curve, solref 2 dt, d0 0.9999)
    inside the closed mechanism: 0.9 tau_s held for 1 s moves motor 4 by less than a
    resolver count; under a ramp of tau_s per second the friction torque peaks at tau_s
    (within 0.5 %) and the shaft then slides."""
    pl = _bench(f"{F}.belt.model=constraint")
    h = rig.hold(pl, 3, 0.9 * BELT.static_Nm)
    assert abs(h.slip) < 0.1 * RESOLVER_COUNT and abs(h.creep) < 1e-5
    b = rig.breakaway(_bench(f"{F}.belt.model=constraint"), 3, "belt", BELT.static_Nm, 2 * BELT.static_Nm, 0.1)
    assert b.slid and b.tau == pytest.approx(BELT.static_Nm, rel=5e-3)


def test_mujoco_default_soft_friction_creeps_through_stiction():
    """The same element with MuJoCo's default solreffriction/solimpfriction (0.02 s, 0.9):
    half of tau_s drags the shaft along at centiradians per second (measured 0.078 rad/s,
    over 1e4 times the tight setting's creep): no stiction worth the name."""
    pl = _bench(f"{F}.belt.model=constraint", f"{F}.solreffriction=[0.02,1]",
                f"{F}.solimpfriction=[0.9,0.95,0.001,0.5,2]")
    assert rig.hold(pl, 3, 0.5 * BELT.static_Nm).creep > 1e-2


def test_lugre_element_sticks_without_creep():
    """MuJoCo's dcmotor LuGre element on the belt (a bristle state): under half of tau_s,
    the shaft deflects by the pre-sliding tau/sigma_0 and then stays (creep below 1e-9
    rad/s: the state holds, no soft constraint); under the ramp, friction peaks within 3 %
    of tau_s (LuGre's breakaway is rate-dependent: measured 0.992 tau_s). It needs dt <= 0.25 ms:
    at 0.5 ms the explicit bristle force rings and drifts (README)."""
    dt = 2.5e-4
    pl = _bench(f"{F}.belt.model=lugre", dt=dt)
    a = pl.model.actuator("lugre_belt").id
    sigma_0 = pl.model.actuator_dynprm[a, 5]
    h = rig.hold(pl, 3, 0.5 * BELT.static_Nm, duration=1.0)
    assert abs(h.creep) < 1e-9
    assert abs(h.slip) < 3 * 0.5 * BELT.static_Nm / sigma_0
    b = rig.breakaway(_bench(f"{F}.belt.model=lugre", dt=dt), 3, "belt", BELT.static_Nm, 2 * BELT.static_Nm, 0.1)
    assert b.slid and b.tau == pytest.approx(BELT.static_Nm, rel=3e-2)


def test_lugre_stiffness_from_the_coordinate_inertia():
    """sigma_0 = J (2 pi f)^2 with J the belt coordinate's inertia: at least motor 4's rotor
    (J_mot4 = 8.12e-5 kg m^2, Table A.1) and the pulleys and crank reflected on top."""
    pl = _bench(f"{F}.belt.model=lugre")
    a = pl.model.actuator("lugre_belt").id
    J = pl.model.actuator_dynprm[a, 5] / (2 * np.pi * BELT.lugre_frequency_hz) ** 2
    assert 8.12e-5 < J < 1e-3
    assert pl.model.actuator_dynprm[a, 6] == pytest.approx(2 * BELT.lugre_damping_ratio * J * 2 * np.pi
                                                            * BELT.lugre_frequency_hz, rel=1e-9)


def test_journal_friction_follows_the_pin_reaction():
    """The load the journal law uses is the radial part of the arm's force on the rod at B:
    Newton's law on the rod, F_B = m (a_com - g) - F_C with F_C the closure force at C (the
    connect constraint's force), agrees with it to round-off (the rods' weight, 0.35 N,
    against loads of 0.4-0.8 N, is not lost); the limit is then the pin's
    constant frictionloss + mu_s r |F_radial| at rest."""
    scn = load_scenario(TRANSPARENCY, [f"{F}.pins.journal=true"])
    pl = simulated_device(scn)
    m, d = pl.model, pl.data
    fu = pl.friction
    mujoco.mj_rnePostConstraint(m, d)
    for k, (jnt, body) in enumerate(zip(fu.pin_jnts, fu.pin_bodies)):
        name = m.body(body).name  # rod_ij
        eq = m.equality(f"close_C_{name[-2:]}").id
        rows = (d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY) & (d.efc_id == eq)
        assert m.eq_obj1id[eq] == body
        F_on_rod_at_C = d.efc_force[rows]  # a connect row's force acts on body1 (the rod) as +f
        acc = np.zeros(6)  # (rot, lin) at the centre of mass, world frame, classical
        mujoco.mj_objectAcceleration(m, d, mujoco.mjtObj.mjOBJ_BODY, body, acc, 0)
        a_minus_g = acc[3:]  # MuJoCo carries gravity as an acceleration of the world: this is a - g
        F_B = m.body_mass[body] * a_minus_g - F_on_rod_at_C
        axis = d.xaxis[jnt]
        radial = F_B - (F_B @ axis) * axis
        assert fu.pin_load[k] == pytest.approx(np.linalg.norm(radial), rel=1e-6, abs=1e-9)
    p = scn.device.overrides.friction.pins
    assert m.dof_frictionloss[fu.pin_dofs] == pytest.approx(
        fu.journal.base + p.mu_static * p.radius_m * fu.pin_load, rel=1e-9)


def test_no_friction_section_keeps_the_model():
    """Without the section nothing is added (no tendons, actuators, pre-step), so every
    existing result stands; with it, the stage tendons and LuGre actuators appear."""
    pl = simulated_device(load_scenario(TRANSPARENCY))
    assert pl.pre_step is None and pl.model.ntendon == 6 and pl.model.nu == 4 and pl.model.na == 0
    pl = simulated_device(load_scenario(TRANSPARENCY, [f"{F}.gear_56.model=lugre", f"{F}.belt.model=constraint"]))
    assert pl.model.ntendon == 6 + 4 and pl.model.nu == 4 and pl.model.na == 3 and pl.pre_step is not None


def test_bad_friction_values_name_the_field():
    with pytest.raises(ScenarioError, match=r"device.overrides.friction.belt.*static_Nm"):
        load_scenario(TRANSPARENCY, [f"{F}.belt.static_Nm=0.001"])
    with pytest.raises(ScenarioError, match=r"device.overrides.friction.gear_34.model"):
        load_scenario(TRANSPARENCY, [f"{F}.gear_34.model=karnopp"])


@pytest.mark.slow
def test_transparency_feels_the_transmission_friction():
    """Transparency (§8.3.4) with the stages' Stribeck friction on: the operator feels more
    force than without it (the transmission's friction is felt through the gear ratios:
    measured +0.21 N peak, +0.055 N RMS), the figure is dt-converged (< 2 % on halving dt),
    and the LuGre realisation of the same Stribeck curve (zeta 0.02) gives the same RMS force
    within 5 %."""
    from haptic_sim.cosim import simulate
    from haptic_sim.outputs.metrics import compute

    def felt(*overrides, dt=5e-4):
        scn = load_scenario(TRANSPARENCY, [*overrides, f"rates.dt={dt}", "logging.rrd=false"])
        r = simulate(scn)
        assert r.status == "ok", r.reason
        m = compute(r, scn)
        return m["force_measured_max_N"]["norm"], m["force_error_rms_N"]["norm"]

    stages = [f"{F}.{s}.model=constraint" for s in ("gear_34", "gear_56", "belt")]
    lugre = [f"{F}.{s}.{k}" for s in ("gear_34", "gear_56", "belt") for k in ("model=lugre", "lugre_damping_ratio=0.02")]
    off, on, on_half, on_lugre = felt(), felt(*stages), felt(*stages, dt=2.5e-4), felt(*lugre)
    assert on[0] > off[0] + 0.1 and on[1] > off[1] + 0.03
    assert on_half[0] == pytest.approx(on[0], rel=0.02) and on_half[1] == pytest.approx(on[1], rel=0.02)
    assert on_lugre[1] == pytest.approx(on[1], rel=0.05)


def test_compiled_limits_are_the_laws():
    """The per-step kernels of the device compute the laws of haptic_sim.engine.friction."""
    rng = np.random.default_rng(1)
    qvel = rng.normal(size=8)
    dofs, coefs = np.array([[0, 1], [2, 0], [3, 4]]), np.array([[1.0, -1.0], [1.0, 0.0], [1.0, -1.0]])
    tc, ts, ws = np.array([3e-3, 9e-3, 8e-3]), np.array([4.5e-3, 13.5e-3, 12e-3]), np.array([0.2, 0.2, 0.1])
    out = np.zeros(5)
    hi_friction._stage_limits(qvel, dofs, coefs, tc, ts, ws, np.array([4, 0, 2]), out)
    v = (qvel[dofs] * coefs).sum(axis=1)
    assert out[[4, 0, 2]] == pytest.approx(law.stribeck_limit(v, tc, ts, ws), rel=1e-12)
    cfrc, axis = rng.normal(size=(3, 6)), rng.normal(size=(3, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    load, out = np.zeros(2), np.zeros(8)
    idx, base = np.array([2, 1]), np.array([2e-3, 1e-3])
    pins = hi_friction.Journals(idx, idx, np.array([5, 6]), base, 0.002, 0.15, 0.2, 0.05)
    hi_friction._journal_limits(cfrc, axis, qvel, pins, load, out)
    F = cfrc[idx, 3:]
    radial = F - np.sum(F * axis[idx], axis=1, keepdims=True) * axis[idx]
    assert load == pytest.approx(np.linalg.norm(radial, axis=1), rel=1e-12)
    assert out[[5, 6]] == pytest.approx(base + law.journal_limit(load, 0.002, 0.15, 0.2, qvel[[5, 6]], 0.05), rel=1e-12)


@pytest.mark.parametrize("dt", [5e-4, 2.5e-4])
def test_lugre_sticks_only_above_the_explicit_stability_bound(dt):
    """MuJoCo applies the LuGre bristle force explicitly: the stuck bristle (spring sigma_0 on
    inertia J, natural frequency f) advanced from the old speed gains (omega_n dt)^2 of its
    energy per step and sigma_1 removes 2 zeta omega_n dt, so it holds only for
    zeta > omega_n dt / 2 = pi f dt. On a lone hinge (J = 1e-4 kg m^2, f = 100 Hz, half of
    tau_s held after a 0.2 s ramp): 0.8 of the bound drifts (measured 2.5e-3 and 1e-4 rad/s
    at 0.5 and 0.25 ms), 1.25 of it sticks (measured 5e-12 and 9e-10 rad/s)."""
    J, f, tc, ts, ws = 1e-4, 100.0, 3e-3, 4.5e-3, 0.2

    def creep(zeta):
        s0, s1 = law.lugre_coefficients(J, f, zeta)
        xml = f"""<mujoco><option timestep="{dt}" integrator="implicitfast"/><worldbody><body>
          <joint name="j" type="hinge"/><inertial pos="0 0 0" mass="1" diaginertia="{J} {J} {J}"/></body></worldbody>
          <actuator><motor joint="j"/><dcmotor joint="j" input="none" resistance="1" motorconst="0"
          lugre="{s0} {s1} {tc} {ts} {ws}"/></actuator></mujoco>"""
        m = mujoco.MjModel.from_xml_string(xml)
        d = mujoco.MjData(m)
        n = int(round(0.2 / dt))
        for k in range(n):
            s = (k + 1) / n
            d.ctrl[0] = 0.5 * ts * (s - np.sin(2 * np.pi * s) / (2 * np.pi))
            mujoco.mj_step(m, d)
        for _ in range(int(round(0.5 / dt))):
            mujoco.mj_step(m, d)
        q0 = d.qpos[0]
        for _ in range(int(round(0.5 / dt))):
            mujoco.mj_step(m, d)
        return abs(d.qpos[0] - q0) / 0.5

    bound = np.pi * f * dt
    assert creep(0.8 * bound) > 1e-5
    assert creep(1.25 * bound) < 1e-8
