"""The loop run many samples per compiled call (haptic_sim.compiled_loop) is the interpreted
loop (haptic_sim.cosim) bit for bit: the same kernels in the same order, so every logged
number, the status, the reason and the sample a run stops at are equal, for a run that ends
ok and for each way a compiled call hands the run back (a failed check, an unstable loop, a
current loop saturating inside a step, a failed controller, the hand's block ending). The
one column allowed to differ is controller_step_us, a wall time."""
import importlib
import inspect
import pkgutil
import time

import mujoco
import numpy as np
import pytest

import haptic_sim
from haptic_sim import compiled_loop, cosim, mujoco_c, mujoco_log
from haptic_sim.config.controller import full_controller_overrides
from haptic_sim.config.scenario import load_scenario
from haptic_sim.devices.haptic_interface import constants
from haptic_sim.engine import clock
from haptic_sim.paths import SCENARIOS_DIR

DEFAULT = SCENARIOS_DIR / "default.yaml"


def _run(scn, compiled: bool, monkeypatch, progress=None):
    """simulate(scn) with the compiled samples or interpreted; (result, what the calls returned)."""
    stops = []
    real_of, real_run = compiled_loop.CompiledSamples.__dict__["of"], compiled_loop.CompiledSamples.run
    with monkeypatch.context() as mp:
        if compiled:
            mp.setattr(compiled_loop.CompiledSamples, "run", lambda self, *a: stops.append(real_run(self, *a))
                       or stops[-1])
        else:
            mp.setattr(compiled_loop.CompiledSamples, "of", classmethod(lambda cls, sim: None))
        result = cosim.simulate(scn, progress=progress)
    assert compiled_loop.CompiledSamples.__dict__["of"] is real_of
    return result, stops


def _assert_same(a, b):
    assert (a.status, a.reason, a.log.n) == (b.status, b.reason, b.log.n)
    for c in a.log.columns:
        if c != "controller_step_us":
            assert np.array_equal(a.log.column(c), b.log.column(c), equal_nan=True), c
    n = a.log.n
    assert np.array_equal(a.log.body_xpos[:n], b.log.body_xpos[:n])
    assert np.array_equal(a.log.body_xquat[:n], b.log.body_xquat[:n])


CASES = {
    # an ok run across the hand's first block (4096 steps, 2.048 s), every block of eq. 8.2 on
    "full controller": (["duration=2.2", *full_controller_overrides()], "ok", {compiled_loop.HANDOVER}),
    "baseline, filtered and biased sensor, decimated log": (
        ["duration=2.2", "sensors.force.bandwidth_hz=200", "sensors.force.bias_N=[0.1,0.0,-0.2]",
         "logging.decimation=7"], "ok", {compiled_loop.HANDOVER}),
    "ideal actuators": (["duration=0.6", "actuators.enabled=false"], "ok", set()),
    # the last sample the first of a call (250 samples from sample 1), or the last of one
    "a call pausing before the last sample": (["duration=0.251"], "ok", {compiled_loop.PAUSED, compiled_loop.DONE}),
    "a call ending at the last sample": (["duration=0.25"], "ok", {compiled_loop.DONE}),
    # a stiff spring: the current loops saturate inside steps, then the references sit at their clamp
    "unstable, saturating": (["environment.K=1e6"], "unstable", {compiled_loop.SATURATED, compiled_loop.UNSTABLE}),
    "closure gap": (["divergence.max_constraint_violation_m=1e-9"], "diverged", {compiled_loop.CHECK_FAILED}),
    "contact force": (["divergence.force_max_N=10"], "unstable", {compiled_loop.UNSTABLE}),
    # the analytic plant (engine.analytic_plant) behind the same kernels
    "analytic plant, full controller": (["duration=2.2", "device.backend=analytic", *full_controller_overrides()],
                                        "ok", {compiled_loop.HANDOVER}),
    "analytic plant, unstable, saturating": (["environment.K=1e6", "device.backend=analytic"], "unstable",
                                             {compiled_loop.SATURATED, compiled_loop.UNSTABLE}),
}


@pytest.mark.parametrize("case", [pytest.param(c, marks=pytest.mark.slow) if c.startswith("analytic") else c
                                  for c in CASES])
def test_compiled_samples_are_the_interpreted_loop_bit_for_bit(case, monkeypatch):
    sets, status, stops = CASES[case]
    scn = load_scenario(DEFAULT, sets)
    fast, seen = _run(scn, True, monkeypatch)
    slow, none = _run(scn, False, monkeypatch)
    assert seen and not none, "the compiled samples were not used, or used when switched off"
    assert fast.status == status, fast.reason
    assert stops <= set(seen), f"{case}: expected the calls to stop at {stops}, they stopped at {set(seen)}"
    _assert_same(fast, slow)


