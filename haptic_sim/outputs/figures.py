"""A static PNG summary of a run: forces, force error, motor torques against their ratings,
the terms of the control law per motor (tau_f, tau_d, tau_oss, tau_n of eq. 8.2), theta_m
and the ICT.

Drawn by outputs.raster (a small plotter on Pillow, far cheaper than matplotlib for one
fixed figure) on a fixed layout, long traces reduced to their min/max envelope
(outputs.panels.envelope).
Missing columns are skipped (their panel stays empty).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from haptic_sim import signals as S
from haptic_sim.controllers.terms import TERMS
from haptic_sim.engine.motors import HAPTIC_INTERFACE_MOTORS, ratings_of
from haptic_sim.outputs import tracking_figure
from haptic_sim.outputs.files import atomic_output
from haptic_sim.outputs.panels import finish, series
from haptic_sim.outputs.raster import Figure, grid
from haptic_sim.outputs.runlog import RunLog
from haptic_sim.signals import AXES

DEFAULT_RATINGS = ratings_of(HAPTIC_INTERFACE_MOTORS)
"""The haptic interface's motor ratings (Fig. 2.10), the report's default."""


def _forces(axes, log: RunLog) -> None:
    for a in AXES:
        ax = next(axes)
        series(ax, log, S.F_D.column(a), f"F_d,{a} desired", color="C0")
        series(ax, log, S.F_M.column(a), f"F_m,{a} measured", color="C1", alpha=0.8)
        finish(ax, f"force {a}", "F [N]")
        ax = next(axes)
        col = S.F_ERR.column(a)
        if col in log.index and np.isfinite(log.column(col)).any():  # all NaN: no force sensor
            peak = np.nanmax(np.abs(log.column(col)))
            series(ax, log, col, f"F_err,{a} (max |·| = {peak:.3g} N)", color="C3")
        finish(ax, f"force error {a} = F_d - F_m", "F_err [N]")


def _torques(axes, log: RunLog, ratings: dict) -> None:
    for k in range(len(ratings["C_nom"])):
        ax = next(axes)
        series(ax, log, S.TAU_M.column(k + 1), f"tau_m,{k + 1}", color="C2")
        for key, style in (("C_nom", "--"), ("C_max", ":")):
            c = ratings[key][k]
            ax.axhline(c, color="k", ls=style, lw=0.8, label=f"±{key} = {c:g} N·m")
            ax.axhline(-c, color="k", ls=style, lw=0.8)
        finish(ax, f"motor {k + 1} torque", "tau [N·m]")


CONTRIBUTIONS = tuple((t.name, f"{t.name} {t.label}") for t in TERMS)
"""The terms of eq. 8.2 (their signals' names, haptic_sim.signals.TERMS), with their labels."""


def _contributions(axes, log: RunLog) -> None:
    for k in range(4):
        ax = next(axes)
        for j, (name, label) in enumerate(CONTRIBUTIONS):
            series(ax, log, S.TERMS[name].column(k + 1), label, color=f"C{j}")
        finish(ax, f"motor {k + 1}: terms of eq. 8.2", "tau [N·m]")


def _posture(axes, log: RunLog) -> None:
    ax = next(axes)
    series(ax, log, S.THETA_M.column(), "theta_m", scale=180.0 / np.pi, color="C4")
    finish(ax, "median-base angle theta_m", "theta_m [deg]")
    ax = next(axes)
    series(ax, log, S.ICT.column(), "ICT", color="C5")
    finish(ax, "inverse condition number of J", "ICT [-]")


def build_figure(log: RunLog, ratings: dict | None = None, title: str = "") -> Figure:
    """The report, 1600 x 1600 pixels: force and force error per axis, the motor torques
    against ``ratings`` (default :data:`DEFAULT_RATINGS`; a panel per motor), the terms of
    eq. 8.2 per motor, theta_m and the ICT."""
    ratings = DEFAULT_RATINGS if ratings is None else ratings
    n_motors = len(ratings["C_nom"])
    fig = Figure(1600, 1600)
    # fixed margins for 5 rows of titled panels with tick labels, axis labels and legends
    slot = grid(5, 12, left=0.045, right=0.99, bottom=0.035, top=0.945, wspace=1.6, hspace=0.42)
    boxes = [slot(r, r + 1, 4 * j, 4 * j + 4) for j in range(3) for r in (0, 1)]
    boxes += [slot(2, 3, 3 * k, 3 * k + 3) for k in range(n_motors)]
    boxes += [slot(3, 4, 3 * k, 3 * k + 3) for k in range(4)]
    boxes += [slot(4, 5, 0, 6), slot(4, 5, 6, 12)]
    axes = iter([fig.panel(b) for b in boxes])
    _forces(axes, log)
    _torques(axes, log, ratings)
    _contributions(axes, log)
    _posture(axes, log)
    if title:
        fig.suptitle(title)
    return fig


def write_report(path, log: RunLog, ratings: dict | None = None, title: str = "") -> Path:
    """Write the PNG summary of ``log`` to ``path`` (atomically); return the path.

    ``ratings`` = {"C_nom": [one per motor], "C_max": [one per motor]} in N·m (at most 4
    motors), drawn as dashed (nominal) and dotted (peak) lines at ± on the motor-torque
    panels; default :data:`DEFAULT_RATINGS` (the haptic interface). A position-controlled
    device's log (a platform reference in it, the S.L.O.T.H.) gets the tracking panels of
    :mod:`haptic_sim.outputs.tracking_figure` instead (its ratings are required).
    """
    if tracking_figure.is_tracking_log(log) and ratings is not None:
        fig = tracking_figure.build_figure(log, ratings, title)
    else:
        fig = build_figure(log, ratings, title)
    path = Path(path)
    with atomic_output(path) as tmp:
        fig.save_png(tmp)
    return path
