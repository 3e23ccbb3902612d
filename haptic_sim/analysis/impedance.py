"""The rendered impedance Z(jω) = F_op(jω)/V(jω) at the knob, measured in simulation
(``haptic-sim impedance``).

Stepped sine: per frequency f the scenario runs with its own device, controller and
environment, the operator's hand (its K_T, R_T; the scenario's defaults where it has none)
following the ``sine`` trajectory of the scenario section ``operator`` about the start point
P0 along one axis, x_ref = P0 + u A sin(2π f t) (config.operator.SineSpec). After
``settle_s`` the fundamental's Fourier coefficients over whole periods of the logged
samples (t = k Tc) give

    Z(jω) = F_op(jω) / (jω P(jω)),

F_op the hand's force on the knob (eq. 8.6): what the operator feels. The loop evaluates
F_op at each physics step k dt and holds it over the step. RK4 integrates the held force
exactly, so the knob receives the logged force through a ZOH of dt, whose fundamental is
F_op(jω) (1 - e^{-jω dt})/(jω dt): Z carries that factor under RK4 (without it Z would lead
by ω dt/2, a lag of the integration, not of the device). The semi-implicit Euler schemes
(Euler, implicit, implicitfast) give the mass the centred second difference
x_{n+1} - 2 x_n + x_{n-1} = dt² F_n/m, with no lag: no factor. The force sensor's
F_m is the force on the hand, -F_op through the sensor's filter, and the 1-DOF rig has
none. V(jω) = jω P(jω) holds exactly for the fundamental of the periodic steady state.
Each frequency is snapped to the grid of Tc so that the window holds a whole number M of
periods in a whole number N of samples: f = M / (N Tc).

Linearity is checked twice: at every frequency the harmonics 2 and 3 of F_op against its
fundamental (``harmonic_ratio``), and at the middle frequency a second run at half the
amplitude, whose Z must agree (``linearity``).
"""
from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from haptic_sim import signals as S
from haptic_sim.config.operator import Operator, SineSpec
from haptic_sim.config.scenario import Scenario, ScenarioError
from haptic_sim.cosim import simulate
from haptic_sim.signals import AXES

#: the excitation's defaults: the hand's amplitude [m], the start-up before the window [s],
#: the shortest window [s]
AMPLITUDE_M, SETTLE_S, WINDOW_S = 5e-4, 0.4, 0.1


@dataclass(frozen=True)
class Excitation:
    """The hand's sine: along ``axis`` (one of AXES), amplitude [m]; the run settles for
    ``settle_s`` and is analysed over at least ``window_s`` of whole periods."""

    axis: str = "z"
    amplitude_m: float = AMPLITUDE_M
    settle_s: float = SETTLE_S
    window_s: float = WINDOW_S


@dataclass(frozen=True)
class Point:
    """Z at one frequency: the complex impedance [N·s/m], and the largest of the harmonics
    2 and 3 of F_op over its fundamental."""

    frequency_Hz: float
    Z: complex
    harmonic_ratio: float


def grid_frequency(f: float, Tc: float, window_s: float) -> tuple[float, int, int]:
    """(f on the grid, M periods, N samples): M = ceil(f window_s) periods of f in N =
    round(M / (f Tc)) samples of Tc, f = M / (N Tc)."""
    M = max(1, int(np.ceil(f * window_s - 1e-9)))
    N = max(2, int(round(M / (f * Tc))))
    return M / (N * Tc), M, N


def frequencies(low: float, high: float, n: int, Tc: float, window_s: float = WINDOW_S) -> list[float]:
    """n log-spaced frequencies over [low, high] Hz, snapped to the grid (grid_frequency),
    without repeats; high must lie below the Nyquist frequency 1/(2 Tc)."""
    if not (0 < low <= high < 0.5 / Tc):
        raise ScenarioError(f"--f-range: {low:g},{high:g} Hz must satisfy 0 < LOW <= HIGH < 1/(2 Tc) = "
                            f"{0.5 / Tc:g} Hz (give e.g. --f-range 1,100)")
    raw = np.geomspace(low, high, n) if n > 1 else np.array([low])
    return sorted({grid_frequency(f, Tc, window_s)[0] for f in raw})


