"""``haptic-sim validate``: the tolerance logic (compare.py), the page (page.py) on a small
real case, and the command's contract."""
from __future__ import annotations

import re
from dataclasses import replace

import pytest

from haptic_sim.batch.validation import cases as C
from haptic_sim.batch.validation.compare import AGREES, DIFFERS, EXPLAINED, FAILED, compare, within
from haptic_sim.batch.validation.page import page
from haptic_sim.batch.validation.run import cross_validate
from haptic_sim.cli import main

SLOTH = next(c for c in C.CASES if c.device == "sloth")


def _row(status="ok", **metrics):
    return {"status": status, "reason": "" if status == "ok" else "constraint violation", "metrics": metrics}


def test_the_tolerance_is_one_percent_or_the_floor_whichever_is_larger():
    assert within(1.0, 1.0099, floor=0.0)
    assert not within(1.0, 1.0101, floor=0.0)
    assert within(1e-4, 2e-4, floor=1e-3)  # 100 % apart, both below the floor
    assert not within(1.0, float("nan"), floor=1.0)


def test_each_motor_is_compared_and_a_difference_is_flagged_unless_explained():
    ref = _row(tracking_error_max_m=1e-4, tracking_error_rms_m=5e-5, **{"motor_torque_rms_Nm.0": 0.8,
                                                                        "motor_torque_rms_Nm.1": 0.7})
    other = _row(tracking_error_max_m=1.2e-4, tracking_error_rms_m=5.0001e-5, **{"motor_torque_rms_Nm.0": 0.8,
                                                                                 "motor_torque_rms_Nm.1": 0.75})
    rows = {r.key: r for r in compare(SLOTH, ref, other)}
    assert set(rows) == {"tracking_error_max_m", "tracking_error_rms_m", "motor_torque_rms_Nm.0",
                         "motor_torque_rms_Nm.1"}  # the metrics neither run has are left out
    assert rows["tracking_error_max_m"].verdict == DIFFERS  # 20 µm apart: above 1 % and the 1 µm floor
    assert rows["tracking_error_max_m"].difference == pytest.approx(0.2)
    assert rows["tracking_error_rms_m"].verdict == AGREES
    assert rows["motor_torque_rms_Nm.1"].verdict == DIFFERS and rows["motor_torque_rms_Nm.1"].metric.endswith("motor 2")
    # explained where the case's probe agrees: here the probe's analytic run is its own run
    case = replace(SLOTH, explanation=C.Explanation("the cause", "the right one", ("x=1",)))
    probe_ok = _row(tracking_error_max_m=1.2e-4, **{"motor_torque_rms_Nm.1": 0.75})
    rows = {r.key: r for r in compare(case, ref, other, (probe_ok, other))}
    assert rows["motor_torque_rms_Nm.1"].verdict == EXPLAINED and "0.75" in rows["motor_torque_rms_Nm.1"].note
    rows = {r.key: r for r in compare(case, ref, other, (ref, other))}  # a probe that changes nothing
    assert rows["motor_torque_rms_Nm.1"].verdict == DIFFERS


def test_a_run_that_did_not_finish_is_one_row_naming_it():
    rows = compare(SLOTH, _row(), _row("diverged"))
    assert len(rows) == 1 and rows[0].verdict == FAILED and "analytic: diverged" in rows[0].note


def test_the_page_of_a_small_case_holds_its_differences():
    """The 1-DOF wall, shortened, against itself at half the step (its RK4 plant is converged
    there): every row agrees, and each difference on the page is that of its two values."""
    case = C.Case("wall", "one_dof/wall.yaml", "one_dof", "test", ("duration=0.3",))
    sides = (C.SIDES[0], ("half step", ("rates.dt=5e-5",)))
    rows = cross_validate([case], sides, workers=1)
    assert rows and all(r.verdict == AGREES for r in rows)
    text = page(rows, [case], "haptic-sim validate --test", "2026-01-01", "a machine", 1.0, sides)
    assert "`haptic-sim validate --test` on 2026-01-01, on a machine" in text
    table = [ln for ln in text.split("## Table", 1)[1].splitlines() if ln.startswith("| wall |")]
    assert len(table) == len(rows)
    for line, r in zip(table, rows):
        cells = [c.strip() for c in line.strip("|").split("|")]
        ref, val, diff = float(cells[3]), float(cells[4]), float(re.match(r"([-+0-9.e]+) %", cells[5]).group(1))
        assert diff == pytest.approx(100 * (val - ref) / abs(ref), abs=2e-3 + 1e-3 * abs(diff))
    assert f"{len(rows)} rows agree" in text


def test_an_unknown_case_is_bad_input_naming_the_field(capsys):
    assert main(["validate", "--case", "nope"]) == 2
    err = capsys.readouterr().err
    assert "--case" in err and "sloth_pick_place" in err
