"""A small raster plotter on Pillow: the panels of report.png (time traces, horizontal
reference lines, a grid at "nice" ticks, titles, axis labels, legends).

Why not matplotlib: report.png is the last output of ``haptic-sim run`` to be finished,
and matplotlib spends most of its time importing and laying out the report's texts;
Pillow (a dependency of matplotlib, so nothing new is installed) draws the same panels
directly. Titles are drawn as one line that fits the figure (:func:`one_line`): a
scenario's name may be long or in any script. The look follows matplotlib's defaults: its colour cycle
(:data:`CYCLE`), 5 % margins around the data, at most 5 intervals of 1, 2, 2.5 or 5 × 10^k
between ticks (MaxNLocator(5)), DejaVu Sans (matplotlib's font, read from its package data;
Pillow's own font where that is missing), sizes in points at 100 dpi. Lines are drawn at
twice the resolution and the image is reduced by 2 (a box filter) before it is written:
Pillow draws without anti-aliasing, the reduction smooths the edges.

Coordinates: a :class:`Figure` is ``width`` x ``height`` pixels; a :class:`Panel`'s box is
given in figure fractions (left, bottom, right, top), as matplotlib's. The classes keep what
was plotted (:attr:`Panel.lines`, each :class:`Line` with its label and data) for tests and
callers that look at a figure without reading pixels.
"""
from __future__ import annotations

import importlib.util
import math
import os
import unicodedata
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from PIL import Image, ImageDraw, ImageFont

#: matplotlib's default colour cycle (rcParams["axes.prop_cycle"], "tab10"); a colour "Cn"
#: is the n-th, as matplotlib reads it
CYCLE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
         "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf")
DPI = 100
"""Pixels per inch of the written image: a size in points is ``pt * DPI / 72`` pixels."""
SUPERSAMPLE = 2
"""Drawn at this many times the written resolution, then reduced (anti-aliasing)."""
MARGIN = 0.05
"""Of the data range, added on each side of a panel's limits (matplotlib's axes.[xy]margin)."""
STEPS = (1.0, 2.0, 2.5, 5.0, 10.0)
"""The tick intervals, × 10^k (matplotlib's MaxNLocator default steps)."""
MAX_INTERVALS = 5
"""At most this many tick intervals per axis (MaxNLocator(5))."""
_DASHES = {"-": None, "--": (3.7, 1.6), ":": (1.0, 1.65)}
"""On and off lengths of a line style, in line widths (matplotlib's lines.*_pattern)."""
_GRID = (235, 235, 235)  # matplotlib's grid colour #b0b0b0 at alpha 0.3, over white
_TEXT = (0, 0, 0)
_FRAME = (0, 0, 0)


def _rgb(color) -> tuple[int, int, int]:
    """An RGB triple from "Cn", "#rrggbb", "k" (black) or a triple."""
    if isinstance(color, str):
        if color[:1] == "C" and color[1:].isdigit():
            color = CYCLE[int(color[1:]) % len(CYCLE)]
        if color == "k":
            return (0, 0, 0)
        if color.startswith("#") and len(color) == 7:
            return tuple(int(color[i:i + 2], 16) for i in (1, 3, 5))
        raise ValueError(f"unknown colour {color!r}: use 'Cn', '#rrggbb' or 'k'")
    return tuple(int(c) for c in color)


def _over_white(rgb, alpha: float) -> tuple[int, int, int]:
    return tuple(int(round(alpha * c + (1.0 - alpha) * 255)) for c in rgb)


def _font_file() -> str | None:
    """matplotlib's DejaVu Sans (the font of its default style), found without importing it."""
    spec = importlib.util.find_spec("matplotlib")
    for root in (spec.submodule_search_locations or []) if spec else []:
        path = os.path.join(root, "mpl-data", "fonts", "ttf", "DejaVuSans.ttf")
        if os.path.exists(path):
            return path
    return None


