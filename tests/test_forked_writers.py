"""report.png, timeseries.parquet and run.rrd written by forked children (outputs.forked_writers): the same files
as written in-process, a failure in a child is an error of the run, nothing left behind."""
import numpy as np
import pytest

from haptic_sim.config.scenario import load_scenario
from haptic_sim.outputs import forked_writers
from haptic_sim.outputs.logstore import LogStorage
from haptic_sim.outputs.runlog import RunLog
from haptic_sim.paths import SCENARIOS_DIR
from haptic_sim.run import run_scenario

pytestmark = pytest.mark.skipif(not forked_writers.available(), reason="needs os.fork")


def test_the_child_draws_the_same_png_as_the_process(tmp_path):
    scn = load_scenario(SCENARIOS_DIR / "default.yaml", ["duration=0.2"])
    a = run_scenario(scn, tmp_path / "a", rrd=False)
    b = run_scenario(scn, tmp_path / "b", rrd=False, parallel=True)
    assert (tmp_path / "a" / "report.png").read_bytes() == (tmp_path / "b" / "report.png").read_bytes()
    assert a["force_error_max_N"] == b["force_error_max_N"]


def _wave_log(storage=None) -> RunLog:
    cols = ["t_s", "F_m_x_N", "tau_m_1_Nm"]
    log = RunLog(cols, 3000, n_bodies=0, storage=storage)
    t = np.arange(3000) * 1e-3
    for k in range(3000):
        log.append(np.array([t[k], np.sin(7 * t[k]), 0.1 * np.cos(3 * t[k])]), np.zeros((0, 3)), np.zeros((0, 4)))
    return log


def test_rows_in_the_log_file_draw_what_rows_sent_through_the_pipe_draw(tmp_path):
    """A log kept in the file of the child's LogStorage (made after the fork) is read by the
    child where it is (nothing sent but the header) and gives the PNG of the same log sent
    through the pipe."""
    ratings = {"C_nom": [0.3], "C_max": [0.6]}
    with LogStorage.in_directory(tmp_path) as storage:
        assert storage.file_backed
        in_file = forked_writers.ReportProcess(storage)
        log = _wave_log(storage)
        assert log.file_layout is not None
        in_file.send(log, path=tmp_path / "in_file.png", ratings=ratings, title="wave")
        in_file.wait()
    piped = forked_writers.ReportProcess()
    piped.send(_wave_log(), path=tmp_path / "piped.png", ratings=ratings, title="wave")
    piped.wait()
    assert (tmp_path / "in_file.png").read_bytes() == (tmp_path / "piped.png").read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in_file.png", "piped.png"]


def test_a_failing_child_fails_the_run(tmp_path):
    log = RunLog(["t_s", "tau_m_1_Nm"], 5, n_bodies=0)
    for k in range(5):
        log.append(np.array([k * 1e-3, 0.1]), np.zeros((0, 3)), np.zeros((0, 4)))
    child = forked_writers.ReportProcess()
    child.send(log, path=tmp_path / "report.png", ratings={"C_nom": [0.3], "C_max": []}, title="broken ratings")  # no C_max
    with pytest.raises(RuntimeError, match="report.png could not be drawn"):
        child.wait()
    assert not list(tmp_path.iterdir()), "no file, not even a temporary one"


@pytest.mark.parametrize("kind", [forked_writers.ReportProcess, forked_writers.ArrowProcess])
def test_kill_before_any_log_leaves_nothing(tmp_path, kind):
    child = kind()
    child.kill()
    assert not list(tmp_path.iterdir())


def test_killing_an_earlier_child_does_not_wait_for_a_later_one(tmp_path):
    """Each child closes the pipes of the children forked before it: an earlier one sees the
    end of its pipe when the parent stops it (it used to wait for ever, the later child
    holding its pipe open, whenever a run stopped between the forks and the sending)."""
    import time

    first, second = forked_writers.ReportProcess(), forked_writers.ArrowProcess()
    t0 = time.monotonic()
    first.wait()  # nothing sent: the pipe's end reaches the first child at once
    assert time.monotonic() - t0 < 30
    second.kill()


