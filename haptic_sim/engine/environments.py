"""Virtual environments: the desired force F_d from the controller's own estimates.

Each environment maps the controller-side estimates of the end-effector position x (m)
and velocity v (m/s), both in the fixed frame O (z up, thesis §2.3), to the desired
force ``F_d`` (N, shape (3,)).

Sign convention: ``F_d`` is the force the device must apply ON THE OPERATOR'S HAND.
A positive component pushes the hand along that axis.  With this convention the
desired impedance carries the minus sign of eq. 7.8, Z_d(s) = -(M_d s + B_d + K_d/s),
so a spring pulls the hand back towards its anchor and a damper opposes the motion
(§7.3.1, §8.3 "Ambienti virtuali"; §8.3 writes Z_d = K/s and Z_d = B without the sign).

Both forms of the laws are here: every environment keeps its parameters in one float
vector ``par`` (``par[0]`` its kind, the rest its parameters, set from the constructor's
arguments) and its state in ``state`` (the time-ramp obstacle's |F_d|; empty for the
others); its law is :func:`force_into` (par, state, x, v), written so that numba compiles
it as it is. ``desired_force`` runs it interpreted; :data:`environment_force` is the same
function compiled, which the impedance controller's compiled sample
(controllers/impedance.py) and the loop's true F_d (haptic_sim.loop_kernels) call with the
same arrays. The compiled form is made on first use (module ``__getattr__``), so importing
this module, as the scenario schema does, loads no numba. The object is the one source of
its parameters and state. An environment without ``par`` (the teleoperation couplings, a
dm_env agent's commanded force) is called through ``desired_force``.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

# the kinds of par[0]
NONE, SPRING, DAMPER, OBSTACLE, OBSTACLE_TIME_RAMP, WALL = 0.0, 1.0, 2.0, 3.0, 4.0, 5.0


class Environment(Protocol):
    """Anything with ``desired_force(x, v) -> F_d`` (N, shape (3,))."""

    def desired_force(self, x, v) -> np.ndarray: ...


def _vec3(x) -> np.ndarray:
    return np.asarray(x, dtype=float).reshape(3)


# ----------------------------------------------------------------------------- the laws
def force_into(par, state, x, v, out):
    """F_d of the environment (par, state) at (x, v) into out (3), by its kind par[0]; the
    laws are the classes' (their docstrings), s = n . (x - point) the signed distance."""
    kind = par[0]
    if kind == SPRING:  # par = [kind, K, anchor (3)]
        for i in range(3):
            out[i] = -par[1] * (x[i] - par[2 + i])
    elif kind == DAMPER:  # par = [kind, B]
        for i in range(3):
            out[i] = -par[1] * v[i]
    elif kind == OBSTACLE or kind == OBSTACLE_TIME_RAMP:
        # par = [kind, point (3), normal (3), F_max, stiffness, (time ramp:) rate, Tc]; state = [|F_d|]
        s = par[4] * (x[0] - par[1]) + par[5] * (x[1] - par[2]) + par[6] * (x[2] - par[3])  # index order
        if kind == OBSTACLE:
            magnitude = min(max(par[8] * (par[7] / par[8] - s), 0.0), par[7])
        else:
            step = par[9] * par[10]
            if s < par[7] / par[8]:
                state[0] = min(par[7], state[0] + step)
            else:
                state[0] = max(0.0, state[0] - step)
            magnitude = state[0]
        for i in range(3):
            out[i] = magnitude * par[4 + i]
    elif kind == WALL:  # par = [kind, point (3), normal (3), K, B]
        s = par[4] * (x[0] - par[1]) + par[5] * (x[1] - par[2]) + par[6] * (x[2] - par[3])
        if s >= 0.0:
            out[:] = 0.0
        else:
            magnitude = -par[7] * s - par[8] * (par[4] * v[0] + par[5] * v[1] + par[6] * v[2])
            for i in range(3):
                out[i] = magnitude * par[4 + i]
    else:
        out[:] = 0.0


