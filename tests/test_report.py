"""The static PNG report of a run."""
import struct

import numpy as np
import pytest

from haptic_sim.outputs.figures import CONTRIBUTIONS, DEFAULT_RATINGS, build_figure, write_report
from haptic_sim.outputs.runlog import RunLog

COLUMNS = (["t_s"] + [f"F_{p}_{a}_N" for p in ("d", "m", "err") for a in "xyz"]
           + [f"tau_m_{k}_Nm" for k in range(1, 5)] + ["theta_m_rad", "ict"])


def synthetic_log(n=2000, columns=COLUMNS):
    """Sinusoids at 1 kHz; F_err = F_d - F_m; torques up to 1.5 N·m; theta_m around 35°."""
    log = RunLog(list(columns), n, n_bodies=0)
    t = np.arange(n) * 1e-3
    sig = {"t_s": t, "theta_m_rad": np.radians(35 + 10 * np.sin(t)), "ict": 0.4 + 0.1 * np.cos(3 * t)}
    for j, a in enumerate("xyz"):
        sig[f"F_d_{a}_N"] = 5 * np.sin(2 * np.pi * (j + 1) * t)
        sig[f"F_m_{a}_N"] = sig[f"F_d_{a}_N"] + 0.2 * np.sin(40 * t + j)
        sig[f"F_err_{a}_N"] = sig[f"F_d_{a}_N"] - sig[f"F_m_{a}_N"]
    for k in range(1, 5):
        sig[f"tau_m_{k}_Nm"] = 1.5 * np.sin(2 * np.pi * k * t)
    for i in range(n):
        log.append(np.array([sig[c][i] for c in columns]), np.zeros((0, 3)), np.zeros((0, 4)))
    return log


def png_size(path):
    """(width, height) in pixels of a PNG file; asserts the signature and the IHDR chunk."""
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    assert head[12:16] == b"IHDR"
    return struct.unpack(">II", head[16:24])


@pytest.mark.parametrize("ratings", [None, {"C_nom": [0.3] * 4, "C_max": [2.0] * 4}])
def test_report_is_a_png(tmp_path, ratings):
    path = write_report(tmp_path / "report.png", synthetic_log(), ratings=ratings, title="synthetic run")
    assert path.stat().st_size > 50_000
    w, h = png_size(path)
    assert (w, h) == (1600, 1600)
    assert not path.with_name(path.name + ".tmp").exists()


def test_report_with_missing_columns(tmp_path):
    path = write_report(tmp_path / "few.png", synthetic_log(200, ["t_s", "F_m_x_N", "ict"]))
    assert png_size(path) == (1600, 1600)


def test_default_ratings_are_fig_2_10():
    assert DEFAULT_RATINGS["C_nom"] == [0.311, 0.311, 0.311, 0.386]
    assert DEFAULT_RATINGS["C_max"] == [1.99, 1.99, 1.99, 2.85]


def test_terms_of_the_control_law_have_a_panel_per_motor():
    """The report's contributions panel: tau_f, tau_d, tau_oss, tau_n per motor, one panel per motor, one line
    per logged term; a term the run did not log leaves no line."""
    cols = ["t_s"] + [f"{c}_{k}_Nm" for c in ("tau_f", "tau_d", "tau_n") for k in range(1, 5)]
    log = RunLog(cols, 50, n_bodies=0)
    for i in range(50):
        log.append(np.r_[i * 1e-3, np.arange(12) * 0.01 * i], np.zeros((0, 3)), np.zeros((0, 4)))
    fig = build_figure(log)
    panels = [ax for ax in fig.axes if ax.get_title().endswith("terms of eq. 8.2")]
    assert [ax.get_title() for ax in panels] == [f"motor {k}: terms of eq. 8.2" for k in range(1, 5)]
    labels = dict(CONTRIBUTIONS)
    for k, ax in enumerate(panels, start=1):
        assert [ln.get_label() for ln in ax.lines] == [labels["tau_f"], labels["tau_d"], labels["tau_n"]]
        np.testing.assert_allclose(ax.lines[2].get_ydata(), log.column(f"tau_n_{k}_Nm"))


def test_envelope_keeps_every_bin_extreme_in_time_order():
    """A long trace is drawn by the minimum and maximum of each bin: the same range per bin
    (a one-sample spike survives), in time order, at most MAX_POINTS points; a short one
    is drawn as it is."""
    from haptic_sim.outputs.panels import MAX_POINTS, envelope

    rng = np.random.default_rng(7)
    t = np.arange(100_003) * 1e-3
    y = rng.normal(size=t.size)
    y[54_321] = 40.0  # a spike of one sample
    te, ye = envelope(t, y)
    assert te.size <= MAX_POINTS and np.all(np.diff(te) >= 0)
    assert ye.max() == 40.0 and ye.min() == y.min()
    size = -(-t.size // (MAX_POINTS // 2))
    bins = -(-t.size // size)
    for b in (0, 17, bins - 1):  # each bin's extremes are among the drawn points
        seg = y[b * size:(b + 1) * size]
        drawn = ye[(te >= t[b * size]) & (te <= t[min((b + 1) * size, t.size) - 1])]
        assert seg.max() in drawn and seg.min() in drawn
    short_t, short_y = envelope(t[:500], y[:500])
    np.testing.assert_array_equal(short_t, t[:500])
    np.testing.assert_array_equal(short_y, y[:500])
