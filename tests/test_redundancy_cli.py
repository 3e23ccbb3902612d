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


def test_a_dead_worker_is_a_failed_row():
    """The sweep backend's row of a worker that died becomes a study row with status 'failed'."""
    from haptic_sim.batch.redundancy.run import _as_study_row
    from haptic_sim.batch.sweep.backends import _crash_row

    task = {"run_id": "7_hold", "values": {"method": 7, "trajectory": "hold", "dt_s": 1e-3}}
    row = _as_study_row(_crash_row(task, "worker process died"))
    assert (row["run_id"], row["method"], row["trajectory"], row["status"]) == ("7_hold", 7, "hold", "failed")
    assert len(row["crms_Nm"]) == 4 and row["reason"] == "worker process died"
