"""Discrete-time LTI blocks for a controller sampled at period Tc (thesis §8.1.8).

Every continuous block of the controller is discretised explicitly, by zero-order hold
("zoh": Ad = e^{A Tc}, Bd = int_0^Tc e^{A s} ds B, from the exponential of the augmented
matrix [[A, B], [0, 0]] Tc) or by Tustin's bilinear rule s = 2/Tc (z-1)/(z+1) ("tustin"
or "bilinear", eq. 8.32; eq. 8.33 is the resulting second-order filter). These are the
formulas of ``scipy.signal.cont2discrete`` (methods "zoh" and "bilinear"), written here in
NumPy with the controllable canonical realisation of ``scipy.signal.tf2ss``: the blocks are
tiny, and importing scipy.signal costs more than the rest of a CLI call's imports
(tests/test_blocks.py checks both against scipy.signal, the independent reference).

A block is single-input single-output and filters ``n`` independent channels at once:
the state is an array of shape (n_states, n) and one ``step`` is one compiled pass over
preallocated arrays, with no allocation, so it can run at 1 kHz for every joint.
"""

import math

import numpy as np

from haptic_sim.engine.jit import njit

#: Padé [13/13] coefficients and the 1-norm up to which it is accurate to unit roundoff
#: (Higham 2005, "The scaling and squaring method for the matrix exponential revisited",
#: Table 2.3, theta_13)
_PADE13 = (64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0,
           129060195264000.0, 10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0,
           40840800.0, 960960.0, 16380.0, 182.0, 1.0)
_THETA13 = 5.371920351148152


def _expm_one(A: np.ndarray) -> np.ndarray:
    norm = np.abs(A).sum(axis=0).max()
    s = max(0, math.ceil(math.log2(norm / _THETA13))) if norm > 0 else 0
    A = A / 2.0**s
    b, I = _PADE13, np.eye(A.shape[0])
    A2 = A @ A
    A4 = A2 @ A2
    A6 = A4 @ A2
    U = A @ (A6 @ (b[13] * A6 + b[11] * A4 + b[9] * A2) + b[7] * A6 + b[5] * A4 + b[3] * A2 + b[1] * I)
    V = A6 @ (b[12] * A6 + b[10] * A4 + b[8] * A2) + b[6] * A6 + b[4] * A4 + b[2] * A2 + b[0] * I
    E = I + 2.0 * np.linalg.solve(V - U, U)  # = (V - U)^-1 (V + U), exact where U has a zero diagonal
    for _ in range(s):
        E = E @ E
    return E


def expm(A) -> np.ndarray:
    """Matrix exponential of a square matrix or a stack of them (shape (..., n, n)):
    Padé [13/13] with scaling and squaring (Higham 2005, Algorithm 2.3 with m = 13 always,
    accurate to about unit roundoff; the same method as ``scipy.linalg.expm``)."""
    A = np.asarray(A, dtype=float)
    if A.ndim < 2 or A.shape[-1] != A.shape[-2]:
        raise ValueError(f"expm needs square matrices, got shape {A.shape}")
    flat = A.reshape(-1, *A.shape[-2:])
    return np.stack([_expm_one(a) for a in flat]).reshape(A.shape)


def tf2ss(num, den):
    """Controllable canonical realisation (A, B, C, D) of the proper SISO transfer function
    num(s)/den(s) (coefficients, highest power first): the realisation of
    ``scipy.signal.tf2ss``, A with first row -den[1:]/den[0] over a shifted identity."""
    num, den = np.trim_zeros(np.atleast_1d(np.asarray(num, dtype=float)), "f"), \
        np.trim_zeros(np.atleast_1d(np.asarray(den, dtype=float)), "f")
    if den.size == 0:
        raise ValueError("the denominator is zero")
    if num.size > den.size:
        raise ValueError(f"improper transfer function: numerator degree {num.size - 1} > "
                         f"denominator degree {den.size - 1}")
    num, den = num / den[0], den / den[0]
    num = np.concatenate((np.zeros(den.size - num.size), num))
    K = den.size
    if K == 1:  # a static gain
        return np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 1)), np.array([[num[0]]])
    A = np.vstack((-den[1:][None, :], np.eye(K - 2, K - 1)))
    B = np.eye(K - 1, 1)
    C = (num[1:] - num[0] * den[1:])[None, :]
    return A, B, C, np.array([[num[0]]])


