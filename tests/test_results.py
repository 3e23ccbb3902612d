"""``haptic-sim report``: the full controller and its ablations on the six thesis scenarios."""
import pytest

from haptic_sim.batch import sweep
from haptic_sim.batch import thesis_report as results
from haptic_sim.batch.redundancy import in_loop
from haptic_sim.config.controller import CONTROLLER_BLOCKS
from serial_backend import InThisProcess


def test_each_configuration_switches_exactly_its_blocks():
    spec = results._sweep_spec(next((results.SCENARIOS_DIR / "thesis").glob("*.yaml")), [], list(results.CONFIGS))
    (zipped,) = spec["axes"]["zip"]
    runs = [{p: zipped[p][i] for p in zipped} for i in range(len(results.CONFIGS))]
    assert [results._config_of(v) for v in runs] == list(results.CONFIGS)
    assert runs[0] == {p: True for p in CONTROLLER_BLOCKS.values()}  # full: eq. 8.2 has all four terms
    assert runs[-1] == {p: False for p in CONTROLLER_BLOCKS.values()}  # baseline: tau_f only


def test_one_scenario_in_this_process_gives_its_tables_and_figure(tmp_path, monkeypatch):
    """The page of one thesis scenario (its five configurations of 50 ms, in this process,
    no stability margins): one row per configuration, its full-controller figure."""
    monkeypatch.setattr(sweep, "ProcessPoolBackend", InThisProcess)
    out = tmp_path / "docs" / "results.md"
    runs = results.build_results(out, tmp_path / "runs", ["duration=0.05"], workers=1, scenarios=["spring_traj2"],
                                 margins=False, methods=False)
    assert set(runs) == {"spring_traj2"} and set(runs["spring_traj2"]) == set(results.CONFIGS)
    assert all(row["status"] == "ok" for row in runs["spring_traj2"].values())
    text = out.read_text()
    assert text.count("| spring_traj2 | ") == 1 + len(results.CONFIGS)  # the full table, the ablation table
    assert (out.parent / "results" / "spring_traj2.png").stat().st_size > 0
    assert "## Ablations" in text and "## Stability margin" not in text


def test_the_methods_section_runs_each_method_at_both_steps(monkeypatch):
    """tau_n from methods 7, 8 and 9 on one scenario (50 ms, in this process) at rates.dt and
    at rates.dt / 2: one table row per method, each with its change at dt/2 and the verdict."""


    seen = []

    def task(t):
        seen.append((t["values"]["method"], t["values"]["dt_scale"], t["overrides"]))
        return in_loop.in_loop_task(t)

    monkeypatch.setattr(in_loop, "ProcessPoolBackend", lambda workers, task_fn: InThisProcess(workers, task))
    lines = results._methods_section(["duration=0.05"], 1, ["spring_traj2"])
    assert sorted(seen) == [(m, s, ["duration=0.05"]) for m in (7, 8, 9) for s in (0.5, 1.0)]
    rows = [line for line in lines if line.startswith("| spring_traj2 | ")]
    assert [r.split(" | ")[1:3] for r in rows] == [["7", "ok"], ["8", "ok"], ["9", "ok"]]
    assert all(r.rstrip(" |").endswith("%") for r in rows)
    assert "Step convergence:" in lines[2]


def test_a_figure_that_moves_two_percent_is_flagged():
    """in_loop.table marks a figure that moves by 2 % or more at dt/2, and unconverged names it."""


    row = {"scenario": "s", "method": 7, "status": "ok", "force_error_max_N": {"norm": 1.0},
           "motor_torque_rms_Nm": [0.1, 0.1, 0.1, 0.2], "ict_mean": 0.7}
    finer = {**row, "force_error_max_N": {"norm": 1.0 / 1.03}}
    (line,) = in_loop.table([row], [finer])[2:]
    assert "1.000 (moves 3.0%)" in line and "0.700 |" in line
    assert [w for w, _ in in_loop.unconverged(in_loop.step_changes([row], [finer]))] == [
        "in the loop, force_error_max_N of method 7 on s"]
    assert in_loop.unconverged(in_loop.step_changes([row], [row])) == []


@pytest.mark.slow
def test_report_runs_every_configuration_and_writes_the_page(tmp_path):
    """A short version (50 ms per run, two of the scenarios and one block scenario): 5
    configurations each, one row each, the block scenario with and without its block, the
    stability margins, the page with its tables and the full controller's figure per
    scenario."""
    out = tmp_path / "docs" / "results.md"
    names = ["spring_traj2", "transparency", "transparency_pin_friction"]
    runs = results.build_results(out, tmp_path / "runs", ["duration=0.05"], workers=2, scenarios=names)
    assert set(runs) == {"spring_traj2", "transparency", "block:transparency_pin_friction"}
    assert set(runs["block:transparency_pin_friction"]) == {"full", "without tau_oss"}
    thesis = {n: by for n, by in runs.items() if not n.startswith("block:")}
    assert all(set(by) == set(results.CONFIGS) for by in thesis.values())
    assert all(row["status"] == "ok" for by in runs.values() for row in by.values())
    text = out.read_text()
    for name in names[:2]:
        assert (out.parent / "results" / f"{name}.png").stat().st_size > 0
        # the full table, the ablation table, the margin table, a row per method of tau_n
        assert text.count(f"| {name} | ") == 1 + len(results.CONFIGS) + 1 + len(in_loop.METHODS)
    assert text.count("| transparency_pin_friction | tau_oss |") == 2
    assert "## Ablations" in text and "Floor: ≤ 2 N on every scenario" in text
    assert "## Each block where it exists for" in text and "## Stability margin" in text
    assert "## tau_n from methods 7, 8 and 9 (ch. 4)" in text
