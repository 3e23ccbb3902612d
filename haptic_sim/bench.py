"""Benchmarks that print their figures (never asserted in tests).

``physics``: microseconds per ``mj_step`` of a scene at its default timestep and at 1/2
and 1/4 of it, median of repeated runs: the physical limit every other benchmark is
measured against.

``scenario``: the co-simulation loop's wall time against two bare-physics baselines, both
shown because they answer different questions:

- free fall: ``mj_step(m, d, n)`` from the keyframe with zero torque and no hand, the
  figure reported since the first benchmark (kept so older numbers stay comparable). Its
  trajectory is not the run's: the device falls to its stops, with fewer active
  contacts and constraint rows than a run on the hand's trajectory, so a step costs less
  (about 39 vs 45 us on the default scenario) and loop / free fall overstates the glue.
- replay (MuJoCo): the run's own physics inputs (ctrl and xfrc_applied of every physics step,
  recorded from one loop run) replayed through MuJoCo's C mj_step in one compiled loop
  from the run's initial state, checked to reproduce the run's final qpos bit for bit.
  Same trajectory, same steps, nothing else: loop / replay is the loop's glue alone (1 =
  none). Not available where the device changes its model between steps (a ``pre_step``,
  e.g. state-dependent friction limits): replaying ctrl and forces alone would not
  reproduce the run.

With ``device.backend: analytic`` the bare physics is the analytic plant's own step
(engine.analytic_plant.bare_steps_s: the run's number of steps, each from the initial state),
and there is no replay. Both backends print the µs per simulated ms of the loop and of the
bare physics.
"""
from __future__ import annotations

import statistics
import time
from pathlib import Path

import mujoco
import numpy as np

from . import mujoco_c
from . import signals as S
from .engine import analytic_plant
from .engine.jit import njit

#: the controller's step time: the log column, and the key of its percentiles in a result
STEP = S.CONTROLLER_STEP.column()


def step_cost_us(model: mujoco.MjModel, dt: float, sim_time: float = 0.5, repeats: int = 5) -> float:
    """Median µs per mj_step over ``repeats`` runs of ``sim_time`` from keyframe 0 (or qpos0)."""
    model.opt.timestep = dt
    data = mujoco.MjData(model)
    n = max(1, int(round(sim_time / dt)))
    costs = []
    for _ in range(repeats):
        if model.nkey:
            mujoco.mj_resetDataKeyframe(model, data, 0)
        else:
            mujoco.mj_resetData(model, data)
        t0 = time.perf_counter()
        mujoco.mj_step(model, data, n)
        costs.append((time.perf_counter() - t0) / n * 1e6)
    return statistics.median(costs)


def bench_physics(model_path: str | Path, repeats: int = 5) -> dict:
    model = mujoco.MjModel.from_xml_path(str(model_path))
    dt0 = model.opt.timestep
    rows = []
    for div in (1, 2, 4):
        dt = dt0 / div
        us = step_cost_us(model, dt, repeats=repeats)
        rows.append({"dt_s": dt, "us_per_step": us, "realtime_factor": dt / (us * 1e-6)})
    return {"model": str(model_path), "nv": model.nv, "neq": model.neq, "repeats": repeats, "rows": rows}


def format_physics(res: dict) -> str:
    lines = [f"{res['model']}: nv={res['nv']}, equalities={res['neq']}, median of {res['repeats']} runs",
             f"{'dt [s]':>10}  {'us/mj_step':>10}  {'realtime x':>10}"]
    for r in res["rows"]:
        lines.append(f"{r['dt_s']:>10.3g}  {r['us_per_step']:>10.1f}  {r['realtime_factor']:>10.1f}")
    return "\n".join(lines)


class _InputRecorder:
    """The physics inputs of one loop run (``simulate(scn, live=recorder)``): the initial
    state (mjSTATE_INTEGRATION, as the loop's clock starts), ctrl and xfrc_applied of every
    physics step (MuJoCo's control callback, set from the loop's start to its end: it runs
    inside each mj_step, after the loop set them), and the final qpos."""

    SPEC = mujoco.mjtState.mjSTATE_INTEGRATION

    def __init__(self):
        self.ctrl, self.xfrc = [], []
        self.state0 = self.qpos_end = None
        self.pre_step, self.n_steps = False, 0

    def _control(self, m, d) -> None:
        self.ctrl.append(d.ctrl.copy())
        self.xfrc.append(d.xfrc_applied.copy())

    def start(self, sim) -> None:
        m, d = sim.model, sim.data
        self.state0 = np.empty(mujoco.mj_stateSize(m, self.SPEC))
        mujoco.mj_getState(m, d, self.state0, self.SPEC)
        self.pre_step = sim.pl.pre_step is not None
        mujoco.set_mjcb_control(self._control)

    def update(self, sim) -> None:
        pass

    def finish(self, sim) -> None:
        mujoco.set_mjcb_control(None)
        self.qpos_end, self.n_steps = sim.data.qpos.copy(), sim.k_phys


