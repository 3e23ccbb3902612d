"""A run as a Rerun recording (``.rrd``): the mechanism in 3D and every logged signal.

Entity tree (all in the MuJoCo world frame, z up, metres, time line ``sim_time`` in s):

- ``/mechanism/<body>``: one entity per MuJoCo body; its geoms are static primitives in
  the body frame (from the compiled model), its pose an animated ``Transform3D``.
  The world body holds only the fixed frame (planes are skipped) and is not animated.
- ``/world/hand/x_ref`` (point) and ``/world/hand/trail`` (static line of the whole
  reference path); ``/world/end_effector/P`` (point).
- ``/world/forces/operator`` (F_op) and ``/world/forces/desired`` (F_d): arrows at the
  end effector P, :data:`FORCE_SCALE_M_PER_N` metres per newton.
- ``/ratings/motor/<k>/{nominal,peak}_{pos,neg}``: ±C_nom and ±C_max of each motor as
  constant series (when the ratings are given), for the torque panels;
- ``/signals/...``: one scalar time series per column but ``t_s``, see
  :func:`signal_path`; the series name is the column name, so the legend carries the unit.
  The terms of eq. 8.2 are ``/signals/motor/tau_f/<k>`` (and tau_d, tau_oss, tau_n), the
  internal-motion block's own signals ``/signals/internal_motion/...``.

The file carries its layout, :func:`haptic_sim.outputs.blueprint.build_blueprint` (the
panels of report.png), as its default blueprint.

Everything time-varying is sent with ``send_columns``, a call per entity for all its
samples: a ``rr.log`` call per sample costs orders of magnitude more.
"""
from __future__ import annotations

import uuid
from pathlib import Path

import mujoco
import numpy as np
import rerun as rr

from haptic_sim import signals as S
from haptic_sim.outputs.blueprint import RATINGS, build_blueprint
from haptic_sim.outputs.entities import rating_path, signal_path
from haptic_sim.outputs.files import atomic_output
from haptic_sim.outputs.runlog import RunLog

TIMELINE = "sim_time"
"""Name of the Rerun time line; values are the time column t (haptic_sim.signals.T), in seconds."""
FORCE_SCALE_M_PER_N = 0.005
"""Length of the force arrows: 5 mm per newton (10 N -> 5 cm)."""


def body_path(model: mujoco.MjModel, body_id: int) -> str:
    """``/mechanism/<body name>`` (``body_<id>`` for an unnamed body)."""
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, body_id) or f"body_{body_id}"
    return f"/mechanism/{rr.escape_entity_path_part(name)}"


def xyzw(quat_wxyz: np.ndarray) -> np.ndarray:
    """MuJoCo (w, x, y, z) quaternions -> Rerun (x, y, z, w)."""
    return np.asarray(quat_wxyz)[..., [1, 2, 3, 0]]


def _z_axis(quat_wxyz: np.ndarray) -> np.ndarray:
    """Local z axis, in the parent frame, of unit MuJoCo quaternions (n, 4) -> (n, 3)."""
    w, x, y, z = np.asarray(quat_wxyz).T
    return np.column_stack([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])


def geom_archetypes(model: mujoco.MjModel, body_id: int) -> list:
    """The body's geoms as Rerun primitives in the body frame, one batch per shape."""
    shapes: dict[int, list[int]] = {}
    for g in range(model.body_geomadr[body_id], model.body_geomadr[body_id] + model.body_geomnum[body_id]):
        shapes.setdefault(int(model.geom_type[g]), []).append(g)
    out = []
    for gtype, ids in shapes.items():
        size, pos, quat = model.geom_size[ids], model.geom_pos[ids], xyzw(model.geom_quat[ids])
        colors = np.round(np.clip(model.geom_rgba[ids], 0.0, 1.0) * 255).astype(np.uint8)
        if gtype == mujoco.mjtGeom.mjGEOM_CAPSULE:
            # MuJoCo: centred, half-length size[1] along z; Rerun: from origin to +length along z.
            base = pos - _z_axis(model.geom_quat[ids]) * size[:, 1:2]
            out.append(rr.Capsules3D(lengths=2 * size[:, 1], radii=size[:, 0], translations=base,
                                     quaternions=quat, colors=colors, fill_mode="solid"))
        elif gtype == mujoco.mjtGeom.mjGEOM_CYLINDER:
            out.append(rr.Cylinders3D(lengths=2 * size[:, 1], radii=size[:, 0], centers=pos,
                                      quaternions=quat, colors=colors, fill_mode="solid"))
        elif gtype == mujoco.mjtGeom.mjGEOM_SPHERE:
            out.append(rr.Ellipsoids3D(half_sizes=np.repeat(size[:, :1], 3, axis=1), centers=pos,
                                       quaternions=quat, colors=colors, fill_mode="solid"))
        elif gtype == mujoco.mjtGeom.mjGEOM_BOX:
            out.append(rr.Boxes3D(half_sizes=size, centers=pos, quaternions=quat, colors=colors,
                                  fill_mode="solid"))
        # planes (the floor) and meshes/heightfields are not drawn
    return out


