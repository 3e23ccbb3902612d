"""``haptic-sim redundancy --docs``: docs/redundancy.md and its charts (docs/redundancy/*.png).

The study runs at the step dt and at dt/2 (batch/redundancy/run.py, two folders of rows; methods
4-6 also with the position level's reading A), what moves also at dt/4 and dt/8 (growth.py), and
every figure of the page comes from those rows: the table, the charts (figures.py), the claims
(claims.py, each with its verdict at both steps), the §4.8 experiment (experiment48.py), the
errata (errata.py) and the in-loop comparison of methods 7-9 (in_loop.py). Every index that moves by more than STEP_TOLERANCE from dt to dt/2 is
marked on the page and returned to the caller, which prints it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from haptic_sim.outputs.files import write_text_atomic

from . import claims as C
from . import errata, experiment48, in_loop
from . import growth as G
from .figures import write_charts
from .indices import C_MAX_NM, INDEX_KEYS, relative_change
from .run import DEFAULT_METHODS, DEFAULT_TRAJECTORIES, position_methods, run_study

STEP_TOLERANCE = in_loop.STEP_TOLERANCE
CHARTS_DIR = "redundancy"
PAGE = "redundancy.md"
#: the §4.8 figures held to the step tolerance (the drift is a bound, checked at both steps)
RUN48_FIGURES = ("ict_end", "t_reach_s", "t_settle_s", "theta_m_min_deg")


@dataclass(frozen=True)
class Moved:
    """A figure that moves by more than the tolerance on halving the step; ``infinite``: it
    grows as 1/dt (growth.py), no finite quantity of the continuous method."""

    what: str
    change: float  #: relative
    infinite: bool = False


def _fmt(v, digits=3) -> str:
    if isinstance(v, (list, tuple)):
        return " / ".join(_fmt(x, digits) for x in v)
    return "nan" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{digits}g}"


def step_changes(rows, finer) -> tuple[dict, list[Moved]]:
    """({(method, trajectory): {index: relative change}}, the indices above the tolerance)."""
    fine = {(r["method"], r["trajectory"]): r for r in finer}
    changes, moved = {}, []
    for r in rows:
        key = (r["method"], r["trajectory"])
        if r["status"] != "ok" or fine[key]["status"] != "ok":
            continue
        changes[key] = relative_change(r, fine[key])
        moved += [Moved(f"{k} of method {key[0]} on {key[1]}", v) for k, v in changes[key].items()
                  if not v < STEP_TOLERANCE]
    return changes, moved


def _cell(r, k, ch, infinite) -> str:
    if (r["method"], r["trajectory"], k) in infinite:
        return "not finite (grows as 1/dt)"
    return _fmt(r[k]) + (" (moves {:.0%})".format(ch[k]) if ch.get(k, 0.0) >= STEP_TOLERANCE else "")


def _table(rows, changes, infinite=frozenset()) -> list[str]:
    """The rows with their indices; ``infinite``: the (method, trajectory, index) that grow as 1/dt."""
    head = ["method", "trajectory", "status", *INDEX_KEYS]
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        ch = changes.get((r["method"], r["trajectory"]), {})
        cells = [str(r["method"]), r["trajectory"], r["status"], *(_cell(r, k, ch, infinite) for k in INDEX_KEYS)]
        out.append("| " + " | ".join(cells) + " |")
    return out


def _readings(rows, rows_a, changes, changes_a, inf_b, inf_a) -> list[str]:
    """Methods 4-6 with reading B (the default) and reading A, side by side, and the largest
    relative difference A - B of each index over the rows."""
    by_b = {(r["method"], r["trajectory"]): r for r in rows}
    head = ["method", "trajectory", "reading", "status", *INDEX_KEYS]
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    diff = {k: 0.0 for k in INDEX_KEYS}
    for a in rows_a:
        key = (a["method"], a["trajectory"])
        b = by_b[key]
        for reading, r, ch, inf in (("B", b, changes, inf_b), ("A", a, changes_a, inf_a)):
            cells = [str(r["method"]), r["trajectory"], reading, r["status"],
                     *(_cell(r, k, ch.get(key, {}), inf) for k in INDEX_KEYS)]
            out.append("| " + " | ".join(cells) + " |")
        if a["status"] == b["status"] == "ok":
            for k, v in relative_change(a, b).items():
                if (*key, k) not in inf_a | inf_b:
                    diff[k] = max(diff[k], v)
    return out + ["", "Largest relative difference of reading A from reading B over these rows (finite indices): "
                  + ", ".join(f"{k} {v:.1%}" for k, v in diff.items()) + "."]


def _peak_step(g) -> str:
    """For a CMAX growing as c + k/dt: the step below which it passes the motor's peak torque."""
    if g.key != "cmax_Nm" or not g.one_over_dt:
        return "–"
    c = g.values[0] - g.k / g.dts[0]
    return f"{g.k / (C_MAX_NM[g.component] - c) * 1e3:.3g} ms" if C_MAX_NM[g.component] > c else "every step"


