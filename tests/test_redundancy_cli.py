"""``haptic-sim redundancy`` (haptic_sim/batch/redundancy/run.py): the rows it writes, resuming
from the row files, and bad input."""
import json

import pandas as pd

from haptic_sim.cli import main


def test_writes_the_summaries_and_resumes(tmp_path):
    out = tmp_path / "rd"
    args = ["redundancy", "--methods", "4", "--trajectories", "sine_fast_5hz", "--out", str(out), "--workers", "1"]
    assert main(args) == 0
    rows = json.loads((out / "summary.json").read_text())
    assert [(r["method"], r["trajectory"], r["status"]) for r in rows] == [(4, "sine_fast_5hz", "ok")]
    assert len(rows[0]["crms_Nm"]) == 4 and len(rows[0]["theta_m_range_deg"]) == 2
    table = pd.read_parquet(out / "summary.parquet")
    assert list(table["method"]) == [4] and table["ict_mean"][0] == rows[0]["ict_mean"]
    row_file = out / "rows" / "4_sine_fast_5hz.json"
    stamp = row_file.stat().st_mtime_ns
    assert main(args) == 0  # resumed: the row is read back, not computed again
    assert row_file.stat().st_mtime_ns == stamp


def test_bad_selection_exits_2(tmp_path, capsys):
    assert main(["redundancy", "--methods", "10", "--out", str(tmp_path / "a")]) == 2
    assert "method 10" in capsys.readouterr().err
    assert main(["redundancy", "--trajectories", "spiral", "--out", str(tmp_path / "b")]) == 2
    assert "trajectory 'spiral'" in capsys.readouterr().err
    assert main(["redundancy", "--methods", "1.5", "--out", str(tmp_path / "c")]) == 2
    assert not (tmp_path / "a").exists()