@lru_cache(maxsize=None)
def font(points: float) -> ImageFont.FreeTypeFont:
    """The font at ``points`` (at :data:`DPI`, drawn at :data:`SUPERSAMPLE`)."""
    size = max(1, int(round(_px(points))))
    path = _font_file()
    return ImageFont.truetype(path, size) if path else ImageFont.load_default(size)


def one_line(text: str, fnt: ImageFont.FreeTypeFont, max_width: float, keep_end: int = 24) -> str:
    """``text`` as one line at most ``max_width`` pixels long in ``fnt``: control characters,
    line breaks and lone surrogates become spaces, runs of white space one space, and a line
    too long is cut in the middle, an ellipsis in place of what is left out, keeping its last
    ``keep_end`` characters (a title's status). A character the font lacks is drawn as its
    missing-glyph box."""
    clean = " ".join("".join(" " if unicodedata.category(c) in ("Cc", "Cs", "Zl", "Zp") else c
                             for c in text).split())
    if fnt.getlength(clean) <= max_width:
        return clean
    end = clean[len(clean) - keep_end:] if 0 < keep_end < len(clean) else ""
    if fnt.getlength(end) > max_width / 3:
        end = ""
    lo, hi = 0, len(clean) - len(end)  # the longest start that fits with the ellipsis and the end
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if fnt.getlength(clean[:mid] + "\u2026" + end) <= max_width:
            lo = mid
        else:
            hi = mid - 1
    return clean[:lo].rstrip() + "\u2026" + end


def nice_step(span: float) -> float:
    """The smallest step m × 10^k (m in :data:`STEPS`) that splits ``span`` (> 0) into at most
    :data:`MAX_INTERVALS` intervals."""
    raw = span / MAX_INTERVALS
    k = math.floor(math.log10(raw))
    return next(m * 10.0**k for m in STEPS if m * 10.0**k >= raw * (1 - 1e-9))


def nice_ticks(lo: float, hi: float) -> np.ndarray:
    """The ticks within [lo, hi]: the multiples of :func:`nice_step` of its span."""
    span = hi - lo
    if not (np.isfinite(span) and span > 0):
        return np.array([lo])
    step = nice_step(span)
    first, last = math.ceil(lo / step - 1e-9), math.floor(hi / step + 1e-9)
    return np.arange(first, last + 1) * step


SCIENTIFIC = (1e-2, 1e4)
"""Ticks whose largest magnitude lies outside [1e-2, 1e4) are labelled as multiples of a
power of ten written above the axis ("1e−4"), so that a label stays a few characters wide."""


def tick_labels(ticks: np.ndarray) -> tuple[list[str], str]:
    """The labels of ``ticks`` and the power of ten they are multiples of ("" for none, see
    :data:`SCIENTIFIC`): the fewest decimals that tell every tick exactly (to 1e-9 of a step),
    minus signs as U+2212."""
    big = float(np.max(np.abs(ticks))) if ticks.size else 0.0
    e = 0
    if big > 0 and not SCIENTIFIC[0] <= big < SCIENTIFIC[1]:
        e = math.floor(math.log10(big))
    scaled = ticks / 10.0**e
    step = abs(scaled[1] - scaled[0]) if scaled.size > 1 else (abs(scaled[0]) or 1.0)
    d = next((d for d in range(8) if np.all(np.abs(np.round(scaled, d) - scaled) <= step * 1e-9)), 8)
    labels = [f"{(0.0 if abs(v) <= step * 1e-9 else v):.{d}f}".replace("-", "\u2212") for v in scaled]
    return labels, (f"1e{e}".replace("-", "\u2212") if e else "")


def limits(values: list[np.ndarray]) -> tuple[float, float]:
    """The view limits of the finite values: their range widened by :data:`MARGIN` on each
    side; a single value gets ±1 % of itself (±0.05 at 0); no value: (0, 1)."""
    finite = [v[np.isfinite(v)] for v in values]
    finite = [v for v in finite if v.size]
    if not finite:
        return 0.0, 1.0
    lo, hi = min(float(v.min()) for v in finite), max(float(v.max()) for v in finite)
    if hi == lo:
        d = 0.01 * abs(lo) or 0.05
        return lo - d, hi + d
    d = MARGIN * (hi - lo)
    return lo - d, hi + d


