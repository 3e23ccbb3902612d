"""``haptic-sim run``: one scenario in, metrics.json + timeseries.parquet + run.rrd +
report.png out."""
from __future__ import annotations

import sys
import time
from pathlib import Path

from haptic_sim.config.scenario import Scenario
from haptic_sim.engine.motors import ratings_of
from haptic_sim.outputs import forked_writers
from haptic_sim.outputs.logstore import LogStorage
from haptic_sim.outputs import metrics as metrics_mod
from haptic_sim.outputs.files import remove_if_empty, write_json_atomic
from haptic_sim.phases import NoPhases, Phases


def _progress_bar(total_hint: int):
    """A tqdm bar on a terminal, shown only when the run takes more than 2 s."""
    if not sys.stderr.isatty():
        return None, None
    from tqdm import tqdm

    bar = tqdm(total=total_hint, unit="ms", delay=2.0, mininterval=0.5, leave=False, desc="simulating")
    last = [0]

    def update(k, n):
        if k - last[0] >= 100 or k == n:
            bar.update(k - last[0])
            last[0] = k

    return bar, update


def run_scenario(scn: Scenario, out_dir: Path, rrd: bool = True, spawn: bool = False, live: str | None = None,
                 report: bool = True, phases: Phases | None = None, parallel: bool = False) -> dict:
    """Simulate and write every artefact (``report``: report.png);
    returns the metrics (status "ok", "diverged" or "unstable").
    ``live``: stream the run to a Rerun viewer as it runs, "spawn" or a viewer's gRPC address.
    ``phases`` (haptic_sim.phases) records the time of the simulation's phases, of the
    metrics and of each output file (with the import of its library). ``parallel``: draw
    report.png and write run.rrd in child processes forked before the simulation
    (outputs.forked_writers: they import Pillow and rerun while it runs) while this
    process writes the other files: for one run on a machine with a free core (the CLI); a
    sweep already keeps every core busy. A run served by ``haptic-sim serve`` takes the
    server's spare Arrow writer instead of forking its own, for timeseries.parquet and
    run.rrd (forked_writers.take_spare). The log is kept in a file-backed mapping of a
    removed file in ``out_dir`` (outputs.logstore: the kernel may write its pages to the disk
    and drop them, so the run does not need the log's size in memory; the writers read the
    same pages), in memory where that cannot be made; ``out_dir`` is made first (the folders
    it made are removed again, if still empty, when the run stops on an error)."""
    if scn.teleop is not None:  # a master-slave run: its own outputs
        from haptic_sim.teleop.outputs import run_teleop

        return run_teleop(scn, out_dir, rrd=rrd, spawn=spawn)
    ph = NoPhases() if phases is None else phases
    created = [p for p in (out_dir, *out_dir.parents) if not p.exists()]
    out_dir.mkdir(parents=True, exist_ok=True)
    with LogStorage.in_directory(out_dir) as storage:
        try:
            m = _run_and_write(scn, out_dir, storage, rrd, spawn, live, report, ph, parallel)
        except BaseException:
            remove_if_empty(created)
            raise
    return m


def _run_and_write(scn: Scenario, out_dir: Path, storage: LogStorage, rrd: bool, spawn: bool, live: str | None,
                   report: bool, ph: Phases, parallel: bool) -> dict:
    """run_scenario's run, its log kept by ``storage``."""
    rrd = rrd and scn.logging.rrd
    rrd_in_child = rrd and not spawn  # spawn: this process writes run.rrd and starts the viewer
    children = {}  # output file(s) -> its writer's child, forked before any thread exists (live stream, recording)
    arrow_files = ()  # the files of the Arrow writer's child (forked_writers.ArrowProcess)
    if parallel and forked_writers.available():  # each inherits the log's file: no copy of the rows is sent
        if report:
            children["report.png"] = forked_writers.ReportProcess(storage)
        spare = forked_writers.take_spare(storage)  # haptic-sim serve's: pyarrow and rerun loaded
        if spare is not None:  # both Arrow files (this process has no pyarrow)
            arrow_files = ("timeseries.parquet", "run.rrd") if rrd_in_child else ("timeseries.parquet",)
            children[", ".join(arrow_files)] = spare
        elif rrd_in_child:  # imports rerun while this process simulates; the parquet table is written here
            arrow_files = ("run.rrd",)
            children["run.rrd"] = forked_writers.ArrowProcess(storage)
    try:
        with ph("import simulation"):  # after the forks: the children import Pillow and rerun meanwhile
            from haptic_sim.cosim import simulate
        stream = None
        if live is not None:
            from haptic_sim.outputs.live import LiveStream

            stream = LiveStream(None if live == "spawn" else live, recording_name=scn.name)
        n = int(round(scn.duration / scn.rates.Tc))
        bar, update = _progress_bar(n)
        try:
            result = simulate(scn, progress=update, live=stream, phases=ph, log_storage=storage)
        finally:
            if bar is not None:
                bar.close()
        with ph("metrics"):
            m = metrics_mod.compute(result, scn)  # status "diverged" when a metric is not a finite number
        ratings = ratings_of(result.motors)
        title = f"{scn.name} — {m['status']}"
        rrd_kwargs = dict(recording_name=scn.name, ratings=ratings)
        if "report.png" in children:
            with ph("report.png: log sent to the child"):
                children["report.png"].send(result.log, path=out_dir / "report.png", ratings=ratings, title=title)
        if arrow_files:
            name = ", ".join(arrow_files)
            with ph(f"{name}: log sent to the child"):
                children[name].send(result.log, parquet=out_dir / "timeseries.parquet"
                                    if "timeseries.parquet" in arrow_files else None,
                                    rrd=dict(path=out_dir / "run.rrd", model=result.model, **rrd_kwargs)
                                    if "run.rrd" in arrow_files else None)
    except BaseException:  # nothing to write, or only part of it sent
        for child in children.values():
            child.kill()
        raise
    m["outputs"] = (["metrics.json", "timeseries.parquet"] + (["report.png"] if report else [])
                    + (["run.rrd"] if rrd else []))
    waiting = list(children.items())  # the children not collected yet
    failed = None
    try:
        if rrd and "run.rrd" not in arrow_files:
            with ph("run.rrd"):
                from haptic_sim.outputs.recording import write_rrd

                write_rrd(out_dir / "run.rrd", result.model, result.log, spawn=spawn, **rrd_kwargs)
        if "timeseries.parquet" not in arrow_files:
            with ph("timeseries.parquet"):
                result.log.write_parquet(out_dir / "timeseries.parquet")
        if report and "report.png" not in children:
            with ph("report.png"):
                from haptic_sim.outputs.figures import write_report

                write_report(out_dir / "report.png", result.log, ratings, title=title)
        while waiting:  # every child collected before a failure is raised
            name, proc = waiting[0]
            w0 = time.perf_counter()
            try:
                cpu = proc.wait()
            except RuntimeError as exc:
                waiting.pop(0)
                failed = failed or exc
                continue
            waiting.pop(0)
            ph.add(f"{name}: waiting for the child (CPU: the child's)", time.perf_counter() - w0, cpu)
    except BaseException:  # interrupted, or a write failed here: the children stop, nothing half-made is left
        for _, proc in waiting:
            proc.kill()
        raise
    if failed is not None:
        raise failed
    with ph("scenario.resolved.json, metrics.json"):
        write_json_atomic(out_dir / "scenario.resolved.json", scn.resolved_dict())
        write_json_atomic(out_dir / "metrics.json", m)
    return m