def excited(scn: Scenario, f: float, exc: Excitation, duration: float) -> Scenario:
    """The scenario with the hand on the sine of ``exc`` at f, run for ``duration``, logged
    at every sample; a scenario without an operator gets the default hand (config.operator)."""
    if exc.axis not in AXES:
        raise ScenarioError(f"--axis: {exc.axis!r} is not an axis (give one of {', '.join(AXES)})")
    if not (np.isfinite(exc.amplitude_m) and exc.amplitude_m > 0):
        raise ScenarioError(f"--amplitude: {exc.amplitude_m!r} m must be a positive number of metres")
    sine = SineSpec(type="sine", amplitude=exc.amplitude_m, frequency=f, axis=exc.axis)
    op = Operator(trajectory=sine) if scn.operator is None else scn.operator.model_copy(update={"trajectory": sine})
    doc = scn.model_dump()
    doc.update(duration=duration, operator=op.model_dump())
    doc["logging"] = {**doc["logging"], "decimation": 1, "rrd": False}
    return Scenario.model_validate(doc)


def fundamental(x: np.ndarray, M: int, h: int = 1) -> complex:
    """The complex amplitude of harmonic h of the M periods in the N samples x:
    (2/N) sum x_k e^{-j 2π h M k / N}."""
    k = np.arange(len(x))
    return complex(2.0 / len(x) * np.sum(x * np.exp(-2j * np.pi * h * M * k / len(x))))


def measure_at(scn: Scenario, f: float, exc: Excitation) -> Point:
    """Z at f (snapped to the grid, module docstring) from one run of the excited scenario;
    a run that stops early is a ScenarioError naming the frequency."""
    Tc = scn.rates.Tc
    f, M, N = grid_frequency(f, Tc, exc.window_s)
    k0 = int(np.ceil(exc.settle_s / Tc))
    run = simulate(excited(scn, f, exc, (k0 + N) * Tc))
    if run.status != "ok":
        raise ScenarioError(f"--f-range: the run at {f:g} Hz stopped ({run.status}: {run.reason}); "
                            "lower --amplitude or the frequency range")
    log = run.log
    t = log.column(S.T.column())
    start = int(np.searchsorted(t, k0 * Tc - 0.5 * Tc))
    if len(t) - start < N:
        raise ScenarioError(f"--f-range: the run at {f:g} Hz logged {len(t) - start} samples of the {N} "
                            "its window needs")
    window = slice(start, start + N)
    P = log.column(S.P.column(exc.axis))[window]
    F = log.column(S.F_OP.column(exc.axis))[window]
    P1, F1 = fundamental(P, M), fundamental(F, M)
    harm = max((abs(fundamental(F, M, h)) for h in (2, 3) if h * M < N / 2), default=0.0)  # below Nyquist
    w, dt = 2.0 * np.pi * f, scn.rates.dt
    rk4 = run.model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    held = (1.0 - np.exp(-1j * w * dt)) / (1j * w * dt) if rk4 else 1.0  # F_op held over each step
    return Point(f, F1 * held / (1j * w * P1), harm / abs(F1))


@dataclass(frozen=True)
class Linearity:
    """The same frequency at the amplitude and at half of it: the relative difference of Z."""

    frequency_Hz: float
    amplitudes_m: tuple[float, float]
    relative_difference: float


def measure(scn: Scenario, freqs: list[float], exc: Excitation) -> tuple[list[Point], Linearity]:
    """Z at each frequency (sequential runs), and the linearity check at the middle one."""
    if scn.teleop is not None:
        raise ScenarioError("teleop: a teleoperation scenario has two plants; impedance runs a single-device "
                            "scenario (set teleop: null, or give the master's own scenario)")
    points = [measure_at(scn, f, exc) for f in freqs]
    mid = points[len(points) // 2]
    half = Excitation(exc.axis, exc.amplitude_m / 2, exc.settle_s, exc.window_s)
    Z_half = measure_at(scn, mid.frequency_Hz, half).Z
    return points, Linearity(mid.frequency_Hz, (exc.amplitude_m, half.amplitude_m),
                             abs(Z_half - mid.Z) / abs(mid.Z))