def _growth_lines(growths) -> list[str]:
    out = ["| index | method | trajectory | reading | motor | at dt, dt/2, dt/4, dt/8 | ratio of successive "
           "increases | k of c + k/dt [index unit x s] | above the peak torque below dt = |",
           "|---|---|---|---|---|---|---|---|---|"]
    for g in growths:
        out.append(f"| {g.key} | {g.method} | {g.trajectory} | {g.reading} | {g.component + 1} | "
                   f"{' / '.join(f'{v:.3g}' for v in g.values)} | {' / '.join(f'{r:.2f}' for r in g.ratios)} | "
                   f"{g.k:.3g} | {_peak_step(g)} |")
    return out


def _claims(rows, finer, fast) -> list[str]:
    out = ["| claim | thesis | verdict | figures (dt) | same verdict at dt/2 |", "|---|---|---|---|---|"]
    for a, b in zip(C.check(rows, fast), C.check(finer, fast)):
        out.append(f"| {a.text} | {a.where} | {'holds' if a.holds else 'does not hold'} | {a.evidence} | "
                   f"{'yes' if a.holds == b.holds else 'no'} |")
    return out


def _run48(coarse, fine) -> tuple[list[str], list[Moved]]:
    out = ["| run | ICT start | ICT end | reaches 0.92 ± 0.005 at [s] | settles (±1e-3) from [s] | min theta_m "
           "[deg] | end-effector drift [m] (dt, dt/2) |", "|---|---|---|---|---|---|---|"]
    moved = []
    for a, b in zip(coarse, fine):
        for k in RUN48_FIGURES:
            x, y = getattr(a, k), getattr(b, k)
            if math.isfinite(x) and math.isfinite(y) and abs(y) > 0 and not abs(x - y) / abs(y) < STEP_TOLERANCE:
                moved.append(Moved(f"§4.8 {a.label}: {k}", abs(x - y) / abs(y)))
        out.append(f"| {a.label} | {a.ict_start:.3f} | {a.ict_end:.3f} | {_fmt(a.t_reach_s)} | "
                   f"{_fmt(a.t_settle_s)} | {a.theta_m_min_deg:.2f} | {a.drift_m:.1e}, {b.drift_m:.1e} |")
    return out, moved


def _verdicts48(runs) -> list[str]:
    ascent = [r for r in runs if r.label != "method 9, G1 = 1"]
    settle = next(r for r in runs if r.label == "method 9, G1 = 1")
    up = all(math.isfinite(r.t_reach_s) and r.t_reach_s <= 1.5 for r in ascent)
    floor = min(r.theta_m_min_deg for r in ascent)
    drift = max(r.drift_m for r in runs)
    return [f"- Methods 1, 4, 7 and 9 with G1 = 0 raise the ICT from {ascent[0].ict_start:.2f} to 0.92 within about "
            f"1 s: **{'holds' if up else 'does not hold'}** (reached at "
            + ", ".join(f"{_fmt(r.t_reach_s)} s" for r in ascent) + f"; theta_m >= {floor:.2f} deg).",
            f"- Method 9 with G1 = 1 settles in about 7 s: **{'holds' if 5.0 <= settle.t_settle_s <= 9.0 else 'does not hold'}** "
            f"(settled from {settle.t_settle_s:.1f} s, read as 5-9 s; ICT {settle.ict_start:.3f} -> {settle.ict_end:.3f}, "
            "no overshoot: the damping D_n removes the thesis' oscillation).",
            f"- The end-effector drifts less than 1e-5 m: **{'holds' if drift < 1e-5 else 'does not hold'}** "
            f"(largest {drift:.1e} m)."]


def _infinite(growths, reading: str) -> frozenset:
    return frozenset((g.method, g.trajectory, g.key) for g in growths if g.reading == reading and g.one_over_dt)


