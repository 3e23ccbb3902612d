"""Electrical dynamics of the current-controlled motors (thesis §8.1.7, Fig. 8.18).

Per motor, with current reference i_ref and shaft speed omega:

    PI on the current error      u = Kp e + z,  e = i_ref - i
                                 z' = Ki e + (sat(u) - u) / T_t      (back-calculation)
    amplifier (mu_v, tau_v)      tau_v v' = mu_v sat(u) - v,  |mu_v sat(u)| <= v_bus
    motor R-L + back-EMF         L i' = v - R i - Ke omega           (eq. 8.28-8.29)
    torque                       tau = Kt i

with i_ref clamped to +-i_peak (current saturation) and sat() the amplifier's voltage
limit (voltage saturation).  The state (i, v, z) is advanced exactly by a matrix
exponential over each step dt with i_ref and omega held (ZOH), so it is stable and
dt-independent for any dt; the torque handed to the plant over a step is the exact mean
of Kt i over it (the integral row of the same exponential), so the plant receives the
loop's impulse without the O(dt) lead of an end-of-step sample.  Parameters come from
:class:`haptic_sim.engine.motors.MotorParams` (the motors' data and catalogue entries).
"""


import numpy as np

from haptic_sim.engine.jit import njit
from haptic_sim.engine.lti import expm
from haptic_sim.engine.motors import BANDWIDTH_HZ, MU_V, TAU_V

SUBSTEP = 25e-6
"""Time resolution [s] of the saturation logic (tau_v / 10), see :class:`CurrentLoop`."""


def design_pi(R, L, bandwidth_hz=BANDWIDTH_HZ, mu_v=MU_V, tau_v=TAU_V):
    """PI gains (Kp [V/A], Ki [V/(A·s)]) for a closed-loop -3 dB bandwidth bandwidth_hz.

    Ki/Kp = R/L cancels the motor pole, leaving the loop gain mu_v Kp / (L s (1 + tau_v s))
    and i/i_ref = wn²/(s² + s/tau_v + wn²), wn² = mu_v Kp/(L tau_v).  Its -3 dB frequency
    w solves 2 wn⁴ = (wn² - w²)² + (w/tau_v)², i.e. wn² = w sqrt(2 w² + 1/tau_v²) - w².
    """
    w = 2.0 * np.pi * np.asarray(bandwidth_hz, dtype=float)
    wn2 = w * np.sqrt(2.0 * w**2 + 1.0 / tau_v**2) - w**2
    Kp = wn2 * np.asarray(L) * tau_v / mu_v
    return Kp, Kp * np.asarray(R) / np.asarray(L)


@njit
def _linear_flow(lin, w, y, i_ref, omega, i_peak):
    """The common case of :meth:`CurrentLoop.step`, compiled: the inputs (i_ref clamped to
    +-i_peak, omega) into w, then y = [Phi Gamma; integral row; check rows] w per motor
    with the linear flow lin (n, rows, 6). If no check row (rows 4 on) exceeds 1 the step
    is linear throughout for every motor, and the new states (i, v, z) are written into
    w (y[:, 3] is then the integral of i over the step). Returns that."""
    n, rows, cols = lin.shape
    ok = True
    for k in range(n):
        w[k, 3] = min(max(i_ref[k], -i_peak[k]), i_peak[k])
        w[k, 4] = omega[k]
        for r in range(rows):
            acc = 0.0
            for c in range(cols):
                acc += lin[k, r, c] * w[k, c]
            y[k, r] = acc
            if r >= 4 and acc > 1.0:
                ok = False
    if ok:
        for k in range(n):
            w[k, 0], w[k, 1], w[k, 2] = y[k, 0], y[k, 1], y[k, 2]
    return ok


#: the actuator models of :func:`drive`: ideal (no electrical dynamics), the current loop
#: with its step-mean torque, the current loop with its end-of-step torque
IDEAL, MEAN, END = 0, 1, 2


@njit
def drive(mode, lin, w, y, i_ref, omega, i_peak, gain, tau):
    """One step dt of the actuators of n motors, compiled, the torques into tau: IDEAL:
    i = i_ref clamped to +-i_peak, tau = gain i (gain = Kt); MEAN, END: the current loop's
    linear flow (_linear_flow) and tau = gain times the integral of i over the step (MEAN,
    gain = Kt/dt: Kt times the step mean of i) or the end-of-step i (END, gain = Kt).
    State w, scratch y, flow lin: :class:`CurrentLoop`. Returns False, tau untouched, where
    a current loop saturates within the step (:meth:`Actuators.saturated_step` finishes it)."""
    n = w.shape[0]
    if mode == IDEAL:
        for k in range(n):
            w[k, 0] = min(max(i_ref[k], -i_peak[k]), i_peak[k])
            tau[k] = gain[k] * w[k, 0]
        return True
    if not _linear_flow(lin, w, y, i_ref, omega, i_peak):
        return False
    for k in range(n):
        tau[k] = gain[k] * (y[k, 3] if mode == MEAN else w[k, 0])
    return True


