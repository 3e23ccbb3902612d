"""The bar charts of the ch. 4 comparison laid out as the thesis' Figs. 4.14-4.27, drawn from the
study's rows with the project's plotter (outputs/raster.py):

- Figs. 4.14-4.15: ICT mean and standard deviation, bars per method, one bar per trajectory;
- Figs. 4.16-4.19, 4.20-4.23, 4.24-4.27: CRMS, CMAX and WMAX, one figure per trajectory, bars
  per method, one bar per motor, with the limits of Fig. 2.10 drawn as lines (rated torque C_nom,
  peak torque C_max, rated speed; motors 1-3 and motor 4 apart).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from haptic_sim.outputs.raster import Figure

from .indices import C_MAX_NM, C_NOM_NM, W_MAX_RPM

#: (row key, what it is, unit, the limits per motor, the limit's name, the thesis' figures)
MOTOR_INDICES = (("crms_Nm", "CRMS", "N m", C_NOM_NM, "C_nom", "4.16-4.19"),
                 ("cmax_Nm", "CMAX", "N m", C_MAX_NM, "C_max", "4.20-4.23"),
                 ("wmax_rpm", "WMAX", "rpm", W_MAX_RPM, "rated speed", "4.24-4.27"))
ICT_INDICES = (("ict_mean", "ICT mean", "4.14"), ("ict_std", "ICT standard deviation", "4.15"))
SIZE = (900, 420)


@dataclass(frozen=True)
class Chart:
    """A written chart: its file (relative to the page's folder), title and the thesis' figure."""

    path: str
    title: str
    thesis_figure: str


def _methods(rows) -> list[int]:
    return sorted({r["method"] for r in rows})


def _value(rows, method, trajectory, key):
    for r in rows:
        if r["method"] == method and r["trajectory"] == trajectory:
            return r[key]
    return None


def _grouped(panel, methods, series, labels, width=0.8):
    """One bar per series in each method's slot."""
    k = len(series)
    w = width / k
    for j, (vals, label) in enumerate(zip(series, labels)):
        x = np.asarray(methods, float) - width / 2 + (j + 0.5) * w
        panel.bar(x, [np.nan if v is None else v for v in vals], w, f"C{j}", label)
    panel.bar([methods[-1] + 1.6], [np.nan], width)  # an empty slot on the right: room for the legend
    panel.set_xticks(methods)
    panel.set_xlabel("method")


def ict_chart(rows, key, name, trajectories, path: Path) -> None:
    methods = _methods(rows)
    fig = Figure(*SIZE)
    ax = fig.panel((0.08, 0.14, 0.97, 0.90))
    _grouped(ax, methods, [[_value(rows, m, t, key) for m in methods] for t in trajectories], trajectories)
    ax.set_ylabel(name)
    ax.legend()
    fig.suptitle(f"{name} per method and trajectory")
    fig.save_png(path)


def motor_chart(rows, key, name, unit, limits, limit_name, trajectory, path: Path) -> None:
    methods = _methods(rows)
    fig = Figure(*SIZE)
    ax = fig.panel((0.08, 0.14, 0.97, 0.90))
    per_motor = [[(_value(rows, m, trajectory, key) or [np.nan] * 4)[i] for m in methods] for i in range(4)]
    _grouped(ax, methods, per_motor, [f"motor {i + 1}" for i in range(4)])
    ax.axhline(limits[0], color="C7", ls="--", label=f"{limit_name}, motors 1-3")
    ax.axhline(limits[3], color="k", ls=":", label=f"{limit_name}, motor 4")
    ax.set_ylabel(f"{name} [{unit}]")
    ax.legend()
    fig.suptitle(f"{name} per method and motor on {trajectory}")
    fig.save_png(path)


def write_charts(rows, trajectories, folder: Path, prefix: str) -> list[Chart]:
    """Every chart of the page into ``folder`` (files named ``prefix``-...png); returns them in
    the order of the thesis' figures, paths relative to the folder's parent."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for key, name, fig in ICT_INDICES:
        f = folder / f"{key}.png"
        ict_chart(rows, key, name, trajectories, f)
        out.append(Chart(f"{prefix}/{f.name}", name, f"Fig. {fig}"))
    for key, name, unit, limits, limit_name, figs in MOTOR_INDICES:
        for t in trajectories:
            f = folder / f"{key.split('_')[0]}_{t}.png"
            motor_chart(rows, key, name, unit, limits, limit_name, t, f)
            out.append(Chart(f"{prefix}/{f.name}", f"{name} on {t}", f"Figs. {figs}"))
    return out