def test_a_child_stopped_while_it_writes_leaves_no_file(tmp_path):
    """kill() while the child writes: neither the file nor its temporary stays."""
    child = forked_writers.ReportProcess()
    child.send(_wave_log(), path=tmp_path / "report.png", ratings={"C_nom": [0.3], "C_max": [0.6]}, title="w")
    child.kill()
    assert [p.name for p in tmp_path.iterdir() if p.name != "report.png"] == []


def _contents(path) -> dict:
    """{(entity, static): {column: values}} of the file's only recording, row ids and the
    start time left out (they are fresh in every file)."""
    from rerun.chunk import RrdReader

    reader = RrdReader(path)
    (entry,) = reader.recordings()
    out: dict = {}
    for ch in reader.store(store=entry).stream().to_chunks():
        batch = ch.to_record_batch()
        cols = out.setdefault((ch.entity_path, ch.is_static), {})
        for name in batch.schema.names:
            if "RowId" not in name and name != "RecordingInfo:start_time":
                cols.setdefault(name, []).extend(batch.column(name).to_pylist())
    return out


def test_the_rrd_child_writes_the_same_recording_as_the_process(tmp_path):
    """run.rrd written by the forked child (pandas kept out, rerun in strict mode) holds the
    same entities, components and values as the one written in-process from the same run."""
    from haptic_sim.cosim import simulate
    from haptic_sim.engine.motors import ratings_of
    from haptic_sim.outputs.recording import write_rrd

    res = simulate(load_scenario(SCENARIOS_DIR / "default.yaml", ["duration=0.2"]))
    kwargs = dict(recording_name="same", ratings=ratings_of(res.motors))
    write_rrd(tmp_path / "a.rrd", res.model, res.log, **kwargs)
    child = forked_writers.ArrowProcess()  # the log through the pipe
    child.send(res.log, rrd=dict(path=tmp_path / "b.rrd", model=res.model, **kwargs))
    child.wait()
    a, b = _contents(tmp_path / "a.rrd"), _contents(tmp_path / "b.rrd")
    assert a.keys() == b.keys() and len(a) > 100
    for key in a:
        assert a[key] == b[key], key


def test_a_failing_rrd_child_fails_the_run(tmp_path):
    log = RunLog(["t_s"], 3, n_bodies=1)  # a log of one body for a model of many: write_rrd refuses it
    for k in range(3):
        log.append(np.array([k * 1e-3]), np.zeros((1, 3)), np.zeros((1, 4)))
    import mujoco

    from haptic_sim.paths import DEFAULT_MODEL

    child = forked_writers.ArrowProcess()
    child.send(log, rrd=dict(path=tmp_path / "run.rrd", model=mujoco.MjModel.from_xml_path(str(DEFAULT_MODEL))))
    with pytest.raises(RuntimeError, match="^run.rrd could not be written"):
        child.wait()
    assert not list(tmp_path.iterdir()), "no file, not even a temporary one"


def _ready_spare(close=frozenset()):
    """A spare Arrow writer (as haptic-sim serve forks it), once it says its libraries are
    imported; this process is its parent here, so it collects it (os.waitpid)."""
    import time

    pid, fd = forked_writers.fork_spare(set(close))
    deadline = time.monotonic() + 60
    while not forked_writers.spare_ready(fd):
        assert time.monotonic() < deadline, "the spare did not get ready in 60 s"
        time.sleep(0.02)
    return pid, fd


def _tables_equal(a, b):
    import pyarrow.parquet as pq

    ta, tb = pq.read_table(a), pq.read_table(b)
    assert ta.column_names == tb.column_names and ta.num_rows == tb.num_rows > 0
    for c in ta.column_names:
        np.testing.assert_array_equal(ta.column(c).to_numpy(), tb.column(c).to_numpy(), err_msg=c)


