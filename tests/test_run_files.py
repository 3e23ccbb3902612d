"""The files of a run (outputs.run_files): every run kind writes the same five through the
same function, metrics.json last, nothing half-written on an error."""
import json

import pytest
from PIL import Image

from haptic_sim import run as run_mod
from haptic_sim.config.scenario import load_scenario
from haptic_sim.outputs import run_files
from haptic_sim.outputs.files import atomic_output
from haptic_sim.outputs.run_files import OUTPUTS
from haptic_sim.paths import SCENARIOS_DIR

DEFAULT = SCENARIOS_DIR / "default.yaml"
TELEOP = SCENARIOS_DIR / "teleop" / "contact.yaml"


@pytest.fixture
def writes(monkeypatch):
    """The folders write_run_files wrote, in call order (every run kind goes through it)."""
    called = []
    write = run_files.write_run_files

    def spy(out_dir, files, **kwargs):
        called.append(out_dir)
        return write(out_dir, files, **kwargs)

    monkeypatch.setattr(run_mod, "write_run_files", spy)  # run_scenario's
    monkeypatch.setattr(run_files, "write_run_files", spy)  # imported where it is called (dm_env)
    return called


@pytest.mark.parametrize("path,size", [(DEFAULT, (1600, 1600)), (TELEOP, (1600, 1200))], ids=["device", "teleop"])
def test_every_run_kind_writes_the_five_files_through_one_function(tmp_path, writes, path, size):
    out = tmp_path / "o"
    m = run_mod.run_scenario(load_scenario(path, ["duration=0.1"]), out)
    assert writes == [out]
    assert {p.name for p in out.iterdir()} == set(OUTPUTS)  # no temporary file left either
    on_disk = json.loads((out / "metrics.json").read_text())
    assert on_disk["outputs"] == list(OUTPUTS) == m["outputs"]
    assert on_disk["status"] == "ok" and on_disk["scenario"] == load_scenario(path).name
    assert on_disk["sim_time_s"] == pytest.approx(0.1, abs=2e-3)
    resolved = json.loads((out / "scenario.resolved.json").read_text())
    assert resolved["duration"] == 0.1 and resolved["name"] == on_disk["scenario"]
    with Image.open(out / "report.png") as png:
        assert png.format == "PNG" and png.size == size


def test_report_and_recording_may_be_left_out(tmp_path):
    m = run_mod.run_scenario(load_scenario(DEFAULT, ["duration=0.05"]), tmp_path, rrd=False, report=False)
    expected = [f for f in OUTPUTS if f not in ("run.rrd", "report.png")]
    assert m["outputs"] == expected and sorted(p.name for p in tmp_path.iterdir()) == sorted(expected)


def test_a_failed_file_leaves_no_metrics_and_no_temporary(tmp_path, monkeypatch):
    """metrics.json is written last: a folder without one holds no complete run; the file
    being written when the error came is not left half-made."""
    from haptic_sim.outputs import figures

    def fail(path, *args, **kwargs):
        with atomic_output(path) as tmp:
            tmp.write_bytes(b"half a png")
            raise OSError(28, "No space left on device")

    monkeypatch.setattr(figures, "write_report", fail)
    with pytest.raises(OSError):
        run_mod.run_scenario(load_scenario(DEFAULT, ["duration=0.05"]), tmp_path / "o")
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == ["run.rrd", "timeseries.parquet"]


def test_a_dm_env_episode_writes_the_files_of_a_run(tmp_path, writes):
    from haptic_sim.interfaces.dm_env import ControllerPolicy, HapticSimEnv

    env = HapticSimEnv(load_scenario(DEFAULT, ["duration=0.05"]))
    policy, ts = ControllerPolicy(env), env.reset()
    while not ts.last():
        ts = env.step(policy(ts))
    m = env.write_files(tmp_path, rrd=False)
    assert writes == [tmp_path] and m["status"] == "ok"
    assert {p.name for p in tmp_path.iterdir()} == set(OUTPUTS) - {"run.rrd"}
