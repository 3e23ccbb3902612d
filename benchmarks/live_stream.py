"""Slowdown of `haptic-sim run --live`: the co-simulation loop's wall time with and without
the live stream to a Rerun viewer, interleaved repeats in one process. Prints the figures;
asserts nothing.

    python benchmarks/live_stream.py [--scenario scenarios/default.yaml] [--repeats 7]
                                     [--address rerun+http://127.0.0.1:9876/proxy] [--set PATH=VALUE]

Without --address it starts a headless Rerun gRPC server (``python -m rerun --serve-grpc``)
on a free port as the viewer, and stops it at the end. The loop's wall time is the
figure (metrics.json's wall_time_s: the run clock, outputs excluded); the time the
stream's batches take inside the loop is printed beside it (the direct cost, less noisy
than the difference of two wall times on a busy machine; the SDK's own sending thread
comes on top, on another core where there is one). Reported: the median and the best (least disturbed)
of each, and their ratios. Target: live / off <= 1.10.
"""
from __future__ import annotations

import argparse
import socket
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from haptic_sim.config.scenario import load_scenario  # noqa: E402
from haptic_sim.cosim import simulate  # noqa: E402
from haptic_sim.outputs.live import LiveStream  # noqa: E402
from haptic_sim.paths import SCENARIOS_DIR  # noqa: E402


class TimedStream(LiveStream):
    """The live stream, with the time its batches take inside the loop (the last one, sent
    after the run clock stops, is not counted)."""

    def __init__(self, *a, **kw):
        super().__init__(*a, **kw)
        self.send_s = 0.0
        self.in_loop = 0

    def update(self, sim):
        t0, n = time.perf_counter(), self.batches
        super().update(sim)
        if self.batches > n:
            self.send_s += time.perf_counter() - t0
            self.in_loop += 1


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default=str(SCENARIOS_DIR / "default.yaml"))
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--address", help="a running viewer's gRPC address (default: start a headless server)")
    ap.add_argument("--set", action="append", default=[], metavar="PATH=VALUE")
    args = ap.parse_args()
    server = None
    address = args.address
    if address is None:
        port = free_port()
        server = subprocess.Popen([sys.executable, "-m", "rerun", "--serve-grpc", "--port", str(port)],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        address = f"rerun+http://127.0.0.1:{port}/proxy"
        time.sleep(3.0)
    try:
        scn = load_scenario(args.scenario, args.set)
        simulate(scn)  # one-off start-up (imports, compiled kernels)
        off, live, send, batches = [], [], [], []
        for _ in range(args.repeats):
            off.append(simulate(scn).wall_time_s)
            stream = TimedStream(address)
            live.append(simulate(scn, live=stream).wall_time_s)
            send.append(stream.send_s)
            batches.append(stream.in_loop)
    finally:
        if server is not None:
            server.terminate()
            server.wait(timeout=10)
    med, best = statistics.median, min
    print(f"scenario {scn.name}: {scn.duration:g} s simulated, {args.repeats} interleaved repeats, viewer {address}")
    print(f"loop wall time, off:  median {med(off):.3f} s, best {best(off):.3f} s")
    print(f"loop wall time, live: median {med(live):.3f} s, best {best(live):.3f} s "
          f"({med(batches):.0f} batches in the loop, {med(send) * 1e3:.0f} ms in them, median)")
    print(f"slowdown live/off: medians {med(live) / med(off):.3f}, best {best(live) / best(off):.3f}, "
          f"time in the batches / loop time (median) {med(s / o for s, o in zip(send, off)):.3f}")


if __name__ == "__main__":
    main()