@dataclass
class Line:
    """A plotted trace (or a horizontal line: ``horizontal``), as it was given."""

    xdata: np.ndarray
    ydata: np.ndarray
    label: str | None
    color: tuple[int, int, int]
    width: float  # points
    style: str
    horizontal: bool = False

    def get_label(self) -> str | None:
        return self.label

    def get_ydata(self) -> np.ndarray:
        return self.ydata


@dataclass
class Panel:
    """A set of axes: ``box`` = (left, bottom, right, top) in figure fractions."""

    box: tuple[float, float, float, float]
    lines: list[Line] = field(default_factory=list)
    title: str = ""
    xlabel: str = ""
    ylabel: str = ""
    legend_on: bool = False

    def plot(self, x, y, label: str | None = None, color="C0", lw: float = 1.0, alpha: float = 1.0,
             ls: str = "-") -> Line:
        if ls not in _DASHES:
            raise ValueError(f"line style {ls!r}: use one of {sorted(_DASHES)}")
        line = Line(np.asarray(x, float), np.asarray(y, float), label, _over_white(_rgb(color), alpha), lw, ls)
        self.lines.append(line)
        return line

    def axhline(self, y: float, color="k", ls: str = "-", lw: float = 1.0, label: str | None = None) -> Line:
        line = self.plot([np.nan, np.nan], [y, y], label, color, lw, 1.0, ls)
        line.horizontal = True
        return line

    def set_title(self, text: str) -> None:
        self.title = text

    def get_title(self) -> str:
        return self.title

    def set_xlabel(self, text: str) -> None:
        self.xlabel = text

    def set_ylabel(self, text: str) -> None:
        self.ylabel = text

    def legend(self) -> None:
        self.legend_on = True


class Figure:
    """``width`` x ``height`` pixels of panels (:meth:`panel`), a title above them
    (:meth:`suptitle`), written by :meth:`save_png`."""

    def __init__(self, width: int, height: int):
        self.width, self.height = width, height
        self.axes: list[Panel] = []
        self.title = ""

    def panel(self, box: tuple[float, float, float, float]) -> Panel:
        ax = Panel(box)
        self.axes.append(ax)
        return ax

    def suptitle(self, text: str) -> None:
        self.title = text

    def image(self) -> Image.Image:
        """The figure drawn, at ``width`` x ``height``."""
        s = SUPERSAMPLE
        img = Image.new("RGB", (self.width * s, self.height * s), "white")
        draw = ImageDraw.Draw(img)
        for ax in self.axes:
            _draw_panel(img, draw, ax)
        if self.title:
            title = one_line(self.title, font(12), 0.96 * img.width)
            draw.text((img.width / 2, 0.02 * img.height), title, fill=_TEXT, font=font(12), anchor="mt")
        return img.reduce(s)

    def save_png(self, path_or_file, compress_level: int = 1) -> None:
        self.image().save(path_or_file, format="PNG", compress_level=compress_level)


def grid(nrows: int, ncols: int, left: float, right: float, bottom: float, top: float,
         wspace: float, hspace: float):
    """``slot(r0, r1, c0, c1)``: the box of rows r0..r1-1 and columns c0..c1-1 of a grid
    laid out as matplotlib's GridSpec (spaces as fractions of the average cell; row 0 on top)."""
    cw = (right - left) / (ncols + wspace * (ncols - 1))
    ch = (top - bottom) / (nrows + hspace * (nrows - 1))

    def slot(r0: int, r1: int, c0: int, c1: int) -> tuple[float, float, float, float]:
        x0 = left + c0 * cw * (1 + wspace)
        x1 = left + (c1 - 1) * cw * (1 + wspace) + cw
        y1 = top - r0 * ch * (1 + hspace)
        y0 = top - (r1 - 1) * ch * (1 + hspace) - ch
        return x0, y0, x1, y1

    return slot


