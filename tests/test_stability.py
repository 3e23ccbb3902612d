"""haptic_sim.engine.stability: instabilities are detected and named."""
import json
import math

import mujoco
import numpy as np
import pytest

from haptic_sim.config.limits import Divergence
from haptic_sim.engine.stability import Signal, SignalMonitor, StabilityMonitor
from haptic_sim.paths import MODELS_DIR, REPO_ROOT

TC = 1e-3
I_PEAK = [33.2, 33.2, 33.2, 28.5]


@pytest.fixture(scope="module")
def model():
    return mujoco.MjModel.from_xml_path(str(MODELS_DIR / "haptic_interface" / "scene.xml"))


def _run(monitor, n, i_ref=lambda k: np.zeros(4), qpos=None, F=lambda k: np.zeros(3)):
    """Feed n samples; returns (sample, reason) of the first failing check, or (None, "")."""
    for k in range(1, n + 1):
        why = monitor.check(k * TC, i_ref(k), qpos, F(k))
        if why:
            return k, why
    return None, ""


def test_sustained_saturation_ends_the_run_brief_saturation_does_not(model):
    spec = Divergence()  # saturation_max_s = 50 ms
    q = model.qpos0.copy()
    sat = np.array([0.0, 40.0, 0.0, 0.0])  # motor 2 above its clamp
    k, why = _run(StabilityMonitor(spec, TC, I_PEAK, model), 200, i_ref=lambda k: sat if k > 20 else np.zeros(4),
                  qpos=q)
    # from t = 21 ms on, held > 50 ms first at t = 72 ms
    assert k == 72 and why.startswith("current saturation: motor 2") and "t = 0.0720 s" in why
    brief = lambda k: sat if (k // 40) % 2 else np.zeros(4)  # 40 ms on, 40 ms off
    assert _run(StabilityMonitor(spec, TC, I_PEAK, model), 400, i_ref=brief, qpos=q) == (None, "")


def test_joint_through_its_stop(model):
    spec = Divergence(stop_penetration_max_rad=math.radians(1.0))
    j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "theta_m")
    assert j >= 0 and model.jnt_limited[j]
    lo = model.jnt_range[j, 0]
    q = model.qpos0.copy()
    mon = StabilityMonitor(spec, TC, I_PEAK, model)
    q[model.jnt_qposadr[j]] = lo - math.radians(0.9)  # within the tolerance: soft stop
    assert mon.check(TC, np.zeros(4), q, np.zeros(3)) == ""
    q[model.jnt_qposadr[j]] = lo - math.radians(1.1)
    why = mon.check(2 * TC, np.zeros(4), q, np.zeros(3))
    assert why.startswith("joint theta_m 1.10 deg through its stop"), why


def test_wild_force(model):
    mon = StabilityMonitor(Divergence(force_max_N=150.0), TC, I_PEAK, model)
    assert mon.check(TC, np.zeros(4), model.qpos0, np.array([0.0, 0.0, 149.0])) == ""
    assert "151.0 N > 150 N" in mon.check(2 * TC, np.zeros(4), model.qpos0, np.array([0.0, 0.0, 151.0]))


def test_growing_oscillation_is_found_a_large_smooth_task_is_not(model):
    """A 100 Hz oscillation growing as exp(t / 30 ms) grows x5.3 per 50 ms window; its second
    difference is (2 sin(pi f Tc))^2 = 0.38 of its amplitude (above the 2 N floor from about
    5 N, t = 0.12 s). The first window has nothing to compare with, so the third growth is
    seen at the end of the fourth window, t = 0.2 s. A 40 N, 5 Hz task (second difference
    0.04 N), a decaying ring and a steady 100 Hz limit cycle of 10 N do not grow."""
    spec = Divergence()
    t = lambda k: k * TC
    growing = lambda k: np.array([0.0, 0.0, 0.1 * math.exp(t(k) / 0.03) * math.sin(2 * math.pi * 100 * t(k))])
    k, why = _run(StabilityMonitor(spec, TC, I_PEAK, model), 1000, qpos=model.qpos0, F=growing)
    assert why.startswith("growing oscillation") and k == 200, (k, why)
    for calm in (lambda k: np.array([0.0, 0.0, 40.0 * math.sin(2 * math.pi * 5 * t(k))]),
                 lambda k: np.array([0.0, 0.0, 20.0 * math.exp(-t(k) / 0.05) * math.sin(2 * math.pi * 100 * t(k))]),
                 lambda k: np.array([0.0, 0.0, 10.0 * math.sin(2 * math.pi * 100 * t(k))])):
        assert _run(StabilityMonitor(spec, TC, I_PEAK, model), 2000, qpos=model.qpos0, F=calm) == (None, "")


