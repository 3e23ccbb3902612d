"""The files of a teleoperation run (outputs.run_files): its metrics (teleop.metrics), the
recording of both robots (teleop.recording) and its report (teleop.figure)."""
from __future__ import annotations

from pathlib import Path

from haptic_sim.outputs.run_files import RunFiles

from .loop import simulate_teleop
from .metrics import compute


def simulate_teleop_files(scn) -> RunFiles:
    """Run the teleoperation scenario ``scn`` and return what outputs.run_files writes of it."""
    result = simulate_teleop(scn)

    def write_recording(path: Path, spawn: bool):
        from .recording import write_teleop_rrd

        return write_teleop_rrd(path, result, scn, spawn=spawn)

    def draw_report(path: Path, title: str):
        from .figure import write_teleop_report

        return write_teleop_report(path, result.log, scn.teleop.mapping.force_scale, title=title)

    return RunFiles(scn.name, result.log, compute(result, scn), scn.resolved_dict(), write_recording, draw_report)
