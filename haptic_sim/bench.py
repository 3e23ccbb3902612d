"""Benchmarks that print their figures (never asserted in tests).

``physics``: microseconds per ``mj_step`` of a scene at its default timestep and at 1/2
and 1/4 of it, median of repeated runs: the physical limit every other benchmark is
measured against.
"""
from __future__ import annotations

import statistics
import time
from pathlib import Path

import mujoco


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
