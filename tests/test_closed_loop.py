"""The 1-DOF rig's sampled-data closed loop (haptic_sim.analysis.closed_loop) against the
exact sampled-wall theory (haptic_sim/batch/zwidth/theory.py), an independent model of
the same loop built from the rig's parameters."""
from __future__ import annotations

import pytest

from haptic_sim.analysis import closed_loop as cl
from haptic_sim.analysis.linearize import plant_at
from haptic_sim.analysis.operating_point import operating_point
from haptic_sim.batch.zwidth.search import one_dof_theory
from haptic_sim.config.scenario import ScenarioError, load_scenario


@pytest.mark.parametrize("name", ["wall", "wall_delay", "wall_da_delay"])
def test_wall_boundary_agrees_with_the_exact_theory(name):
    scn = load_scenario(f"scenarios/one_dof/{name}.yaml")
    op = operating_point(scn, 0.0)
    plant = plant_at(op)
    m, b = op.plant.apparent_mass_damping(op.plant.params.axis)
    for row in one_dof_theory(scn, op.plant, [0.0, 5.0], m, b)["boundary"]:
        got = cl.wall_boundary(op, plant, row["B"], rel_tol=1e-7)
        assert got == pytest.approx(row["K_max_exact_with_current_loop"], rel=1e-2), row


def test_wall_loop_poles_and_margin_at_the_scenarios_stiffness():
    """wall.yaml's K = 3000 N/m, B = 0 lies inside the boundary, wall_da_delay.yaml's the same
    K outside; at B = 0 the loop gain scales with K, so the gain margin is K_max / K."""
    for name, stable in (("wall", True), ("wall_da_delay", False)):
        op = operating_point(load_scenario(f"scenarios/one_dof/{name}.yaml"), 0.2)
        doc = cl.report(op, plant_at(op))
        assert doc["K_N_per_m"] == pytest.approx(3000.0) and doc["B_Ns_per_m"] == 0.0
        assert doc["stable"] is stable
        assert doc["gain_margin"] == pytest.approx(doc["K_max_N_per_m"] / doc["K_N_per_m"], rel=1e-3)


def test_closed_loop_needs_the_virtual_wall():
    op = operating_point(load_scenario("scenarios/one_dof/wall.yaml", ["controller={type: passive}"]), 0.0)
    with pytest.raises(ScenarioError, match="controller"):
        cl.virtual_wall(op, cl.WallLaw(1000.0, 0.0))
