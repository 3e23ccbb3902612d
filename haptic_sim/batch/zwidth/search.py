"""``haptic-sim zwidth``: the Z-width of a device, the range of virtual-wall stiffness K and
damping B it renders stably (Colgate and Brown 1994, "Factors affecting the Z-width of a
haptic display", Proc. IEEE ICRA, 3205-3210).

The scenario must have a wall environment (``environment: {type: wall, ...}``, see
:class:`haptic_sim.engine.environments.Wall`); ``axis`` replaces its normal. Its device should
start at rest on the wall surface with a constant load pressing it in (the operator's
hand held inside the wall, or the weight of the 1-DOF rig's carriage): each run is then
the response of the contact to a step load.

1. Grid: every K of a geometric grid times every B (B = 0 always included), one run each,
   classified by :func:`classify`.
2. Boundary: per B, the first loss of stability going up in K is bracketed between the
   highest stable K below the lowest unstable one (the bracket is widened by factors of 2
   beyond the grid when the grid has no stable or no unstable point) and refined by
   geometric bisection until K_unstable / K_stable - 1 <= rel_tol; K_max is their
   geometric mean. The runs of one round (one per B) are independent and run on the
   sweep's process pool (haptic_sim.batch.sweep.ProcessPoolBackend).
3. ``DIR/zwidth.json`` (the boundary, the grid, the device's apparent mass and damping
   along the axis, the sample period, the loop delay beyond the ZOH, the criterion and,
   for the 1-DOF rig with the virtual_wall controller, the theory of
   haptic_sim/batch/zwidth/theory.py) and ``DIR/zwidth.png``, both written atomically.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from haptic_sim import signals as S
from haptic_sim.outputs.files import atomic_output, write_json_atomic
from haptic_sim.config.base import InputError
from haptic_sim.config.scenario import apply_overrides, load_scenario, validate_scenario

CRITERION = {
    "name": "contact oscillation decays, without bouncing",
    "text": ("s = n . (P - point) is the true penetration of the knob into the wall (P logged at every "
             "controller sample; s < 0 inside) and v_n its rate by differences of consecutive samples. Contact "
             "starts at the first sample with s < 0; the first window follows it, the last window ends the run. "
             "A (K, B) is stable when the run did not diverge, the knob stays inside the wall at every sample "
             "after the first window (no bouncing: the step load keeps it pressed in, so leaving the wall means "
             "an oscillation larger than the initial transient) and the peak-to-peak amplitude of v_n over the "
             "last window is smaller than over the first window (the contact oscillation decays). Otherwise it is "
             "unstable: growing or sustained oscillation, a bouncing limit cycle, or divergence. The velocity, "
             "not s, is measured so that a slow drift of the penetration does not count as oscillation. For a "
             "linear loop the ratio is exp(sigma D), sigma the growth rate of the least damped mode and D the "
             "time between the windows, so the test is sigma < 0: the asymptotic stability the eigenvalue "
             "analysis of the sampled loop decides."),
    "stable_if": ("status ok and s < 0 after the first window and "
                  "growth = p2p(v_n, last window) / p2p(v_n, first window) < 1"),
}


class ZWidthError(InputError):
    """Bad zwidth input: the CLI prints it and exits 2."""


@dataclass(frozen=True)
class ZWidthSpec:
    """What to sweep: the B values [N·s/m], the K grid [N/m], the bisection tolerance."""

    B: tuple[float, ...] = (0.0,)
    K_min: float = 500.0
    K_max: float = 20000.0
    K_points: int = 6
    rel_tol: float = 0.005
    window_s: float | None = None  #: None: a sixth of the scenario's duration
    axis: str | None = None  #: "x", "y", "z": the wall normal; None: the scenario's

    def __post_init__(self):
        if any(not (b >= 0.0 and math.isfinite(b)) for b in self.B):
            raise ZWidthError(f"--B {list(self.B)}: the wall damping values must be finite and >= 0 N s/m")
        if not (0.0 < self.K_min < self.K_max and math.isfinite(self.K_max)):
            raise ZWidthError(f"--K-range {self.K_min:g},{self.K_max:g}: give 0 < LOW < HIGH in N/m")
        if not 2 <= self.K_points <= 200:
            raise ZWidthError(f"--K-points {self.K_points}: give 2 to 200 grid stiffnesses")
        if len(self.B) > 50:
            raise ZWidthError(f"--B: {len(self.B)} values; give at most 50")
        if not 1e-6 <= self.rel_tol < 1.0:  # below 1e-6 the bisection outlasts any use (and float64)
            raise ZWidthError(f"--rel-tol {self.rel_tol:g}: give a relative bracket width in [1e-6, 1), e.g. 0.005")
        if self.window_s is not None and not (self.window_s > 0.0 and math.isfinite(self.window_s)):
            raise ZWidthError(f"--window {self.window_s:g}: give a window length > 0 s")
        if self.axis is not None and self.axis not in ("x", "y", "z"):
            raise ZWidthError(f"--axis {self.axis!r}: give x, y or z")

    @property
    def B_values(self) -> list[float]:
        """The B values, sorted, with B = 0 included."""
        return sorted(set(float(b) for b in self.B) | {0.0})

    def K_grid(self) -> list[float]:
        return [float(k) for k in np.geomspace(self.K_min, self.K_max, self.K_points)]


# ----------------------------------------------------------------------------- one run
def classify(log, point, normal, window_s: float, status: str = "ok", reason: str = "") -> dict:
    """The criterion of :data:`CRITERION` on one run's log: {"stable", "growth",
    "samples_out_of_wall", "status", "reason"}. Raises ZWidthError when the knob never touches the wall or the run is too
    short for two windows after contact."""
    if status != "ok":
        return {"stable": False, "growth": None, "samples_out_of_wall": None, "status": status, "reason": reason}
    t = log.column(S.T.column())
    P = np.stack([log.column(c) for c in S.P.columns()], axis=1)
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    s = (P - np.asarray(point, float)) @ n
    inside = np.flatnonzero(s < 0.0)
    if inside.size == 0:
        raise ZWidthError("the knob never entered the wall: start the device on the wall surface (environment.point: "
                          "null) with a load pressing it in (the operator's hand inside the wall, or gravity)")
    v = np.diff(s) / np.diff(t)
    tv = t[1:]
    t_c = t[inside[0]]
    if t[-1] - t_c < 2.0 * window_s:
        raise ZWidthError(f"duration: {t[-1] - t_c:.3g} s of contact is shorter than two windows of {window_s:g} s; "
                          "lengthen the scenario (duration) or shorten --window")
    first = v[(tv > t_c) & (tv <= t_c + window_s)]
    last = v[tv > t[-1] - window_s]
    growth = float(np.ptp(last) / np.ptp(first)) if np.ptp(first) > 0 else math.inf
    out = int(np.count_nonzero(s[t > t_c + window_s] >= 0.0))
    return {"stable": bool(growth < 1.0 and out == 0), "growth": growth, "samples_out_of_wall": out,
            "status": status, "reason": reason}


def run_point(task: dict) -> dict:
    """One (K, B): simulate the task's resolved scenario and classify it (a pool task)."""
    from haptic_sim.cosim import simulate

    scn = validate_scenario(task["scenario"], f"zwidth run {task['run_id']}")
    res = simulate(scn)
    if task.get("rrd_dir"):
        from haptic_sim.engine.motors import ratings_of
        from haptic_sim.outputs.recording import write_rrd

        folder = Path(task["rrd_dir"]) / task["run_id"]
        folder.mkdir(parents=True, exist_ok=True)
        write_rrd(folder / "run.rrd", res.model, res.log, recording_name=f"{scn.name} {task['run_id']}",
                  ratings=ratings_of(res.motors))
    env = scn.environment
    point = res.log.data[0, [res.log.index[c] for c in S.P.columns()]] if env.point is None else env.point
    out = classify(res.log, point, env.normal, task["window_s"], res.status, res.reason)
    return {"run_id": task["run_id"], "values": task["values"], **task["values"], **out}