def recorded_inputs(scn) -> dict | None:
    """One loop run's physics inputs (:class:`_InputRecorder`), one ctrl and xfrc_applied per
    physics step (a multi-stage integrator, RK4, calls the control callback once per stage:
    every stage's are the same, the first is kept); None where the device runs a
    ``pre_step`` (its model changes between steps: not a replay of inputs alone)."""
    from .cosim import simulate

    rec = _InputRecorder()
    try:
        simulate(scn, live=rec)
    finally:
        mujoco.set_mjcb_control(None)
    if rec.pre_step or not rec.n_steps:
        return None
    calls = len(rec.ctrl) // rec.n_steps
    if calls * rec.n_steps != len(rec.ctrl):
        raise RuntimeError(f"replay: {len(rec.ctrl)} control callbacks for {rec.n_steps} physics steps")
    return {"state0": rec.state0, "ctrl": np.array(rec.ctrl[::calls]), "xfrc": np.array(rec.xfrc[::calls]),
            "qpos_end": rec.qpos_end}


@njit(nogil=False)
def _replay(mj_step, m, d, ctrl_in, xfrc_in, ctrl, xfrc):
    """Physics step k on ctrl_in[k], xfrc_in[k] through MuJoCo's C mj_step (haptic_sim.mujoco_c)."""
    for k in range(ctrl_in.shape[0]):
        ctrl[:] = ctrl_in[k]
        xfrc[:, :] = xfrc_in[k]
        mujoco_c.step(mj_step, m, d)


def replay_s(model: mujoco.MjModel, data: mujoco.MjData, inputs: dict) -> float:
    """Wall time [s] of replaying ``inputs`` (:func:`recorded_inputs`) from their initial
    state; raises where the replay does not reproduce the run's final qpos bit for bit."""
    mujoco.mj_setState(model, data, inputs["state0"], _InputRecorder.SPEC)
    args = (*mujoco_c.addresses(model, data), inputs["ctrl"], inputs["xfrc"], data.ctrl, data.xfrc_applied)
    t0 = time.perf_counter()
    _replay(*args)
    wall = time.perf_counter() - t0
    if not np.array_equal(data.qpos, inputs["qpos_end"]):
        raise RuntimeError("replay: the run's inputs replayed do not reproduce its final qpos")
    return wall


def bench_scenario(scenario_path: str | Path, repeats: int = 5, overrides=()) -> dict:
    """Realtime factor of a scenario's co-simulation (no recording written), the bare
    ``mj_step`` cost over the same simulated time on two trajectories (a free fall, and a
    replay of the run's own inputs: the module docstring), the loop's ratios to both, and
    the controller step time (p50, p99 of one run's samples), over ``repeats`` interleaved
    runs.

    The headline figures are the best run's (the least disturbed: on a shared machine
    every other process only adds time, so the minimum estimates the cost itself, as
    ``timeit`` advises); the medians over the runs are reported beside them."""
    from .cosim import build_plant, simulate
    from haptic_sim.config.scenario import load_scenario

    scn = load_scenario(scenario_path, overrides)
    pl = build_plant(scn)
    analytic = pl.analytic is not None  # device.backend: analytic: the bare physics is its own step
    n = int(round(scn.duration / scn.rates.dt))
    key = mujoco.mj_name2id(pl.model, mujoco.mjtObj.mjOBJ_KEY, scn.device.keyframe)
    inputs = recorded_inputs(scn) if mujoco_c.MJ_STEP and not analytic else None  # no C mj_step: no replay
    if inputs is not None:
        replay_s(pl.model, pl.data, inputs)  # the replay kernel loads (or compiles) before the clock
    walls, bare, replay, p50, p99 = [], [], [], [], []
    for _ in range(repeats):  # loop and bare physics interleaved, so all see the same machine
        res = simulate(scn)
        walls.append(res.wall_time_s)
        step = res.log.column(STEP)[1:]
        p50.append(float(np.percentile(step, 50)))
        p99.append(float(np.percentile(step, 99)))
        if analytic:
            bare.append(analytic_plant.bare_steps_s(pl.analytic, n))
        else:
            mujoco.mj_resetDataKeyframe(pl.model, pl.data, key)  # same start, zero torque: it falls
            t0 = time.perf_counter()
            mujoco.mj_step(pl.model, pl.data, n)
            bare.append(time.perf_counter() - t0)
        if inputs is not None:
            replay.append(replay_s(pl.model, pl.data, inputs))
    ratios = [w / b for w, b in zip(walls, bare)]
    wall, bare_s = min(walls), min(bare)
    return {
        "scenario": str(scenario_path), "overrides": list(overrides), "sim_time_s": scn.duration,
        "backend": "analytic" if analytic else "mujoco",
        "us_per_sim_ms": {"loop": wall / scn.duration * 1e3, "bare": bare_s / scn.duration * 1e3,
                          "loop_median": statistics.median(walls) / scn.duration * 1e3,
                          "bare_median": statistics.median(bare) / scn.duration * 1e3},
        "dt_s": scn.rates.dt, "Tc_s": scn.rates.Tc,
        "wall_time_s": wall, "realtime_factor": scn.duration / wall,
        "bare_mj_step_s": bare_s, "bare_realtime_factor": scn.duration / bare_s,
        "loop_over_bare_physics": wall / bare_s,
        "replay_mj_step_s": min(replay) if replay else None,
        "replay_mj_step_median_s": statistics.median(replay) if replay else None,
        "loop_over_replay": wall / min(replay) if replay else None,
        STEP: {"p50": min(p50), "p99": min(p99)},
        "median": {"realtime_factor": scn.duration / statistics.median(walls),
                   "bare_realtime_factor": scn.duration / statistics.median(bare),
                   "loop_over_bare_physics": statistics.median(ratios),
                   "loop_over_replay": (statistics.median([w / r for w, r in zip(walls, replay)])
                                        if replay else None),
                   STEP: {"p50": statistics.median(p50), "p99": statistics.median(p99)}},
        "repeats": repeats,
    }


