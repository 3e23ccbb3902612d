"""report.png of a teleoperation run: the force felt at the master against the scaled contact
force at the slave, the master's mapped position against the slave's, per axis; the
master-slave position error, the channel's packet ages and the stabiliser's observers.

The same comparison as the recording's blueprint (teleop.recording), drawn by outputs.raster
on a fixed layout (the panels' helpers of outputs.panels).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from haptic_sim.outputs.files import atomic_output
from haptic_sim.outputs.panels import envelope, finish, series
from haptic_sim.outputs.raster import Figure, grid
from haptic_sim.outputs.runlog import RunLog
from haptic_sim import signals as S


def build_figure(log: RunLog, force_scale: float, title: str = "") -> Figure:
    """1600 x 1200 pixels. Row 1, per axis: F_h = -F_op (felt at the master) and k_f F_e (the
    contact force at the slave, scaled by the mapping's ``force_scale`` k_f). Row 2, per axis:
    the master's position mapped to the slave's frame x_m,map and the slave's P_s [mm]. Row 3:
    |P_s - x_m,map| [mm], the age of the packet each side holds [ms], the passivity
    observers W of both ports [J]."""
    fig = Figure(1600, 1200)
    slot = grid(3, 3, left=0.05, right=0.99, bottom=0.05, top=0.94, wspace=0.3, hspace=0.42)
    for j, a in enumerate(S.AXES):
        ax = fig.panel(slot(0, 1, j, j + 1))
        series(ax, log, S.F_OP.column(a), f"F_h,{a} felt", scale=-1.0, color="C0")
        series(ax, log, S.F_E.column(a), f"k_f F_e,{a} contact", scale=force_scale, color="C1", alpha=0.8)
        finish(ax, f"force {a}: felt vs contact", "F [N]")
        ax = fig.panel(slot(1, 2, j, j + 1))
        series(ax, log, S.X_M_MAP.column(a), f"x_m,map,{a} master", scale=1e3, color="C0")
        series(ax, log, S.slave_column(S.P.column(a)), f"P_s,{a} slave", scale=1e3, color="C1", ls="--")
        finish(ax, f"position {a}: master vs slave", "[mm]")
    ax = fig.panel(slot(2, 3, 0, 1))
    slave, master = [S.slave_column(c) for c in S.P.columns()], list(S.X_M_MAP.columns())
    if all(c in log.index for c in slave + master):
        e = np.linalg.norm([log.column(s) - log.column(m) for s, m in zip(slave, master)], axis=0)
        ax.plot(*envelope(log.column(S.T.column()), 1e3 * e), label="|P_s - x_m,map|", color="C3")
    finish(ax, "master-slave position error", "[mm]")
    ax = fig.panel(slot(2, 3, 1, 2))
    series(ax, log, S.AGE_FWD.column(), "forward (at the slave)", scale=1e3, color="C4")
    series(ax, log, S.AGE_BACK.column(), "backward (at the master)", scale=1e3, color="C5")
    finish(ax, "channel: age of the packet held", "[ms]")
    ax = fig.panel(slot(2, 3, 2, 3))
    series(ax, log, S.W_MASTER.column(), "W master", color="C0")
    series(ax, log, S.W_SLAVE.column(), "W slave", color="C1")
    finish(ax, "stabiliser: passivity observers", "W [J]")
    if title:
        fig.suptitle(title)
    return fig


def write_teleop_report(path, log: RunLog, force_scale: float, title: str = "") -> Path:
    """Write :func:`build_figure` of ``log`` to ``path`` (atomically); return the path."""
    path = Path(path)
    with atomic_output(path) as tmp:
        build_figure(log, force_scale, title).save_png(tmp)
    return path
