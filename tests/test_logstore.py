"""Where ``haptic-sim run`` keeps its log (outputs.logstore, issue 14 item 4): in a file-backed
shared mapping of a removed file of the output folder, whose pages are the kernel's to write
back and drop (none of them anonymous memory), with nothing left in the folder; the outputs
are those of a log kept in memory, a diverged run's included."""
import numpy as np
import pyarrow.parquet as pq
import pytest

from haptic_sim import cosim, run as run_mod
from haptic_sim.config.scenario import load_scenario
from haptic_sim.outputs import forked_writers, logstore
from haptic_sim.outputs.logstore import LogStorage
from haptic_sim.outputs.runlog import RunLog
from haptic_sim.paths import SCENARIOS_DIR

pytestmark = pytest.mark.skipif(not forked_writers.available(), reason="a file-backed log needs os.fork (POSIX)")

OUTPUTS = {"metrics.json", "timeseries.parquet", "report.png", "run.rrd", "scenario.resolved.json"}


def _mapping_of(layout) -> dict:
    """The smaps fields [kB] of this process's mapping of a removed log file as large as ``layout``."""
    found, fields = None, {}
    with open("/proc/self/smaps") as f:
        for line in f:
            head = line.split()
            if "-" in head[0] and len(head) >= 5 and not head[0].endswith(":"):  # a mapping's first line
                lo, hi = (int(v, 16) for v in head[0].split("-"))
                found = (logstore.FILE_PREFIX in line and line.rstrip().endswith("(deleted)")
                         and hi - lo >= layout.nbytes)
                if found and fields:
                    break
                fields = {} if found else fields
            elif found and head[0].endswith(":") and len(head) == 3:
                fields[head[0][:-1]] = int(head[1])
    return fields


def _run(tmp_path, monkeypatch, name, overrides, in_memory=False):
    """run_scenario as the CLI calls it (writers forked), and the log it made."""
    logs = []
    simulate = cosim.simulate  # run_scenario imports it after forking report.png's child

    def keep(*args, **kwargs):
        res = simulate(*args, **kwargs)
        logs.append(res.log)
        return res

    monkeypatch.setattr(cosim, "simulate", keep)
    if in_memory:  # the fallback: no mapping can be made, the run goes on in memory
        def refuse(self, layout):
            raise OSError("no mapping on this file system")

        monkeypatch.setattr(LogStorage, "_mapped", refuse)
    scn = load_scenario(SCENARIOS_DIR / "default.yaml", overrides)
    m = run_mod.run_scenario(scn, tmp_path / name, parallel=True)
    monkeypatch.undo()
    return m, logs[0]


def test_the_run_log_is_file_backed_and_leaves_no_file(tmp_path, monkeypatch):
    m, log = _run(tmp_path, monkeypatch, "o", ["duration=0.2"])
    assert m["status"] == "ok"
    assert log.file_layout is not None and log.storage.fd is None  # mapped; its descriptor closed with the run
    assert {p.name for p in (tmp_path / "o").iterdir()} == OUTPUTS  # no .runlog- file, not even a hidden one
    smaps = _mapping_of(log.file_layout)
    assert smaps, "the log's arrays are a mapping of the removed file"
    assert smaps["Anonymous"] == 0  # every page of it is the file's (page cache), none the process's own
    # the pages the loop wrote are resident: rows and poses of 201 samples, at least
    assert smaps["Rss"] * 1024 >= (log.n * (len(log.columns) + 7 * log.n_bodies) * 8) * 0.99


@pytest.mark.parametrize("overrides", [["duration=0.2"], ["duration=0.2", "device.overrides.payload_mass_kg=1e6"]],
                         ids=["ok", "diverged"])
def test_a_file_backed_log_writes_what_a_log_in_memory_writes(tmp_path, monkeypatch, overrides):
    """The same parquet columns (bar the wall time of each controller step), the same PNG and
    the same recording's entities from a log in the file as from a log in memory; a run
    stopped by a divergence writes the rows it logged up to it, no more."""
    from test_forked_writers import _contents

    ma, a = _run(tmp_path, monkeypatch, "file", overrides)
    mb, b = _run(tmp_path, monkeypatch, "memory", overrides, in_memory=True)
    assert a.file_layout is not None and b.file_layout is None
    assert ma["status"] == mb["status"]
    if len(overrides) > 1:
        assert ma["status"] in ("diverged", "unstable") and a.n < a.n_max - 1
    ta, tb = (pq.read_table(tmp_path / d / "timeseries.parquet") for d in ("file", "memory"))
    assert ta.num_rows == tb.num_rows == a.n == b.n
    for c in ta.schema.names:
        if c != "controller_step_us":
            assert np.array_equal(ta[c].to_numpy(), tb[c].to_numpy(), equal_nan=True), c
    assert (tmp_path / "file" / "report.png").read_bytes() == (tmp_path / "memory" / "report.png").read_bytes()
    ra, rb = _contents(tmp_path / "file" / "run.rrd"), _contents(tmp_path / "memory" / "run.rrd")
    assert ra.keys() == rb.keys()
    # the wall time of each step apart; repr: a diverged run's NaN equals NaN, bit for bit
    assert [k for k in ra if repr(ra[k]) != repr(rb[k])] == [("/signals/timing/controller_step", False)]


def test_a_log_made_again_in_the_same_file_starts_clean(tmp_path):
    """A second log of the storage (log_signals_of, once a controller's signals are known)
    reuses the file's pages: NaN rows and zero poses, as a log in memory starts."""
    with LogStorage.in_directory(tmp_path) as storage:
        first = RunLog(["t_s", "x"], 4, 2, storage=storage)
        first.append(np.array([1.0, 2.0]), np.ones((2, 3)), np.ones((2, 4)))
        second = RunLog(["t_s"], 3, 2, storage=storage)
    assert second.file_layout is not None and not list(tmp_path.iterdir())
    assert np.isnan(second.data).all() and not second.body_xpos.any() and not second.body_xquat.any()
