"""The comparison of ``haptic-sim validate``: the rows of one case's two runs (sweep rows:
status, reason, flat metrics) turned into the page's rows, one per metric (per motor for a
list metric), each with its difference and its verdict against the tolerance of
cases.py (REL_TOL of the MuJoCo value, or the metric's floor where that is larger)."""
from __future__ import annotations

import math
from dataclasses import dataclass

from .cases import REL_TOL, Case, Metric

#: verdicts: within the tolerance; outside it and explained by the case's probe (cases.Explanation);
#: outside it unexplained; a run that did not finish, or a metric one side lacks
AGREES, EXPLAINED, DIFFERS, FAILED = "agrees", "explained", "DIFFERS", "run failed"


@dataclass(frozen=True)
class Compared:
    """One row of the page."""

    case: str
    metric: str  #: the label, with the motor for a per-motor metric
    key: str  #: the flat metrics key
    unit: str
    reference: float | None  #: the MuJoCo plant's value
    value: float | None  #: the analytic plant's value
    floor: float
    verdict: str
    note: str = ""

    @property
    def difference(self) -> float | None:
        """(analytic - MuJoCo) / |MuJoCo|, None where either is missing or MuJoCo's is 0."""
        if self.reference is None or self.value is None or self.reference == 0.0:
            return None
        return (self.value - self.reference) / abs(self.reference)


def within(reference: float, value: float, floor: float, rel_tol: float = REL_TOL) -> bool:
    """|value - reference| <= max(rel_tol |reference|, floor); False for a non-finite value."""
    if not (math.isfinite(reference) and math.isfinite(value)):
        return False
    return abs(value - reference) <= max(rel_tol * abs(reference), floor)


def _keys(metric: Metric, flat_a: dict, flat_b: dict) -> list[tuple[str, str]]:
    """(key, label) of a metric: itself, or its entries .0, .1, ... for a list (named by
    metric.entries, else motor 1, 2, ...)."""
    if metric.key in flat_a or metric.key in flat_b:
        return [(metric.key, metric.label)]
    out, i = [], 0
    while f"{metric.key}.{i}" in flat_a or f"{metric.key}.{i}" in flat_b:
        entry = metric.entries[i] if metric.entries and i < len(metric.entries) else f"motor {i + 1}"
        out.append((f"{metric.key}.{i}", f"{metric.label}, {entry}"))
        i += 1
    return out


def _number(v) -> float | None:
    return None if v is None else float(v)


def _probe_note(case: Case, key: str, metric: Metric, probe: tuple[dict, dict] | None, labels) -> tuple[bool, str]:
    """(explained, note) of a row outside the tolerance: the case's probe (its Explanation's
    two runs) agrees within it, and the note says so with the probe's values."""
    ex = case.explanation
    if ex is None or probe is None:
        return False, ""
    if any(r["status"] != "ok" for r in probe):
        return False, "its probe did not finish"
    a, b = (_number(r["metrics"].get(key)) for r in probe)
    if a is None or b is None:
        return False, ""
    sides = [f"{label} with {', '.join(f'`{o}`' for o in over)}" if over else label
             for label, over in zip(labels, (ex.reference, ex.other))]
    agree = within(a, b, metric.floor)
    diff = f"{100 * (b - a) / abs(a):+.2f} %" if a else f"{b - a:+.3g}"
    note = f"probe: {sides[0]} {a:.5g}, {sides[1]} {b:.5g} ({diff}{'' if agree else ', outside the tolerance'})"
    return agree, note


def compare(case: Case, ref_row: dict, row: dict, probe: tuple[dict, dict] | None = None,
            labels=("MuJoCo", "analytic")) -> list[Compared]:
    """The page's rows of one case: ``ref_row`` the reference run's sweep row (the MuJoCo
    plant's), ``row`` the other's (the analytic plant's), ``labels`` theirs; ``probe`` the rows
    of the case's Explanation (MuJoCo's, the analytic's), which explain a row outside the
    tolerance where they agree within it."""
    failed = [f"{side}: {r['status']} ({r.get('reason') or 'no reason'})" for side, r in
              zip(labels, (ref_row, row)) if r["status"] != "ok"]
    if failed:
        return [Compared(case.name, "the run", "status", "", None, None, 0.0, FAILED, "; ".join(failed))]
    a, b = ref_row["metrics"], row["metrics"]
    out = []
    for metric in case.metrics:
        for key, label in _keys(metric, a, b):
            ref, val = _number(a.get(key)), _number(b.get(key))
            if ref is None and val is None:
                continue  # neither run has it (e.g. no ICT on a device without redundancy)
            if ref is None or val is None:
                verdict, note = FAILED, f"only the {labels[1] if ref is None else labels[0]} run has it"
            elif within(ref, val, metric.floor):
                verdict, note = AGREES, ""
            else:
                explained, note = _probe_note(case, key, metric, probe, labels)
                verdict = EXPLAINED if explained else DIFFERS
            out.append(Compared(case.name, label, key, metric.unit, ref, val, metric.floor, verdict, note))
    return out