def profile_scenario(scenario_path: str | Path, top: int = 15, overrides=()) -> str:
    """Where the time of one run goes (cProfile, internal time)."""
    import cProfile
    import io
    import pstats

    from .cosim import simulate
    from haptic_sim.config.scenario import load_scenario

    scn = load_scenario(scenario_path, overrides)
    prof = cProfile.Profile()
    prof.enable()
    simulate(scn)
    prof.disable()
    buf = io.StringIO()
    pstats.Stats(prof, stream=buf).sort_stats("tottime").print_stats(top)
    return buf.getvalue()


def format_scenario(res: dict) -> str:
    c, med, us = res[STEP], res["median"], res["us_per_sim_ms"]
    mc = med[STEP]
    analytic = res["backend"] == "analytic"
    bare = (f"  bare analytic step {res['bare_mj_step_s']:.3f} s   realtime x{res['bare_realtime_factor']:.2f} "
            f"({med['bare_realtime_factor']:.2f}) (the plant's own steps alone)" if analytic else
            f"  bare mj_step       {res['bare_mj_step_s']:.3f} s   realtime x{res['bare_realtime_factor']:.2f} "
            f"(free fall)")
    replay = ("  replay             n/a (the analytic plant: its bare step is the replay)" if analytic else
              "  replay mj_step     n/a (a device that changes its model between steps, pre_step, or no C mj_step)"
              if res["replay_mj_step_s"] is None else
              f"  replay mj_step     {res['replay_mj_step_s']:.3f} s   realtime "
              f"x{res['sim_time_s'] / res['replay_mj_step_s']:.2f} (the run's own inputs)")
    return "\n".join([
        f"{res['scenario']}{(' with ' + ' '.join(res['overrides'])) if res['overrides'] else ''}: "
        f"{res['sim_time_s']:g} s simulated, dt = {res['dt_s']:g} s, Tc = {res['Tc_s']:g} s "
        f"(best of {res['repeats']} runs; median in brackets)",
        f"  co-simulation      {res['wall_time_s']:.3f} s   realtime x{res['realtime_factor']:.2f} "
        f"({med['realtime_factor']:.2f})",
        bare,
        replay,
        f"  us per sim. ms     loop {us['loop']:.1f} ({us['loop_median']:.1f})   bare {us['bare']:.1f} "
        f"({us['bare_median']:.1f})",
        f"  loop / bare        {res['loop_over_bare_physics']:.2f} ({med['loop_over_bare_physics']:.2f})"
        + ("" if analytic else " free fall")
        + ("" if res["loop_over_replay"] is None else
           f";  {res['loop_over_replay']:.2f} ({med['loop_over_replay']:.2f}) replay"),
        f"  controller step    p50 {c['p50']:.1f} us   p99 {c['p99']:.1f} us "
        f"({mc['p50']:.1f}, {mc['p99']:.1f})",
    ])
