"""The panel helpers the report figures share (report.png, the tracking report), drawn by
outputs.raster."""
from __future__ import annotations

import numpy as np

from haptic_sim.outputs.raster import Panel
from haptic_sim.outputs.runlog import RunLog
from haptic_sim.signals import T

MAX_POINTS = 2000
"""Most points drawn per trace: 1000 bins of a minimum and a maximum each (a panel is about
500 pixels wide)."""


def envelope(t: np.ndarray, y: np.ndarray, max_points: int = MAX_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """(t, y) reduced to at most ``max_points`` points: the samples split into at most
    max_points/2 consecutive bins, each drawn by its minimum and its maximum in time order,
    so the trace covers the same range in every bin (peaks and spikes stay). Shorter series
    are returned as they are. A bin holding a NaN draws that NaN (a gap, as in the full trace)."""
    n = y.size
    if n <= max_points:
        return t, y
    size = -(-n // (max_points // 2))  # samples per bin
    bins = -(-n // size)
    padded = np.concatenate((y, np.full(bins * size - n, y[-1])))
    lo, hi = padded.reshape(bins, size).argmin(axis=1), padded.reshape(bins, size).argmax(axis=1)
    idx = (np.sort(np.stack((lo, hi), axis=1), axis=1) + size * np.arange(bins)[:, None]).ravel()
    idx = np.minimum(idx, n - 1)
    return t[idx], y[idx]


def series(ax: Panel, log: RunLog, column: str, label: str, scale: float = 1.0, **style) -> np.ndarray | None:
    """Plot ``column`` against the time t if the log has it (its :func:`envelope`); return the
    plotted values."""
    if column not in log.index:
        return None
    t, y = envelope(log.column(T.column()), log.column(column) * scale)
    ax.plot(t, y, label=label, lw=1.0, **style)
    return y


def finish(ax: Panel, title: str, ylabel: str) -> None:
    """Title, axis labels and legend of a panel (the legend where it has lines)."""
    ax.set_title(title)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(ylabel)
    if ax.lines:
        ax.legend()