class Actuators:
    """What the loop (haptic_sim.cosim) uses of an actuator block of n motors: the state
    w (n, 6) with the current i and the amplifier voltage v in its first two columns,
    :meth:`kernel` (the arguments of :func:`drive` for steps of dt), :meth:`step`."""

    Kt: np.ndarray
    i_peak: np.ndarray
    w: np.ndarray

    def kernel(self, dt):
        """(mode, lin, w, y, i_peak, gain) of :func:`drive` for steps of dt [s]."""
        raise NotImplementedError

    def step(self, i_ref, omega, dt, out=None):
        """Advance all motors by dt [s] with i_ref [A] and omega [rad/s] held (ZOH); return
        the torques handed to the plant over the step [N·m], written into ``out`` if given
        (e.g. MuJoCo's ctrl), else into an array owned by the block and overwritten by the
        next call."""
        tau = self._tau if out is None else out
        mode, lin, w, y, i_peak, gain = self.kernel(dt)
        if not drive(mode, lin, w, y, i_ref, omega, i_peak, gain, tau):
            self.saturated_step(dt, tau)
        return tau

    def saturated_step(self, dt, tau):
        """The rest of a step that :func:`drive` found saturating (a current loop's)."""
        raise NotImplementedError

    @property
    def current(self):
        """Motor currents i [A] (copy)."""
        return self.w[:, 0].copy()

    @property
    def voltage(self):
        """Amplifier output voltages v [V] (copy)."""
        return self.w[:, 1].copy()


class IdealActuators(Actuators):
    """actuators.enabled = false: torque = Kt i_ref at once, i_ref clamped to +-i_peak (no
    electrical dynamics; the voltage is logged as zero)."""

    def __init__(self, motors):
        self.Kt = np.array([m.Kt for m in motors])
        self.i_peak = np.array([m.i_peak for m in motors])
        n = len(motors)
        self.w = np.zeros((n, 6))
        self._tau = np.zeros(n)
        self._none = (np.zeros((n, 0, 6)), np.zeros((n, 0)))

    def kernel(self, dt):
        return IDEAL, self._none[0], self.w, self._none[1], self.i_peak, self.Kt


#: the propagators of this process' current loops, {their matrices, dt: CurrentLoop._design}:
#: the matrix exponentials are the design's cost, which a sweep worker would otherwise pay
#: every run for the same motors and rates (a pure function of the key: the same numbers)
_PROPAGATORS: dict = {}
_PROPAGATORS_KEPT = 32


