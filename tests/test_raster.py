"""The raster plotter of report.png (outputs.raster): its ticks are matplotlib's
MaxNLocator(5) rule, its labels tell the ticks exactly, and a value is drawn at the pixel
the panel's limits put it at."""
import numpy as np
import pytest
from PIL import Image

from haptic_sim.outputs import raster


@pytest.mark.parametrize("lo, hi", [(0.0, 1.0), (-0.15, 3.15), (-2.09, 2.09), (77.27, 77.53), (-5.4e-4, 2.7e-5),
                                    (-1.2e-12, 1.2e-12), (3.0, 3.0000001), (-28.5, 28.5), (1e5, 7e5)])
def test_ticks_are_nice_multiples_covering_the_range(lo, hi):
    """MaxNLocator(5): the smallest step m x 10^k (m in 1, 2, 2.5, 5, 10) that splits the range
    into at most 5 intervals; every multiple of it within [lo, hi], at least 2 of them."""
    t = raster.nice_ticks(lo, hi)
    step = raster.nice_step(hi - lo)
    assert 2 <= t.size <= 6 and np.allclose(np.diff(t), step, rtol=1e-6)  # ticks of 3.0 differ by rounding
    mantissa = step / 10 ** np.floor(np.log10(step))
    assert min(abs(mantissa - m) for m in raster.STEPS) < 1e-9
    assert (hi - lo) / step <= raster.MAX_INTERVALS * (1 + 1e-9)
    # the next smaller step would make more than 5 intervals
    smaller = [m * 10.0 ** k for k in range(-14, 7) for m in raster.STEPS if m * 10.0 ** k < step * (1 - 1e-9)]
    assert (hi - lo) / max(smaller) > raster.MAX_INTERVALS
    tol = 1e-9 * step + 1e-15 * max(abs(lo), abs(hi))  # a few ulps of the range's ends
    assert t[0] >= lo - tol and t[-1] <= hi + tol
    assert t[0] - step < lo and t[-1] + step > hi  # every multiple within the range


def test_labels_tell_each_tick_and_are_short():
    labels, power = raster.tick_labels(np.array([-0.5, 0.0, 0.5, 1.0]))
    assert labels == ["\u22120.5", "0.0", "0.5", "1.0"] and power == ""
    labels, power = raster.tick_labels(np.array([0.0, 2.5, 5.0, 7.5]))
    assert labels == ["0.0", "2.5", "5.0", "7.5"]
    labels, power = raster.tick_labels(np.array([-4e-4, -2e-4, 0.0]))
    assert labels == ["\u22124", "\u22122", "0"] and power == "1e\u22124"
    labels, power = raster.tick_labels(np.array([77.3, 77.4, 77.5]))
    assert labels == ["77.3", "77.4", "77.5"]


def test_limits_are_the_range_with_matplotlibs_margins():
    assert raster.limits([np.array([0.0, 3.0]), np.array([np.nan, 1.0])]) == pytest.approx((-0.15, 3.15))
    assert raster.limits([np.array([np.nan])]) == (0.0, 1.0)
    assert raster.limits([np.array([2.0, 2.0])]) == pytest.approx((1.98, 2.02))


def test_a_value_is_drawn_where_the_limits_put_it(tmp_path):
    """A horizontal trace at y = 1 in a panel whose data run from 0 to 2 lies at mid-height
    of the panel's box, in its colour; a NaN sample leaves a gap."""
    fig = raster.Figure(400, 300)
    ax = fig.panel((0.2, 0.2, 0.9, 0.8))
    t = np.linspace(0.0, 1.0, 101)
    y = np.ones_like(t)
    y[45:56] = np.nan  # a gap in the middle
    ax.plot(t, y, color="C3", lw=2.0)
    ax.plot([0.0, 1.0], [0.0, 2.0], color="C0", lw=0.5)  # sets the limits to (-0.1, 2.1)
    fig.save_png(tmp_path / "p.png")
    img = np.asarray(Image.open(tmp_path / "p.png").convert("RGB")).astype(int)
    row = int(round((1 - 0.5) * 300))  # y = 1 is the middle of (-0.1, 2.1), the middle of the box
    red = np.array(raster._rgb("C3"))
    x_of = lambda tv: (0.2 + 0.7 * (tv + 0.05) / 1.1) * 400  # noqa: E731 - x limits (-0.05, 1.05)
    near = lambda x: np.abs(img[row - 2: row + 3, int(round(x))] - red).sum(axis=1).min()  # noqa: E731
    assert near(x_of(0.2)) < 60 and near(x_of(0.8)) < 60  # the trace, in its colour
    assert near(x_of(0.5)) > 200  # the gap
    assert np.abs(img[row - 30, int(round(x_of(0.2)))] - red).sum() > 200  # nothing red off the trace


def test_a_bar_fills_from_zero_to_its_height(tmp_path):
    """Two bars of heights 1 and 2 centred on x = 1 and 2 (width 0.5): the x limits take in the
    bars' edges, the y limits zero; the pixels inside a bar are its colour from y = 0 to its
    height, and a NaN height draws nothing."""
    fig = raster.Figure(400, 300)
    ax = fig.panel((0.2, 0.2, 0.9, 0.8))
    ax.bar([1.0, 2.0, 3.0], [1.0, 2.0, np.nan], 0.5, color="C2")
    ax.set_xticks([1, 2, 3])
    fig.save_png(tmp_path / "b.png")
    img = np.asarray(Image.open(tmp_path / "b.png").convert("RGB")).astype(int)
    green = np.array(raster._rgb("C2"))
    # x limits: (0.75, 3.25) with 5 % margins, y limits (0, 2) with 5 % margins
    X = lambda v: int(round((0.2 + 0.7 * (v - 0.625) / 2.75) * 400))  # noqa: E731
    Y = lambda v: int(round((1 - (0.2 + 0.6 * (v + 0.1) / 2.2)) * 300))  # noqa: E731
    is_green = lambda x, y: np.abs(img[y, x] - green).sum() < 30  # noqa: E731
    assert is_green(X(1.0), Y(0.5)) and is_green(X(2.0), Y(1.5))
    assert not is_green(X(1.0), Y(1.5))  # above the first bar
    assert not is_green(X(1.5), Y(0.5))  # between the bars
    assert not is_green(X(3.0), Y(0.5))  # the NaN bar