# ----------------------------------------------------------------------------- theory
def one_dof_theory(scn, pl, B_values, m: float, b: float) -> dict | None:
    """The sampled-wall theory (haptic_sim/batch/zwidth/theory.py) for the 1-DOF rig rendering the
    wall with the virtual_wall controller; None for other set-ups."""
    from haptic_sim.batch.zwidth import theory as th
    from haptic_sim.cosim import build_actuators

    if scn.device.type != "one_dof" or scn.controller.type != "virtual_wall":
        return None
    T, delay = scn.rates.Tc, loop_delay(scn)
    ideal = th.SampledWall(m, b, T, delay)
    loop = None
    if scn.actuators.enabled:  # the current loop in force units: i_ref = F r / K_t, omega = v / r, F = K_t i / r
        cl, r, Kt = build_actuators(scn, pl), pl.params.capstan_radius_m, pl.motors[0].Kt
        A, Bw, C = cl.state_space(0)
        loop = th.SampledWall(m, b, T, delay, th.Actuator(A, Bw[:, :1] * (r / Kt), Bw[:, 1:] / r, C * (Kt / r)))

    def row(B):
        out = {"B": B, "K_max_exact": th.k_max_exact(ideal, B), **th.closed_form_bounds(b, T, B, delay)}
        if loop is not None:
            out["K_max_exact_with_current_loop"] = th.k_max_exact(loop, B)
        return out

    return {"model": "m x'' + b x' = F, F_k = -K x_k - B (x_k - x_{k-1})/T through a ZOH, delayed by delay_s; "
                     "with_current_loop: F through the motor's current loop (CurrentLoop.state_space, back-EMF "
                     "included)",
            "references": ["Colgate & Schenkel 1997 (passivity)", "Gil, Avello, Rubio & Florez 2004 (stability)",
                           "Gil, Sanchez, Hulin, Preusche & Hirzinger 2009 (delay)"],
            "boundary": [row(B) for B in B_values],
            "curve": [row(float(B)) for B in np.linspace(0.0, max(B_values), 41 if max(B_values) > 0 else 1)]}