def __getattr__(name: str):
    """``environment_force``: :func:`force_into` compiled (engine.jit.njit), made on first use."""
    if name == "environment_force":
        from haptic_sim.engine.jit import njit

        compiled = globals()["environment_force"] = njit(force_into)
        return compiled
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


class Law:
    """An environment of this module: its ``par`` and ``state`` (module docstring)."""

    par: np.ndarray
    state = np.zeros(0)

    def _set(self, par) -> None:
        """par (set once, by the constructor) and its floats, which desired_force reads."""
        self.par = np.asarray(par, dtype=float)
        self._floats = self.par.tolist()

    @property
    def arrays(self) -> tuple:
        """(par, state): what force_into reads (for a compiled caller)."""
        return self.par, self.state

    def bind(self, par, state) -> None:
        """Keep par and state in the given float64 arrays of their shapes from now on (e.g.
        views of a compiled caller's state); their values are copied over."""
        par[...], state[...] = self.par, self.state
        self.par, self.state = par, state

    def desired_force(self, x, v) -> np.ndarray:
        """force_into interpreted, on Python floats (the same IEEE operations as on arrays, and
        cheaper); x and v are indexed as given (arrays or sequences of 3)."""
        out = np.empty(3)
        force_into(self._floats, self.state, x, v, out)
        return out


class NoEnvironment(Law):
    """Free space, Z_d = 0 so F_d = 0: the transparency test of §8.3.4 (Fig. 8.40)."""

    def __init__(self):
        self._set(np.array([NONE]))


class Spring(Law):
    """Purely elastic environment, Z_d = K/s (§8.3, eq. 7.8 with M_d = B_d = 0).

    F_d = -K (x - anchor), K in N/m, anchor in m (fixed frame).
    """

    def __init__(self, K: float, anchor):
        self._set(np.concatenate(([SPRING, float(K)], _vec3(anchor))))

    K = property(lambda self: float(self.par[1]))
    anchor = property(lambda self: self.par[2:5])


class Damper(Law):
    """Purely dissipative environment, Z_d = B (§8.3, §8.3.2 uses Z_d = 40).

    F_d = -B v, B in N s/m.
    """

    def __init__(self, B: float):
        self._set(np.array([DAMPER, float(B)]))

    B = property(lambda self: float(self.par[1]))


class Obstacle(Law):
    """Plane obstacle of §8.3 "Ambiente ostacolo" and §8.3.3 (Fig. 8.24).

    The thesis: the force "increases approaching the obstacle, reaches its maximum at
    the contact point and decreases moving away", from 0 to F_max = 40 N (design
    specification) over a space of 20 mm, with the obstacle stiffness 2 N/mm ("minimum
    value to simulate contact with a rigid body").  So, with the signed distance
    s = n . (x - point) from the obstacle surface (n the unit outward normal, s > 0 on
    the free side) and the ramp width delta = F_max / stiffness (20 mm):

        |F_d| = 0                          for s >= delta  (no contact yet)
        |F_d| = stiffness (delta - s)      for 0 <= s < delta
        |F_d| = F_max                      for s < 0      (at and beyond the surface)

    and F_d = |F_d| n pushes the hand out along the outward normal.  ``point`` is a point
    of the surface where F_max is reached; the force starts ``delta`` before it.
    This is the thesis' first method, which it warns can go unstable (dF_d/dt grows with
    the approach speed); :class:`ObstacleTimeRamp` is the second one, which it uses.
    """

    _kind = OBSTACLE

    def __init__(self, point, normal, F_max: float, stiffness: float):
        if F_max <= 0.0 or stiffness <= 0.0:
            raise ValueError("F_max and stiffness must be > 0")
        n = _vec3(normal)
        if np.linalg.norm(n) == 0.0:
            raise ValueError("normal must be a non-zero 3-vector")
        self._set(np.concatenate(([self._kind], _vec3(point), n / np.linalg.norm(n),
                                  [float(F_max), float(stiffness)])))

    point = property(lambda self: self.par[1:4])
    normal = property(lambda self: self.par[4:7])
    F_max = property(lambda self: float(self.par[7]))
    stiffness = property(lambda self: float(self.par[8]))

    @property
    def ramp_width(self) -> float:
        """delta = F_max / stiffness (m): the distance over which F_d rises to F_max."""
        return self.F_max / self.stiffness


