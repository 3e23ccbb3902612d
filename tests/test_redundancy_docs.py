"""``haptic-sim redundancy --docs`` (batch/redundancy/page.py, claims.py, figures.py): the claims'
verdicts follow the rows they are computed from, the step check flags what moves, and the
command writes the page with its charts."""
import math

import pytest

from haptic_sim.batch.redundancy import claims as C
from haptic_sim.batch.redundancy import page
from haptic_sim.batch.redundancy.indices import C_NOM_NM
from haptic_sim.cli import main

TRAJ = ("sine_1hz", "sine_fast", "sine_fast_5hz", "hold", "helix")


def _rows(crms_of=lambda m, t: 0.5):
    """Synthetic rows: every index the same, CRMS of each motor crms_of(method, trajectory) x C_nom."""
    return [{"method": m, "trajectory": t, "status": "ok", "ict_mean": 0.8, "ict_std": 0.05,
             "crms_Nm": [crms_of(m, t) * c for c in C_NOM_NM], "cmax_Nm": [0.5] * 4, "wmax_rpm": [100.0] * 4,
             "theta_m_range_deg": [40.0, 80.0]} for m in range(1, 10) for t in TRAJ]


def _verdict(claims, start):
    return next(c.holds for c in claims if c.text.startswith(start))


def test_a_claim_holds_or_not_as_the_rows_say():
    best = _rows(lambda m, t: 0.3 if m in (8, 9) else 0.6)
    assert _verdict(C.check(best), "Methods 8 and 9 have the lowest CRMS")
    worst = _rows(lambda m, t: 0.9 if m in (8, 9) else 0.6)
    assert not _verdict(C.check(worst), "Methods 8 and 9 have the lowest CRMS")
    over = _rows(lambda m, t: 1.01 if (m, t) == (4, "hold") else 0.6)
    assert not _verdict(C.check(over), "All motors stay within C_nom")


def test_the_fast_reading_is_the_one_whose_trajectory_2_claims_hold():
    """CRMS near C_nom for methods 1-6 and low for 7-9 on one reading only: that reading wins."""
    rows = _rows(lambda m, t: (1.0 if m <= 6 else 0.5) if t == "sine_fast_5hz" else 0.5)
    reading = C.fast_reading(rows)
    assert reading["sine_fast_5hz"] > reading["sine_fast"]


def test_the_step_check_flags_what_moves_more_than_2_percent():
    rows, finer = _rows(), _rows()
    finer[0] = {**finer[0], "cmax_Nm": [0.5, 0.5, 0.5, 0.52]}  # 3.8 % on motor 4
    changes, moved = page.step_changes(rows, finer)
    assert [m.what for m in moved] == ["cmax_Nm of method 1 on sine_1hz"]
    assert moved[0].change == pytest.approx(0.02 / 0.52)
    assert max(v for ch in changes.values() for v in ch.values()) == moved[0].change
    assert not any(math.isnan(v) for ch in changes.values() for v in ch.values())


def test_docs_refuses_a_selection(tmp_path, capsys):
    assert main(["redundancy", "--docs", "--methods", "1", "--out", str(tmp_path / "s"),
                 "--docs-dir", str(tmp_path / "d")]) == 2
    assert "--docs" in capsys.readouterr().err


@pytest.mark.slow
def test_docs_writes_the_page_and_its_charts(tmp_path, capsys):
    docs = tmp_path / "docs"
    assert main(["redundancy", "--docs", "--out", str(tmp_path / "study"), "--docs-dir", str(docs)]) == 0
    text = (docs / "redundancy.md").read_text()
    for section in ("## Step convergence", "## The thesis' claims", "## The §4.8 experiment", "## Errata",
                    "## In the loop: methods 7, 8 and 9",
                    "## Table (step dt)", "## The position level's two readings (methods 4-6)"):
        assert section in text
    assert len(list((docs / "redundancy").glob("*.png"))) == 2 + 3 * len(TRAJ)
    # the known non-convergence is on the page as growing like 1/dt, not as a number
    assert "| cmax_Nm | 4 | sine_1hz | B |" in text and "not finite (grows as 1/dt)" in text
    assert "Every finite figure of the page moves by less than the tolerance." in text
    err = capsys.readouterr().err
    assert "cmax_Nm of method 4 on sine_1hz" in err and "grows as 1/dt" in err
