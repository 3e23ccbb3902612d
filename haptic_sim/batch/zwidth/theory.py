"""Stability of a sampled virtual wall on a damped mass: exact boundary and closed forms.

The 1-DOF reference case of docs/architecture.md ("Performance notes", last bullet). The device is
the continuous plant

    m x'' + b x' = F                                  (mass m [kg], viscous damping b [N·s/m])

driven through a zero-order hold of period T by the sampled wall

    F_k = -K y_k - B (y_k - y_{k-1}) / T              (backward-difference velocity)

with y_k = x(k T) the sampled position and F_k applied from k T + tau on (tau = delay_s:
the loop delay beyond the ZOH, any multiple of T or fraction of it). Optionally the
force reaches the mass through a linear continuous actuator (:class:`Actuator`), e.g. the
current loop of :meth:`haptic_sim.engine.actuators.CurrentLoop.state_space` with its back-EMF.

Exact analysis: the continuous part (actuator + mass) is discretised exactly for a
piecewise-constant input delayed by tau = d T + alpha T, 0 <= alpha < 1 (Åström &
Wittenmark, *Computer-Controlled Systems*, 3rd ed., §2.3, "systems with time delay"):

    s_{k+1} = Phi s_k + Gamma_0 u_{k-d} + Gamma_1 u_{k-d-1},
    Gamma_0 = int_0^{(1-alpha)T} e^{A r} dr B,
    Gamma_1 = e^{A (1-alpha) T} int_0^{alpha T} e^{A r} dr B,

closed with the wall law; the loop is asymptotically stable iff the spectral radius of
the closed-loop matrix is < 1. :func:`k_max_exact` finds the largest stiffness K of that
stable range at a given B by a geometric scan and bisection. This is the exact
counterpart of the Routh-Hurwitz analysis of Gil, Avello, Rubio and Flórez (2004),
"Stability analysis of a 1 DOF haptic interface using the Routh-Hurwitz criterion",
IEEE Trans. Control Systems Technology 12(4), 583-588.

Closed forms (both in :func:`closed_form_bounds`):

- passivity (Colgate and Schenkel 1997, "Passivity of a class of sampled-data systems:
  application to haptic interfaces", J. Robotic Systems 14(1), 37-47): the sampled wall
  on the damped mass is passive iff b > K T/2 + |B|, i.e. K < 2 (b - |B|)/T;
- stability for small T, short delay and light damping (Gil et al. 2004 without delay;
  with a delay tau, Gil, Sánchez, Hulin, Preusche and Hirzinger 2009, "Stability
  boundary for haptic rendering: influence of physical damping", J. Computing and
  Information Science in Engineering 9(1), 011005): K < (b + B)/(T/2 + tau).
  Derivation in one line: the ZOH and the delay lag the spring force by T/2 + tau,
  which is the negative damping K (T/2 + tau) set against b + B.

Everything here is NumPy/SciPy: no MuJoCo, so it checks the simulation independently.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm
from scipy.signal import tf2ss


@dataclass(frozen=True)
class Actuator:
    """A linear actuator between the commanded force u and the force F on the mass [N]:
    z' = A z + B u + E v, F = C z, with v the speed of the mass [m/s] (back-EMF)."""

    A: np.ndarray
    B: np.ndarray  #: (n, 1)
    E: np.ndarray  #: (n, 1)
    C: np.ndarray  #: (1, n)

    @staticmethod
    def from_tf(num, den) -> "Actuator":
        """F/u = num/den (proper, unit DC gain), independent of v."""
        A, B, C, D = tf2ss(num, den)
        if np.any(D):
            raise ValueError("actuator transfer function must be strictly proper")
        return Actuator(A, B, np.zeros_like(B), C)

    def dc_gain(self) -> float:
        """F/u at rest: -C A^-1 B."""
        return float(-(self.C @ np.linalg.solve(self.A, self.B))[0, 0])