def test_a_controller_failing_inside_a_compiled_call_fails_the_run_as_the_interpreted_loop(monkeypatch):
    """The controller's constants are spoilt at sample 501 (a compiled call pauses there:
    SAMPLES_PER_CALL = 250 from sample 1): the rods are too short for the three spheres of
    eq. 3.17 to meet, so the estimator's forward kinematics fails at once, in a compiled call
    or interpreted; the run ends as diverged with the same reason and log."""
    assert compiled_loop.SAMPLES_PER_CALL == 250
    scn = load_scenario(DEFAULT, ["duration=1.0"])
    results = []
    for compiled in (True, False):
        real = cosim.build_controller
        made = []

        def build(*args):
            ctrl = real(*args)
            if not made:  # the run's own (the warm-up's spare comes second)
                ctrl._c = ctrl._c.copy()
                made.append(ctrl)
            return ctrl

        def progress(k, n):
            if k == 501:
                made[0]._c[constants.B] = 1e-3

        monkeypatch.setattr(cosim, "build_controller", build)
        results.append(_run(scn, compiled, monkeypatch, progress))
        monkeypatch.setattr(cosim, "build_controller", real)
    (fast, seen), (slow, _) = results
    assert compiled_loop.CONTROLLER_FAILED in seen
    assert fast.status == "diverged" and fast.reason.startswith("controller failed at t = 0.5010 s"), fast.reason
    assert fast.log.n == 502
    _assert_same(fast, slow)


@pytest.mark.parametrize("sets", [["sensors.force.noise_std_N=0.1"], ["rates.compute_delay=true"],
                                  ["controller={type: passive}"]],
                         ids=["noisy sensor", "computation delay", "no compiled sample"])
def test_loops_that_need_python_inside_a_sample_run_interpreted(sets, monkeypatch):
    """A noisy force sensor draws from NumPy's generator; delayed outputs are queued in Python;
    a controller declares no compiled sample (controllers.base.Controller.compiled, None by
    default): those runs are not offered to a compiled call (CompiledSamples.of)."""
    _, seen = _run(load_scenario(DEFAULT, ["duration=0.1", *sets]), True, monkeypatch)
    assert seen == []


def test_mjdata_fields_read_in_compiled_code_are_the_bindings():
    """mujoco_c.data_fields finds mjData's time and efc_pos pointer in the struct: what the
    compiled readers give is what the bindings give, step after step (efc_pos lives in the
    arena and is read through the pointer each time)."""
    scn = load_scenario(DEFAULT)
    for _ in range(2):  # the second mjData gets the offsets found for the first, checked on it
        pl = cosim.build_plant(scn)
        m, d = pl.model, pl.data
        fields = mujoco_c.data_fields(d)
        assert fields is not None and d.time == 0.0  # the probes written to find time are undone
        for _ in range(5):
            mujoco.mj_step(m, d)
            assert mujoco_c.time_of(d._address, fields) == d.time
            assert np.array_equal(mujoco_c.efc_pos(d._address, fields, d.nefc), d.efc_pos)


def test_the_compiled_clock_is_perf_counters():
    """engine.clock.now_ns reads the clock of time.perf_counter (CLOCK_MONOTONIC on Linux):
    two readings bracket perf_counter_ns."""
    if not clock.CLOCK_GETTIME:
        pytest.skip("no clock_gettime in this C library")
    a = clock.now_ns(clock.CLOCK_GETTIME, clock.MONOTONIC)
    b = time.perf_counter_ns()
    c = clock.now_ns(clock.CLOCK_GETTIME, clock.MONOTONIC)
    assert a <= b <= c


def test_captured_warning_texts_are_counted():
    """mujoco_log.captured's list counts MuJoCo's texts in an array (what a compiled call
    reads): a NaN in qpos makes mj_step warn (BADQPOS) and reset mjData."""
    m = mujoco.MjModel.from_xml_string("<mujoco><worldbody><body><freejoint/><geom size='.1'/></body>"
                                       "</worldbody></mujoco>")
    d = mujoco.MjData(m)
    with mujoco_log.captured() as texts:
        assert texts.number[0] == 0
        d.qpos[0] = np.nan
        mujoco.mj_step(m, d)
    assert len(texts) == 1 and "QPOS" in texts[0] and texts.number[0] == 1


def _kernels():
    """Every compiled kernel defined in the package's modules (haptic_sim and its
    subpackages, controllers among them; ``__main__`` modules run a command on import)."""
    names = {"haptic_sim"} | {m.name for m in pkgutil.walk_packages(haptic_sim.__path__, "haptic_sim.")
                              if not m.name.endswith(".__main__")}
    found = {}
    for name in sorted(names):
        mod = importlib.import_module(name)
        for attr, obj in vars(mod).items():
            py_func = getattr(obj, "py_func", None)
            if py_func is not None and py_func.__module__ == name and hasattr(obj, "typeof_pyval"):
                found[f"{name}.{attr}"] = py_func
    return found


def test_no_compiled_kernel_takes_more_than_12_arguments():
    """State goes to the kernels as named records (haptic_sim.loop_state), not as long
    positional lists: every compiled kernel of the package takes at most 12 parameters,
    counted on its Python signature."""
    kernels = _kernels()
    assert {"haptic_sim.compiled_loop._samples", "haptic_sim.loop_kernels.record_sample",
            "haptic_sim.loop_kernels.physics_steps", "haptic_sim.devices.sloth.dynamics.terms_kernel",
            "haptic_sim.devices.haptic_interface.friction._journal_limits",
            "haptic_sim.controllers.estimator.estimate"} <= set(kernels)
    long = {k: len(inspect.signature(f).parameters) for k, f in kernels.items()
            if len(inspect.signature(f).parameters) > 12}
    assert not long, long
