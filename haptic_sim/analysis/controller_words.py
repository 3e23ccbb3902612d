"""The impedance controller's sample (controllers/impedance.py, eq. 8.2) linearised over its
state words, whatever blocks of eq. 8.2 are switched on.

One sample, ``estimate`` then ``sample_kernel`` from F_d, maps the controller's state words
w (the record STATE, then the parts) and the readings to the next words:

    (w, theta_mot, F_m, F_d) -> w+,   i_ref, P, v among the words of w+.

The map is differentiated by central differences about the run's own words at the
operating point, one column per float word of w and per reading (:func:`jacobian`). The
states are then chosen from the map itself (a structural selection, :func:`states`):

- a word is *read* where its column has an entry off its own diagonal (a word the sample
  overwrites before it reads it has a zero column: a scratch array, a filter's input row,
  the estimate, the dynamics terms);
- a word is *written* where its row has an entry off its own diagonal (a gain, a filter's
  matrix, an untouched slot of a buffer keep their row e_i: parameters, not states);
- the states are the words read and written, kept where the readings reach them and they
  reach i_ref, P or v through the map's entries (structural controllability and
  observability: a block whose output the point masks, such as the acceleration spectrum
  behind a saturated s_0, has no path to the outputs and drops out);
- states with the same rows, equal at the point, are lumped into one (exact lumping: the
  acceleration filter of eq. 8.30 runs on the same q as the velocity filter and carries
  the same states; their difference is an uncontrollable mode of the filter's poles).

A structural selection rather than a numerical minimal realisation: every state kept is a
named word of a block (:func:`block_of` names it), and no tolerance decides which lightly
damped mode survives. The LTI blocks enter exactly (their rows are the DiscreteLTI
matrices); the kinematics, the dynamics terms, the observer's model torques and tau_n to
the differences' error (tau_n's s_0, where it is not saturated, carries the round-off of
the ICT's closed-form eigenvalues on the z axis: entries below COLUMN_TOL of their column's
largest are not asked to converge).

Not differentiable, and checked at the point (:func:`check_clamp`, :func:`check_smooth`):
- the current clamp, refused where a reference is at or beyond it (the sample is
  differentiated with it switched off: its derivative inside);
- tau_n's saturation of s_0 at qdd0_max, refused at its corner and linear held deep on one
  side (the saturated s_0 is a constant there: with the default gains the self-motion runs
  at its capped rate for seconds, so this is where tau_n is);
- tau_n's range keeping, refused within a band of an end of a range;
- the spectrum: its window index (an integer) is not differentiated, and a point where its
  centroid reaches i_ref (its circular buffer and its refresh make the sample's map depend
  on the sample's index) is refused.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from haptic_sim import signals as S
from haptic_sim.config.scenario import ScenarioError
from haptic_sim.controllers import impedance as imp
from haptic_sim.controllers.estimator import estimate
from haptic_sim.controllers.internal_motion import GAINS, InternalMotionControl
from haptic_sim.devices.haptic_interface import kernels as kern

#: central-difference step, relative to max(1, |x|) [word units], and the agreement asked of
#: the differences at h and h/2: relative to each entry, to the column's largest entry, and
#: the round-off floor ROUND max(1, |w+|) / h of each entry
H, RTOL, COLUMN_TOL, ROUND = 1e-6, 1e-5, 1e-5, 1e-10
#: the factor a column's step shrinks by when its differences disagree, and how often
SHRINK, TRIES = 8.0, 8
#: a clamp or saturation is refused within this fraction of its corner
CORNER_MARGIN = 1e-3
#: the words that are not differentiated: the record's integer and switch fields (the parts'
#: table of offsets and shapes, the terms' switches, the clamp's and the balance's flags) and
#: the spectrum's window index
DISCRETE_FIELDS = ("parts", "switches", "clamp", "dob_aligned")
DISCRETE_PARTS = (imp.SP_K,)
#: the index of each of tau_n's gains in its gain vector (the record's im_gv)
GAIN_INDEX = {name: i for i, name in enumerate(GAINS)}


def word_names(words: np.ndarray) -> list[str]:
    """The name of every word: ``field[i,j]`` of the record, ``part[i,j,k]`` of the parts."""
    names = []
    for f in imp.STATE.names:
        shape = imp.STATE.fields[f][0].shape
        names += [f] if shape == () else [f"{f}[{','.join(map(str, i))}]" for i in np.ndindex(shape)]
    rec = words[:imp.RECORD_WORDS].view(imp.STATE)[0]
    for i, p in enumerate(imp.PARTS):
        shape = tuple(int(d) for d in rec["parts"][i][1:])
        names += [f"{p}[{','.join(map(str, j))}]" for j in np.ndindex(shape)]
    return names


def block_of(name: str) -> str:
    """The block of eq. 8.2 (or the estimator) that owns a word, by its field's name."""
    field = name.split("[")[0]
    for prefix, block in (("deriv_", "velocity filter (eq. 8.30)"), ("accel_", "acceleration filter (eq. 8.30)"),
                          ("pid_", "impedance PID (eq. 8.3)"), ("dob_", "observer filter Q (eq. 8.4-8.5)"),
                          ("align_", "observer's aligned balance F(s)"), ("tau_prev", "observer's held torque"),
                          ("sp_", "acceleration spectrum (eq. 4.67-4.70)"), ("im_", "internal motion (eq. 8.27)")):
        if field.startswith(prefix):
            return block
    return field


