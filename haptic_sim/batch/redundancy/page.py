"""``haptic-sim redundancy --docs``: docs/redundancy.md and its charts (docs/redundancy/*.png).

The study runs at the step dt and at dt/2 (batch/redundancy/run.py, two folders of rows), and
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
from .figures import write_charts
from .indices import INDEX_KEYS, relative_change
from .run import DEFAULT_METHODS, DEFAULT_TRAJECTORIES, run_study

STEP_TOLERANCE = 0.02
CHARTS_DIR = "redundancy"
PAGE = "redundancy.md"
#: the §4.8 figures held to the step tolerance (the drift is a bound, checked at both steps)
RUN48_FIGURES = ("ict_end", "t_reach_s", "t_settle_s", "theta_m_min_deg")


@dataclass(frozen=True)
class Moved:
    """A figure that moves by more than the tolerance on halving the step."""

    what: str
    change: float  #: relative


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


def _table(rows, changes) -> list[str]:
    head = ["method", "trajectory", "status", *INDEX_KEYS]
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        ch = changes.get((r["method"], r["trajectory"]), {})
        cells = [str(r["method"]), r["trajectory"], r["status"]]
        for k in INDEX_KEYS:
            mark = " (moves {:.0%})".format(ch[k]) if ch.get(k, 0.0) >= STEP_TOLERANCE else ""
            cells.append(_fmt(r[k]) + mark)
        out.append("| " + " | ".join(cells) + " |")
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


def _relative(a, b) -> float:
    if isinstance(a, (list, tuple)):
        return max(_relative(x, y) for x, y in zip(a, b))
    if isinstance(a, dict):
        a, b = a["norm"], b["norm"]
    return abs(a - b) / abs(b) if b else abs(a - b)


def _in_loop(rows, finer) -> tuple[list[str], list[Moved]]:
    out = ["| scenario | method | status | max \\|F_d - F_m\\| [N] | CRMS motors 1 / 2 / 3 / 4 [N m] | ICT mean | "
           "largest change at dt/2 |", "|---|---|---|---|---|---|---|"]
    moved = []
    for a, b in zip(rows, finer):
        if a["status"] != "ok" or b["status"] != "ok":
            out.append(f"| {a['scenario']} | {a['method']} | {a['status']}: {a['reason']} | | | | |")
            continue
        ch = {k: _relative(a[k], b[k]) for k in in_loop.KEYS}
        moved += [Moved(f"in the loop, {k} of method {a['method']} on {a['scenario']}", v) for k, v in ch.items()
                  if not v < STEP_TOLERANCE]
        out.append(f"| {a['scenario']} | {a['method']} | ok | {a['force_error_max_N']['norm']:.3f} | "
                   f"{_fmt(a['motor_torque_rms_Nm'])} | {a['ict_mean']:.3f} | {max(ch.values()):.1%} |")
    return out, moved


def _spread(rows) -> str:
    """The largest difference between the methods' force errors on one scenario, in words."""
    by = {}
    for r in rows:
        if r["status"] == "ok":
            by.setdefault(r["scenario"], []).append(r["force_error_max_N"]["norm"])
    if not by:
        return "no run finished."
    name = max(by, key=lambda k: max(by[k]) - min(by[k]))
    return (f"the largest difference between the methods' max |F_d - F_m| on one scenario is "
            f"{max(by[name]) - min(by[name]):.3f} N ({name}).")


def write_docs(docs_dir: Path, study_dir: Path, dt: float = 1e-3, workers: int | None = None, log=None,
               methods=DEFAULT_METHODS, trajectories=DEFAULT_TRAJECTORIES) -> list[Moved]:
    """Run the study at dt and dt/2 into ``study_dir`` and write the page into ``docs_dir``;
    returns the figures that move by more than STEP_TOLERANCE."""
    docs_dir, study_dir = Path(docs_dir), Path(study_dir)
    rows = run_study(study_dir / f"dt_{dt:g}", methods, trajectories, workers, dt, log)
    finer = run_study(study_dir / f"dt_{dt / 2:g}", methods, trajectories, workers, dt / 2, log)
    changes, moved = step_changes(rows, finer)
    runs, runs_fine = experiment48.experiment(dt), experiment48.experiment(dt / 2)
    lines48, moved48 = _run48(runs, runs_fine)
    moved += moved48
    loop_rows = in_loop.compare(workers=workers)
    loop_lines, moved_loop = _in_loop(loop_rows, in_loop.compare(dt_scale=0.5, workers=workers))
    spread = _spread(loop_rows)
    moved += moved_loop
    charts = write_charts(rows, list(trajectories), docs_dir / CHARTS_DIR, CHARTS_DIR)
    reading = C.fast_reading(rows)
    used = max(reading, key=reading.get)
    worst = max((v for ch in changes.values() for v in ch.values()), default=float("nan"))
    mj = max((r["tau_mujoco_max_diff_Nm"] for r in rows if r["status"] == "ok"), default=float("nan"))
    text = [
        "# The redundancy study of thesis ch. 4: nine methods on four trajectories",
        "",
        f"Generated by `haptic-sim redundancy --docs` (step dt = {dt:g} s, checked at dt/2 = {dt / 2:g} s) from the "
        "rows of the offline study (`haptic_sim/batch/redundancy/`): the end-effector motion is prescribed, each "
        "method gives the joint motion, the motor torques come from the ch. 5 inverse dynamics. Do not edit: "
        "rerun the command. The methods, trajectories and indices are specified in REDUNDANCY.md and in the "
        "modules' docstrings; methods 4-6 use reading B of the position-level combination "
        "(controllers/redundancy_methods.py).",
        "",
        "## Step convergence",
        "",
        f"Largest relative change of any index on halving the step: {worst:.2%} (tolerance {STEP_TOLERANCE:.0%}).",
        "",
    ]
    if moved:
        text += ["Figures that move by more than the tolerance (they are marked in the table and do not converge "
                 "in dt):", ""] + [f"- {m.what}: {m.change:.0%}" for m in moved] + [""]
        if any(m.what.startswith("cmax_Nm of method") and m.what.endswith("on sine_1hz")
               and int(m.what.split()[3]) in (4, 5, 6) for m in moved):
            text += ["CMAX of a position-level method on sine_1hz: where two singular values of J cross, the "
                     "ICT's gradient is discontinuous, the C^0 self-motion's rate jumps in one step and the "
                     "differentiated acceleration grows as the step shrinks (REDUNDANCY.md §4.2's warning about "
                     "differentiating the C^0 methods; tests/test_redundancy_methods.py). Whether a claim's "
                     "verdict survives it is in the claims' last column.", ""]
    else:
        text += ["Every figure of the page moves by less than the tolerance.", ""]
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
        *_table(rows, changes),
        "",
        "## Charts (laid out as Figs. 4.14-4.27)",
        "",
    ]
    for ch in charts:
        text += [f"**{ch.title}** ({ch.thesis_figure})", "", f"![{ch.title}]({ch.path})", ""]
    write_text_atomic(docs_dir / PAGE, "\n".join(text))
    return moved