@njit
def advance(M, z, w, u):
    """[x+; y] = M [x; u] for every channel (columns of z), then x <- x+: one compiled pass
    (at these sizes NumPy's per-call overhead is most of the cost)."""
    ns = z.shape[0] - 1
    for j in range(z.shape[1]):
        z[ns, j] = u[j]
    for r in range(M.shape[0]):
        for j in range(z.shape[1]):
            acc = 0.0
            for k in range(M.shape[1]):
                acc += M[r, k] * z[k, j]
            w[r, j] = acc
    for r in range(ns):
        for j in range(z.shape[1]):
            z[r, j] = w[r, j]


_METHODS = ("zoh", "tustin", "bilinear")

VELOCITY_FILTER_DAMPING = 0.7
"""Damping r of the second-order velocity filter of eq. 8.30 (thesis §8.1.8) in every
controller that estimates velocities from sampled positions."""


def _discretise(A, B, C, D, Tc, method):
    """(Ad, Bd, Cd, Dd) of x' = A x + B u, y = C x + D u sampled at Tc: the formulas of
    scipy.signal.cont2discrete for "zoh" and "bilinear" (= "tustin", its gbt with alpha 1/2)."""
    if method not in _METHODS:
        raise ValueError(f"method must be one of {sorted(_METHODS)}, got {method!r}")
    A, B, C, D = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (A, B, C, D))
    n, m = B.shape
    if method == "zoh":  # exp([[A, B], [0, 0]] Tc) = [[Ad, Bd], [0, I]]
        E = expm(np.block([[A, B], [np.zeros((m, n + m))]]) * Tc)
        return E[:n, :n], E[:n, n:], C.copy(), D.copy()
    I_minus = np.eye(n) - 0.5 * Tc * A  # Tustin: s = 2/Tc (z - 1)/(z + 1)
    Ad = np.linalg.solve(I_minus, np.eye(n) + 0.5 * Tc * A)
    Bd = np.linalg.solve(I_minus, Tc * B)
    Cd = np.linalg.solve(I_minus.T, C.T).T
    return Ad, Bd, Cd, D + 0.5 * (C @ Bd)