def _discrete_words(words) -> np.ndarray:
    """Indices of the words of DISCRETE_FIELDS and DISCRETE_PARTS."""
    rec = words[:imp.RECORD_WORDS].view(imp.STATE)[0]
    out = []
    for f in DISCRETE_FIELDS:
        o = imp.STATE.fields[f][1] // 8
        out += range(o, o + max(1, int(np.prod(imp.STATE.fields[f][0].shape))))
    for i in DISCRETE_PARTS:
        o, d0, d1, d2 = (int(v) for v in rec["parts"][i])
        out += range(o, o + d0 * d1 * d2)
    return np.array(out, dtype=int)


def sampler(op, clamped: bool = True):
    """The sample as a function of (words, theta_mot, F_m, F_d) -> words+ on copies, and the
    point: the run's words (``clamped`` False: the current clamp switched off), the unquantised
    motor angles, F_m = -F_op, and F_d at the estimate."""
    cs = op.controller.compiled()
    words0, c, variant = cs.words.copy(), cs.c, cs.variant
    if not clamped:
        words0[:imp.RECORD_WORDS].view(imp.STATE)[0]["clamp"] = 0.0

    def sample(w, theta, F_m, F_d=None):
        w = w.copy()
        s = w[:imp.RECORD_WORDS].view(imp.STATE)[0]
        if estimate(s, c, theta, variant[0]) != kern.OK:
            raise ScenarioError("--at: the estimate fails at the operating point (no assembly)")
        s["F_d"] = op.environment.desired_force(s["P"].copy(), s["v"].copy()) if F_d is None else F_d
        st = imp.sample_kernel(imp.TERMS_ONLY, w, c, theta, F_m, *variant)
        if st != kern.OK:
            raise ScenarioError(f"--at: the controller's sample fails at the operating point (code {st})")
        return w

    theta0 = np.asarray(op.data.qpos[op.plant.motor_joints.qpos_adr] * op.plant.motor_joints.scale, float)
    F_m0 = -np.asarray(op.F_op, float)
    F_d0 = sample(words0, theta0, F_m0)[:imp.RECORD_WORDS].view(imp.STATE)[0]["F_d"].copy()
    return sample, words0, theta0, F_m0, F_d0


@dataclass(frozen=True)
class WordJacobian:
    """d w+ / d (w, theta_mot, F_m, F_d), sparse (n_w x (n_w + 10)), the words at the point
    before and after the sample."""

    J: sp.csc_matrix
    w0: np.ndarray
    w1: np.ndarray
    n_mot: int
    rough: tuple[int, ...] = ()  #: columns whose differences did not agree (refused if a state's or a reading's)


