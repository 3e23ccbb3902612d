"""report.png for a position-controlled device (the S.L.O.T.H.): the platform against its
reference, the tracking error, the motor torques against their ratings, the motor speeds
against the maximum speed, and the closure gap with the platform tilt.

Used by :func:`haptic_sim.outputs.figures.write_report` when the log has a platform
reference (``P_ref_x_m``). Drawn by outputs.raster on a fixed layout.
"""
from __future__ import annotations

import numpy as np

from haptic_sim.outputs.panels import finish, series
from haptic_sim.outputs.raster import Figure, grid
from haptic_sim import signals as S
from haptic_sim.outputs.runlog import RunLog
from haptic_sim.signals import AXES


def is_tracking_log(log: RunLog) -> bool:
    return S.P_REF.column("x") in log.index


def build_figure(log: RunLog, ratings: dict, title: str = "") -> Figure:
    """1600 x 1400 pixels: the platform and its tracking error per axis, then a column per
    motor (``ratings``: C_nom and C_max per motor [N·m], ``speed_max_rpm`` optional) of its
    torque, then the motor speeds and, beside them, the closure gap and the tilt."""
    n = len(ratings["C_nom"])
    fig = Figure(1600, 1400)
    ncols = 3 * n if n else 3
    slot = grid(4, ncols, left=0.05, right=0.99, bottom=0.04, top=0.94, wspace=1.2, hspace=0.45)
    w = ncols // 3
    for j, a in enumerate(AXES):
        ax = fig.panel(slot(0, 1, w * j, w * (j + 1)))
        series(ax, log, S.P_REF.column(a), f"P_ref,{a}", scale=1e3, color="C0")
        series(ax, log, S.P.column(a), f"P_{a} (plant)", scale=1e3, color="C1", ls="--")
        finish(ax, f"platform {a}", "[mm]")
        ax = fig.panel(slot(1, 2, w * j, w * (j + 1)))
        e = series(ax, log, S.TRACK_ERR_AXES.column(a), f"P_{a} - P_ref,{a}", scale=1e3, color="C3")
        if e is not None and e.size:
            ax.set_title(f"tracking error {a} (max |·| = {np.nanmax(np.abs(e)):.3g} mm)")
        finish(ax, ax.get_title() or f"tracking error {a}", "[mm]")
    c_max = ratings.get("speed_max_rpm")
    for k in range(n):
        ax = fig.panel(slot(2, 3, 3 * k, 3 * k + 3))
        tau = series(ax, log, S.TAU_M.column(k + 1), f"tau_m,{k + 1}", color="C2")
        for key, style in (("C_nom", "--"), ("C_max", ":")):
            c = ratings[key][k]
            ax.axhline(c, color="k", ls=style, lw=0.8, label=f"±{key} = {c:g} N·m")
            ax.axhline(-c, color="k", ls=style, lw=0.8)
        if tau is not None and tau.size:
            ax.set_title(f"motor {k + 1} torque (RMS {np.sqrt(np.mean(tau**2)):.3g} N·m)")
        finish(ax, ax.get_title(), "tau [N·m]")
    for k in range(n):
        ax = fig.panel(slot(3, 4, 2 * k, 2 * k + 2))
        series(ax, log, S.OMEGA_MOT.column(k + 1), f"motor {k + 1}", scale=60 / (2 * np.pi), color="C4")
        if c_max is not None:
            ax.axhline(c_max[k], color="k", ls=":", lw=0.8, label=f"±max {c_max[k]:g} rpm")
            ax.axhline(-c_max[k], color="k", ls=":", lw=0.8)
        finish(ax, f"motor {k + 1} speed", "[rpm]")
    ax = fig.panel(slot(3, 4, 2 * n, 3 * n))
    series(ax, log, S.EQ_GAP.column(), "closure gap [µm]", scale=1e6, color="C5")
    series(ax, log, S.TILT.column(), "tilt [µrad]", scale=1e6, color="C6")
    finish(ax, "closure and tilt", "[µm], [µrad]")
    if title:
        fig.suptitle(title)
    return fig
