"""Instability detector of the co-simulation loop: a run that has gone unstable ends as
``unstable`` with the reason, the time and the signal, instead of running on (or worse,
finishing ``ok``) with the motors at their peaks and the plant against its stops.

Checked once per controller sample on the plant's true state (the detector belongs to
the testbed, not to the controller, which never sees it):

- **sustained current saturation**: a motor's current reference held at its clamp
  +-i_peak (eq. 8.28's input saturated) for longer than ``saturation_max_s``;
- **a joint pressed through a stop**: a limited joint of the MJCF more than
  ``stop_penetration_max_rad`` beyond its range (the stops are soft, solref 2 ms: a
  crank falling onto one sinks a few tenths of a degree; a motor at peak torque pushes
  it further);
- **a force far beyond the task**: the hand-knob contact force |F_op| (eq. 8.6) above
  ``force_max_N``;
- **growing oscillation**: the envelope (maximum over a window of ``oscillation_window_s``)
  of the second difference of F_op at Tc, |F_k - 2 F_k-1 + F_k-2|, grows by more than
  ``oscillation_growth`` per window for ``oscillation_windows`` windows in a row and ends
  above ``oscillation_floor_N``. The second difference passes an oscillation of
  frequency f with gain (2 sin(pi f Tc))^2 and the operator's few-hertz motions with
  ~1e-3, so a smooth task, however large its force, does not trigger it.

The same mechanism checks the signals of a loop that joins plants (the master-slave
teleoperation: the contact force, the operator force, the master-slave position
error), fed to :class:`SignalMonitor` by the loop that has them, once per sample:

- **a signal far beyond the task**: its norm above the bound the loop gives it (a
  ``divergence`` field: ``force_max_N`` for forces, ``position_error_max_m``);
- **oscillation about its trend**: per window of ``trend_window_s``, the RMS of the signal
  about its own least-squares line in the window (ramps and holds count as nothing; the
  second difference above is blind to the few-hertz bouncing of a probe on a block, which
  it passes with gain ~4e-3) that is *growing* (above ``trend_floor``, in N or mm, and
  ``trend_growth`` times the previous window's, ``trend_growing_windows`` windows in a
  row) or, for forces, *sustained* (above ``trend_floor`` ``trend_sustained_windows``
  windows in a row: a limit cycle).

Each check's verdict is a reason naming the signal, its value and the time; a loop ends as
``unstable`` on the first one. The thresholds are the scenario's ``divergence`` fields
(haptic_sim/config/limits.py).
"""
from __future__ import annotations

import math

import numpy as np

from haptic_sim.engine.jit import njit

#: what instability_check returns: nothing found, or which check failed (its details in out[])
OK, SATURATION, STOP, FORCE, OSCILLATION = 0, 1, 2, 3, 4


@njit
def instability_check(t, i_ref, i_clamp, sat_since, qpos, j_adr, j_lo, j_hi, F, hist, lim, out):
    """The checks of the module docstring, compiled (one sample). State: sat_since (per
    motor, NaN when not at the clamp), hist = [F1 x, y, z, F2 x, y, z, envelope now,
    envelope of the last window, growing windows, samples, samples of history]; lim =
    [saturation_max_s, stop_penetration_max_rad, force_max_N, window samples, growth,
    windows, floor]. Returns a code and writes the failing signal into out."""
    # current saturation held for saturation_max_s
    first = math.inf
    m = -1
    for k in range(i_ref.shape[0]):
        if abs(i_ref[k]) >= i_clamp[k]:
            if math.isnan(sat_since[k]):
                sat_since[k] = t
            if sat_since[k] < first:
                first, m = sat_since[k], k
        else:
            sat_since[k] = math.nan
    if m >= 0 and t - first > lim[0]:
        out[0], out[1] = m, t - first
        return SATURATION
    # a joint through its stop
    worst, j = -math.inf, -1
    for n in range(j_adr.shape[0]):
        q = qpos[j_adr[n]]
        over = max(j_lo[n] - q, q - j_hi[n])
        if over > worst:
            worst, j = over, n
    if j >= 0 and worst > lim[1]:
        out[0], out[1], out[2] = j, worst, qpos[j_adr[j]]
        return STOP
    # force far beyond the task
    f = math.sqrt(F[0] * F[0] + F[1] * F[1] + F[2] * F[2])
    if f > lim[2]:
        out[0] = f
        return FORCE
    # growing oscillation: envelope of the second difference of F per window
    if hist[10] >= 2:
        for a in range(3):
            d2 = abs(F[a] - 2.0 * hist[a] + hist[3 + a])
            if d2 > hist[6]:
                hist[6] = d2
    for a in range(3):
        hist[3 + a], hist[a] = hist[a], F[a]
    hist[10] += 1
    hist[9] += 1
    if hist[9] >= lim[3]:
        hist[9] = 0
        env, prev = hist[6], hist[7]
        hist[8] = hist[8] + 1 if env > lim[4] * prev else 0  # NaN prev (first window): no growth
        hist[7], hist[6] = env, 0.0
        if hist[8] >= lim[5] and env > lim[6]:
            out[0], out[1] = env, hist[8]
            return OSCILLATION
    return OK


