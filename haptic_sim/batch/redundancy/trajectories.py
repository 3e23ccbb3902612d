"""The end-effector trajectories of the ch. 4 comparison (§4.7, Figs. 4.10-4.13) and of the
§4.8 test, prescribed as s(t), s_dot(t), s_ddot(t) in the fixed frame O (m, m/s, m/s^2).

What the thesis states (REDUNDANCY.md §4.1) and what is chosen here where it does not:

- ``sine_1hz`` (trajectory 1): a sinusoid along z, 1 Hz, amplitude 0.1 m (zero-to-peak, A-30);
- ``sine_fast`` (trajectory 2): along z, 10 Hz, 0.01 m, the ch. 4 value that Figs. 4.14-4.27
  use; ``sine_fast_5hz`` the ch. 8 reading (5 Hz, "the highest human frequency", §8.3);
- ``hold`` (trajectory 3): holding the position after the positioning move; the move is the
  3-4-5 law of Table 4.1 (with G(1) = 1, A-29), taken as ch. 8's rise of 0.05 m along z in
  0.5 s, then held to 3 s;
- ``helix`` (trajectory 4): axis along z, radius 0.05 m, pitch 0.05 m, path speed 0.1 m/s,
  2 turns (3.18 s per turn);
- ``still``: the §4.8 test, the end-effector held at its start point.

Not stated, chosen [S]: every trajectory is centred on the §4.8 point C = [0, 0, 0.511] m (the
sinusoids oscillate about it, the hold rises from it, the helix's axis is the z axis and its
height runs from C_z - 0.05 to C_z + 0.05 m); each starts at rest and the "cubic ramp" to the
cruise speed is a smoothstep 3 x^2 - 2 x^3 of the amplitude (sinusoids: over one period of
trajectory 1, 0.5 s for the fast ones) or of the path speed (helix, 0.5 s); the durations are
the ramp plus 3 periods (1 Hz), plus 1.5 s (fast), 3 s (hold) and the two turns (helix).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

CENTRE = np.array([0.0, 0.0, 0.511])


@dataclass(frozen=True)
class Trajectory:
    """One prescribed end-effector motion: ``kind`` (sine, rise, helix, still) and its numbers."""

    name: str
    kind: str
    duration: float  #: s
    amplitude: float = 0.0  #: m (sine: zero-to-peak; rise: the rise; helix: the radius)
    frequency: float = 0.0  #: Hz (sine)
    ramp: float = 0.0  #: s, the cubic ramp of the amplitude (sine) or path speed (helix), or the rise time
    pitch: float = 0.0  #: m per turn (helix)
    speed: float = 0.0  #: m/s along the path (helix)
    start: tuple[float, float, float] = tuple(CENTRE)  #: still: the held point

    def sample(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(s, s_dot, s_ddot), each (len(t), 3), at the times t [s]."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        return {"sine": _sine, "rise": _rise, "helix": _helix, "still": _still}[self.kind](self, t)


def _smoothstep(x):
    """(e, e', e'') of e = 3 x^2 - 2 x^3 on [0, 1], 1 beyond (derivatives in x)."""
    x = np.clip(x, 0.0, 1.0)
    inside = (x < 1.0).astype(float)
    return 3 * x**2 - 2 * x**3, (6 * x - 6 * x**2) * inside, (6 - 12 * x) * inside


def _z_only(t, z, zd, zdd, centre=CENTRE):
    S = np.tile(centre, (t.size, 1))
    S[:, 2] += z
    V, A = np.zeros_like(S), np.zeros_like(S)
    V[:, 2], A[:, 2] = zd, zdd
    return S, V, A


def _sine(tr: Trajectory, t):
    """z = C_z + A e(t/T_r) sin(2 pi f t)."""
    w = 2 * np.pi * tr.frequency
    e, e1, e2 = _smoothstep(t / tr.ramp)
    e1, e2 = e1 / tr.ramp, e2 / tr.ramp**2
    s, c = np.sin(w * t), np.cos(w * t)
    A = tr.amplitude
    return _z_only(t, A * e * s, A * (e1 * s + e * w * c), A * (e2 * s + 2 * e1 * w * c - e * w * w * s))


def _rise(tr: Trajectory, t):
    """The 3-4-5 law of Table 4.1, s = h (10 x^3 - 15 x^4 + 6 x^5), x = t/T, then held."""
    T, h = tr.ramp, tr.amplitude
    x = np.clip(t / T, 0.0, 1.0)
    inside = (t < T).astype(float)
    z = h * (10 * x**3 - 15 * x**4 + 6 * x**5)
    zd = h * (30 * x**2 - 60 * x**3 + 30 * x**4) / T * inside
    zdd = h * (60 * x - 180 * x**2 + 120 * x**3) / T**2 * inside
    return _z_only(t, z, zd, zdd)


def helix_turn_length(tr: Trajectory) -> float:
    return float(np.hypot(2 * np.pi * tr.amplitude, tr.pitch))


def _helix(tr: Trajectory, t):
    """x = R cos phi, y = R sin phi, z = C_z - pitch + pitch phi/(2 pi), phi_dot ramped by the
    smoothstep to the angular rate of the path speed."""
    R, T = tr.amplitude, tr.ramp
    wc = 2 * np.pi * tr.speed / helix_turn_length(tr)
    x = np.clip(t / T, 0.0, 1.0)
    e, e1, _ = _smoothstep(x)
    # phi = wc * integral of e: T (x^3 - x^4/2) inside the ramp, T/2 + (t - T) after
    phi = wc * np.where(t < T, T * (x**3 - x**4 / 2), T / 2 + (t - T))
    phid = wc * e
    phidd = wc * e1 / T
    c, s = np.cos(phi), np.sin(phi)
    k = tr.pitch / (2 * np.pi)
    S = np.column_stack([R * c, R * s, CENTRE[2] - tr.pitch + k * phi])
    V = np.column_stack([-R * s * phid, R * c * phid, k * phid])
    A = np.column_stack([-R * (c * phid**2 + s * phidd), R * (-s * phid**2 + c * phidd), k * phidd])
    return S, V, A


def _still(tr: Trajectory, t):
    return _z_only(t, np.zeros(t.size), np.zeros(t.size), np.zeros(t.size), np.asarray(tr.start, dtype=float))


def _helix_trajectory() -> Trajectory:
    h = Trajectory("helix", "helix", 0.0, amplitude=0.05, ramp=0.5, pitch=0.05, speed=0.1)
    wc = 2 * np.pi * h.speed / helix_turn_length(h)
    return Trajectory("helix", "helix", h.ramp / 2 + 4 * np.pi / wc, amplitude=0.05, ramp=0.5, pitch=0.05, speed=0.1)


#: the comparison's trajectories by name (§4.7)
TRAJECTORIES = {
    "sine_1hz": Trajectory("sine_1hz", "sine", 4.0, amplitude=0.1, frequency=1.0, ramp=1.0),
    "sine_fast": Trajectory("sine_fast", "sine", 2.0, amplitude=0.01, frequency=10.0, ramp=0.5),
    "sine_fast_5hz": Trajectory("sine_fast_5hz", "sine", 2.0, amplitude=0.01, frequency=5.0, ramp=0.5),
    "hold": Trajectory("hold", "rise", 3.0, amplitude=0.05, ramp=0.5),
    "helix": _helix_trajectory(),
}


def still(point, duration: float) -> Trajectory:
    """The §4.8 test: the end-effector held at ``point`` for ``duration`` s."""
    return Trajectory("still", "still", float(duration), start=tuple(float(v) for v in point))