class DiscreteLTI:
    """x[k+1] = Ad x[k] + Bd u[k],  y[k] = Cd x[k] + Dd u[k], for ``n`` channels.

    ``Ad, Bd, Cd, Dd`` are the discrete matrices of one SISO system (shapes (ns, ns),
    (ns, 1), (1, ns), (1, 1)); every channel runs the same system with its own state.
    Build it with :meth:`from_ss`, :meth:`from_tf`, :meth:`lowpass1` or :meth:`pid`.

    ``step`` returns an array owned by the block and overwritten by the next ``step``
    (this is what keeps it allocation-free): copy it if you need to keep it.
    """

    def __init__(self, Ad, Bd, Cd, Dd, Tc, n=1):
        Ad, Bd, Cd, Dd = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (Ad, Bd, Cd, Dd))
        ns = Ad.shape[0]
        if Ad.shape != (ns, ns) or Bd.shape != (ns, 1) or Cd.shape != (1, ns) or Dd.shape != (1, 1):
            raise ValueError("DiscreteLTI is SISO: need Ad (ns,ns), Bd (ns,1), Cd (1,ns), Dd (1,1)")
        self.Ad, self.Bd, self.Cd, self.Dd = Ad, Bd, Cd, Dd
        self.Tc = float(Tc)
        self.n = int(n)
        # One matrix for the whole update: [x+; y] = [[Ad, Bd], [Cd, Dd]] @ [x; u].
        self._M = np.block([[Ad, Bd], [Cd, Dd]])
        self._z = np.zeros((ns + 1, self.n))  # [x; u], the state lives in its first ns rows
        self._w = np.zeros((ns + 1, self.n))  # [x+; y]
        self.x = self._z[:ns]
        self._y = self._w[ns]
        self._shape = (self.n,)

    def bind(self, M, z, w) -> None:
        """Keep the block's matrices and state in M, z, w from now on (arrays of the shapes of
        its own, e.g. fields of a controller's state record, which a compiled sample steps
        with :func:`advance`); their values are copied over."""
        M[...], z[...], w[...] = self._M, self._z, self._w
        self._M, self._z, self._w = M, z, w
        ns = self.n_states
        self.x, self._y = z[:ns], w[ns]

    @property
    def arrays(self) -> tuple:
        """(M, z, w): the arrays :func:`advance` steps (for a compiled caller)."""
        return self._M, self._z, self._w

    @property
    def n_states(self):
        return self.Ad.shape[0]

    @classmethod
    def from_ss(cls, A, B, C, D, Tc, n=1, method="zoh"):
        """Discretise the continuous SISO system x' = A x + B u, y = C x + D u."""
        return cls(*_discretise(A, B, C, D, Tc, method), Tc, n)

    @classmethod
    def from_tf(cls, num, den, Tc, n=1, method="zoh"):
        """Discretise the proper continuous transfer function num(s)/den(s).

        With method "tustin" this is the substitution s = 2/Tc (z-1)/(z+1) (eq. 8.32):
        for num = k1 k2, den = s^2 + k1 s + k1 k2 (velocity filter, eq. 8.30) it gives
        eq. 8.33.
        """
        return cls.from_ss(*tf2ss(num, den), Tc, n, method)

    @classmethod
    def velocity_filter(cls, f_n, Tc, n=1, method="tustin", derivative=1, r=VELOCITY_FILTER_DAMPING):
        """Velocity (derivative=1) or acceleration (2) estimate from sampled positions:
        s^d F(s) with F(s) = k1 k2 / (s^2 + k1 s + k1 k2), the second-order filter of
        eq. 8.30, natural frequency w_n = 2 pi f_n = sqrt(k1 k2) and damping
        r = 0.5 sqrt(k1 / k2) (eq. 8.31); by default discretised by Tustin (eq. 8.32-8.33).
        """
        wn = 2 * np.pi * f_n
        k1, k2 = 2 * r * wn, wn / (2 * r)
        num = [k1 * k2] + [0.0] * derivative
        return cls.from_tf(num, [1.0, k1, k1 * k2], Tc, n, method)

    @classmethod
    def lowpass1(cls, tau, Tc, n=1, method="zoh"):
        """First-order low-pass 1/(1 + tau s), unit DC gain, time constant tau [s]."""
        return cls.from_tf([1.0], [tau, 1.0], Tc, n, method)

    @classmethod
    def pid(cls, Kp, Ki, Kd, Tf, Tc, n=1, method="zoh"):
        """PID Kp + Ki/s + Kd s/(1 + Tf s): eq. 8.3 (K_f + K_i/s + K_d s) with the
        derivative made proper by a first-order roll-off of time constant Tf [s].

        Built as a parallel realisation, with one state per non-zero I or D term, so
        that a P, PI or PD controller has no cancelled pole-zero pair.
        """
        poles, gains_in, gains_out = [], [], []  # one diagonal state per I or D term
        D = float(Kp)
        if Ki != 0.0:  # x' = u, y = Ki x
            poles.append(0.0), gains_in.append(1.0), gains_out.append(Ki)
        if Kd != 0.0:  # Kd s/(1+Tf s) = Kd/Tf (1 - 1/(1+Tf s)): x' = (u - x)/Tf, y = Kd/Tf (u - x)
            if Tf <= 0.0:
                raise ValueError("a derivative term needs Tf > 0 to be proper")
            poles.append(-1.0 / Tf), gains_in.append(1.0 / Tf), gains_out.append(-Kd / Tf)
            D += Kd / Tf
        return cls.from_ss(np.diag(poles), np.reshape(gains_in, (-1, 1)), np.reshape(gains_out, (1, -1)),
                           [[D]], Tc, n, method)

    def reset(self, u0=None):
        """Zero state, or (u0 given: scalar or (n,)) the steady state x = (I - Ad)^-1 Bd u0
        for that constant input, so that the first output is already the DC response."""
        if u0 is None:
            self.x[:] = 0.0
            return
        I_minus_A = np.eye(self.n_states) - self.Ad
        if np.linalg.matrix_rank(I_minus_A) < self.n_states:
            raise ValueError("the block has a pole at z = 1 (an integrator): no steady state")
        self.x[:] = np.linalg.solve(I_minus_A, self.Bd) * np.broadcast_to(u0, (self.n,))

    def step(self, u):
        """Advance one period with input u (shape (n,)) and return y[k] (shape (n,))."""
        if type(u) is not np.ndarray or u.shape != self._shape or u.dtype != np.float64:
            u = np.broadcast_to(np.asarray(u, dtype=float), self._shape)
        advance(self._M, self._z, self._w, u)
        return self._y
