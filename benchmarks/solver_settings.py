"""What MuJoCo's solver options, flags and constraint formulations cost per mj_step on a
shipped model, on each candidate's own closed-loop trajectory.

Every candidate is the shipped robot file with one edit (an ``<option>`` attribute, a
``<flag>``, or a structural change), written with its scene into a temporary folder. For
each, the scenario runs once through the co-simulation loop with that scene
(``device.model``) and its physics inputs are recorded (``haptic_sim.bench.recorded_inputs``);
the recordings are then replayed through MuJoCo's C ``mj_step`` (``replay_s``, checked to
reproduce the run bit for bit), candidates interleaved, ``--repeats`` times. The clock is
this thread's CPU time, not the wall: on a shared machine the other processes' time would
otherwise land on whichever candidate ran beside them. The table gives µs per step (best
and median), the median over the repeats of the ratio to the shipped model's time in the
same repeat, Newton iterations and constraint rows per step, and whether the shipped run's
inputs replayed through the candidate give the shipped trajectory to the bit (a stage that
is skipped without changing the result) or the largest qpos difference at the end of that
open-loop replay (the plant is open-loop unstable: a measure of difference, not of error).

``--parts``: instead, where a step's time goes: µs of each stage of mj_forward, called
repeatedly on the shipped model at the scenario's initial state (best of 7 runs of 2000).

Run: python benchmarks/solver_settings.py haptic_interface [--scenario S] [--full-controller] [--parts]
     python benchmarks/solver_settings.py sloth
"""
from __future__ import annotations

import argparse
import shutil
import statistics
import tempfile
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np

from haptic_sim import bench as B
from haptic_sim.config.scenario import full_controller_overrides, load_scenario
from haptic_sim.cosim import build_plant
from haptic_sim.paths import MODELS_DIR

STATE = mujoco.mjtState.mjSTATE_INTEGRATION  # the recordings' initial state (bench.recorded_inputs)
SCENARIOS = {"haptic_interface": "scenarios/thesis/spring_traj2.yaml", "sloth": "scenarios/sloth/pick_place.yaml"}


def _option(**attrs):
    return lambda root: [root.find("option").set(k, v) for k, v in attrs.items()]


def _flag(**attrs):
    def edit(root):
        opt = root.find("option")
        flag = opt.find("flag")
        if flag is None:
            flag = ET.SubElement(opt, "flag")
        for k, v in attrs.items():
            flag.set(k, v)
    return edit


def _fuse_static(root):
    root.find("compiler").set("fusestatic", "true")


def _lower_chains_by_joint_equalities(root):
    """The haptic interface's cranks 2 and 3 tied to crank 1 (theta_m_i = theta_m, theta_n_i =
    theta_n_1: the three lower chains are identical and the median base only slides) in
    place of their closures close_A_2, close_A_3 at the median base: 4 rows for 6."""
    eq = root.find("equality")
    for el in list(eq):
        if el.tag == "connect" and el.get("name") in ("close_A_2", "close_A_3"):
            eq.remove(el)
    for i in (2, 3):
        for a, b in ((f"theta_m_{i}", "theta_m"), (f"theta_n_{i}", "theta_n_1")):
            ET.SubElement(eq, "joint", name=f"twin_{a}", joint1=a, joint2=b, polycoef="0 1 0 0 0")


COMMON = {
    "contact, island on (MuJoCo's default)": _flag(contact="enable", island="enable"),
    "contact on": _flag(contact="enable"),
    "island on": _flag(island="enable"),
    "tolerance 1e-6": _option(tolerance="1e-6"),
    "jacobian sparse": _option(jacobian="sparse"),
    "warmstart off": _flag(warmstart="disable"),
    "Euler": _option(integrator="Euler"),
}
CANDIDATES = {
    "haptic_interface": {
        **COMMON,
        "tolerance 1e-8": _option(tolerance="1e-8"),
        "iterations 10": _option(iterations="10"),
        "ls_iterations 10": _option(ls_iterations="10"),
        "noslip_iterations 10": _option(noslip_iterations="10"),
        "CG": _option(solver="CG"),
        "fusestatic": _fuse_static,
        "lower chains 2, 3 by joint equalities": _lower_chains_by_joint_equalities,
        "frictionloss off (not the device)": _flag(frictionloss="disable"),
    },
    "sloth": {**COMMON, "implicitfast": _option(integrator="implicitfast")},
}


def write_scene(device: str, edit, folder: Path) -> Path:
    """The device's scene with ``edit`` applied to its robot file, in ``folder``."""
    src = MODELS_DIR / device
    text = (src / f"{device}.xml").read_text()
    head, body = text.split("<mujoco", 1)
    root = ET.fromstring("<mujoco" + body)
    if edit is not None:
        edit(root)
    folder.mkdir(parents=True)
    (folder / f"{device}.xml").write_text(head + ET.tostring(root, encoding="unicode"))
    shutil.copy(src / "scene.xml", folder / "scene.xml")
    return folder / "scene.xml"


def cpu_replay_s(model, data, inputs) -> float:
    t0 = time.thread_time()
    B.replay_s(model, data, inputs)
    return time.thread_time() - t0


