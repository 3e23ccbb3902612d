"""The files of a run, for every run kind: metrics.json, timeseries.parquet, run.rrd,
report.png and scenario.resolved.json, written one after another by :func:`write_run_files`.

A run kind (``haptic-sim run`` of one device, a teleoperation run, a sweep's artefacts, a
dm_env episode) hands over a :class:`RunFiles`: its log, its metrics, its resolved scenario
and the two writers that depend on what it simulated (the recording of its models, the
report's panels). Each file is written atomically (outputs.files.atomic_output: the user's
umask, no half-written file on an error), metrics.json last, so that a folder with a
metrics.json holds the complete run.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from haptic_sim.outputs.files import write_json_atomic
from haptic_sim.outputs.runlog import RunLog
from haptic_sim.phases import NoPhases, Phases

OUTPUTS = ("metrics.json", "timeseries.parquet", "report.png", "run.rrd", "scenario.resolved.json")
"""Every file of a run; report.png and run.rrd may be left out (``--no-report``, ``--no-rrd``)."""


@dataclass(frozen=True)
class RunFiles:
    """What a run kind gives :func:`write_run_files`.

    ``write_recording(path, spawn)`` writes run.rrd at ``path`` (atomically) and, where
    ``spawn``, opens it in a spawned viewer; ``draw_report(path, title)`` draws report.png at
    ``path`` (atomically)."""

    name: str  #: the scenario's name (the report's title)
    log: RunLog
    metrics: dict  #: metrics.json's fields; its "outputs" is set by write_run_files
    resolved: dict  #: the scenario with every default filled in (Scenario.resolved_dict())
    write_recording: Callable[[Path, bool], object]
    draw_report: Callable[[Path, str], object]


def write_run_files(out_dir: Path, files: RunFiles, rrd: bool = True, report: bool = True, spawn: bool = False,
                    phases: Phases | None = None) -> dict:
    """Write the run's files into ``out_dir`` (which exists): timeseries.parquet, run.rrd
    (``rrd``; ``spawn``: then shown in a viewer), report.png (``report``; titled with the
    scenario's name and the run's status), scenario.resolved.json, metrics.json. Returns the
    metrics, their "outputs" the files written. ``phases`` (haptic_sim.phases) times each
    file."""
    ph = NoPhases() if phases is None else phases
    m = files.metrics
    m["outputs"] = [f for f in OUTPUTS if (rrd or f != "run.rrd") and (report or f != "report.png")]
    with ph("timeseries.parquet"):
        files.log.write_parquet(out_dir / "timeseries.parquet")
    if rrd:
        with ph("run.rrd"):
            files.write_recording(out_dir / "run.rrd", spawn)
    if report:
        with ph("report.png"):
            files.draw_report(out_dir / "report.png", f"{files.name} — {m['status']}")
    with ph("scenario.resolved.json, metrics.json"):
        write_json_atomic(out_dir / "scenario.resolved.json", files.resolved)
        write_json_atomic(out_dir / "metrics.json", m)
    return m