def loop_delay(scn) -> float:
    """The loop delay beyond the ZOH [s]: Tc/2 of D/A conversion, Tc of computation."""
    r = scn.rates
    return (0.5 * r.Tc if r.da_delay else 0.0) + (r.Tc if r.compute_delay else 0.0)


# ----------------------------------------------------------------------------- the sweep
@dataclass
class _Bracket:
    B: float
    K_stable: float | None = None
    K_unstable: float | None = None
    widenings: int = 0
    runs: list = field(default_factory=list)

    def next_K(self, rel_tol: float) -> float | None:
        if self.K_stable is not None and self.K_unstable is not None:
            if self.K_unstable / self.K_stable - 1.0 <= rel_tol:
                return None
            return math.sqrt(self.K_stable * self.K_unstable)
        if self.widenings >= MAX_WIDENINGS:
            return None
        self.widenings += 1
        return 2.0 * self.K_stable if self.K_unstable is None else 0.5 * self.K_unstable

    def add(self, row: dict) -> None:
        self.runs.append(row)
        K = row["K"]
        if row["stable"]:
            if self.K_stable is None or K > self.K_stable:
                self.K_stable = K
        elif self.K_unstable is None or K < self.K_unstable:
            self.K_unstable = K

    def result(self) -> dict:
        ok = self.K_stable is not None and self.K_unstable is not None
        return {"B": self.B, "K_max": math.sqrt(self.K_stable * self.K_unstable) if ok else None,
                "K_stable": self.K_stable, "K_unstable": self.K_unstable,
                "note": "" if ok else ("stable at every K tried" if self.K_unstable is None
                                       else "unstable at every K tried")}


#: bracket widenings by a factor of 2 beyond the grid (2^12 = 4096 times its range)
MAX_WIDENINGS = 12