def _px(points: float) -> float:
    """``points`` in pixels of the drawing (at :data:`DPI`, times :data:`SUPERSAMPLE`)."""
    return points * DPI / 72 * SUPERSAMPLE


def _thin() -> int:
    """The width in pixels of the frame, grid, tick and legend-box lines (0.8 pt, matplotlib's)."""
    return max(1, int(round(_px(0.8))))


def _dashed(xy: np.ndarray, style: str, width_px: float) -> list[np.ndarray]:
    """The polyline ``xy`` (n x 2 pixels, finite) split into its dashes, at the vertices
    (densified to a pixel per vertex first, so a dash is placed to within a pixel)."""
    pattern = _DASHES[style]
    if pattern is None or len(xy) < 2:
        return [xy]
    seg = np.hypot(*np.diff(xy, axis=0).T)
    reps = np.maximum(1, np.ceil(seg).astype(int))
    t = np.concatenate([np.arange(r) / r + i for i, r in enumerate(reps)] + [[len(xy) - 1]])
    dense = np.column_stack([np.interp(t, np.arange(len(xy)), xy[:, j]) for j in (0, 1)])
    s = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(dense, axis=0).T))))
    on, off = (p * max(width_px, 1.0) for p in pattern)
    in_dash = (s % (on + off)) < on
    edges = np.flatnonzero(np.diff(np.r_[0, in_dash.astype(np.int8), 0]))
    return [dense[a:b] for a, b in zip(edges[::2], edges[1::2]) if b - a >= 2]


def _draw_polyline(draw: ImageDraw.ImageDraw, xy: np.ndarray, color, width_px: float, style: str) -> None:
    ok = np.isfinite(xy).all(axis=1)  # a NaN sample is a gap
    edges = np.flatnonzero(np.diff(np.r_[0, ok.astype(np.int8), 0]))
    w = max(1, int(round(width_px)))
    for a, b in zip(edges[::2], edges[1::2]):
        for piece in _dashed(xy[a:b], style, width_px):
            if len(piece) >= 2:
                draw.line(piece.ravel().tolist(), fill=color, width=w)
            else:
                draw.point(piece.ravel().tolist(), fill=color)


def _text_size(text: str, f) -> tuple[int, int]:
    x0, y0, x1, y1 = f.getbbox(text)
    return x1 - x0, y1 - y0


