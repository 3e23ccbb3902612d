"""Scaling as the work grows: wall time and peak memory of `haptic-sim run`
against the simulated duration (1, 10, 100 s) and against the logging decimation, beside the
size of the log the run keeps. Prints the figures; asserts nothing.

    PYTHONPATH=$PWD python benchmarks/scaling.py [--scenario S] [--durations 1,10,100]
        [--decimations 1,10,100] [--decimation-duration 10] [--floor-repeats 3] [--no-rrd] [--json]

Each point is one `python -m haptic_sim.cli run S --set duration=D --set logging.decimation=N`
in a fresh process (every output written; --no-rrd passes --no-rrd to it), its wall time,
CPU time (its own and its children's, from os.wait4) and its memory. The log of a run holds,
per logged sample, every column (float64) and the pose of every body (xpos 3 + xquat 4
float64): bytes per logged sample = 8 (columns + 7 bodies), 2504 B for the default run.

Memory is the peak, over the run, of the memory the run allocates, summed over its process
and any children, sampled every 20 ms: the proportional set size of its anonymous and
shared-memory pages (Pss_Anon + Pss_Shmem, /proc/PID/smaps_rollup; heap, arrays, the log).
The libraries' file pages are left out: they are the same in every run, and their Pss
depends on the other processes of the machine that map the same files (another user's
Python). Not ru_maxrss: it starts at the launcher's own resident size (exec records the
high-water mark of the memory it replaces: vfork's, the launcher's); it is printed beside
("maxrss"), with the figures computed in a subprocess so that this launcher stays small.
"growth" is the peak above that of a 0.05 s run of the same scenario (the libraries and the
model; the largest of --floor-repeats such runs), to set against the log's bytes: a run
whose memory grows faster than its log keeps something per physics step.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from haptic_sim.paths import REPO_ROOT, SCENARIOS_DIR


def _tree(pid: int) -> list[int]:
    """``pid`` and its descendants (those alive now)."""
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        try:
            for task in os.listdir(f"/proc/{p}/task"):
                with open(f"/proc/{p}/task/{task}/children") as f:
                    todo += [int(c) for c in f.read().split()]
        except (OSError, ValueError):
            continue
    return out


def tree_pss(pid: int) -> int:
    """Pss_Anon + Pss_Shmem of process ``pid`` and its descendants [B] (0 for those gone meanwhile)."""
    total = 0
    for p in _tree(pid):
        try:
            with open(f"/proc/{p}/smaps_rollup") as f:
                total += sum(int(line.split()[1]) for line in f if line.startswith(("Pss_Anon:", "Pss_Shmem:"))) * 1024
        except (OSError, ValueError):
            continue
    return total


class PeakPss:
    """The peak of :func:`tree_pss` of ``pid``, sampled every ``interval`` s in a thread until stop()."""

    def __init__(self, pid: int, interval: float = 0.02):
        self.peak, self._pid, self._interval = 0, pid, interval
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self):
        while not self._stop.is_set():
            self.peak = max(self.peak, tree_pss(self._pid))
            self._stop.wait(self._interval)

    def stop(self) -> int:
        self._stop.set()
        self._thread.join()
        return self.peak


def one_run(scenario: Path, out: Path, overrides: list[str], outputs: bool) -> dict:
    argv = [sys.executable, "-m", "haptic_sim.cli", "run", str(scenario), "--out", str(out)]
    for o in overrides:
        argv += ["--set", o]
    if not outputs:
        argv.append("--no-rrd")
    t0 = time.perf_counter()
    p = subprocess.Popen(argv, cwd=REPO_ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    sampler = PeakPss(p.pid)
    err = p.stderr.read().decode()  # until the run closes it (exits), so that a long traceback cannot block it
    _, status, ru = os.wait4(p.pid, 0)
    wall = time.perf_counter() - t0
    peak = sampler.stop()
    p.returncode = os.waitstatus_to_exitcode(status)
    if p.returncode not in (0, 3):
        raise RuntimeError(f"{argv}: exit {p.returncode}\n{err}")
    m = json.loads((out / "metrics.json").read_text())
    files = {f.name: f.stat().st_size for f in out.iterdir() if f.is_file()}
    return {"wall_s": wall, "cpu_s": ru.ru_utime + ru.ru_stime, "peak_pss_B": peak,
            "maxrss_B": ru.ru_maxrss * 1024,
            "loop_s": m["wall_time_s"], "samples": m["samples"], "status": m["status"], "files_B": files}


def bytes_per_sample(scenario: Path) -> int:
    """8 (columns + 7 bodies) for the scenario's log, read from a log the loop builds, in a
    subprocess (this process stays small: see the module's docstring)."""
    code = ("import sys; from haptic_sim.config.scenario import load_scenario; from haptic_sim.cosim import simulate; "
            "log = simulate(load_scenario(sys.argv[1], ['duration=0.01'])).log; "
            "print((log.data.nbytes + log.body_xpos.nbytes + log.body_xquat.nbytes) // log.n_max)")
    return int(subprocess.run([sys.executable, "-c", code, str(scenario)], cwd=REPO_ROOT, check=True,
                              capture_output=True, text=True).stdout.split()[-1])


def _floats(text):
    return [float(v) for v in text.split(",") if v.strip()]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default=str(SCENARIOS_DIR / "default.yaml"))
    ap.add_argument("--durations", default="1,10,100")
    ap.add_argument("--decimations", default="1,10,100")
    ap.add_argument("--decimation-duration", type=float, default=10.0)
    ap.add_argument("--floor-repeats", type=int, default=3, help="0.05 s runs whose largest peak is the floor")
    ap.add_argument("--no-rrd", action="store_true", help="the runs write no run.rrd")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    scenario = Path(args.scenario).resolve()
    outputs = not args.no_rrd
    bps = bytes_per_sample(scenario)
    res = {"scenario": str(scenario), "bytes_per_logged_sample": bps, "outputs": outputs,
           "duration": [], "decimation": []}
    with tempfile.TemporaryDirectory(prefix="scaling-") as tmp:
        one_run(scenario, Path(tmp) / "warm", ["duration=0.05"], outputs)  # numba cache warm
        floors = [one_run(scenario, Path(tmp) / f"floor{i}", ["duration=0.05"], outputs)
                  for i in range(max(1, args.floor_repeats))]
        floor = max(floors, key=lambda r: r["peak_pss_B"])
        floor["peaks_pss_B"] = [r["peak_pss_B"] for r in floors]
        res["floor"] = floor
        for d in _floats(args.durations):
            r = one_run(scenario, Path(tmp) / f"d{d:g}", [f"duration={d}"], outputs)
            res["duration"].append({"duration_s": d, **r})
        for n in _floats(args.decimations):
            r = one_run(scenario, Path(tmp) / f"n{n:g}", [f"duration={args.decimation_duration}",
                                                         f"logging.decimation={int(n)}"], outputs)
            res["decimation"].append({"decimation": int(n), "duration_s": args.decimation_duration, **r})
    for r in res["duration"] + res["decimation"]:
        r["log_B"] = r["samples"] * bps
        r["growth_B"] = r["peak_pss_B"] - floor["peak_pss_B"]
    if args.json:
        print(json.dumps(res, indent=2))
        return 0
    mb = 1e6
    print(f"{scenario.name}: {bps} bytes per logged sample; a 0.05 s run peaks at {floor['peak_pss_B'] / mb:.0f} MB "
          f"(the largest of {', '.join(f'{v / mb:.0f}' for v in floor['peaks_pss_B'])}) "
          f"({'every output' if outputs else 'no run.rrd'})")
    print(f"{'point':<22}{'wall s':>9}{'CPU s':>9}{'loop s':>9}{'samples':>9}{'log MB':>9}{'peak MB':>9}"
          f"{'growth MB':>10}{'growth/log':>11}{'maxrss MB':>10}  files MB")
    for key, label in (("duration", "duration {duration_s:g} s"), ("decimation", "decimation {decimation}")):
        for r in res[key]:
            files = ", ".join(f"{k} {v / mb:.1f}" for k, v in sorted(r["files_B"].items()) if v > 1e5)
            print(f"{label.format(**r):<22}{r['wall_s']:>9.2f}{r['cpu_s']:>9.2f}{r['loop_s']:>9.2f}{r['samples']:>9d}"
                  f"{r['log_B'] / mb:>9.1f}{r['peak_pss_B'] / mb:>9.0f}{r['growth_B'] / mb:>10.0f}"
                  f"{r['growth_B'] / r['log_B']:>11.2f}{r['maxrss_B'] / mb:>10.0f}  {files}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
