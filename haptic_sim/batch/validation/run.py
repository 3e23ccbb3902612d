"""The runs of ``haptic-sim validate``: every case on each side (cases.SIDES: the MuJoCo and
the analytic plant), as tasks of the sweep's process pool (batch.sweep.ProcessPoolBackend:
one worker process per core, the longest runs first, each run deterministic, its row as
batch.worker.run_task writes it)."""
from __future__ import annotations

from typing import Iterable

from haptic_sim.config.scenario import load_scenario
from haptic_sim.paths import SCENARIOS_DIR

from .cases import SIDES, Case
from .compare import Compared, compare


#: the side labels of a case's probe runs (its Explanation's overrides)
PROBE = " (probe)"


def _sides_of(case: Case, sides) -> list[tuple[str, tuple[str, ...]]]:
    """The runs of a case: each side, and the probe of its explanation (MuJoCo's with the
    reference overrides, the analytic's with the other overrides where it has some)."""
    out = list(sides)
    ex = case.explanation
    if ex is not None:
        (ref, ref_over), (other, other_over) = sides
        out.append((ref + PROBE, (*ref_over, *ex.reference)))
        if ex.other:
            out.append((other + PROBE, (*other_over, *ex.other)))
    return out


def tasks_of(cases: Iterable[Case], sides=SIDES, overrides: Iterable[str] = ()) -> list[dict]:
    """One sweep task per case and run (:func:`_sides_of`), every scenario validated first (a
    bad override is a ScenarioError before anything runs); ``overrides`` apply to every run."""
    from haptic_sim.batch.sweep import run_id_of

    tasks = []
    for case in cases:
        for label, side in _sides_of(case, sides):
            scn = load_scenario(SCENARIOS_DIR / case.file, [*case.overrides, *overrides, *side])
            resolved = scn.resolved_dict()
            tasks.append({"run_id": run_id_of(resolved), "values": {"case": case.name, "side": label},
                          "scenario": resolved, "artifacts": None, "rrd": False})
    return tasks


def run_pairs(cases: Iterable[Case], sides=SIDES, workers: int | None = None, overrides: Iterable[str] = (),
              on_row=None) -> dict[str, dict[str, dict]]:
    """{case name: {side label: row}} of every case on every side (and its probe); ``on_row(row)``
    is called as each run comes back."""
    from haptic_sim.batch.sweep import ProcessPoolBackend

    tasks = tasks_of(cases, sides, overrides)
    out: dict[str, dict[str, dict]] = {}

    def got(row):
        out.setdefault(row["values"]["case"], {})[row["values"]["side"]] = row
        if on_row is not None:
            on_row(row)

    backend = ProcessPoolBackend(workers)
    try:
        backend.run(tasks, got)
    finally:
        backend.close()
    return out


def cross_validate(cases: Iterable[Case], sides=SIDES, workers: int | None = None, overrides: Iterable[str] = (),
                   on_row=None) -> list[Compared]:
    """The page's rows: every case run on both sides (:func:`run_pairs`) and compared, a
    difference checked against the case's probe."""
    cases = list(cases)
    runs = run_pairs(cases, sides, workers, overrides, on_row)
    (ref, _), (other, _) = sides
    out = []
    for c in cases:
        r = runs[c.name]
        probe = None
        if c.explanation is not None:
            probe = (r[ref + PROBE], r.get(other + PROBE, r[other]))
        out += compare(c, r[ref], r[other], probe, (ref, other))
    return out
