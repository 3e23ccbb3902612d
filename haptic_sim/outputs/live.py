"""``haptic-sim run SCENARIO --live``: the run streamed to a Rerun viewer while it runs.

The same entities and layout as run.rrd (haptic_sim.outputs.recording, .blueprint), at
:data:`RATE_HZ` samples per simulated second (run.rrd keeps every one), sent in batches:
every :data:`EVERY_S` of wall-clock time the samples logged since the last batch go out, one
``send_columns`` call per entity, and never more often than :data:`BUDGET` allows, so the
loop pays at most a few per cent (benchmarks/live_stream.py measures it). The columns the
loop fills after the run (the hand reference x_ref, the force error, the device's post-run columns) and the ratings
follow when it ends. The viewer is spawned, or reached at a gRPC address
(``rerun+http://HOST:9876/proxy``, what ``rerun`` prints when it starts).

The numbers of the run do not depend on the stream: the loop's state is only read.
"""
from __future__ import annotations

import time
import uuid

import rerun as rr

from haptic_sim.outputs.blueprint import build_blueprint
from haptic_sim.engine.motors import ratings_of
from haptic_sim.outputs.recording import send_ratings, send_rows, send_static, send_trail
from haptic_sim.signals import T

EVERY_S = 0.5
"""Wall-clock time between two batches [s], at least."""
RATE_HZ = 100.0
"""Samples per simulated second the viewer gets (every n-th logged sample; run.rrd has them all)."""
BUDGET = 0.04
"""The share of the loop's wall-clock time the batches may take: after a batch that took
T, the next waits at least T / BUDGET (so a slow viewer or a busy machine gets fewer,
larger batches rather than a slower run)."""


class LiveStream:
    """A hook of :func:`haptic_sim.cosim.simulate` (``live=``): ``start(sim)`` before the
    clock, ``update(sim)`` after each logged sample, ``finish(sim)`` after the run."""

    def __init__(self, address: str | None = None, recording_name: str | None = None, every_s: float = EVERY_S,
                 rate_hz: float | None = RATE_HZ, application_id: str = "haptic-sim"):
        self.address, self.recording_name, self.rate_hz = address, recording_name, rate_hz
        self.every_s, self.application_id = every_s, application_id
        self.rec: rr.RecordingStream | None = None
        self.batches = 0

    def start(self, sim) -> None:
        log = sim.log
        self._live = [c for c in log.columns if c != T.column() and c not in sim.post_columns]
        self.ratings = ratings_of(sim.motors)
        blueprint = build_blueprint(log.columns, ratings=True)
        rec = self.rec = rr.RecordingStream(self.application_id, recording_id=str(uuid.uuid4()))
        if self.address:
            rec.connect_grpc(self.address, default_blueprint=blueprint)
        else:
            rec.spawn(default_blueprint=blueprint)
        if self.recording_name:
            rec.send_recording_name(self.recording_name)
        send_static(rec, sim.model, log.columns)
        period = sim.Tc * sim.scn.logging.decimation  # between two logged samples
        self._step = 1 if self.rate_hz is None else max(1, int(round(1.0 / (self.rate_hz * period))))
        self._next = 0  # the next row to send
        self._due = time.perf_counter() + self.every_s

    def update(self, sim) -> None:
        if time.perf_counter() < self._due:
            return
        t0 = time.perf_counter()
        self._send(sim)
        t1 = time.perf_counter()
        self._due = t1 + max(self.every_s, (t1 - t0) / BUDGET)

    def _send(self, sim) -> None:
        log = sim.log
        if log.n > self._next:
            rows = slice(self._next, log.n, self._step)
            send_rows(self.rec, sim.model, log, rows, self._live)
            self._next = rows.start + len(range(*rows.indices(log.n))) * self._step
            self.batches += 1

    def finish(self, sim) -> None:
        """The last samples, then what the run computes at its end; the stream is closed."""
        try:
            self._send(sim)
            post = [c for c in sim.post_columns if c in sim.log.index]
            if sim.log.n:
                send_rows(self.rec, sim.model, sim.log, slice(0, sim.log.n, self._step), columns=post,
                          poses=False)
                send_trail(self.rec, sim.log)
                send_ratings(self.rec, sim.log, self.ratings)
            self.rec.flush()
        finally:
            self.rec.disconnect()