def solver_stats(model, data, inputs) -> tuple[float, float]:
    """(mean Newton iterations, mean constraint rows) per step of a replay."""
    mujoco.mj_setState(model, data, inputs["state0"], STATE)
    it = rows = 0
    for ctrl, xfrc in zip(inputs["ctrl"], inputs["xfrc"]):
        data.ctrl[:], data.xfrc_applied[:] = ctrl, xfrc
        mujoco.mj_step(model, data)
        it += int(data.solver_niter[0])
        rows += data.nefc
    n = len(inputs["ctrl"])
    return it / n, rows / n


def same_as_shipped(model, data, shipped_inputs) -> str:
    if shipped_inputs["state0"].size != mujoco.mj_stateSize(model, STATE):
        return "n/a"
    try:
        B.replay_s(model, data, shipped_inputs)
    except RuntimeError:
        return f"{np.max(np.abs(data.qpos - shipped_inputs['qpos_end'])):.1e}"
    return "same"


#: the stages of mj_forward timed by --parts: parts of mj_fwdPosition that allocate nothing (the
#: rest of it, collision and making the constraint rows, fills the arena: called alone again
#: and again it would overflow), mj_fwdPosition whole, then the later phases
STAGES = ("kinematics", "comPos", "tendon", "crb", "factorM", "fwdPosition", "fwdVelocity", "fwdActuation",
          "fwdAcceleration", "fwdConstraint", "forward", "step")


def stage_costs(model, data, calls: int = 2000, repeats: int = 7) -> dict[str, float]:
    """Best µs per call of each of STAGES on the current state (restored before each call of
    mj_step, whose cost is net of the restore)."""
    state = np.empty(mujoco.mj_stateSize(model, STATE))
    mujoco.mj_getState(model, data, state, STATE)
    mujoco.mj_forward(model, data)

    def best(f) -> float:
        out = np.inf
        for _ in range(repeats):
            t0 = time.thread_time()
            for _ in range(calls):
                f(model, data)
            out = min(out, (time.thread_time() - t0) / calls * 1e6)
        return out

    restore = lambda m, d: mujoco.mj_setState(m, d, state, STATE)  # noqa: E731
    costs = {name: best(getattr(mujoco, f"mj_{name}")) for name in STAGES if name != "step"}
    costs["step"] = best(lambda m, d: (restore(m, d), mujoco.mj_step(m, d))) - best(restore)
    return costs


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("device", choices=sorted(CANDIDATES))
    ap.add_argument("--scenario", help="default: " + ", ".join(f"{k}: {v}" for k, v in SCENARIOS.items()))
    ap.add_argument("--full-controller", action="store_true")
    ap.add_argument("--repeats", type=int, default=21)
    ap.add_argument("--parts", action="store_true", help="where a step's time goes (the shipped model)")
    a = ap.parse_args()
    overrides = list(full_controller_overrides()) if a.full_controller else []
    if a.parts:
        scn = load_scenario(a.scenario or SCENARIOS[a.device], overrides)
        pl = build_plant(scn)
        print(f"{a.device}: nv {pl.model.nv}, bodies {pl.model.nbody}, rows {pl.data.nefc}, MuJoCo {mujoco.__version__}")
        for name, us in stage_costs(pl.model, pl.data).items():
            print(f"  mj_{name:16s} {us:7.2f} us")
        return
    candidates = {"shipped": None, **CANDIDATES[a.device]}
    runs = {}
    with tempfile.TemporaryDirectory() as tmp:
        for k, (name, edit) in enumerate(candidates.items()):
            scene = write_scene(a.device, edit, Path(tmp) / str(k))
            scn = load_scenario(a.scenario or SCENARIOS[a.device], overrides + [f"device.model={scene}"])
            pl = build_plant(scn)
            runs[name] = (pl, B.recorded_inputs(scn))
        times = {name: [] for name in candidates}
        for r in range(a.repeats):
            for name in (list(candidates) if r % 2 == 0 else list(candidates)[::-1]):
                pl, inputs = runs[name]
                times[name].append(cpu_replay_s(pl.model, pl.data, inputs) / len(inputs["ctrl"]) * 1e6)
        shipped = runs["shipped"][1]
        print(f"{a.device}, {a.scenario or SCENARIOS[a.device]}{' (full controller)' if a.full_controller else ''}, "
              f"MuJoCo {mujoco.__version__}, {a.repeats} repeats, CPU time of the replay")
        print(f"{'candidate':40s} {'best us':>8} {'median':>8} {'ratio':>6} {'iters':>6} {'rows':>5}  shipped inputs")
        for name, t in times.items():
            pl, inputs = runs[name]
            ratio = statistics.median(x / y for x, y in zip(t, times["shipped"]))
            it, rows = solver_stats(pl.model, pl.data, inputs)
            print(f"{name:40s} {min(t):8.2f} {statistics.median(t):8.2f} {ratio:6.3f} {it:6.2f} {rows:5.1f}  "
                  f"{same_as_shipped(pl.model, pl.data, shipped)}")


if __name__ == "__main__":
    main()