ALL = slice(None)


def _vec3(log: RunLog, signal: S.Signal, rows: slice = ALL) -> np.ndarray | None:
    """The columns x, y, z of a per-axis signal (their ``rows``) as an (n, 3) array, or None
    if any is missing."""
    names = signal.columns()
    if not all(c in log.index for c in names):
        return None
    return np.column_stack([log.column(c)[rows] for c in names])


def send_static(rec: rr.RecordingStream, model: mujoco.MjModel, columns) -> None:
    """What does not change over a run: the frame, the geoms of every body (in the body
    frame), the styles of the points, arrows and series of a log with ``columns``."""
    rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    for b in range(model.nbody):
        for arch in geom_archetypes(model, b):
            rec.log(body_path(model, b), arch, static=True)
    has = set(columns).issuperset
    if has(S.X_REF.columns()):
        rec.log("/world/hand/x_ref", rr.Points3D.from_fields(radii=0.004, colors=(40, 120, 255)), static=True)
    if has(S.P.columns()):
        rec.log("/world/end_effector/P", rr.Points3D.from_fields(radii=0.004, colors=(230, 60, 60)), static=True)
        for name, force, color in _ARROWS:
            if has(force.columns()):
                rec.log(f"/world/forces/{name}", rr.Arrows3D.from_fields(colors=color, radii=0.0015), static=True)
    for column in columns:
        if column != S.T.column():
            rec.log(signal_path(column), rr.SeriesLines(names=column), static=True)


_ARROWS = (("operator", S.F_OP, (255, 150, 0)), ("desired", S.F_D, (0, 200, 120)))
"""The force arrows at P: entity name, force signal, colour."""


def send_rows(rec: rr.RecordingStream, model: mujoco.MjModel, log: RunLog, rows: slice = ALL,
              columns=None, poses: bool = True) -> None:
    """The samples ``rows`` of the log: body poses (``poses``), the end-effector point and
    force arrows, the hand reference and the scalar series of ``columns`` (default: all but
    t_s; the points and arrows go with their columns), one call per entity."""
    sim_time = rr.TimeColumn(TIMELINE, duration=log.column(S.T.column())[rows])
    for b in range(1, model.nbody if poses else 1):
        rec.send_columns(body_path(model, b), indexes=[sim_time], columns=rr.Transform3D.columns(
            translation=log.body_xpos[: log.n][rows, b], quaternion=xyzw(log.body_xquat[: log.n][rows, b])))
    columns = [c for c in log.columns if c != S.T.column()] if columns is None else columns
    wanted = set(columns)
    p = _vec3(log, S.P, rows)
    if p is not None and S.P.column("x") in wanted:
        rec.send_columns("/world/end_effector/P", indexes=[sim_time], columns=rr.Points3D.columns(positions=p))
        for name, force, _ in _ARROWS:
            f = _vec3(log, force, rows)
            if f is not None and force.column("x") in wanted:
                rec.send_columns(f"/world/forces/{name}", indexes=[sim_time], columns=rr.Arrows3D.columns(
                    origins=p, vectors=f * FORCE_SCALE_M_PER_N))
    x_ref = _vec3(log, S.X_REF, rows)
    if x_ref is not None and S.X_REF.column("x") in wanted:
        rec.send_columns("/world/hand/x_ref", indexes=[sim_time], columns=rr.Points3D.columns(positions=x_ref))
    for column in columns:
        rec.send_columns(signal_path(column), indexes=[sim_time],
                         columns=rr.Scalars.columns(scalars=log.data[: log.n][rows, log.index[column]]))


