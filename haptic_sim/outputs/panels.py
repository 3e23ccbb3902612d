"""The panel helpers the report figures share (report.png, the tracking report)."""
from __future__ import annotations

import numpy as np
from matplotlib import rcParams
from matplotlib.ticker import MaxNLocator

from haptic_sim.outputs.runlog import RunLog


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


#: matplotlib's colour cycle, read once: a colour named "Cn" is looked up in
#: rcParams["axes.prop_cycle"] at every use, about 3 ms each in matplotlib 3.11 (a tenth of
#: report.png's drawing for its 62 traces); :func:`series` resolves the names here
CYCLE = tuple(rcParams["axes.prop_cycle"].by_key().get("color", ["k"]))


def series(ax, log: RunLog, column: str, label: str, scale: float = 1.0, **style) -> np.ndarray | None:
    """Plot ``column`` against t_s if the log has it (its :func:`envelope`); return the
    plotted values. A ``color`` "Cn" is the n-th of :data:`CYCLE`, as matplotlib reads it."""
    if column not in log.index:
        return None
    c = style.get("color")
    if isinstance(c, str) and c[:1] == "C" and c[1:].isdigit():
        style["color"] = CYCLE[int(c[1:]) % len(CYCLE)]
    t, y = envelope(log.column("t_s"), log.column(column) * scale)
    ax.plot(t, y, label=label, lw=1.0, **style)
    return y


TICKS_MADE = 7
"""Major ticks made per axis by :func:`prepare`: MaxNLocator(5) places at most 6 in view (a
seventh is made on demand)."""


def prepare(ax) -> None:
    """The parts of a panel that need no data: the time axis label, the grid and at most 5
    major ticks per axis, the ticks made now. matplotlib builds each tick as artists (a line,
    a grid line, a label) the first time an axis is drawn with that many: made with the
    panel, they are only moved and relabelled when the data comes (report.png's child
    prepares its panels while the run is simulated; making the ticks was about a quarter of
    the drawing after the log arrived, issue 14)."""
    ax.set_xlabel("t [s]")
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_locator(MaxNLocator(5))
    ax.grid(True, alpha=0.3)
    for axis in (ax.xaxis, ax.yaxis):
        axis.get_major_ticks(TICKS_MADE)


def finish(ax, title: str, ylabel: str) -> None:
    """Title, label and legend of a :func:`prepare`d panel, drawn cheaply: the title at a
    fixed height (an automatic one measures every tick label of the panel)."""
    ax.set_title(title, fontsize=10, y=1.0, pad=4)
    ax.set_ylabel(ylabel)
    if ax.lines:
        ax.legend(fontsize=8, loc="upper right")
