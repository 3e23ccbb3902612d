"""haptic-sim converge: results of the continuous system, not of the step."""
import os
import subprocess
import sys

import pytest

from haptic_sim.batch.converge import Row, run_converge
from haptic_sim.config.controller import full_controller_overrides
from haptic_sim.config.scenario import load_scenario
from haptic_sim.paths import REPO_ROOT, SCENARIOS_DIR

THESIS = sorted((SCENARIOS_DIR / "thesis").glob("*.yaml"))


def test_richardson_extrapolation_recovers_the_limit_of_a_first_and_second_order_sequence():
    # m(dt) = m0 + c dt^p at dt, dt/2, dt/4: observed order p, extrapolated m0 (exact for one term)
    for p in (1, 2):
        r = Row("m", tuple(3.0 + 0.4 * h**p for h in (1.0, 0.5, 0.25)), 1e-3)
        assert r.order == pytest.approx(p, abs=1e-12)
        assert r.extrapolated == pytest.approx(3.0, abs=1e-12)
    # the floor: 2 % of the dt/2 value, or the absolute tolerance near zero
    assert Row("m", (1.0, 1.019, 1.02), 1e-3).meets() and not Row("m", (1.0, 1.03, 1.03), 1e-3).meets()
    assert Row("m", (0.0010, 0.0004, 0.0003), 1e-3).meets()
    # a non-monotone sequence is extrapolated at first order (the conservative choice)
    assert Row("m", (1.0, 1.2, 1.1), 1e-3).order == 1.0


@pytest.mark.slow
def test_converge_exits_3_when_a_run_goes_unstable():
    """The issue's configuration (alpha = 0.5 with the full controller on spring_traj2) goes
    unstable at every dt with the exact mean torque: converge must say so (exit 3)."""
    args = ["converge", "scenarios/thesis/spring_traj2.yaml", "--full-controller",
            "--set", "controller.inverse_dynamics_inertia=0.5", "--set", "duration=1.2"]
    res = subprocess.run([sys.executable, "-m", "haptic_sim.cli", *args], cwd=REPO_ROOT, capture_output=True,
                         text=True, timeout=600, env=dict(os.environ, PYTHONPATH=str(REPO_ROOT)))
    assert res.returncode == 3, res.stdout + res.stderr
    assert "unstable" in res.stdout and "not converged" in res.stderr


@pytest.mark.slow
@pytest.mark.parametrize("path", THESIS, ids=[p.stem for p in THESIS])
def test_thesis_scenarios_with_the_full_controller_are_converged_at_the_default_dt(path):
    """Every headline metric of the six thesis scenarios with the full controller moves by
    less than 2 % when the shipped dt is halved (the project's standard)."""
    scn = load_scenario(path, full_controller_overrides())
    dts, runs, rows = run_converge(scn)
    assert [m["status"] for m in runs] == ["ok"] * 3, [m["reason"] for m in runs]
    assert len(rows) >= 4
    bad = [(r.name, r.values) for r in rows if not r.meets()]
    assert not bad, bad


def test_a_teleoperation_run_is_converged_on_its_own_metrics():
    """converge runs a teleoperation scenario by its own loop and reads its own metrics: the
    master-slave tracking in free motion (0.3 s) moves by less than the 2 % floor on halving dt."""
    dts, runs, rows = run_converge(load_scenario(SCENARIOS_DIR / "teleop" / "free_motion.yaml", ["duration=0.3"]))
    names = {r.name for r in rows}
    assert {"max master–slave error, free [m]", "rms master–slave error, free [m]"} <= names
    assert all(m["status"] == "ok" for m in runs)
    assert all(r.meets() for r in rows if "master–slave" in r.name)