def send_trail(rec: rr.RecordingStream, log: RunLog) -> None:
    """The whole path of the hand reference, as a static line (once the run is over)."""
    x_ref = _vec3(log, S.X_REF)
    if x_ref is not None:
        rec.log("/world/hand/trail", rr.LineStrips3D([x_ref], radii=0.0008, colors=(40, 120, 255)), static=True)


def send_ratings(rec: rr.RecordingStream, log: RunLog, ratings: dict) -> None:
    """±C_nom and ±C_max per motor as two-point constant series over the run."""
    if not log.n:
        return
    t = log.column(S.T.column())
    ends = rr.TimeColumn(TIMELINE, duration=[t[0], t[-1]])
    for key, name in RATINGS:
        for k, c in enumerate(ratings[key], start=1):
            for sign, v in (("pos", c), ("neg", -c)):
                path = rating_path(k, name, sign)
                rec.log(path, rr.SeriesLines(names=f"{'+' if v > 0 else '-'}{key} = {abs(v):g} Nm", colors=(0, 0, 0),
                                             widths=1.0 if key == "C_nom" else 0.5), static=True)
                rec.send_columns(path, indexes=[ends], columns=rr.Scalars.columns(scalars=[v, v]))


ROWS_PER_FLUSH = 4096
"""Samples sent to the stream between two flushes: the recording's buffers hold one such
block (a few MB), not the whole run (a 100 s run's recording is about 270 MB)."""


def send_recording(rec: rr.RecordingStream, model: mujoco.MjModel, log: RunLog, ratings: dict | None = None) -> None:
    """Everything of ``log`` (recorded on ``model``) to the stream ``rec``, the samples
    :data:`ROWS_PER_FLUSH` at a time, each block flushed to the sink before the next."""
    send_static(rec, model, log.columns)
    for a in range(0, log.n, ROWS_PER_FLUSH):
        send_rows(rec, model, log, rows=slice(a, min(log.n, a + ROWS_PER_FLUSH)))
        rec.flush()
    send_trail(rec, log)
    if ratings is not None:
        send_ratings(rec, log, ratings)


def write_rrd(path, model: mujoco.MjModel, log: RunLog, application_id: str = "haptic-sim",
              spawn: bool = False, recording_name: str | None = None, ratings: dict | None = None) -> Path:
    """Write ``log`` (recorded on ``model``) to the Rerun file ``path``, with its layout
    (haptic_sim.outputs.blueprint); return the path. ``ratings`` = {"C_nom": [...],
    "C_max": [...]} per motor [N·m] are drawn on the torque panels.

    The file is complete when this returns: written under a temporary name, flushed and
    closed, then renamed. Each call has its own ``RecordingStream`` with a fresh recording
    id, never the global one, so several runs in one process do not mix. ``spawn=True``
    then spawns a viewer and streams the finished file to it (same recording id), so a
    viewer that fails to start cannot spoil the file.
    """
    if log.n_bodies != model.nbody:
        raise ValueError(f"log has {log.n_bodies} bodies, the model {model.nbody}: not its log")
    path = Path(path)
    recording_id = str(uuid.uuid4())
    blueprint = build_blueprint(log.columns, ratings=ratings is not None)
    with atomic_output(path) as tmp:
        rec = rr.RecordingStream(application_id, recording_id=recording_id)
        rec.save(tmp, default_blueprint=blueprint)
        try:
            if recording_name:
                rec.send_recording_name(recording_name)
            send_recording(rec, model, log, ratings)
            rec.flush()
        finally:
            rec.disconnect()
    if spawn:
        show(path, application_id, recording_id)
    return path


def show(path: Path, application_id: str, recording_id: str) -> None:
    """Spawn a Rerun viewer and stream the recording file ``path`` to it (its blueprint
    with it)."""
    viewer = rr.RecordingStream(application_id, recording_id=recording_id, send_properties=False)
    viewer.spawn()
    try:
        viewer.log_file_from_path(path)
        viewer.flush()
    finally:
        viewer.disconnect()