class StabilityMonitor:
    """Per-sample checks of the module docstring; :meth:`check` returns the reason of
    the first one that fails, or ``""``."""

    def __init__(self, spec, Tc: float, i_peak, model, limits=None):
        """``model``: the MuJoCo model whose limited joints' stops are checked, their qpos
        addresses into the loop's qpos; ``limits``: None, or the stops of another plant's
        qpos instead (an analytic plant's minimal coordinates): (addresses, lower, upper,
        names)."""
        self.spec, self.Tc = spec, float(Tc)
        self.i_clamp = np.asarray(i_peak, float) * (1.0 - 1e-9)
        self.sat_since = np.full(len(self.i_clamp), np.nan)
        if limits is None:
            lim = np.flatnonzero(np.asarray(model.jnt_limited, bool)
                                 & np.isin(model.jnt_type, (2, 3)))  # mjJNT_SLIDE, mjJNT_HINGE
            limits = (model.jnt_qposadr[lim], model.jnt_range[lim, 0], model.jnt_range[lim, 1],
                      [model.joint(int(j)).name for j in lim])
        self.j_adr = np.asarray(limits[0]).astype(np.int64)
        self.j_lo, self.j_hi = (np.array(v, dtype=float) for v in limits[1:3])
        self.j_names = list(limits[3])
        win_n = max(1, int(round(spec.oscillation_window_s / self.Tc)))
        self.hist = np.zeros(11)
        self.hist[7] = np.nan
        self.lim = np.array([spec.saturation_max_s, spec.stop_penetration_max_rad, spec.force_max_N, win_n,
                             spec.oscillation_growth, spec.oscillation_windows, spec.oscillation_floor_N], float)
        self.out = np.zeros(3)
        instability_check(0.0, np.zeros(len(self.i_clamp)), self.i_clamp, self.sat_since.copy(),
                          np.zeros(max(1, model.nq, int(self.j_adr.max(initial=-1)) + 1)), self.j_adr, self.j_lo, self.j_hi, np.zeros(3), self.hist.copy(),
                          self.lim, self.out)  # load the kernel

    def check(self, t: float, i_ref, qpos, F_op) -> str:
        return self.reason(instability_check(t, i_ref, self.i_clamp, self.sat_since, qpos, self.j_adr, self.j_lo,
                                             self.j_hi, F_op, self.hist, self.lim, self.out), t)

    def kernel(self) -> tuple:
        """The monitor's own arguments of :func:`instability_check` (its state and limits: i_clamp,
        sat_since, j_adr, j_lo, j_hi, hist, lim, out), for a loop that calls it from its own
        compiled code and hands the code to :meth:`reason`."""
        return self.i_clamp, self.sat_since, self.j_adr, self.j_lo, self.j_hi, self.hist, self.lim, self.out

    def reason(self, code: int, t: float) -> str:
        """The reason of a :func:`instability_check` code at time t ("" for OK)."""
        if code == OK:
            return ""
        s, o = self.spec, self.out
        if code == SATURATION:
            m = int(o[0])
            return (f"current saturation: motor {m + 1} reference at its clamp {self.i_clamp[m]:.1f} A for "
                    f"{o[1] * 1e3:.0f} ms (> {s.saturation_max_s * 1e3:g} ms) at t = {t:.4f} s")
        if code == STOP:
            j = int(o[0])
            return (f"joint {self.j_names[j]} {math.degrees(o[1]):.2f} deg through its stop "
                    f"(> {math.degrees(s.stop_penetration_max_rad):.2f} deg; q = {math.degrees(o[2]):.2f} deg, "
                    f"range {math.degrees(self.j_lo[j]):.1f}..{math.degrees(self.j_hi[j]):.1f} deg) at t = {t:.4f} s")
        if code == FORCE:
            return f"contact force |F_op| = {o[0]:.1f} N > {s.force_max_N:g} N at t = {t:.4f} s"
        return (f"growing oscillation: the envelope of the contact force's second difference grew "
                f"x{s.oscillation_growth:g} per {s.oscillation_window_s * 1e3:g} ms window "
                f"{int(o[1])} windows in a row, to {o[0]:.2f} N, at t = {t:.4f} s")


