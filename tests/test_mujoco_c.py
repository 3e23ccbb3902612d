"""MuJoCo's C mj_step called from compiled code (haptic_sim.mujoco_c): the bindings' step
bit for bit, its warnings through the bindings' handler; and the bench's replay of a run's
own inputs, which reproduces the run."""
import copy

import mujoco
import numpy as np
import pytest

from haptic_sim import bench, cosim, loop_kernels, mujoco_c, mujoco_log, mujoco_plant
from haptic_sim.config.scenario import validate_scenario
from haptic_sim.engine import actuators as act
from haptic_sim.engine.jit import njit

SCENARIO = {"name": "t", "duration": 0.05, "operator": {"trajectory": {"type": "traj1", "ramp_duration": 0.02}},
            "environment": {"type": "spring", "K": 330.0}}


@njit(nogil=False)
def _steps(mj_step, m, d, n):
    for _ in range(n):
        mujoco_c.step(mj_step, m, d)


def test_compiled_step_is_the_bindings_step_bit_for_bit():
    """The same C function: 200 steps under torques from both states agree in every bit
    (positions, velocities, the solver's warm start, time)."""
    pl = cosim.build_plant(validate_scenario(SCENARIO))
    m, d = pl.model, pl.data
    d.ctrl[:] = 0.05 * np.arange(1, m.nu + 1)
    e = copy.copy(d)
    _steps(*mujoco_c.addresses(m, d), 200)
    for _ in range(200):
        mujoco.mj_step(m, e)
    for f in ("qpos", "qvel", "qacc_warmstart", "act"):
        assert np.array_equal(getattr(d, f), getattr(e, f)), f
    assert d.time == e.time  # 200 dt, summed one step at a time


def test_a_warning_in_a_compiled_step_reaches_the_handler_and_the_counters():
    """A NaN velocity: MuJoCo warns (mjWARN_BADQVEL) through the Python handler mujoco_log set
    and resets the state, as under the bindings; the counters of mjData count it."""
    pl = cosim.build_plant(validate_scenario(SCENARIO))
    m, d = pl.model, pl.data
    with mujoco_log.captured() as warnings:
        d.qvel[0] = np.nan
        _steps(*mujoco_c.addresses(m, d), 1)
    assert warnings and "qvel" in warnings[0].lower(), warnings
    assert d.warning[mujoco.mjtWarning.mjWARN_BADQVEL].number == 1
    assert np.isfinite(d.qvel).all()


def test_replay_of_a_runs_inputs_reproduces_its_final_state():
    """bench's replay: the recorded ctrl and xfrc_applied of every physics step of one loop run,
    stepped from its initial state, end at its final qpos bit for bit (replay_s checks it)."""
    scn = validate_scenario(SCENARIO)
    inputs = bench.recorded_inputs(scn)
    assert inputs["ctrl"].shape[0] == round(scn.duration / scn.rates.dt)
    assert np.abs(inputs["xfrc"]).max() > 0  # the hand pulled the knob
    pl = cosim.build_plant(scn)
    assert bench.replay_s(pl.model, pl.data, inputs) > 0
    assert np.array_equal(pl.data.qpos, inputs["qpos_end"])


#: a stiff spring: the current loops saturate inside physics steps (Actuators.saturated_step)
SATURATING = {**SCENARIO, "duration": 0.3, "environment": {"type": "spring", "K": 1e6}}


@pytest.mark.parametrize("why,spec", [("arena", SCENARIO), ("no C library", SCENARIO),
                                      ("arena", SATURATING), ("no C library", SATURATING)],
                         ids=["arena", "no C library", "arena, saturating", "no C library, saturating"])
def test_the_loop_steps_through_the_bindings_past_half_the_arena_or_without_the_library(monkeypatch, why, spec):
    """Once a run's arena high-water mark passes mujoco_plant.ARENA_COMPILED of MuJoCo's arena, the
    loop steps with mujoco.mj_step (a fatal error would raise mujoco.FatalError there, not
    end the process), and so it does where mujoco_c found no C library (MJ_STEP 0): no
    compiled step is taken, and the run is the compiled one's bit for bit (the compiled
    samples, and their compiled physics steps), with current loops saturating inside steps
    too, which every path finishes with the NumPy Actuators.saturated_step."""
    scn = validate_scenario(spec)
    saturated = []
    real_saturated = act.CurrentLoop.saturated_step
    monkeypatch.setattr(act.CurrentLoop, "saturated_step",
                        lambda self, dt, tau: saturated.append(1) or real_saturated(self, dt, tau))
    compiled = cosim.simulate(scn)
    n_saturated = len(saturated)
    assert (n_saturated > 0) == (spec is SATURATING)
    calls = []
    monkeypatch.setattr(loop_kernels, "physics_steps", lambda *a: calls.append(a) or a[0])
    if why == "arena":
        monkeypatch.setattr(mujoco_plant, "ARENA_COMPILED", 0.0)  # as if the arena were used up
    else:
        monkeypatch.setattr(mujoco_c, "MJ_STEP", 0)
    bindings = cosim.simulate(scn)
    assert not [a for a in calls if a[0] < a[1]], "a compiled step was taken"
    assert bindings.status == compiled.status and bindings.reason == compiled.reason
    assert len(saturated) - n_saturated == n_saturated
    for c in compiled.log.columns:
        if c != "controller_step_us":
            assert np.array_equal(bindings.log.column(c), compiled.log.column(c), equal_nan=True), c