class CurrentLoop(Actuators):
    """Current loops of n motors, each with its own MotorParams, advanced exactly.

    State per motor x = (i, v, z): current, amplifier output voltage, PI integral term;
    inputs w = (i_ref, omega, v_sat), held over the step.  The loop is linear in each of
    two modes, x' = A x + B w, advanced exactly with expm([[A, B], [0, 0]] t) =
    [[Phi, Gamma], [0, I]] (cached per dt), augmented by the integral of i over the step
    (the row that gives the step-mean torque :meth:`step` returns):

    - linear, |mu_v u| <= v_bus: the equations above with sat(u) = u;
    - saturated, |mu_v u| > v_bus: the amplifier is driven by v_sat = sign(u) v_bus and
      the integrator is pulled back by (v_sat/mu_v - u)/T_t (back-calculation
      anti-windup, tracking time T_t, default Kp/Ki = L/R, the PI integral time).

    The vector field is continuous across |mu_v u| = v_bus (the back-calculation term
    vanishes there), so there is no chattering and a switching instant located to O(h²)
    costs O(h³) in the state.

    Saturation scheme per step: the linear solution over dt is accepted when |mu_v u| and
    |v| stay within v_bus at every point of a grid of spacing h = dt/ceil(dt/substep)
    (extra rows of the same cached matrix: one matmul); then the result is the exact
    linear solution.  Likewise the saturated solution is accepted for a motor that starts
    saturated and stays so, same sign, on the whole grid.  The other motors advance in
    dt/h exact sub-steps; a switch inside a sub-step is located by linear interpolation of
    |mu_v u| - v_bus and both parts are advanced exactly.  The amplifier output is clipped
    to the rails, which only removes interpolation residue.
    """

    def __init__(self, motors, bandwidth_hz=BANDWIDTH_HZ, Kp=None, Ki=None, T_t=None,
                 mu_v=MU_V, tau_v=TAU_V, substep=SUBSTEP, torque_output="mean"):
        if torque_output not in ("end", "mean"):
            raise ValueError(f"torque_output must be 'end' or 'mean', got {torque_output!r}")
        self.torque_output = torque_output
        self.motors = tuple(motors)
        self.n = n = len(self.motors)
        p = {f: np.array([getattr(m, f) for m in self.motors], dtype=float)
             for f in ("Kt", "Ke", "R", "L", "i_peak", "v_bus")}
        self.Kt, self.Ke, self.R, self.L = p["Kt"], p["Ke"], p["R"], p["L"]
        self.i_peak, self.v_bus = p["i_peak"], p["v_bus"]
        self._i_low = -self.i_peak
        Kp_d, Ki_d = design_pi(self.R, self.L, bandwidth_hz, mu_v, tau_v)
        self.Kp = np.broadcast_to(Kp_d if Kp is None else np.asarray(Kp, float), (n,)).copy()
        self.Ki = np.broadcast_to(Ki_d if Ki is None else np.asarray(Ki, float), (n,)).copy()
        with np.errstate(divide="ignore"):  # Ki = 0: no integrator, T_t = inf
            T_t = self.Kp / self.Ki if T_t is None else np.asarray(T_t, float)
        self.T_t = np.broadcast_to(T_t, (n,)).copy()
        self.mu_v, self.tau_v, self.substep = float(mu_v), float(tau_v), float(substep)

        Kp, Ki, T_t, tv = self.Kp, self.Ki, self.T_t, self.tau_v
        # Rows i, v, z; columns of A: i, v, z; columns of B: i_ref, omega, v_sat.
        self._A_lin = np.zeros((n, 3, 3))
        self._A_lin[:, 0, 0], self._A_lin[:, 0, 1] = -self.R / self.L, 1.0 / self.L
        self._A_lin[:, 1, 0], self._A_lin[:, 1, 1] = -mu_v * Kp / tv, -1.0 / tv
        self._A_lin[:, 1, 2] = mu_v / tv
        self._A_lin[:, 2, 0] = -Ki
        self._B_lin = np.zeros((n, 3, 3))
        self._B_lin[:, 0, 1] = -self.Ke / self.L
        self._B_lin[:, 1, 0], self._B_lin[:, 2, 0] = mu_v * Kp / tv, Ki
        self._A_sat = np.zeros((n, 3, 3))
        self._A_sat[:, 0] = self._A_lin[:, 0]
        self._A_sat[:, 1, 1] = -1.0 / tv
        self._A_sat[:, 2, 0], self._A_sat[:, 2, 2] = Kp / T_t - Ki, -1.0 / T_t
        self._B_sat = np.zeros((n, 3, 3))
        self._B_sat[:, 0, 1] = -self.Ke / self.L
        self._B_sat[:, 1, 2] = 1.0 / tv
        self._B_sat[:, 2, 0], self._B_sat[:, 2, 2] = Ki - Kp / T_t, 1.0 / (mu_v * T_t)
        # u = c . [x; w] = Kp (i_ref - i) + z
        self._c_u = np.zeros((n, 6))
        self._c_u[:, 0], self._c_u[:, 2], self._c_u[:, 3] = -Kp, 1.0, Kp

        self.w = np.zeros((n, 6))  # [i, v, z, i_ref, omega, v_sat]; v_sat: saturated flows only
        self._tau = np.zeros(n)
        self._cache = {}

    @staticmethod
    def _flow(A, B, t):
        """(k, 4, 6) matrices of the augmented exponential: rows 0-2 [Phi(t), Gamma(t)],
        row 3 the integral of i over [0, t] as a function of [x; w].  The integral is the
        seventh state q' = i of expm([[A, B, 0], [0, 0, 0], [e_i, 0, 0]] t) (Van Loan's
        block exponential), so it is exact with the flow it integrates."""
        M = np.zeros((A.shape[0], 7, 7))
        M[:, :3, :3], M[:, :3, 3:6] = A, B
        M[:, 6, 0] = 1.0
        return expm(M * t)[:, [0, 1, 2, 6], :6]

    def _checked_flow(self, A, B, dt, m, checks):
        """One (n, 4 + c (m + 1), 6) matrix: the flow [Phi, Gamma] over dt and its integral
        row (:meth:`_flow`), then the c check rows applied to the full 6x6 flow at
        t = j dt/m, j = 0..m (products of the exact flow over dt/m); also returns the
        flow (with its integral row) over dt/m."""
        flow_h = self._flow(A, B, dt / m)
        step_h = np.tile(np.eye(6), (self.n, 1, 1))
        step_h[:, :3] = flow_h[:, :3]
        flow_j = np.tile(np.eye(6), (self.n, 1, 1))
        rows = [self._flow(A, B, dt)]
        for _ in range(m + 1):
            rows.append(checks @ flow_j)
            flow_j = step_h @ flow_j
        return np.concatenate(rows, axis=1), flow_h

    def _propagators(self, dt):
        P = self._cache.get(dt)
        if P is None:
            if not dt > 0.0:
                raise ValueError("dt must be positive")
            key = (dt, self.substep, self.mu_v, self.torque_output,
                   *(a.tobytes() for a in (self._A_lin, self._B_lin, self._A_sat, self._B_sat, self._c_u, self.v_bus,
                                           self.Kt)))
            shared = _PROPAGATORS.get(key)
            if shared is None:
                if len(_PROPAGATORS) >= _PROPAGATORS_KEPT:
                    _PROPAGATORS.clear()
                shared = _PROPAGATORS[key] = self._design(dt)
            lin, sat, m, lin_h, sat_h, mode, gain = shared
            P = (lin, sat, m, lin_h, sat_h, np.empty(lin.shape[:2]), mode, gain)  # y: this block's own
            self._cache[dt] = P
        return P

    def _design(self, dt):
        """(lin, sat, m, lin_h, sat_h, mode, gain) for steps of dt: the propagators, read only
        (:data:`_PROPAGATORS` shares them between blocks of the same motors and loop)."""
        m = max(1, int(np.ceil(dt / self.substep - 1e-9)))
        q = (self.mu_v / self.v_bus)[:, None, None] * self._c_u[:, None, :]  # mu_v u / v_bus
        v = np.zeros((self.n, 1, 6))
        v[:, 0, 1] = 1.0 / self.v_bus
        lin, lin_h = self._checked_flow(self._A_lin, self._B_lin, dt, m, np.concatenate([q, -q, v, -v], axis=1))
        sat, sat_h = self._checked_flow(self._A_sat, self._B_sat, dt, m, q)
        mode, gain = (MEAN, self.Kt / dt) if self.torque_output == "mean" else (END, self.Kt)
        return np.ascontiguousarray(lin), sat, m, lin_h, sat_h, mode, gain

    def kernel(self, dt):
        """The arguments of :func:`drive` for steps of dt [s] (the propagators computed and
        cached on the first call: the matrix exponentials cost milliseconds, which should
        not land inside a run). :meth:`step` with them returns the step-mean torques
        Kt (1/dt) int i dt [N·m] (torque_output "mean", the default: the torque that, held
        over the physics step, delivers the same impulse as the current loop's continuous
        output, exactly, so no O(dt) lead or lag from sampling it), or the end-of-step
        torques Kt i ("end": a plant that holds them over the next step gets them dt/2
        early, an O(dt) lead; kept for comparison). :attr:`current` is the end-of-step current."""
        lin, _, _, _, _, y, mode, gain = self._propagators(dt)
        return mode, lin, self.w, y, self.i_peak, gain

    def saturated_step(self, dt, tau):
        """The rest of a step that :func:`drive` found saturating (its inputs in w, its
        linear flow in y): the motors that stayed linear take it, the others advance in
        the saturated mode or in sub-steps (class docstring); the torques into tau."""
        lin, sat, m, lin_h, sat_h, y, mode, gain = self._propagators(dt)
        w = self.w
        q = y[:, 3].copy()  # the integral of i over the step
        bad = y[:, 4:].max(axis=1) > 1.0
        w[~bad, :3] = y[~bad, :3]
        k = np.flatnonzero(bad)
        wk = w[k]
        sat0, _ = self._mode(k, wk)
        # Saturated all step long (same sign at every grid point): exact too.
        out_s = np.matmul(sat[k], wk[:, :, None])[:, :, 0]
        stays = sat0 & ((np.sign(wk[:, 5])[:, None] * out_s[:, 4:]).min(axis=1) > 1.0)
        wk[stays, :3] = out_s[stays, :3]
        q[k[stays]] = out_s[stays, 3]
        w[k] = wk
        if not stays.all():
            moving = k[~stays]
            q[moving] = self._substeps(moving, m, dt / m, lin_h, sat_h)
        np.multiply(gain, q if mode == MEAN else w[:, 0], out=tau)

    def _mode(self, k, w):
        """For motors k in state w: saturation margin g = |mu_v u| - v_bus, mode g > 0, and
        the saturated amplifier drive v_sat = sign(u) v_bus written into w."""
        u = np.einsum("ij,ij->i", self._c_u[k], w)
        g = np.abs(self.mu_v * u) - self.v_bus[k]
        w[:, 5] = np.sign(u) * self.v_bus[k]  # read by the saturated flow only
        return g > 0.0, g

    def _advance(self, k, sat, t, w):
        """Advance motors k (modes sat, durations t) exactly, computing the exponentials;
        returns the integrals of i over t."""
        A = np.where(sat[:, None, None], self._A_sat[k], self._A_lin[k])
        B = np.where(sat[:, None, None], self._B_sat[k], self._B_lin[k])
        y = np.matmul(self._flow(A, B, t[:, None, None]), w[:, :, None])[:, :, 0]
        w[:, :3] = y[:, :3]
        return y[:, 3]

    def _substeps(self, k, m, h, lin_h, sat_h):
        """Advance motors k by m exact sub-steps of length h.  A mode switch inside a
        sub-step is located by linear interpolation of the margin g between its ends, and
        both parts are advanced exactly, so the switching instant is accurate to O(h²).
        Returns the integrals of i over the m sub-steps."""
        wk = self.w[k]
        q = np.zeros(len(k))
        for _ in range(m):
            sat0, g0 = self._mode(k, wk)
            start = wk.copy()
            flow = np.where(sat0[:, None, None], sat_h[k], lin_h[k])
            y = np.matmul(flow, wk[:, :, None])[:, :, 0]
            wk[:, :3] = y[:, :3]
            q_h = y[:, 3]
            sat1, g1 = self._mode(k, wk)
            sw = np.flatnonzero(sat0 != sat1)
            if sw.size:
                theta = g0[sw] / (g0[sw] - g1[sw])
                part = start[sw]
                q_sw = self._advance(k[sw], sat0[sw], theta * h, part)
                part[:, 5] = wk[sw, 5]  # drive sign after an entry into saturation
                q_sw = q_sw + self._advance(k[sw], sat1[sw], (1.0 - theta) * h, part)
                wk[sw] = part
                q_h[sw] = q_sw
            q += q_h
            np.clip(wk[:, 1], -self.v_bus[k], self.v_bus[k], out=wk[:, 1])  # output stage rails
        self.w[k] = wk
        return q

    def reset(self, i0=None, omega0=None):
        """Zero state, or the steady state for a constant i_ref = i0 and speed omega0:
        i = i0, v = R i0 + Ke omega0, z = v / mu_v."""
        i0 = np.zeros(self.n) if i0 is None else np.broadcast_to(i0, (self.n,))
        omega0 = np.zeros(self.n) if omega0 is None else np.broadcast_to(omega0, (self.n,))
        v0 = self.R * i0 + self.Ke * omega0
        if np.any(np.abs(i0) > self.i_peak) or np.any(np.abs(v0) > self.v_bus):
            raise ValueError("no steady state: |i0| > i_peak or |R i0 + Ke omega0| > v_bus")
        self.w[:] = 0.0
        self.w[:, 0], self.w[:, 1], self.w[:, 2] = i0, v0, v0 / self.mu_v

    def state_space(self, k):
        """(A, B, C) of motor k without saturation: x' = A x + B [i_ref, omega], i = C x,
        x = (i, v, z), the equations of the class docstring (back-EMF included)."""
        return self._A_lin[k].copy(), self._B_lin[k][:, :2].copy(), np.array([[1.0, 0.0, 0.0]])

    def closed_loop_tf(self, k):
        """(num, den) of i/i_ref for motor k at omega = 0, without saturation:
        mu_v (Kp s + Ki) / (s (1 + tau_v s)(R + L s) + mu_v (Kp s + Ki))."""
        num = self.mu_v * np.array([self.Kp[k], self.Ki[k]])
        den = np.polymul([self.tau_v, 1.0, 0.0], [self.L[k], self.R[k]])
        den[2:] += num
        return num, den
