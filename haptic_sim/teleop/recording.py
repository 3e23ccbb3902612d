"""A teleoperation run as one Rerun recording: both robots in 3D, the block, the forces at both
ends, every signal, laid out by a blueprint.

Entity tree (scene frame of haptic_sim/teleop/scene.py: the master at MASTER_BASE, the slave
at SLAVE_BASE, z up, metres; time line ``sim_time``):

- ``/scene/fixed``: the fixed geoms of the composed scene (both frames, the block);
- ``/master/<body>``, ``/slave/<body>``: the moving bodies of each robot (static geoms in the
  body frame, animated Transform3D): two separate entities trees;
- ``/master/markers/hand`` (the hand reference), ``/master/markers/knob`` (P),
  ``/master/forces/felt`` (F_h = -F_op, what the operator feels) and
  ``/master/forces/rendered`` (F_d), in the scene frame (not under a body: a body's
  transform would move them);
- ``/slave/markers/wrist`` (P_s), ``/slave/markers/reference`` (the point its servo tracks),
  ``/slave/forces/contact`` (F_e at the probe tip);
- ``/signals/<group>/<column>``: every logged column, grouped master / slave / channel /
  stabiliser, and ``/signals/compare/...``: felt and contact force, master (mapped) and slave
  position, per axis, the series the blueprint's comparison panels show.
"""
from __future__ import annotations

import uuid
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from haptic_sim import signals as S
from haptic_sim.outputs.files import atomic_output
from haptic_sim.outputs.recording import TIMELINE, geom_archetypes, xyzw, show
from haptic_sim.signals import AXES

from .scene import MASTER_BASE, SLAVE_BASE, build_scene_spec

FORCE_SCALE_M_PER_N = 0.005  #: 5 mm of arrow per newton


def signal_path(column: str) -> str:
    """``/signals/<group>/<column>``: a teleoperation signal's own path (its group: slave,
    channel or stabiliser; haptic_sim.signals.TELEOP), ``/signals/slave/...`` for the slave's
    columns, ``/signals/master/...`` for the master's."""
    c = S.parse(column)
    if c is not None and c.signal in S.TELEOP:
        return c.signal.path(c.index)
    return f"/signals/{'slave' if c is not None and c.slave else 'master'}/{column}"


def compare_path(what: str, axis: str) -> str:
    return f"/signals/compare/{what}/{axis}"


def build_blueprint() -> rrb.Blueprint:
    """Both robots in 3D on the left; on the right the force felt at the master against the
    contact force at the slave and the master's (mapped) against the slave's position, per
    axis, then the channel, the stabiliser's energies and every signal in tabs."""
    force = [rrb.TimeSeriesView(name=f"force {a}: felt at the master vs contact at the slave [N]", origin="/",
                                contents=[compare_path("felt_N", a), compare_path("contact_N", a)]) for a in AXES]
    pos = [rrb.TimeSeriesView(name=f"position {a}: master (mapped) vs slave [m]", origin="/",
                              contents=[compare_path("master_m", a), compare_path("slave_m", a)]) for a in AXES]
    tabs = rrb.Tabs(
        rrb.TimeSeriesView(name="channel: age of the packet held [ms]", origin="/signals/channel"),
        rrb.TimeSeriesView(name="stabiliser: energies [J]", origin="/signals/stabiliser",
                           contents=["/signals/stabiliser/E_*", "/signals/stabiliser/W_*"]),
        rrb.TimeSeriesView(name="master signals", origin="/signals/master"),
        rrb.TimeSeriesView(name="slave signals", origin="/signals/slave"))
    scene = rrb.Spatial3DView(name="master (left) and slave (right)", origin="/",
                              contents=["/scene/**", "/master/**", "/slave/**"])
    right = rrb.Vertical(rrb.Horizontal(*force), rrb.Horizontal(*pos), tabs, row_shares=[2, 2, 2])
    return rrb.Blueprint(rrb.Horizontal(scene, right, column_shares=[2, 3]), rrb.TimePanel(state="expanded"),
                         collapse_panels=False)


def _vec(log, signal: S.Signal, slave: bool = False):
    """The (n, 3) series of a per-axis signal (``slave``: the slave's)."""
    return np.column_stack([log.column(S.slave_column(c) if slave else c) for c in signal.columns()])