def _draw_panel(img: Image.Image, draw: ImageDraw.ImageDraw, ax: Panel) -> None:
    W, H = img.size
    left, bottom, right, top = ax.box
    x0, x1, y0, y1 = left * W, right * W, (1 - top) * H, (1 - bottom) * H  # pixel box, y down
    traces = [ln for ln in ax.lines if not ln.horizontal]
    xlim = limits([ln.xdata for ln in traces])
    ylim = limits([ln.ydata for ln in ax.lines])

    def X(v):
        return x0 + (np.asarray(v) - xlim[0]) / (xlim[1] - xlim[0]) * (x1 - x0)

    def Y(v):
        return y1 - (np.asarray(v) - ylim[0]) / (ylim[1] - ylim[0]) * (y1 - y0)

    tick_font, tick_len, thin = font(10), _px(3.5), _thin()
    xt, yt = nice_ticks(*xlim), nice_ticks(*ylim)
    for v in X(xt):  # the grid under the data
        draw.line([v, y0, v, y1], fill=_GRID, width=thin)
    for v in Y(yt):
        draw.line([x0, v, x1, v], fill=_GRID, width=thin)
    clip = Image.new("RGB", (int(math.ceil(x1 - x0)) + 1, int(math.ceil(y1 - y0)) + 1), "white")
    inner = ImageDraw.Draw(clip)  # the data, cut at the frame
    for ln in ax.lines:
        xs = np.array([xlim[0], xlim[1]]) if ln.horizontal else ln.xdata
        xy = np.column_stack((X(xs) - x0, Y(ln.ydata) - y0))
        _draw_polyline(inner, xy, ln.color, _px(ln.width), ln.style)
    mask = Image.eval(clip.convert("L"), lambda p: 0 if p == 255 else 255)
    img.paste(clip, (int(round(x0)), int(round(y0))), mask)
    draw.rectangle([x0, y0, x1, y1], outline=_FRAME, width=thin)
    xlabels, xpower = tick_labels(xt)
    ylabels, ypower = tick_labels(yt)
    for v, s in zip(X(xt), xlabels):
        draw.line([v, y1, v, y1 + tick_len], fill=_FRAME, width=thin)
        draw.text((v, y1 + tick_len + _px(3.5)), s, fill=_TEXT, font=tick_font, anchor="mt")
    widest = 0
    for v, s in zip(Y(yt), ylabels):
        draw.line([x0 - tick_len, v, x0, v], fill=_FRAME, width=thin)
        draw.text((x0 - tick_len - _px(3.5), v), s, fill=_TEXT, font=tick_font, anchor="rm")
        widest = max(widest, _text_size(s, tick_font)[0])
    label_font = tick_font  # 10 pt, as matplotlib's axis labels
    if ax.xlabel:
        draw.text(((x0 + x1) / 2, y1 + tick_len + _px(3.5) + _px(10) + _px(4)), ax.xlabel, fill=_TEXT,
                  font=label_font, anchor="mt")
    if ax.ylabel:
        w, h = _text_size(ax.ylabel, label_font)
        pad = int(round(_px(2)))
        label = Image.new("L", (w + 2 * pad, h + 2 * pad + int(_px(3))), 0)
        ImageDraw.Draw(label).text((pad, pad), ax.ylabel, fill=255, font=label_font, anchor="lt")
        label = label.rotate(90, expand=True)
        at = (max(0, int(round(x0 - tick_len - _px(3.5) - widest - _px(4) - label.width))),
              int(round((y0 + y1) / 2 - label.height / 2)))
        img.paste(Image.new("RGB", label.size, _TEXT), at, label)
    if ypower:  # above the top left corner, as matplotlib's offset text
        draw.text((x0, y0 - _px(2)), ypower, fill=_TEXT, font=tick_font, anchor="ld")
    if xpower:
        draw.text((x1, y1 + tick_len + _px(3.5) + _px(12)), xpower, fill=_TEXT, font=tick_font, anchor="rt")
    if ax.title:
        draw.text(((x0 + x1) / 2, y0 - _px(4)), ax.title, fill=_TEXT, font=tick_font, anchor="md")
    if ax.legend_on:
        _draw_legend(draw, [ln for ln in ax.lines if ln.label], x1, y0)


def _draw_legend(draw: ImageDraw.ImageDraw, lines: list[Line], x1: float, y0: float) -> None:
    """The legend box in the upper right corner (matplotlib's loc="upper right", fontsize 8)."""
    if not lines:
        return
    f, thin = font(8), _thin()
    row = _px(8) * 1.45
    sample = _px(8) * 2.0
    widest = max(_text_size(ln.label, f)[0] for ln in lines)
    pad, gap = _px(8) * 0.4, _px(8) * 0.8
    w = pad + sample + gap + widest + pad
    h = pad + row * len(lines) + pad * 0.5
    bx1, by0 = x1 - _px(8) * 0.5, y0 + _px(8) * 0.5
    bx0, by1 = bx1 - w, by0 + h
    draw.rounded_rectangle([bx0, by0, bx1, by1], radius=_px(2), fill=(255, 255, 255), outline=(204, 204, 204),
                           width=thin)
    for k, ln in enumerate(lines):
        cy = by0 + pad + row * (k + 0.5)
        xy = np.array([[bx0 + pad, cy], [bx0 + pad + sample, cy]])
        _draw_polyline(draw, xy, ln.color, _px(ln.width), ln.style)
        draw.text((bx0 + pad + sample + gap, cy), ln.label, fill=_TEXT, font=f, anchor="lm")