def write_docs(docs_dir: Path, study_dir: Path, dt: float = 1e-3, workers: int | None = None, log=None,
               methods=DEFAULT_METHODS, trajectories=DEFAULT_TRAJECTORIES) -> list[Moved]:
    """Run the study at dt and dt/2 into ``study_dir`` (methods 4-6 with both readings; what
    moves, also at dt/4 and dt/8) and write the page into ``docs_dir``; returns the figures
    that move by more than STEP_TOLERANCE (``infinite``: those that grow as 1/dt)."""
    docs_dir, study_dir = Path(docs_dir), Path(study_dir)
    rows = run_study(study_dir / f"dt_{dt:g}", methods, trajectories, workers, dt, log)
    finer = run_study(study_dir / f"dt_{dt / 2:g}", methods, trajectories, workers, dt / 2, log)
    changes, moved = step_changes(rows, finer)
    position = tuple(m for m in methods if m in position_methods())
    rows_a = run_study(study_dir / f"dt_{dt:g}_reading_A", position, trajectories, workers, dt, log, "A")
    finer_a = run_study(study_dir / f"dt_{dt / 2:g}_reading_A", position, trajectories, workers, dt / 2, log, "A")
    changes_a, moved_a = step_changes(rows_a, finer_a)
    growths = [*G.follow(study_dir, dt, rows, finer, changes, STEP_TOLERANCE, "B", workers, log),
               *G.follow(study_dir, dt, rows_a, finer_a, changes_a, STEP_TOLERANCE, "A", workers, log)]
    inf_b, inf_a = _infinite(growths, "B"), _infinite(growths, "A")
    moved = [Moved(m.what, m.change, m.what in {f"{k} of method {mm} on {t}" for mm, t, k in inf_b}) for m in moved]
    moved += [Moved(f"reading A: {m.what}", m.change, m.what in {f"{k} of method {mm} on {t}" for mm, t, k in inf_a})
              for m in moved_a]
    runs, runs_fine = experiment48.experiment(dt), experiment48.experiment(dt / 2)
    lines48, moved48 = _run48(runs, runs_fine)
    moved += moved48
    loop_rows, loop_fine = in_loop.compare(workers=workers), in_loop.compare(dt_scale=0.5, workers=workers)
    loop_lines = in_loop.table(loop_rows, loop_fine, STEP_TOLERANCE)
    spread = in_loop.spread(loop_rows)
    moved += [Moved(what, v) for what, v in
              in_loop.unconverged(in_loop.step_changes(loop_rows, loop_fine), STEP_TOLERANCE)]
    finite_rows = [{**r, **{k: [math.nan] * 4 for m, t, k in inf_b if (m, t) == (r["method"], r["trajectory"])}}
                   for r in rows]
    charts = write_charts(finite_rows, list(trajectories), docs_dir / CHARTS_DIR, CHARTS_DIR)
    reading = C.fast_reading(rows)
    used = max(reading, key=reading.get)
    worst = max((v for (m, t), ch in changes.items() for k, v in ch.items() if (m, t, k) not in inf_b),
                default=float("nan"))
    mj = max((r["tau_mujoco_max_diff_Nm"] for r in rows if r["status"] == "ok"), default=float("nan"))
    text = [
        "# The redundancy study of thesis ch. 4: nine methods on four trajectories",
        "",
        f"Generated by `haptic-sim redundancy --docs` (step dt = {dt:g} s, checked at dt/2 = {dt / 2:g} s) from the "
        "rows of the offline study (`haptic_sim/batch/redundancy/`): the end-effector motion is prescribed, each "
        "method gives the joint motion, the motor torques come from the ch. 5 inverse dynamics. Do not edit: "
        "rerun the command. The methods, trajectories and indices are specified in REDUNDANCY.md and in the "
        "modules' docstrings; methods 4-6 use reading B of the position-level combination "
        "(controllers/redundancy_methods.py), and reading A is shown beside it below.",
        "",
        "## Step convergence",
        "",
        f"Largest relative change of any finite index on halving the step: {worst:.2%} (tolerance "
        f"{STEP_TOLERANCE:.0%}).",
        "",
    ]
    if growths:
        text += ["Indices that move by the tolerance or more, followed at dt/4 and dt/8 (growth.py). Where each "
                 "halving doubles the increase (ratio 2), the index is c + k/dt: **not a finite quantity of the "
                 "continuous method (it grows as 1/dt)**, and the table says so instead of giving a number (the "
                 "charts leave its bars out):", "", *_growth_lines(growths), "",
                 "Why: the position-level rate sat(k0 sigma_g) (4.49) is a memoryless function of the index's "
                 "gradient, and the ICT of J (of J_delta for method 5) has a cusp where two singular values "
                 "cross, across which the gradient changes sign with |k0 sigma_g| > y_max on both sides: the "
                 "joint rate jumps by 2 y_max in one step, the differenced acceleration is that jump over dt, "
                 "and in the continuous motion it is an impulse. No smooth saturation removes the jump (its "
                 "input jumps); the velocity level integrates the gradient (4.45) and method 6's Kim-Khosla "
                 "index is smooth, so their CMAX converges. A central difference of 4.44 wide enough for the "
                 "step to resolve (delta = 1e-2 rad instead of 1e-4) gives a finite CMAX, set by delta rather "
                 "than by the method (growth.py, tests/test_redundancy_growth.py). Whether a claim's verdict "
                 "survives it at dt/2 is in the claims' last column; the continuous method's CMAX is unbounded, so "
                 "a claim that it stays within the peak torque holds at a step only (last column above).", ""]
    finite = [m for m in moved if not m.infinite]
    if finite:
        text += ["Finite figures that move by more than the tolerance (marked in the table; they do not converge "
                 "in dt):", ""] + [f"- {m.what}: {m.change:.0%}" for m in finite] + [""]
    else:
        text += ["Every finite figure of the page moves by less than the tolerance.", ""]
    text += [
        "## Cross-check of the motor torques",
        "",
        f"Largest difference between the ch. 5 motor torques and MuJoCo's `mj_inverse` on the MJCF model, over 50 "
        f"samples of every row's motion: {mj:.1e} N m (`tau_mujoco_max_diff_Nm` in the rows).",
        "",
        "## Which trajectory 2",
        "",
        "Ch. 4 says 10 Hz (`sine_fast`), ch. 8 says 5 Hz (`sine_fast_5hz`); both are run. Of the "
        f"{len(C.about_trajectory_2(C.check(rows)))} claims that single out trajectory 2, "
        + ", ".join(f"{n} hold with `{f}`" for f, n in reading.items())
        + f": the thesis' figures are read as using **`{used}`**, and the claims below use it.",
        "",
        "## The thesis' claims",
        "",
        *_claims(rows, finer, used),
        "",
        "## The §4.8 experiment",
        "",
        "End-effector held at [0, 0, 0.5115] m from q = [1.18, 1.18, 1.18, 0.509] rad (figures at dt):",
        "",
        *lines48,
        "",
        *_verdicts48(runs),
        "",
        "## Errata",
        "",
        "| erratum | formula | spec | verdict | found |",
        "|---|---|---|---|---|",
        *[f"| {v.erratum} | {v.formula} | {v.claim} | {'confirmed' if v.confirmed else 'refuted'} | {v.found} |"
          for v in errata.verdicts()],
        "",
        "The project uses the correct forms (kinematics.py, controllers/internal_motion.py); "
        "tests/test_redundancy_errata.py checks each at a configuration where the printed form is wrong.",
        "",
        "## In the loop: methods 7, 8 and 9",
        "",
        "The six thesis scenarios (scenarios/thesis/) with the full controller of eq. 8.2 and tau_n from each "
        "method (`controller.internal_motion_params.method`; batch/redundancy/in_loop.py), at the scenarios' "
        "physics step and at half of it (Tc kept). The in-loop law's defaults keep the self-motion slow while "
        "the task moves (|nu| <= qdd0_max/D_n, controllers/internal_motion.py), which bounds how far the methods "
        f"can differ here: {spread}",
        "",
        *loop_lines,
        "",
        "## Table (step dt)",
        "",
        "Four-motor indices as motor 1 / 2 / 3 / 4; CRMS and CMAX in N m, WMAX in rpm, theta_m range in deg.",
        "",
        *_table(rows, changes, inf_b),
        "",
        "## The position level's two readings (methods 4-6)",
        "",
        "The thesis does not write how q_0 enters the position-level solution (REDUNDANCY.md A-14). Reading B "
        "(the default) seeds the Newton-Raphson with the last solution plus the null-space step; reading A is "
        "the position analogue of 4.39, q = q_NR + P q_0, with q_NR the task-only NR solution and P q_0 = "
        "n(q_NR) rho, rho the integrated rate, followed by a last NR that removes the sum's second-order "
        "end-effector error (controllers/redundancy_methods.py). Both keep the end-effector exact to 1e-9 m. "
        "What A changes: its offset is measured along the tangent n(q_NR) of the task-only solution, which "
        "turns as the task moves, so the joints also move at rho dn/dt (a higher WMAX where rho is large, the "
        "helix), and the self-motion covers less than rho (the §4.8 ascent is slower). The rate and its jumps "
        "are the same in both, so is the 1/dt growth of CMAX.",
        "",
        *_readings(rows, rows_a, changes, changes_a, inf_b, inf_a),
        "",
        "## Charts (laid out as Figs. 4.14-4.27)",
        "",
    ]
    for ch in charts:
        text += [f"**{ch.title}** ({ch.thesis_figure})", "", f"![{ch.title}]({ch.path})", ""]
    write_text_atomic(docs_dir / PAGE, "\n".join(text))
    return moved
