"""``haptic-sim run``: one scenario in, the run's files out (outputs.run_files), and the
one-line summary it prints."""
from __future__ import annotations

import sys
from pathlib import Path

from haptic_sim.config.scenario import Scenario
from haptic_sim.outputs.files import remove_if_empty
from haptic_sim.outputs.run_files import RunFiles, write_run_files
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
                 report: bool = True, phases: Phases | None = None) -> dict:
    """Simulate ``scn`` (one device, or a teleoperation run) and write its files into
    ``out_dir`` (outputs.run_files: ``rrd`` run.rrd, ``spawn`` then shown in a viewer,
    ``report`` report.png); returns the metrics (status "ok", "diverged" or "unstable").
    ``live``: stream the run to a Rerun viewer as it runs, "spawn" or a viewer's gRPC
    address (one device). ``phases`` (haptic_sim.phases) records the time of the
    simulation's phases, of the metrics and of each file. ``out_dir`` is made first; the
    folders it made are removed again, if still empty, when the run stops on an error."""
    ph = NoPhases() if phases is None else phases
    created = [p for p in (out_dir, *out_dir.parents) if not p.exists()]
    out_dir.mkdir(parents=True, exist_ok=True)
    try:
        if scn.teleop is not None:  # two plants: their own loop, metrics, recording and report
            from haptic_sim.teleop.outputs import simulate_teleop_files

            files = simulate_teleop_files(scn)
        else:
            files = cosim_files(scn, _simulate(scn, live, ph), ph)
        return write_run_files(out_dir, files, rrd=rrd and scn.logging.rrd, report=report, spawn=spawn, phases=ph)
    except BaseException:
        remove_if_empty(created)
        raise


def _simulate(scn: Scenario, live: str | None, ph: Phases):
    """The run of one device (haptic_sim.cosim.simulate), with a progress bar on a terminal."""
    with ph("import simulation"):
        from haptic_sim.cosim import simulate
    stream = None
    if live is not None:
        from haptic_sim.outputs.live import LiveStream

        stream = LiveStream(None if live == "spawn" else live, recording_name=scn.name)
    bar, update = _progress_bar(int(round(scn.duration / scn.rates.Tc)))
    try:
        return simulate(scn, progress=update, live=stream, phases=ph)
    finally:
        if bar is not None:
            bar.close()


def cosim_files(scn: Scenario, result, phases: Phases | None = None) -> RunFiles:
    """The files of a run of one device (``result``: a haptic_sim.cosim.RunResult, from
    simulate() or a dm_env episode): its metrics (outputs.metrics), the recording of its
    model (outputs.recording) and the report (outputs.figures), both with the motors'
    torque ratings."""
    from haptic_sim.engine.motors import ratings_of
    from haptic_sim.outputs import metrics as metrics_mod

    with (NoPhases() if phases is None else phases)("metrics"):
        m = metrics_mod.compute(result, scn)  # status "diverged" when a metric is not a finite number
    ratings = ratings_of(result.motors)

    def write_recording(path: Path, spawn: bool):
        from haptic_sim.outputs.recording import write_rrd

        return write_rrd(path, result.model, result.log, spawn=spawn, recording_name=scn.name, ratings=ratings)

    def draw_report(path: Path, title: str):
        from haptic_sim.outputs.figures import write_report

        return write_report(path, result.log, ratings, title=title)

    return RunFiles(scn.name, result.log, m, scn.resolved_dict(), write_recording, draw_report)


def _number(x, fmt: str, scale: float = 1.0) -> str:
    return "n/a" if x is None else format(scale * x, fmt)


def summary(m: dict, out_dir: Path) -> str:
    """The line ``haptic-sim run`` prints: the scenario, its status (and why), the simulated
    and the wall time, the headline figures of its run kind, where the files are."""
    rtf = m.get("realtime_factor")
    parts = [f"sim {m['sim_time_s']:.3f} s in {m['wall_time_s']:.2f} s" + ("" if rtf is None else f" (x{rtf:.1f})")]
    if "force_ratio_contact" in m:  # a teleoperation run (haptic_sim.teleop.metrics)
        parts += [f"master-slave error max {_number(m['position_error_free_m']['max'], '.2f', 1e3)} mm free",
                  f"force ratio in contact {_number(m['force_ratio_contact'], '.3f')}"]
    else:
        fe = (m.get("force_error_max_N") or {}).get("norm")
        parts.append("no force sensor" if fe is None else f"max |F_d - F_m| = {fe:.3f} N")
    reason = f" ({m['reason']})" if m["reason"] else ""
    return f"{m['scenario']}: {m['status']}{reason}; {'; '.join(parts)}; outputs in {out_dir}/"