class ObstacleTimeRamp(Obstacle):
    """Plane obstacle of §8.3 "Ambiente ostacolo", the thesis' second method: the desired
    force is a function of time from the contact instant, not of the distance, so that its
    rate is set a priori ("slegare la forza desiderata dallo stato dell'interfaccia") and
    does not grow with the end-effector's speed.

    The same geometry as :class:`Obstacle` (surface through ``point``, outward normal n,
    s = n . (x - point), ramp width delta = F_max / stiffness = 20 mm): contact starts when
    s < delta. From that instant |F_d| rises at the rate stiffness * approach_speed [N/s]
    (the distance law's slope at the nominal approach speed: 0 -> 40 N in
    delta / approach_speed), is held at F_max, and falls back to 0 at the same rate once
    s >= delta again (the "viceversa per l'allontanamento"). F_d = |F_d| n.

    Stateful: every call of :meth:`desired_force` is one controller sample of ``Tc`` s
    (the controller calls it once per sample); :meth:`reset` returns to no contact.
    """

    _kind = OBSTACLE_TIME_RAMP

    def __init__(self, point, normal, F_max: float, stiffness: float, approach_speed: float, Tc: float):
        super().__init__(point, normal, F_max, stiffness)
        if approach_speed <= 0.0 or Tc <= 0.0:
            raise ValueError("approach_speed and Tc must be > 0")
        self.approach_speed = float(approach_speed)
        self._set(np.concatenate((self.par, [self.stiffness * self.approach_speed, float(Tc)])))
        self.state = np.zeros(1)  # |F_d| [N]

    rate = property(lambda self: float(self.par[9]))  #: d|F_d|/dt [N/s]
    Tc = property(lambda self: float(self.par[10]))

    @property
    def magnitude(self) -> float:
        """|F_d| now [N]."""
        return float(self.state[0])

    def reset(self) -> None:
        self.state[0] = 0.0


class Wall(Law):
    """Unilateral spring-damper wall: the sampled virtual wall of haptics (Colgate and
    Schenkel 1997; Gil, Avello, Rubio and Flórez 2004), used for the Z-width.

    With the signed distance s = n . (x - point) from the surface through ``point`` (n the
    unit outward normal, s < 0 inside the wall) and the normal velocity v_n = n . v:

        F_d = (-K s - B v_n) n      for s < 0  (inside: a spring K [N/m] and damper B [N s/m])
        F_d = 0                      for s >= 0 (free space)

    The law is linear inside the wall, as in the stability analyses of the references
    (the damper may pull while the point moves outwards, still inside); it pushes the hand
    out along n.
    """

    def __init__(self, K: float, B: float, point, normal):
        if K < 0.0 or B < 0.0:
            raise ValueError("K and B must be >= 0")
        n = _vec3(normal)
        if np.linalg.norm(n) == 0.0:
            raise ValueError("normal must be a non-zero 3-vector")
        self._set(np.concatenate(([WALL], _vec3(point), n / np.linalg.norm(n), [float(K), float(B)])))

    point = property(lambda self: self.par[1:4])
    normal = property(lambda self: self.par[4:7])
    K = property(lambda self: float(self.par[7]))
    B = property(lambda self: float(self.par[8]))

    def penetration(self, x) -> float:
        """s = n . (x - point) [m]: negative inside the wall."""
        n, p = self.par[4:7].tolist(), self.par[1:4].tolist()
        return n[0] * (x[0] - p[0]) + n[1] * (x[1] - p[1]) + n[2] * (x[2] - p[2])
