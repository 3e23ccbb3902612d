"""The indices of the offline study that move on halving the step, followed over further
halvings (dt/4, dt/8): an index whose increase doubles at each halving grows as 1/dt and is no
finite quantity of the continuous method. That is what a jump of the joint rate gives: the
centred difference of indices.py turns a jump dq_dot into an acceleration dq_dot/dt over one
sample, so the motor torque's peak (CMAX) grows as 1/dt, and as dt -> 0 the acceleration is an
impulse (a Dirac) of the continuous motion.

The position-level methods (4-5) have such jumps: their rate is a memoryless function,
sat(k0 sigma_g), of the index's gradient (4.49), and the ICT = sigma_min/sigma_max of J (or of
J_delta) has a cusp where two singular values cross (ICT = 1 there), across which sigma_g
changes sign with |k0 sigma_g| > y_max on both sides: the rate jumps by 2 y_max in one step.
No smooth saturation (§4.4's sinusoidal and polynomial ones) removes it, since its input
itself jumps; the velocity level (1-3) integrates the gradient (4.45) and the Kim-Khosla
index (method 6) is smooth, so neither has a jump. The central difference of 4.44 smooths the
cusp over +-delta: wide enough to be resolved by the step, it gives a finite CMAX, but one set
by delta rather than by the method (tests/test_redundancy_growth.py).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .run import run_study

#: the further divisions of the step at which a moving index is followed
FURTHER = (4, 8)
#: the band of the ratio of successive increases read as growth like 1/dt (exactly 2)
RATIO_BAND = (1.75, 2.25)


@dataclass(frozen=True)
class Growth:
    """One index of one row over the steps ``dts`` (dt, dt/2, dt/4, dt/8): ``values`` its
    component ``component`` (the motor that moved most at dt/2) at each step, ``ratios`` the
    ratios of successive increases."""

    method: int
    trajectory: str
    key: str
    reading: str
    dts: tuple[float, ...]
    values: tuple[float, ...]
    component: int

    @property
    def ratios(self) -> tuple[float, ...]:
        d = np.diff(self.values)
        return tuple(float(b / a) if a else float("nan") for a, b in zip(d[:-1], d[1:]))

    @property
    def one_over_dt(self) -> bool:
        return all(RATIO_BAND[0] <= r <= RATIO_BAND[1] for r in self.ratios)

    @property
    def k(self) -> float:
        """The coefficient of 1/dt, index units x s: the last increase over the growth of 1/dt."""
        return (self.values[-1] - self.values[-2]) / (1.0 / self.dts[-1] - 1.0 / self.dts[-2])


def _component(value) -> list[float]:
    return list(value) if isinstance(value, (list, tuple)) else [value]


def follow(study_dir: Path, dt: float, rows, finer, changes, tolerance: float, reading: str = "B",
           workers: int | None = None, log=None) -> list[Growth]:
    """The indices of ``rows`` (at dt) that move by ``tolerance`` or more at dt/2 (``changes``:
    page.step_changes'), each followed at dt/4 and dt/8 (rows into study_dir/dt_<step>[_reading_A])."""
    moving = {key: [k for k, v in ch.items() if not v < tolerance] for key, ch in changes.items()}
    moving = {key: ks for key, ks in moving.items() if ks}
    if not moving:
        return []
    methods = sorted({m for m, _ in moving})
    trajectories = sorted({t for _, t in moving})
    suffix = "" if reading == "B" else f"_reading_{reading}"
    levels = [{(r["method"], r["trajectory"]): r for r in rows}, {(r["method"], r["trajectory"]): r for r in finer}]
    for f in FURTHER:
        got = run_study(study_dir / f"dt_{dt / f:g}{suffix}", methods, trajectories, workers, dt / f, log, reading)
        levels.append({(r["method"], r["trajectory"]): r for r in got})
    out = []
    for (m, t), keys in moving.items():
        for k in keys:
            if any(lv[(m, t)]["status"] != "ok" for lv in levels):
                continue
            a, b = (np.array(_component(levels[i][(m, t)][k])) for i in (0, 1))
            c = int(np.argmax(np.abs(a - b) / np.abs(b)))
            out.append(Growth(m, t, k, reading, (dt, dt / 2, *(dt / f for f in FURTHER)),
                              tuple(float(_component(lv[(m, t)][k])[c]) for lv in levels), c))
    return out