def central_differences(f, x0: np.ndarray, skip=()) -> tuple[sp.csc_matrix, tuple[int, ...]]:
    """d f / d x at x0 by central differences, column by column (the columns in ``skip`` left
    zero), and the columns whose differences did not agree. A column's step starts at
    H max(1, |x_j|) and shrinks by SHRINK until the differences at h and h/2 agree (RTOL per
    entry, COLUMN_TOL of the column's largest, the round-off floor ROUND max(1, |f|) / h)."""
    skip = set(skip)

    def diff(j, h):
        plus, minus = x0.copy(), x0.copy()
        plus[j] += h
        minus[j] -= h
        return (f(plus) - f(minus)) / (2 * h)

    f0 = f(x0)
    floor = ROUND * np.maximum(1.0, np.abs(f0))
    rows, cols, vals, rough = [np.zeros(0, int)], [np.zeros(0, int)], [np.zeros(0)], []
    for j in range(x0.size):
        if j in skip:
            continue
        h = H * max(1.0, abs(x0[j]))
        coarse = diff(j, h)
        for _ in range(TRIES):
            fine = diff(j, h / 2)
            if np.all(np.abs(coarse - fine) <= RTOL * np.abs(fine) + COLUMN_TOL * np.abs(fine).max() + floor / h):
                break
            h /= SHRINK
            coarse = diff(j, h)
        else:
            rough.append(j)
        nz = np.flatnonzero(fine)
        rows.append(nz)
        cols.append(np.full(nz.size, j))
        vals.append(fine[nz])
    J = sp.csc_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(f0.size, x0.size))
    return J, tuple(rough)


def jacobian(op) -> WordJacobian:
    """The sample's map differentiated by central differences, column by column (the words of
    DISCRETE_FIELDS and DISCRETE_PARTS left out: their columns are zero). A column's step
    starts at H max(1, |x|) and shrinks until the differences at h and h/2 agree: a state
    whose word is small but whose output gain is large (a filter's canonical states) would
    otherwise drive the sample through its saturations. A column that never agrees is kept as
    ``rough`` (refused by :func:`check_smooth` where it is a state's or a reading's). The
    current clamp is switched off: it is checked off its corner at the point
    (:func:`check_clamp`), where its derivative is the identity."""
    sample, w0, theta0, F_m0, F_d0 = sampler(op, clamped=False)
    n_w, n_mot = w0.size, theta0.size
    u0 = np.concatenate([theta0, F_m0, F_d0])
    x0 = np.concatenate([w0, u0])
    skip = set(_discrete_words(w0).tolist())

    def f(x):
        return sample(x[:n_w], x[n_w:n_w + n_mot], x[n_w + n_mot:n_w + n_mot + 3], x[n_w + n_mot + 3:])

    J, rough = central_differences(f, x0, skip)
    return WordJacobian(J, w0, f(x0), n_mot, tuple(rough))