def test_an_adopted_spare_writes_what_a_fresh_child_writes(tmp_path, monkeypatch):
    """The spare of haptic-sim serve (its libraries imported before the run, the log file's
    descriptor, the working directory and the environment handed over its socket) writes the
    parquet table the run's own process writes and the recording a child forked for the run
    writes, from the same log kept in the same file; and it answers its exit code and the
    CPU time of its job."""
    import os

    from haptic_sim.cosim import simulate
    from haptic_sim.engine.motors import ratings_of

    with LogStorage.in_directory(tmp_path) as storage:
        res = simulate(load_scenario(SCENARIOS_DIR / "default.yaml", ["duration=0.2"]), log_storage=storage)
        assert res.log.file_layout is not None
        kwargs = dict(recording_name="same", ratings=ratings_of(res.motors))
        fresh = forked_writers.ArrowProcess(storage)
        fresh.send(res.log, rrd=dict(path=tmp_path / "a.rrd", model=res.model, **kwargs))
        fresh.wait()
        res.log.write_parquet(tmp_path / "a.parquet")
        pid, fd = _ready_spare()
        (tmp_path / "sub").mkdir()
        monkeypatch.chdir(tmp_path)  # a relative path is the adopter's
        spare = forked_writers.ArrowProcess.adopt(pid, fd, storage)
        spare.send(res.log, parquet="sub/b.parquet", rrd=dict(path=tmp_path / "b.rrd", model=res.model, **kwargs))
        cwd = os.getcwd()
        cpu = spare.wait()
    _, status = os.waitpid(pid, 0)
    assert os.waitstatus_to_exitcode(status) == 0 and 0 < cpu < 60
    assert os.getcwd() == cwd
    _tables_equal(tmp_path / "a.parquet", tmp_path / "sub" / "b.parquet")
    a, b = _contents(tmp_path / "a.rrd"), _contents(tmp_path / "b.rrd")
    assert a.keys() == b.keys() and len(a) > 100
    for key in a:
        assert a[key] == b[key], key


def test_a_failing_spare_fails_the_run_and_a_killed_one_leaves_nothing(tmp_path):
    import os

    import mujoco

    from haptic_sim.paths import DEFAULT_MODEL

    log = RunLog(["t_s"], 3, n_bodies=1)  # one body for a model of many: write_rrd refuses it
    for k in range(3):
        log.append(np.array([k * 1e-3]), np.zeros((1, 3)), np.zeros((1, 4)))
    pid, fd = _ready_spare()
    spare = forked_writers.ArrowProcess.adopt(pid, fd, None)
    spare.send(log, parquet=tmp_path / "t.parquet",
               rrd=dict(path=tmp_path / "run.rrd", model=mujoco.MjModel.from_xml_path(str(DEFAULT_MODEL))))
    with pytest.raises(RuntimeError, match="^timeseries.parquet, run.rrd could not be written"):
        spare.wait()
    assert os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1]) == 1
    assert [p.name for p in tmp_path.iterdir()] == ["t.parquet"], "no run.rrd, not even a temporary one"
    pid, fd = _ready_spare()
    spare = forked_writers.ArrowProcess.adopt(pid, fd, None)
    spare.send(_wave_log(), parquet=tmp_path / "w.parquet", rrd=None)
    spare.kill()
    os.waitpid(pid, 0)
    assert sorted(p.name for p in tmp_path.iterdir() if p.name != "w.parquet") == ["t.parquet"]


def test_a_held_spare_is_taken_once_and_an_unused_one_ends_with_its_socket(tmp_path):
    """take_spare takes the spare this process holds (and says so on the taken pipe) once;
    a spare whose socket ends without a job exits 0, writing nothing."""
    import os

    pid, fd = _ready_spare()
    taken_r, taken_w = os.pipe()
    forked_writers.hold_spare(pid, fd, taken_w)
    spare = forked_writers.take_spare(None)
    assert spare.pid == pid and os.read(taken_r, 1) == b"T"
    assert forked_writers.take_spare(None) is None
    spare.send(_wave_log(), parquet=tmp_path / "spare.parquet", rrd=None)
    spare.wait()
    os.waitpid(pid, 0)
    _wave_log().write_parquet(tmp_path / "here.parquet")
    _tables_equal(tmp_path / "here.parquet", tmp_path / "spare.parquet")
    os.close(taken_r)
    pid, fd = _ready_spare()
    os.close(fd)
    assert os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1]) == 0
    assert len(list(tmp_path.iterdir())) == 2