def write_teleop_rrd(path, result, scn, spawn: bool = False) -> Path:
    """Write the run's recording (atomic; its own RecordingStream, the blueprint embedded)."""
    log = result.log
    scene = build_scene_spec(scn.teleop.slave).compile()
    index = {name: k for k, name in enumerate(log.body_names)}
    path = Path(path)
    with atomic_output(path) as tmp:
        recording_id = str(uuid.uuid4())
        rec = rr.RecordingStream("haptic-sim", recording_id=recording_id)
        rec.save(tmp, default_blueprint=build_blueprint())
        try:
            rec.send_recording_name(scn.name)
            rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
            t = rr.TimeColumn(TIMELINE, duration=log.column(S.T.column()))
            for arch in geom_archetypes(scene, 0):
                rec.log("/scene/fixed", arch, static=True)
            for b in range(1, scene.nbody):
                name = scene.body(b).name
                side, _, own = name.partition("/")
                k = index.get(name)
                if k is None or side not in ("master", "slave"):
                    continue
                offset = MASTER_BASE if side == "master" else SLAVE_BASE
                ent = f"/{side}/{rr.escape_entity_path_part(own)}"
                for arch in geom_archetypes(scene, b):
                    rec.log(ent, arch, static=True)
                rec.send_columns(ent, indexes=[t], columns=rr.Transform3D.columns(
                    translation=log.body_xpos[: log.n, k] + offset, quaternion=xyzw(log.body_xquat[: log.n, k])))
            P, x_ref = _vec(log, S.P) + MASTER_BASE, _vec(log, S.X_REF) + MASTER_BASE
            P_s = _vec(log, S.P, slave=True) + SLAVE_BASE
            tip = P_s + np.array([0.0, 0.0, -scn.teleop.slave.probe_length_m])
            F_h, F_d, F_e = -_vec(log, S.F_OP), _vec(log, S.F_D), _vec(log, S.F_E)
            for ent, pts, color in (("/master/markers/hand", x_ref, (40, 120, 255)), ("/master/markers/knob", P, (230, 60, 60)),
                                    ("/slave/markers/wrist", P_s, (230, 60, 60)),
                                    ("/slave/markers/reference", _vec(log, S.X_S_REF) + SLAVE_BASE, (40, 120, 255))):
                rec.send_columns(ent, indexes=[t], columns=rr.Points3D.columns(positions=pts))
                rec.log(ent, rr.Points3D.from_fields(radii=0.005, colors=color), static=True)
            for ent, origin, F, color in (("/master/forces/felt", P, F_h, (255, 150, 0)),
                                          ("/master/forces/rendered", P, F_d, (0, 200, 120)),
                                          ("/slave/forces/contact", tip, F_e, (255, 60, 200))):
                rec.send_columns(ent, indexes=[t], columns=rr.Arrows3D.columns(origins=origin,
                                                                                vectors=F * FORCE_SCALE_M_PER_N))
                rec.log(ent, rr.Arrows3D.from_fields(colors=color, radii=0.002), static=True)
            k_f = scn.teleop.mapping.force_scale
            x_m = _vec(log, S.X_M_MAP)
            for i, a in enumerate(AXES):
                for what, series in (("felt_N", F_h[:, i]), ("contact_N", k_f * F_e[:, i]),
                                     ("master_m", x_m[:, i]), ("slave_m", log.column(S.slave_column(S.P.column(a))))):
                    ent = compare_path(what, a)
                    rec.log(ent, rr.SeriesLines(names=f"{what.rsplit('_', 1)[0]} {a}"), static=True)
                    rec.send_columns(ent, indexes=[t], columns=rr.Scalars.columns(scalars=series))
            for k, column in enumerate(log.columns):
                if column == S.T.column():
                    continue
                ent = signal_path(column)
                rec.log(ent, rr.SeriesLines(names=column), static=True)
                rec.send_columns(ent, indexes=[t], columns=rr.Scalars.columns(scalars=log.data[: log.n, k]))
            rec.flush()
        finally:
            rec.disconnect()
    if spawn:
        show(path, "haptic-sim", recording_id)
    return path