@dataclass(frozen=True)
class SampledWall:
    """The sampled loop of the module docstring (SI units)."""

    m: float  #: moving mass [kg]
    b: float  #: viscous damping of the device [N·s/m]
    T: float  #: sample period [s]
    delay_s: float = 0.0  #: loop delay beyond the ZOH [s]
    actuator: Actuator | None = None  #: between F_cmd and F, unit DC gain; None: ideal (F = F_cmd)

    def __post_init__(self):
        for name in ("m", "T"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0 (got {getattr(self, name)!r})")
        if not self.b >= 0:
            raise ValueError(f"b must be >= 0 (got {self.b!r})")
        if not self.delay_s >= 0:
            raise ValueError(f"delay_s must be >= 0 (got {self.delay_s!r})")
        if self.actuator is not None and not math.isclose(self.actuator.dc_gain(), 1.0, rel_tol=1e-9):
            raise ValueError(f"actuator: F/F_cmd must have unit DC gain (got {self.actuator.dc_gain()!r})")

    def continuous(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(A, B, C) of actuator + mass, state (z, x, v): input the commanded force [N],
        output x [m]."""
        A_m = np.array([[0.0, 1.0], [0.0, -self.b / self.m]])
        B_m = np.array([[0.0], [1.0 / self.m]])
        C_m = np.array([[1.0, 0.0]])
        if self.actuator is None:
            return A_m, B_m, C_m
        act = self.actuator
        n_a = act.A.shape[0]
        A = np.zeros((n_a + 2, n_a + 2))
        A[:n_a, :n_a] = act.A
        A[:n_a, n_a + 1:] = act.E  # back-EMF: the speed of the mass drives the actuator
        A[n_a:, :n_a] = B_m @ act.C
        A[n_a:, n_a:] = A_m
        B = np.vstack([act.B, np.zeros((2, 1))])
        C = np.hstack([np.zeros((1, n_a)), C_m])
        return A, B, C

    def discrete(self):
        """(Phi, Gamma_0, Gamma_1, C, d): the exact sampled plant with the delay split
        into d whole samples and a fraction (Gamma_1 = 0 when it is whole)."""
        A, B, C = self.continuous()
        n = A.shape[0]
        d = int(math.floor(self.delay_s / self.T + 1e-9))
        alpha = self.delay_s / self.T - d
        alpha = 0.0 if alpha < 1e-9 else alpha

        def flow(t):  # Van Loan: expm([[A, B], [0, 0]] t) = [[Phi(t), Gamma(t)], [0, 1]]
            M = np.zeros((n + 1, n + 1))
            M[:n, :n], M[:n, n:] = A, B
            E = expm(M * t)
            return E[:n, :n], E[:n, n:]

        Phi, _ = flow(self.T)
        Phi_b, Gamma_0 = flow((1.0 - alpha) * self.T)
        _, G_a = flow(alpha * self.T)
        Gamma_1 = Phi_b @ G_a
        return Phi, Gamma_0, Gamma_1, C, d

    def closed_loop(self, K: float, B: float = 0.0) -> np.ndarray:
        """The closed-loop matrix of the state (s_k, y_{k-1}, u_{k-1}, ..., u_{k-D})."""
        Phi, G0, G1, C, d = self.discrete()
        n = Phi.shape[0]
        D = d + (1 if np.any(G1) else 0)  # past inputs to keep
        N = n + 1 + D
        M = np.zeros((N, N))
        # u_k = -(K + B/T) C s_k + (B/T) y_{k-1}
        u_row = np.zeros(N)
        u_row[:n] = -(K + B / self.T) * C[0]
        u_row[n] = B / self.T

        def input_row(j):  # the row giving u_{k-j}
            if j == 0:
                return u_row
            r = np.zeros(N)
            r[n + j] = 1.0
            return r

        M[:n, :n] = Phi
        M[:n] += np.outer(G0[:, 0], input_row(d))
        if D > d:
            M[:n] += np.outer(G1[:, 0], input_row(d + 1))
        M[n, :n] = C[0]  # y_k becomes the next y_{k-1}
        if D:
            M[n + 1] = u_row  # u_k becomes the next u_{k-1}
            for j in range(2, D + 1):
                M[n + j, n + j - 1] = 1.0
        return M

    def spectral_radius(self, K: float, B: float = 0.0) -> float:
        return float(np.max(np.abs(np.linalg.eigvals(self.closed_loop(K, B)))))


def k_max_exact(plant: SampledWall, B: float = 0.0, rel_tol: float = 1e-9) -> float:
    """The largest K [N/m] of the stable range (spectral radius < 1) starting at K -> 0+,
    at virtual damping B [N·s/m]; 0.0 when the loop is unstable for every small K
    (:func:`first_loss_of_stability` from the scale (b + |B| + m/T)/T)."""
    scale = (plant.b + abs(B) + plant.m / plant.T) / plant.T
    return first_loss_of_stability(lambda K: plant.spectral_radius(K, B), scale, rel_tol)


def first_loss_of_stability(radius, scale: float, rel_tol: float = 1e-9) -> float:
    """The largest gain K of the stable range (``radius(K)`` < 1, a closed loop's spectral
    radius) starting at K -> 0+; 0.0 when radius(1e-6 scale) >= 1. A geometric scan from
    K = 1e-6 scale upwards by factors of 2 brackets the first loss of stability, which
    bisection refines to rel_tol."""
    lo = 1e-6 * scale
    if radius(lo) >= 1.0:
        return 0.0
    hi = lo
    for _ in range(200):
        hi = 2.0 * lo
        if radius(hi) >= 1.0:
            break
        lo = hi
    else:
        raise ArithmeticError("no loss of stability found up to 2^200 times the scale")
    while hi / lo - 1.0 > rel_tol:
        mid = math.sqrt(lo * hi)
        if radius(mid) < 1.0:
            lo = mid
        else:
            hi = mid
    return math.sqrt(lo * hi)


def k_max_passivity(b: float, T: float, B: float = 0.0) -> float:
    """Colgate and Schenkel (1997): passive iff b > K T/2 + |B| (ZOH, no extra delay); the
    bound 2 (b - |B|)/T [N/m], 0 when |B| >= b."""
    return max(0.0, 2.0 * (b - abs(B)) / T)


def k_max_small_T(b: float, T: float, B: float = 0.0, delay_s: float = 0.0) -> float:
    """Gil et al. (2004; 2009 with a delay): K < (b + B)/(T/2 + delay_s) [N/m], the
    stability boundary for small T, short delay and light physical and virtual damping."""
    return (b + B) / (T / 2.0 + delay_s)


def closed_form_bounds(b: float, T: float, B: float = 0.0, delay_s: float = 0.0) -> dict:
    """Both closed forms at one B: {"passivity": ..., "small_T_stability": ...} [N/m];
    passivity is None with an extra delay (Colgate and Schenkel's condition has none)."""
    return {"passivity": k_max_passivity(b, T, B) if delay_s == 0.0 else None,
            "small_T_stability": k_max_small_T(b, T, B, delay_s)}