def _bracket_from_grid(B: float, rows: list[dict]) -> _Bracket:
    """The first loss of stability going up in K: the lowest unstable K and the grid K below it."""
    br = _Bracket(B)
    rows = sorted(rows, key=lambda r: r["K"])
    first_bad = next((i for i, r in enumerate(rows) if not r["stable"]), None)
    if first_bad is None:
        br.K_stable = rows[-1]["K"]
    else:
        br.K_unstable = rows[first_bad]["K"]
        br.K_stable = rows[first_bad - 1]["K"] if first_bad > 0 else None
    return br


class _Serial:
    """Run tasks here, one after the other (--workers 1: no worker processes to start)."""

    def run(self, tasks, on_row):
        for t in tasks:
            on_row(run_point(t))

    def close(self):
        pass


def _point_task(base: dict, K: float, B: float, window_s: float) -> dict:
    data = apply_overrides(base, [f"environment.K={K!r}", f"environment.B={B!r}"])
    return {"run_id": f"K={K:.6g},B={B:.6g}", "values": {"K": K, "B": B}, "scenario": data, "window_s": window_s}


def run_zwidth(scenario_path, out_dir, spec: ZWidthSpec, overrides=(), workers: int | None = None,
               log=None, rrd: bool = False) -> dict:
    """Sweep, refine, write DIR/zwidth.json and DIR/zwidth.png; return the JSON document.
    ``rrd``: also each run's recording, DIR/runs/<K=..,B=..>/run.rrd (laid out, as run's)."""
    from haptic_sim.cosim import build_plant
    from haptic_sim.batch.sweep import ProcessPoolBackend, default_workers

    log = log or (lambda msg: None)
    t0 = time.perf_counter()
    overrides = list(overrides) + ([f"environment.normal={spec.axis}"] if spec.axis else [])
    scn = load_scenario(scenario_path, overrides)
    if scn.environment.type != "wall":
        raise ZWidthError(f"environment.type: zwidth needs a wall environment (type: wall, K, B, normal), "
                          f"got {scn.environment.type!r}")
    window = spec.window_s if spec.window_s is not None else scn.duration / 6.0
    base = scn.resolved_dict()
    B_values, grid = spec.B_values, spec.K_grid()
    validate_scenario(_point_task(base, grid[-1], B_values[-1], window)["scenario"], "zwidth")  # fail before running
    pl = build_plant(scn)
    mass, damping = pl.apparent_mass_damping(scn.environment.normal)

    rrd_dir = str((Path(out_dir) / "runs").resolve()) if rrd else None

    def point(K, B):
        return {**_point_task(base, K, B, window), "rrd_dir": rrd_dir}

    n = min(workers or default_workers(), len(grid) * len(B_values))
    backend = _Serial() if n == 1 else ProcessPoolBackend(n, run_point)
    rows: list[dict] = []

    def run_all(tasks):
        out = []

        def on_row(row):
            if row.get("status") == "failed":  # a crashed worker or a bad run: not a stability verdict
                raise ZWidthError(f"zwidth run {row['run_id']} failed: {row.get('reason')}")
            out.append(row)

        backend.run(tasks, on_row)
        rows.extend(out)
        return out

    try:
        log(f"zwidth {scn.name}: grid of {len(grid)} K x {len(B_values)} B on "
            f"{'this process' if n == 1 else f'{n} worker processes'}")
        grid_rows = run_all([point(K, B) for B in B_values for K in grid])
        brackets = {B: _bracket_from_grid(B, [r for r in grid_rows if r["B"] == B]) for B in B_values}
        while True:
            todo = [(br, br.next_K(spec.rel_tol)) for br in brackets.values()]
            todo = [(br, K) for br, K in todo if K is not None]
            if not todo:
                break
            for row in run_all([point(K, br.B) for br, K in todo]):
                brackets[row["B"]].add(row)
            log("  " + "; ".join(f"B={br.B:g}: [{br.K_stable or 0:.6g}, {br.K_unstable or math.inf:.6g}]"
                                 for br in brackets.values()))
    finally:
        backend.close()

    doc = {
        "scenario": scn.name, "source": str(scenario_path), "overrides": overrides,
        "device": scn.device.type, "controller": scn.controller.type,
        "axis": list(scn.environment.normal),
        "device_mass_kg": mass, "device_damping_Ns_per_m": damping,
        "sample_period_s": scn.rates.Tc, "delay_s": loop_delay(scn),
        "operator": None if scn.operator is None else {"K_T": scn.operator.K_T, "R_T": scn.operator.R_T},
        "current_loop": ({"enabled": True, "amplifier_time_constant_s": scn.actuators.amplifier_time_constant_s,
                          "bandwidth_hz": pl.current_bandwidth_hz} if scn.actuators.enabled else {"enabled": False}),
        "criterion": {**CRITERION, "window_s": window},
        "rel_tol": spec.rel_tol,
        "boundary": [brackets[B].result() for B in B_values],
        "grid": sorted(({k: r[k] for k in ("K", "B", "stable", "growth", "samples_out_of_wall", "status", "reason")}
                        for r in rows),
                       key=lambda r: (r["B"], r["K"])),
        "theory": one_dof_theory(scn, pl, B_values, mass, damping),
        "runs": len(rows),
        "wall_time_s": time.perf_counter() - t0,
    }
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_zwidth_png(out_dir / "zwidth.png", doc)
    write_json_atomic(out_dir / "zwidth.json", doc)
    return doc


