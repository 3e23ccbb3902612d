"""The haptic interface's impedance loop linearised (haptic_sim.analysis.impedance_loop)
against the DiscreteLTI blocks it contains and the simulated Z-width map."""
from __future__ import annotations

import json

import numpy as np
import pytest

from haptic_sim.analysis import impedance_loop as il
from haptic_sim.analysis.linearize import plant_at
from haptic_sim.analysis.operating_point import operating_point
from haptic_sim.config.scenario import load_scenario
from haptic_sim.engine.lti import DiscreteLTI

SCENARIO = "scenarios/zwidth/haptic_interface_wall.yaml"

#: K_max(B) [N/m] of the simulated map at Tc = 1 ms, dt = Tc/16 (docs/zwidth.md, "Haptic
#: interface", row "Tc = 1 ms"), produced by
#:   haptic-sim zwidth scenarios/zwidth/haptic_interface_wall.yaml --out out/zwidth/hi
#: (bisection brackets of 0.5 %), and its dt-converged value at B = 0, 2 K(Tc/32) - K(Tc/16)
#: (docs/zwidth.md, "The physics step matters here": the Euler lead puts dt = Tc/16 3.9 % high)
MAP_TC1 = {0.0: 13415.0, 20.0: 22745.0}
CONVERGED_B0 = 12897.0


@pytest.fixture(scope="module")
def loop():
    op = operating_point(load_scenario(SCENARIO))
    return il.WallLoop(op, plant_at(op))


def test_report_of_the_scenarios_wall(loop, tmp_path):
    """closed_loop.json for the scenario's wall (K = 2000 N/m, B = 0): stable, a margin per
    motor input, its K_max that of the boundary search."""
    line, path = il.write_report(loop.op, plant_at(loop.op), tmp_path)
    doc = json.loads(path.read_text())
    assert doc["controller"] == "impedance" and doc["stable"] is True and doc["K_N_per_m"] == 2000.0
    assert doc["spectral_radius"] == pytest.approx(max(abs(complex(*z)) for z in doc["poles"]))
    assert [m["input"] for m in doc["margins"]] == [f"i_ref_{k}_A" for k in range(1, 5)]
    assert doc["K_max_N_per_m"] == pytest.approx(loop.boundary(0.0), rel=1e-3)
    assert "stable" in line


def test_lti_rows_are_the_blocks_matrices(loop):
    """The differentiated sample's rows of the velocity filter and the PID are kron(Ad, I)
    of their DiscreteLTI matrices: the blocks enter exactly."""
    op, cm = loop.op, loop.cm
    spec = op.scenario.controller
    vf = DiscreteLTI.velocity_filter(spec.velocity_filter_hz, op.Tc, n=4, method="tustin")
    pid = DiscreteLTI.pid(spec.Kp, spec.Ki, spec.Kd, spec.Tf, op.Tc, n=3, method=spec.discretisation)
    v, p = slice(0, cm.n_v), slice(cm.n_v, cm.n_v + cm.n_p)
    assert cm.M[v, v] == pytest.approx(np.kron(vf.Ad, np.eye(4)), abs=1e-8)
    assert cm.M[p, p] == pytest.approx(np.kron(pid.Ad, np.eye(3)), abs=1e-8)


def test_wall_gains_are_the_law_along_the_normal(loop):
    W_P, W_v = il.wall_gains(loop.op, 3000.0, 7.0)
    n = np.asarray(loop.op.environment.normal)
    assert W_P == pytest.approx(-3000.0 * np.outer(n, n), rel=1e-6, abs=1e-6)
    assert W_v == pytest.approx(-7.0 * np.outer(n, n), rel=1e-6, abs=1e-6)


def test_soft_wall_stable_stiff_wall_unstable(loop):
    """The scenario's K = 2000 N/m renders stably, 20 kN/m (above the simulated K_max(0) =
    13.4 kN/m of the map) does not: as the nonlinear simulation's map says."""
    assert loop.loop(2000.0, 0.0).stable
    assert loop.radius(20000.0, 0.0) > 1.0


@pytest.mark.parametrize("B", sorted(MAP_TC1))
def test_boundary_within_5_percent_of_the_map(loop, B):
    assert loop.boundary(B) == pytest.approx(MAP_TC1[B], rel=0.05)


def test_boundary_at_b0_meets_the_dt_converged_map(loop):
    assert loop.boundary(0.0) == pytest.approx(CONVERGED_B0, rel=0.01)