def _feed(monitor, n, *signals):
    for k in range(n):
        why = monitor.check(k * TC, *(f(k) for f in signals))
        if why:
            return k, why
    return None, ""


def test_coupled_signals_checks_name_the_bound_the_growth_and_the_limit_cycle():
    """SignalMonitor (the coupled signals of a teleoperation run), windows of 0.25 s = 250
    samples at Tc, floor 1 N: a 5 Hz oscillation of RMS 2 N about a 10 N/s ramp is sustained
    after its fourth window (sample 999, t = 0.999 s); one whose amplitude grows x2.2 per
    window ends at its third growth above the floor (comment below); the same signal as a
    position (mm, not checked for sustained oscillation) the same; a ramp and hold of 40 N
    (the least-squares line takes it all) and a 0.5 N ripple pass; the bound names the
    signal, its value and the time."""
    spec = Divergence()
    t = lambda k: k * TC
    w = 250
    mk = lambda *sig: SignalMonitor(spec, TC, sig)
    cycle = lambda k: np.array([0.0, 0.0, 10.0 * t(k) + 2.0 * math.sqrt(2) * math.sin(2 * math.pi * 5 * t(k))])
    k, why = _feed(mk(Signal("contact force F_e", "N")), 3000, cycle)
    assert why.startswith("sustained oscillation of the contact force F_e") and k == 4 * w - 1, (k, why)
    # amplitude 0.2 N x 2.2^j in window j: RMS 0.141 x 2.2^j crosses 1 N at j = 3; growth at
    # j = 3, 4, 5: the run ends at the end of window 5 (sample 6 w - 1), before it is sustained
    grow = lambda k: np.array([0.2 * 2.2 ** (k // w) * math.sin(2 * math.pi * 20 * t(k)), 0.0, 0.0])
    k, why = _feed(mk(Signal("operator force F_op", "N")), 5000, grow)
    assert why.startswith("growing oscillation of the operator force") and k == 6 * w - 1, (k, why)
    k, why = _feed(mk(Signal("position error", "mm", 1e3, sustained=False)), 5000, lambda k: grow(k) * 1e-3)
    assert why.startswith("growing oscillation of the position error") and k == 6 * w - 1, (k, why)
    calm = (lambda k: np.array([0.0, 0.0, min(40.0, 40.0 * t(k))]),
            lambda k: np.array([0.0, 0.0, 5.0 + 0.5 * math.sin(2 * math.pi * 8 * t(k))]))
    for f in calm:
        assert _feed(mk(Signal("contact force F_e", "N")), 3000, f) == (None, "")
    k, why = _feed(mk(Signal("contact force F_e", "N", bound=150.0)), 3000, lambda k: np.array([0.0, 0.0, 0.1 * k]))
    assert k == 1501 and why == "contact force F_e |.| = 150.1 N > 150 N at t = 1.5010 s", (k, why)


def test_the_issue_9_run_is_unstable_exit_3_outputs_kept(tmp_path, run_cli):
    """Issue 9: the full controller with alpha = 0.5 on spring_traj2 at dt = 0.125 ms drives
    all four motors to their peaks and theta_m through its stop; it was reported ok / 0. It
    must end unstable, exit 3, with its outputs."""
    out = tmp_path / "out"
    args = ["run", "scenarios/thesis/spring_traj2.yaml", "--out", str(out), "--no-rrd", "--set", "rates.dt=1.25e-4",
            "--set", "controller.inverse_dynamics_inertia=0.5"]
    for b in ("inverse_dynamics", "disturbance_observer", "internal_motion"):
        args += ["--set", f"controller.{b}=true"]
    res = run_cli(args, REPO_ROOT)
    assert res.returncode == 3, res.stdout + res.stderr
    m = json.loads((out / "metrics.json").read_text())
    assert m["status"] == "unstable" and " at t = " in m["reason"] and m["sim_time_s"] < 2.0
    assert (out / "timeseries.parquet").stat().st_size > 0 and (out / "report.png").stat().st_size > 0
