"""``haptic-sim zwidth``: the stability criterion, the output files, bad
input, determinism. The agreement with theory is in test_one_dof.py."""
import json

import numpy as np
import pytest

from haptic_sim.paths import REPO_ROOT, SCENARIOS_DIR
from haptic_sim.outputs.runlog import RunLog
from haptic_sim.config.scenario import load_scenario
from haptic_sim.batch.zwidth.search import ZWidthError, ZWidthSpec, classify, loop_delay, run_zwidth

WALL = SCENARIOS_DIR / "one_dof" / "wall.yaml"
#: a tiny sweep of the 1-DOF wall: 0.6 s runs, coarse bracket
TINY = ["--set", "duration=0.6", "--K-range", "2000,8000", "--K-points", "2", "--rel-tol", "0.5", "--B", "2"]


def _log(s):
    """A log whose knob moves along z by s(t) (1 ms samples) below a wall at z = 0."""
    t = np.arange(s.size) * 1e-3
    log = RunLog(["t_s", "P_x_m", "P_y_m", "P_z_m"], s.size, 1)
    for k in range(s.size):
        log.append(np.array([t[k], 0.0, 0.0, s[k]]), np.zeros((1, 3)), np.zeros((1, 4)))
    return log


T = np.arange(3000) * 1e-3
W = 2 * np.pi * 13.0


@pytest.mark.parametrize("sigma,stable", [(-0.5, True), (-0.01, True), (0.01, False), (0.5, False)])
def test_criterion_is_the_sign_of_the_growth_rate(sigma, stable):
    """A contact oscillation about x_eq = -5 mm, envelope exp(sigma t): decaying is stable,
    growing is not, whatever its size (the linear-loop reading of the criterion); the
    growth reported is exp(sigma D) with D the time between the windows (0.5 s each)."""
    s = -5e-3 + 1e-3 * np.exp(sigma * T) * np.sin(W * T)
    c = classify(_log(s), [0, 0, 0], [0, 0, 1], 0.5)
    assert c["stable"] is stable and c["samples_out_of_wall"] == 0
    assert c["growth"] == pytest.approx(np.exp(sigma * 2.5), rel=0.02)


def test_bouncing_diverged_and_no_contact():
    """Leaving the wall after the first window is a bouncing limit cycle (unstable) even if
    the velocity amplitude does not grow; a diverged run is unstable; a run that never
    touches the wall, or is too short for two windows, is bad input."""
    bounce = -0.5e-3 + 1e-3 * np.sin(W * T)
    c = classify(_log(bounce), [0, 0, 0], [0, 0, 1], 0.5)
    assert not c["stable"] and c["samples_out_of_wall"] > 0 and c["growth"] == pytest.approx(1.0, rel=0.02)
    assert classify(_log(bounce), [0, 0, 0], [0, 0, 1], 0.5, "diverged", "NaN")["stable"] is False
    with pytest.raises(ZWidthError, match="never entered the wall"):
        classify(_log(np.full(100, 1e-3)), [0, 0, 0], [0, 0, 1], 0.01)
    with pytest.raises(ZWidthError, match="shorter than two windows"):
        classify(_log(bounce[:500]), [0, 0, 0], [0, 0, 1], 0.5)


def test_loop_delay_beyond_the_zoh():
    scn = load_scenario(WALL, ["rates.da_delay=true", "rates.compute_delay=true", "rates.Tc=0.002"])
    assert loop_delay(scn) == pytest.approx(0.003), "Tc/2 D/A + Tc computation"


def test_cli_writes_the_map_and_its_figure(tmp_path, run_cli):
    out = tmp_path / "zw"
    res = run_cli(["zwidth", WALL, "--out", out, "--workers", "1", *TINY], REPO_ROOT)
    assert res.returncode == 0, res.stderr
    doc = json.loads((out / "zwidth.json").read_text())
    assert [r["B"] for r in doc["boundary"]] == [0.0, 2.0]
    for r in doc["boundary"]:
        assert r["K_stable"] < r["K_max"] < r["K_unstable"] <= 1.5 * r["K_stable"]
    assert doc["device_mass_kg"] == pytest.approx(0.598) and doc["device_damping_Ns_per_m"] == pytest.approx(2.0)
    assert doc["sample_period_s"] == 1e-3 and doc["delay_s"] == 0.0
    assert doc["criterion"]["window_s"] == pytest.approx(0.1) and "bouncing" in doc["criterion"]["text"]
    assert all(g["stable"] == (g["K"] < 3932) for g in doc["grid"] if g["B"] == 0.0), \
        "K_max(B=0) = 3932 N/m with the current loop (tests/test_one_dof.py)"
    assert (out / "zwidth.png").read_bytes()[:4] == b"\x89PNG"
    assert sorted(p.name for p in out.iterdir()) == ["zwidth.json", "zwidth.png"], "no temporary files left"


@pytest.mark.slow
def test_same_map_in_process_and_on_the_pool(tmp_path):
    """Determinism: --workers 1 (in this process) and 2 (the sweep's process pool) give
    identical verdicts and boundaries."""
    spec = ZWidthSpec(B=(2.0,), K_min=2000.0, K_max=8000.0, K_points=2, rel_tol=0.5)
    a, b = (run_zwidth(WALL, tmp_path / str(n), spec, overrides=["duration=0.6"], workers=n) for n in (1, 2))
    assert a["grid"] == b["grid"] and a["boundary"] == b["boundary"]


@pytest.mark.parametrize("args,field", [
    ([str(SCENARIOS_DIR / "default.yaml")], "environment.type"),
    ([str(WALL), "--K-range", "5000,100"], "--K-range"),
    ([str(WALL), "--B", "0,-1"], "--B"),
    ([str(WALL), "--B", "zero"], "--B"),
    ([str(WALL), "--set", "environment.K=-1"], "environment.K"),
    ([str(WALL), "--rel-tol", "2"], "--rel-tol"),
    ([str(WALL), "--set", "duration=0.1", "--window", "0.5"], "duration"),
])
def test_bad_input_exits_2_naming_the_field(tmp_path, run_cli, args, field):
    out = tmp_path / "zw"
    res = run_cli(["zwidth", *args, "--out", out, "--workers", "1"], REPO_ROOT)
    assert res.returncode == 2, res.stdout + res.stderr
    assert field in res.stderr, res.stderr
    assert not (out / "zwidth.json").exists()