def window_oscillation(x: np.ndarray, w: int) -> np.ndarray:
    """Per window of w samples: the RMS (over the components of x, shape (n, d)) of x about
    its own least-squares line in the window (the trend check of the module docstring)."""
    n = x.shape[0] // w
    if n == 0:
        return np.zeros(0)
    X = x[: n * w].reshape(n, w, -1)
    tt = np.arange(w) - (w - 1) / 2
    mean = X.mean(axis=1, keepdims=True)
    slope = (X * tt[None, :, None]).sum(axis=1, keepdims=True) / np.sum(tt**2)
    res = X - mean - slope * tt[None, :, None]
    return np.sqrt(np.mean(np.sum(res**2, axis=2), axis=1))


class Signal:
    """A signal a loop feeds :class:`SignalMonitor`: its name and unit in the reasons, the
    factor from SI to that unit (the trend floor is in it), its bound (SI, None: none) and
    whether a sustained oscillation of it counts (forces: a limit cycle)."""

    def __init__(self, name: str, unit: str, scale: float = 1.0, bound: float | None = None, sustained: bool = True):
        self.name, self.unit, self.scale, self.bound, self.sustained = name, unit, float(scale), bound, sustained


class SignalMonitor:
    """The bound and trend checks of the module docstring on the signals a loop names, one
    sample at a time (:meth:`check` with one vector per signal, in their order); returns the
    reason of the first one that fails, or ``""``. Windows start at the first sample."""

    def __init__(self, spec, Tc: float, signals):
        self.spec, self.signals = spec, list(signals)
        self.w = max(int(round(spec.trend_window_s / Tc)), 4)
        self._buf = [None] * len(self.signals)
        self._j = 0
        self._prev = [math.nan] * len(self.signals)  # the last window's RMS
        self._growing = [0] * len(self.signals)
        self._big = [0] * len(self.signals)

    def check(self, t: float, *values) -> str:
        s = self.spec
        for i, (sig, v) in enumerate(zip(self.signals, values)):
            v = np.asarray(v, float).ravel()
            if sig.bound is not None:
                f = float(np.linalg.norm(v))
                if not f <= sig.bound:
                    return f"{sig.name} |.| = {f * sig.scale:.1f} {sig.unit} > {sig.bound * sig.scale:g} {sig.unit} at t = {t:.4f} s"
            if self._buf[i] is None:
                self._buf[i] = np.zeros((self.w, v.size))
            self._buf[i][self._j] = v * sig.scale
        self._j += 1
        if self._j < self.w:
            return ""
        self._j = 0
        why = ""
        for i, sig in enumerate(self.signals):
            r = float(window_oscillation(self._buf[i], self.w)[0])
            big = r > s.trend_floor
            self._growing[i] = self._growing[i] + 1 if big and r > s.trend_growth * self._prev[i] else 0
            self._big[i] = self._big[i] + 1 if big else 0
            self._prev[i] = r
            if why:
                continue
            if self._growing[i] >= s.trend_growing_windows:
                why = (f"growing oscillation of the {sig.name}: RMS {r:.2f} {sig.unit} in the window ending at "
                       f"t = {t:.3f} s, x{s.trend_growth:g} per {s.trend_window_s:g} s window "
                       f"{s.trend_growing_windows} windows in a row")
            elif sig.sustained and self._big[i] >= s.trend_sustained_windows:
                why = (f"sustained oscillation of the {sig.name}: RMS above {s.trend_floor:g} {sig.unit} "
                       f"for {s.trend_sustained_windows} windows of {s.trend_window_s:g} s up to t = {t:.3f} s")
        return why
