"""``haptic-sim report``: the full controller and its ablations on the six thesis scenarios."""
import pytest

from haptic_sim.batch import sweep
from haptic_sim.batch import thesis_report as results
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
                                 margins=False)
    assert set(runs) == {"spring_traj2"} and set(runs["spring_traj2"]) == set(results.CONFIGS)
    assert all(row["status"] == "ok" for row in runs["spring_traj2"].values())
    text = out.read_text()
    assert text.count("| spring_traj2 | ") == 1 + len(results.CONFIGS)  # the full table, the ablation table
    assert (out.parent / "results" / "spring_traj2.png").stat().st_size > 0
    assert "## Ablations" in text and "## Stability margin" not in text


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
        # the full table, the ablation table, the margin table
        assert text.count(f"| {name} | ") == 1 + len(results.CONFIGS) + 1
    assert text.count("| transparency_pin_friction | tau_oss |") == 2
    assert "## Ablations" in text and "Floor: ≤ 2 N on every scenario" in text
    assert "## Each block where it exists for" in text and "## Stability margin" in text