# ----------------------------------------------------------------------------- figure
def write_zwidth_png(path, doc: dict, title: str | None = None) -> Path:
    """K_max against B with its bisection bracket, the grid verdicts and, when present, the
    theory curves (drawn on a bare Figure with the Agg canvas, as report.py)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.5, 5.5), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    g = doc["grid"]
    for stable, style in ((True, dict(marker="o", color="C2", label="grid: stable")),
                          (False, dict(marker="x", color="C3", label="grid: unstable"))):
        pts = [(r["B"], r["K"]) for r in g if r["stable"] == stable]
        if pts:
            ax.plot(*zip(*pts), ls="none", ms=4, alpha=0.6, **style)
    th = doc.get("theory")
    if th:
        rows = th["curve"]
        Bs = [r["B"] for r in rows]
        ax.plot(Bs, [r["K_max_exact"] for r in rows], "k-", lw=1.2, label="exact, sampled loop (eigenvalues)")
        if "K_max_exact_with_current_loop" in rows[0]:
            ax.plot(Bs, [r["K_max_exact_with_current_loop"] for r in rows], "k-.", lw=1.0,
                    label="exact, with the current loop")
        ax.plot(Bs, [r["small_T_stability"] for r in rows], "k:", lw=1.0, label="(b + B)/(T/2 + delay)")
        if rows[0]["passivity"] is not None:
            ax.plot(Bs, [r["passivity"] for r in rows], "k--", lw=1.0, label="passivity 2 (b - |B|)/T")
    bd = [r for r in doc["boundary"] if r["K_max"] is not None]
    if bd:
        B = np.array([r["B"] for r in bd])
        K = np.array([r["K_max"] for r in bd])
        err = np.array([[k - r["K_stable"] for k, r in zip(K, bd)], [r["K_unstable"] - k for k, r in zip(K, bd)]])
        ax.errorbar(B, K, yerr=err, fmt="s-", color="C0", ms=5, lw=1.5, capsize=3, label="K_max (simulated)")
    ax.set_xlabel("wall damping B [N·s/m]")
    ax.set_ylabel("wall stiffness K [N/m]")
    ax.grid(True, alpha=0.3)
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title(title or (f"Z-width: {doc['scenario']} ({doc['device']}), T = {doc['sample_period_s'] * 1e3:g} ms, "
                           f"delay {doc['delay_s'] * 1e3:g} ms\nm = {doc['device_mass_kg']:.3g} kg, "
                           f"b = {doc['device_damping_Ns_per_m']:.3g} N·s/m along {doc['axis']}"), fontsize=9)
    path = Path(path)
    with atomic_output(path) as tmp:
        fig.savefig(tmp, format="png")
    return path