def output_words(w0) -> np.ndarray:
    """The indices of i_ref (4), P (3) and v (3) among the words."""
    offsets = {f: imp.STATE.fields[f][1] // 8 for f in ("i_ref", "P", "v")}
    return np.concatenate([offsets["i_ref"] + np.arange(4), offsets["P"] + np.arange(3), offsets["v"] + np.arange(3)])


def states(wj: WordJacobian) -> np.ndarray:
    """The state words (module docstring): read, written, reached from the readings and
    reaching the outputs; in the order of the words."""
    J, n_w = wj.J, wj.w0.size
    A = J[:, :n_w].tocoo()
    off = A.row != A.col
    diag = np.ones(n_w)  # a word with no diagonal entry neither reads nor writes itself
    diag[A.row[~off]] = A.data[~off]
    not_unit = np.abs(diag - 1.0) > 1e-6  # x+ = a x with a != 1 reads and writes x
    read = np.zeros(n_w, bool)
    read[A.col[off]] = True
    written = np.zeros(n_w, bool)
    written[A.row[off]] = True
    Bu = J[:, n_w:].tocoo()
    written[Bu.row] = True
    cand = (read & written) | not_unit
    cand[output_words(wj.w0)] = False
    graph = sp.csr_matrix((np.ones(off.sum()), (A.row[off], A.col[off])), shape=(n_w, n_w))  # i <- j
    reach = _closure(graph, np.unique(Bu.row), cand)
    observe = _closure(graph.T.tocsr(), output_words(wj.w0), cand)
    return np.flatnonzero(cand & reach & observe)


def _closure(graph: sp.csr_matrix, start, allowed) -> np.ndarray:
    """The nodes reached from ``start`` along graph's edges (row <- column read as column ->
    row for graph, its transpose for the reverse), passing through allowed nodes only."""
    seen = np.zeros(graph.shape[0], bool)
    front = np.asarray(start, dtype=int)
    seen[front] = True
    G = graph.tocsc()
    while front.size:
        nxt = np.unique(G[:, front].tocoo().row)
        nxt = nxt[~seen[nxt]]
        seen[nxt] = True
        front = nxt[allowed[nxt]]
    return seen


def lump(A: np.ndarray, B: np.ndarray, x0: np.ndarray) -> np.ndarray:
    """The classes of exactly lumpable states (module docstring): equal at the point, the same
    input rows, the same row sums over every class (partition refinement); a class label per
    state, each class labelled by its first state."""
    key = [_digits(np.concatenate([[x0[i]], B[i]]), 12) for i in range(len(x0))]
    labels = _relabel(key)
    while True:
        sums = np.zeros((len(x0), labels.max() + 1))
        np.add.at(sums.T, labels, A.T)
        new = _relabel([(labels[i], *_digits(sums[i], 10)) for i in range(len(x0))])
        if np.array_equal(new, labels):
            return labels
        labels = new


def _digits(values, n: int) -> tuple:
    """values to n significant digits (equal to the differences' error compare equal)."""
    return tuple(float(f"{v:.{n}g}") for v in values)


def _relabel(keys) -> np.ndarray:
    """Each key's class, numbered by first appearance."""
    first, out = {}, np.empty(len(keys), int)
    for i, k in enumerate(keys):
        out[i] = first.setdefault(k, len(first))
    return out


def check_clamp(op) -> None:
    """Refuse a point where a current reference is at or beyond its clamp (ScenarioError
    naming --at and the motor's field)."""
    sample, w0, theta0, F_m0, F_d0 = sampler(op)
    rec = sample(w0, theta0, F_m0, F_d0)[:imp.RECORD_WORDS].view(imp.STATE)[0]
    if rec["clamp"] == 0.0:
        return
    for k, (tau, Kt, i_max) in enumerate(zip(rec["tau"], rec["Kt"], rec["i_max"])):
        if abs(tau / Kt) >= i_max * (1.0 - CORNER_MARGIN):
            motor = "kollmorgen_1514" if k == 3 else "kollmorgen_1214"
            raise ScenarioError(f"--at: a current reference is at its clamp at the operating point (motor {k + 1}, "
                                f"actuators.{motor}.i_peak); the loop is not linear there (give a time when the "
                                "currents are inside their limits)")


def check_smooth(op, wj: WordJacobian, kept_names) -> None:
    """Refuse the linearisation at a corner of a clamp or saturation (module docstring), or
    where the spectrum's words are states; ScenarioError naming the field."""
    names = word_names(wj.w0)
    bad = [j for j in wj.rough if j >= wj.w0.size or names[j] in kept_names]
    if bad:
        j = bad[0]
        what = names[j] if j < wj.w0.size else f"reading {j - wj.w0.size} (theta_mot, F_m, F_d)"
        raise ScenarioError(f"--at: the controller's sample is not differentiable in {what} at the operating "
                            "point (its central differences do not converge; give --at another time)")
    rec1 = wj.w1[:imp.RECORD_WORDS].view(imp.STATE)[0]
    if any(n.startswith("sp_") for n in kept_names):
        raise ScenarioError("controller.internal_motion_params.G1: the acceleration spectrum's centroid reaches "
                            "tau_n at the operating point (s_0 below qdd0_max, G1 from the spectrum); its "
                            "circular window is not an LTI state: give G1 a fixed value to linearise")
    spec = op.scenario.controller
    if not spec.internal_motion:
        return
    field = "controller.internal_motion_params"
    gv = rec1["im_gv"]
    s_free = free_s0(op)
    if abs(abs(s_free) / gv[GAIN_INDEX["qdd0_max"]] - 1.0) < CORNER_MARGIN:
        raise ScenarioError(f"{field}.qdd0_max: tau_n's s_0 is at its saturation's corner at the operating point "
                            "(not linearisable there; give --at another time)")
    if abs(s_free) < gv[GAIN_INDEX["qdd0_max"]]:  # unsaturated: the range keeping shapes s_0
        q = rec1["q"]
        for j in range(4):
            key = "theta_m" if j == 3 else "theta_1"
            lo, hi = gv[GAIN_INDEX[f"{key}_lo"]], gv[GAIN_INDEX[f"{key}_hi"]]
            band = gv[GAIN_INDEX["range_band" if j == 3 else "theta_1_band"]]
            if min(q[j] - lo, hi - q[j]) < band * (1.0 + CORNER_MARGIN):
                raise ScenarioError(f"{field}.{key}_range: joint {j + 1} is within the band of an end of its "
                                    "range at the operating point, where the range keeping of s_0 is not smooth "
                                    "(give --at another time)")


def free_s0(op) -> float:
    """s_0 of the sample at the point with its saturation lifted (qdd0_max infinite)."""
    sample, w0, theta0, F_m0, F_d0 = sampler(op)
    w = w0.copy()
    rec = w[:imp.RECORD_WORDS].view(imp.STATE)[0]
    rec["im_gv"][GAIN_INDEX["qdd0_max"]] = np.inf
    out = sample(w, theta0, F_m0, F_d0)[:imp.RECORD_WORDS].view(imp.STATE)[0]
    return float(out["im_sig"][InternalMotionControl.signal_names.index(S.QDD0_M.column())])


@dataclass(frozen=True)
class ControllerMap:
    """The controller's sample linearised: rows (x_v+, x_p+, i_ref, P, v), columns (x_v, x_p,
    theta_mot, F_m, F_d); the operating point's F_d0, P0, v0."""

    M: np.ndarray
    n_v: int  #: velocity-filter states
    n_p: int  #: PID states
    n_mot: int
    F_d0: np.ndarray
    P0: np.ndarray
    v0: np.ndarray
    n_e: int = 0  #: the other blocks' states (after x_p)
    state_names: tuple[str, ...] = ()  #: the state words' names (word_names)


def controller_map(op):
    """The sample linearised at the operating point over its states (module docstring), as
    the impedance loop's :class:`ControllerMap`: the states ordered velocity
    filter, PID, then the other blocks' in the order of the words; each lumped class by its
    first state."""
    check_clamp(op)
    wj = jacobian(op)
    names = word_names(wj.w0)
    idx = states(wj)
    check_smooth(op, wj, [names[i] for i in idx])
    n_w, J = wj.w0.size, wj.J
    out = output_words(wj.w0)
    A_full = J[idx][:, idx].toarray()
    labels = lump(A_full, J[idx][:, n_w:].toarray(), wj.w0[idx])
    reps = np.array([np.flatnonzero(labels == k)[0] for k in range(labels.max() + 1)])
    group = lambda prefix: [k for k, r in enumerate(reps) if names[idx[r]].startswith(prefix)]
    v, p = group("deriv_z"), group("pid_z")
    order = v + p + [k for k in range(len(reps)) if k not in v and k not in p]
    members = np.zeros((len(idx), len(reps)))  # lumped state k -> its members
    members[np.arange(len(idx)), labels] = 1.0
    members = members[:, order]
    R = idx[reps[order]]  # the representatives' words
    top = np.hstack([J[R][:, idx].toarray() @ members, J[R][:, n_w:].toarray()])
    bottom = np.hstack([J[out][:, idx].toarray() @ members, J[out][:, n_w:].toarray()])
    rec1 = wj.w1[:imp.RECORD_WORDS].view(imp.STATE)[0]
    return ControllerMap(np.vstack([top, bottom]), len(v), len(p), wj.n_mot, rec1["F_d"].copy(), rec1["P"].copy(),
                         rec1["v"].copy(), n_e=len(order) - len(v) - len(p),
                         state_names=tuple(names[i] for i in R))
