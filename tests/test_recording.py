"""The Rerun recording of a run: read back with rerun.chunk.RrdReader."""
from collections import defaultdict

import mujoco
import numpy as np
import pytest
import rerun as rr
import rerun.blueprint as rrb
from rerun.chunk import RrdReader

from haptic_sim.paths import DEFAULT_MODEL
from haptic_sim.outputs.recording import FORCE_SCALE_M_PER_N, TIMELINE, body_path, signal_path, write_rrd
from haptic_sim.outputs.runlog import RunLog
from haptic_sim.signals import AXES

COLUMNS = (
    ["t_s"]
    + [f"{p}_{a}_{u}" for p, u in (("x_ref", "m"), ("P", "m"), ("P_est", "m"), ("F_op", "N"),
                                   ("F_m", "N"), ("F_d", "N"), ("F_err", "N")) for a in AXES]
    + [f"{p}_{k}_{u}" for p, u in (("tau_m", "Nm"), ("tau_cmd", "Nm"), ("i_ref", "A"), ("i", "A"),
                                   ("v", "V"), ("omega_mot", "rad_s"), ("tau_oss", "Nm")) for k in range(1, 5)]
    + ["theta_11_rad", "theta_12_rad", "theta_13_rad", "theta_m_rad", "ict", "eq_gap_m", "controller_step_us"]
)
DT = 1e-3


@pytest.fixture(scope="module")
def model():
    return mujoco.MjModel.from_xml_path(str(DEFAULT_MODEL))


def synthetic_log(model, n, columns=COLUMNS):
    """A RunLog of n samples at 1 kHz: sinusoids of distinct frequencies in every column,
    the bodies at the home keyframe pose, bobbing 1 cm in z."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) for b in range(model.nbody)]
    log = RunLog(list(columns), n, model.nbody, names)
    t = np.arange(n) * DT
    for k in range(n):
        row = np.sin(2 * np.pi * 0.3 * np.arange(1, len(columns) + 1) * t[k])
        row[0] = t[k]
        xpos = data.xpos.copy()
        xpos[1:, 2] += 0.01 * np.sin(2 * np.pi * t[k])
        log.append(row, xpos, data.xquat)
    return log


def read_chunks(path):
    """{entity path: (static chunks, temporal chunks)} of the file's only recording."""
    reader = RrdReader(path)
    (entry,) = reader.recordings()
    out = defaultdict(lambda: ([], []))
    for ch in reader.store(store=entry).stream().to_chunks():
        out[ch.entity_path][0 if ch.is_static else 1].append(ch)
    return out


def temporal_rows(chunks) -> int:
    return sum(ch.num_rows for ch in chunks[1])


def component(chunks, name, static=False) -> np.ndarray:
    """One component of an entity: (rows, instances, ...) over its temporal chunks, or
    (instances, ...) of its static row."""
    vals = [np.array(ch.to_record_batch().column(name).to_pylist(), dtype=float)
            for ch in chunks[0 if static else 1] if name in ch.to_record_batch().schema.names]
    return vals[0][0] if static else np.concatenate(vals)


@pytest.fixture(scope="module")
def recorded(model, tmp_path_factory):
    log = synthetic_log(model, 240)
    path = write_rrd(tmp_path_factory.mktemp("rrd") / "run.rrd", model, log, recording_name="synthetic")
    return log, path, read_chunks(path)


def test_file_is_a_complete_rerun_recording(recorded):
    log, path, _ = recorded
    assert path.stat().st_size > 10_000
    assert path.read_bytes()[:4] == b"RRF2"
    assert not path.with_name(path.name + ".tmp").exists()
    (entry,) = RrdReader(path).recordings()
    assert entry.application_id == "haptic-sim"


def test_expected_entities(recorded, model):
    _, _, chunks = recorded
    expected = {body_path(model, b) for b in range(model.nbody)} | {
        "/world/hand/x_ref", "/world/hand/trail", "/world/end_effector/P",
        "/world/forces/operator", "/world/forces/desired",
        "/signals/force/measured/x", "/signals/force/desired/y", "/signals/force/error/z",
        "/signals/motor/torque/1", "/signals/motor/torque_cmd/4", "/signals/motor/current/2",
        "/signals/motor/current_ref/3", "/signals/motor/voltage/4", "/signals/motor/speed/1",
        "/signals/motor/tau_oss/2", "/signals/joint/theta_m", "/signals/joint/theta_12",
        "/signals/ict", "/signals/constraint/eq_gap", "/signals/timing/controller_step",
    }
    assert expected <= set(chunks)
    assert "/mechanism/body_0" not in chunks


def test_every_column_is_a_full_time_series(recorded):
    log, _, chunks = recorded
    for k, column in enumerate(log.columns[1:], start=1):
        ent = chunks[signal_path(column)]
        assert temporal_rows(ent) == log.n, column
        np.testing.assert_array_equal(component(ent, "Scalars:scalars")[:, 0], log.data[: log.n, k])
    times = np.concatenate([ch.to_record_batch().column(TIMELINE).to_numpy().astype("int64")
                            for ch in chunks["/signals/ict"][1]])
    np.testing.assert_array_equal(times, np.round(log.column("t_s") * 1e9).astype("int64"))


def test_every_body_pose_is_animated(recorded, model):
    log, _, chunks = recorded
    assert not chunks[body_path(model, 0)][1], "the world body is not animated"
    for b in range(1, model.nbody):
        ent = chunks[body_path(model, b)]
        assert temporal_rows(ent) == log.n
        xyz = component(ent, "Transform3D:translation")[:, 0]
        np.testing.assert_allclose(xyz, log.body_xpos[: log.n, b], atol=1e-7)
        q = component(ent, "Transform3D:quaternion")[:, 0]
        np.testing.assert_allclose(q, log.body_xquat[: log.n, b][:, [1, 2, 3, 0]], atol=1e-7)


def _rot(q_xyzw):
    res = np.zeros(9)
    mujoco.mju_quat2Mat(res, np.asarray(q_xyzw, dtype=float)[[3, 0, 1, 2]])
    return res.reshape(3, 3)


def test_geoms_are_static_and_where_mujoco_puts_them(recorded, model):
    """Capsule/cylinder/sphere sizes, and centres and axes composed with the body pose, equal
    MuJoCo's geom_size, geom_xpos and geom_xmat z axes at the home keyframe; the floor plane
    is not drawn."""
    _, _, chunks = recorded
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    placed = 0
    for b in range(model.nbody):
        geoms = range(model.body_geomadr[b], model.body_geomadr[b] + model.body_geomnum[b])
        ent = chunks[body_path(model, b)]
        for gtype, arch, where in ((mujoco.mjtGeom.mjGEOM_CAPSULE, "Capsules3D", "translations"),
                                   (mujoco.mjtGeom.mjGEOM_CYLINDER, "Cylinders3D", "centers"),
                                   (mujoco.mjtGeom.mjGEOM_SPHERE, "Ellipsoids3D", "centers")):
            ids = [g for g in geoms if model.geom_type[g] == gtype]
            if not ids:
                continue
            origin = component(ent, f"{arch}:{where}", static=True)
            quat = component(ent, f"{arch}:quaternions", static=True)
            if gtype == mujoco.mjtGeom.mjGEOM_SPHERE:
                radii = component(ent, f"{arch}:half_sizes", static=True)[:, 0]
            else:
                radii = component(ent, f"{arch}:radii", static=True)
                length = component(ent, f"{arch}:lengths", static=True)
                np.testing.assert_allclose(length, 2 * model.geom_size[ids, 1], rtol=1e-6)
            np.testing.assert_allclose(radii, model.geom_size[ids, 0], rtol=1e-6)
            R_body = data.xmat[b].reshape(3, 3)
            for j, g in enumerate(ids):
                axis = R_body @ _rot(quat[j])[:, 2]
                centre = data.xpos[b] + R_body @ origin[j]
                if gtype == mujoco.mjtGeom.mjGEOM_CAPSULE:
                    centre = centre + axis * length[j] / 2
                np.testing.assert_allclose(centre, data.geom_xpos[g], atol=1e-6)
                np.testing.assert_allclose(axis, data.geom_xmat[g].reshape(3, 3)[:, 2], atol=1e-6)
                placed += 1
    n_round = np.isin(model.geom_type, [mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_CYLINDER,
                                        mujoco.mjtGeom.mjGEOM_SPHERE]).sum()
    assert placed == n_round
    world = chunks[body_path(model, 0)]
    assert len(component(world, "Cylinders3D:lengths", static=True)) == 1  # fixed platform, no floor


def test_force_arrows_at_the_end_effector(recorded):
    log, _, chunks = recorded
    p = np.column_stack([log.column(f"P_{a}_m") for a in AXES])
    for name, prefix in (("operator", "F_op"), ("desired", "F_d")):
        ent = chunks[f"/world/forces/{name}"]
        assert temporal_rows(ent) == log.n
        np.testing.assert_allclose(component(ent, "Arrows3D:origins")[:, 0], p, atol=1e-7)
        f = np.column_stack([log.column(f"{prefix}_{a}_N") for a in AXES])
        np.testing.assert_allclose(component(ent, "Arrows3D:vectors")[:, 0], f * FORCE_SCALE_M_PER_N, atol=1e-7)
    assert temporal_rows(chunks["/world/hand/x_ref"]) == log.n
    trail = component(chunks["/world/hand/trail"], "LineStrips3D:strips", static=True)[0]
    np.testing.assert_allclose(trail, np.column_stack([log.column(f"x_ref_{a}_m") for a in AXES]), atol=1e-7)


@pytest.mark.parametrize("column, path", [
    ("F_m_x_N", "/signals/force/measured/x"),
    ("F_err_z_N", "/signals/force/error/z"),
    ("P_est_y_m", "/signals/end_effector/estimate/y"),
    ("tau_m_3_Nm", "/signals/motor/torque/3"),
    ("i_1_A", "/signals/motor/current/1"),
    ("i_ref_1_A", "/signals/motor/current_ref/1"),
    ("omega_mot_2_rad_s", "/signals/motor/speed/2"),
    ("theta_m_rad", "/signals/joint/theta_m"),
    ("theta_11_rad", "/signals/joint/theta_11"),
    ("tau_n_4_Nm", "/signals/motor/tau_n/4"),
    ("tau_f_1_Nm", "/signals/motor/tau_f/1"),
    ("tau_d_2_Nm", "/signals/motor/tau_d/2"),
    ("tau_oss_3_Nm", "/signals/motor/tau_oss/3"),
    ("G3", "/signals/internal_motion/G3"),
    ("fbar_z_Hz", "/signals/internal_motion/fbar/z"),
    ("qdd0_m_rad_s2", "/signals/internal_motion/qdd0_m"),
    ("nu_m_rad_s", "/signals/internal_motion/nu_m"),
    ("ict_ctrl", "/signals/internal_motion/ict"),
    ("ict", "/signals/ict"),
    ("foo_bar_3_N", "/signals/foo_bar_3_N"),  # a column haptic_sim.signals does not declare
    ("something_else", "/signals/something_else"),
])
def test_signal_paths(column, path):
    assert signal_path(column) == path


def test_missing_columns_are_skipped(model, tmp_path):
    log = synthetic_log(model, 20, columns=["t_s", "F_m_x_N", "ict"])
    chunks = read_chunks(write_rrd(tmp_path / "few.rrd", model, log))
    assert temporal_rows(chunks["/signals/force/measured/x"]) == 20
    assert not any(p.startswith("/world/") for p in chunks)


def test_runs_in_one_process_do_not_mix(model, tmp_path):
    a = write_rrd(tmp_path / "a.rrd", model, synthetic_log(model, 30))
    b = write_rrd(tmp_path / "b.rrd", model, synthetic_log(model, 50))
    assert RrdReader(a).recordings()[0].recording_id != RrdReader(b).recordings()[0].recording_id
    assert temporal_rows(read_chunks(a)["/signals/ict"]) == 30
    assert temporal_rows(read_chunks(b)["/signals/ict"]) == 50


def test_spawn_streams_the_finished_file_to_the_viewer(model, tmp_path, monkeypatch):
    """spawn=True, with RecordingStream.spawn replaced by a file sink (no viewer, no display):
    the viewer gets the same recording (same id, same entities and rows) as the file."""
    monkeypatch.setattr(rr.RecordingStream, "spawn", lambda self: self.save(tmp_path / "viewer.rrd"))
    path = write_rrd(tmp_path / "run.rrd", model, synthetic_log(model, 40), spawn=True)
    stores = [[(e.application_id, e.recording_id) for e in RrdReader(p).recordings()]
              for p in (tmp_path / "viewer.rrd", path)]
    assert stores[0] == stores[1]
    shown, saved = read_chunks(tmp_path / "viewer.rrd"), read_chunks(path)
    assert set(shown) == set(saved)
    assert temporal_rows(shown["/signals/force/error/x"]) == 40
    assert read_blueprint(tmp_path / "viewer.rrd") == read_blueprint(path), "the viewer gets the layout with the file"


def test_log_of_another_model_is_refused(model, tmp_path):
    log = RunLog(["t_s"], 2, model.nbody + 1)
    with pytest.raises(ValueError, match="bodies"):
        write_rrd(tmp_path / "x.rrd", model, log)


def test_10k_samples_of_every_column_are_written_whole(model, tmp_path):
    log = synthetic_log(model, 10_000)
    chunks = read_chunks(write_rrd(tmp_path / "big.rrd", model, log))
    for column in ("F_m_z_N", "tau_m_4_Nm", "ict"):
        assert temporal_rows(chunks[signal_path(column)]) == 10_000, column
        np.testing.assert_array_equal(component(chunks[signal_path(column)], "Scalars:scalars")[-1:, 0],
                                      log.column(column)[-1:])


def read_blueprint(path) -> dict:
    """{view name: its contents query (list of 'entity expression' lines)} of the file's
    default blueprint, and the containers' kinds, read back with RrdReader."""
    reader = RrdReader(path)
    (bp,) = reader.blueprints()
    views, names, containers = {}, {}, []
    for ch in reader.store(store=bp).stream().to_chunks():
        batch = ch.to_record_batch()
        cols = batch.schema.names
        path_ = ch.entity_path
        if "ViewBlueprint:display_name" in cols:
            names[path_] = batch.column("ViewBlueprint:display_name").to_pylist()[-1][0]
        if "ViewContents:query" in cols:
            views[path_.removesuffix("/ViewContents")] = batch.column("ViewContents:query").to_pylist()[-1]
        if "ContainerBlueprint:container_kind" in cols:
            kind = batch.column("ContainerBlueprint:container_kind").to_pylist()[-1][0]
            containers.append(rrb.components.ContainerKind(kind).name)
    assert bp.application_id == reader.recordings()[0].application_id, "the viewer applies it to this recording"
    return {"views": {names[p]: q for p, q in views.items()}, "containers": containers}


RATINGS = {"C_nom": [0.1, 0.1, 0.1, 0.3], "C_max": [0.4, 0.4, 0.4, 1.2]}


def test_recording_carries_the_report_layout(model, tmp_path):
    """The file's default blueprint has the panels of report.png, and every entity a panel
    names is in the recording (the panel is not empty)."""
    log = synthetic_log(model, 30, columns=COLUMNS + [f"{t}_{k}_Nm" for t in ("tau_f", "tau_d", "tau_n")
                                                      for k in range(1, 5)])
    path = write_rrd(tmp_path / "run.rrd", model, log, ratings=RATINGS)
    bp, chunks = read_blueprint(path), read_chunks(path)
    views = bp["views"]
    expected = ({"mechanism", "all signals", "median-base angle θm [rad]", "inverse condition number of J (ICT)"}
                | {f"force {a}" for a in AXES} | {f"force error {a} = F_d - F_m" for a in AXES}
                | {f"motor {k} torque" for k in range(1, 5)} | {f"motor {k}: terms of eq. 8.2" for k in range(1, 5)})
    assert set(views) == expected
    assert "Tabs" in bp["containers"]
    for name, query in views.items():
        for line in query:
            entity = line.lstrip("+ ").strip()
            if not entity.endswith("**"):
                assert entity in chunks and temporal_rows(chunks[entity]) > 0, (name, entity)
    assert any("/signals/force/desired/x" in q for q in views["force x"])
    assert any("/signals/force/measured/x" in q for q in views["force x"])
    torque = " ".join(views["motor 4 torque"])
    assert "/signals/motor/torque/4" in torque and "/ratings/motor/4/peak_neg" in torque
    assert "/signals/motor/tau_oss/2" in " ".join(views["motor 2: terms of eq. 8.2"])
    assert any("/mechanism/**" in q for q in views["mechanism"]) and any("/world/**" in q for q in views["mechanism"])
    # the ratings series: ±C over the whole run
    peak = component(chunks["/ratings/motor/4/peak_neg"], "Scalars:scalars")
    np.testing.assert_array_equal(peak.ravel(), [-1.2, -1.2])


def test_layout_leaves_out_panels_without_data(model, tmp_path):
    """A log without F_d, ratings or eq. 8.2 terms (a 1-DOF run) gets no empty panel."""
    log = synthetic_log(model, 10, columns=["t_s", "F_m_x_N", "tau_m_1_Nm"])
    views = read_blueprint(write_rrd(tmp_path / "few.rrd", model, log))["views"]
    assert set(views) == {"mechanism", "all signals", "force x", "motor 1 torque"}


def test_run_and_sweep_recordings_open_laid_out(tmp_path):
    """A sweep's --rrd recordings (written by haptic-sim run's own writer) carry the layout:
    the full-controller panels, the torques against the motors' ratings."""
    from haptic_sim.batch.sweep import plan_sweep, run_sweep
    from haptic_sim.paths import SCENARIOS_DIR
    from serial_backend import InThisProcess

    plan = plan_sweep({"name": "one", "base": str(SCENARIOS_DIR / "default.yaml"), "set": {"duration": 0.03},
                       "axes": {"grid": {"controller.Kp": [1.0]}}})
    run_sweep(plan, tmp_path, backend=InThisProcess(), rrd=True, progress=False, log=lambda msg: None)
    (rrd,) = (tmp_path / "runs").glob("*/run.rrd")
    views = read_blueprint(rrd)["views"]
    assert {"mechanism", "force z", "force error z = F_d - F_m", "motor 4 torque", "motor 1: terms of eq. 8.2",
            "median-base angle θm [rad]", "inverse condition number of J (ICT)"} <= set(views)
    assert "/ratings/motor/1/nominal_pos" in " ".join(views["motor 1 torque"])
    assert temporal_rows(read_chunks(rrd)["/ratings/motor/1/nominal_pos"]) == 2


def test_live_stream_sends_the_run_as_it_goes_laid_out(tmp_path, monkeypatch):
    """simulate(live=LiveStream) with the viewer replaced by a file sink: the stream has the
    layout and, batch after batch, every sample of every column (the post-run ones at the
    end); the run's numbers are those of a run without it."""
    from haptic_sim.config.scenario import load_scenario
    from haptic_sim.cosim import simulate
    from haptic_sim.outputs.live import LiveStream
    from haptic_sim.paths import SCENARIOS_DIR

    sink = tmp_path / "viewer.rrd"
    monkeypatch.setattr(rr.RecordingStream, "spawn", lambda self, default_blueprint=None: self.save(sink, default_blueprint))
    scn = load_scenario(SCENARIOS_DIR / "default.yaml", ["duration=0.05"])
    live = LiveStream(every_s=0.0, rate_hz=None)  # every sample, batches as often as BUDGET allows
    res = simulate(scn, live=live)
    assert live.batches >= 2, "sent while it runs, not only at the end"
    chunks = read_chunks(sink)
    for column in res.log.columns[1:]:
        assert temporal_rows(chunks[signal_path(column)]) == res.log.n, column
    np.testing.assert_array_equal(component(chunks["/signals/force/error/z"], "Scalars:scalars").ravel(),
                                  res.log.column("F_err_z_N"))
    assert temporal_rows(chunks["/ratings/motor/4/peak_pos"]) == 2
    assert "motor 1: terms of eq. 8.2" in read_blueprint(sink)["views"]
    np.testing.assert_array_equal(res.log.column("F_m_z_N"), simulate(scn).log.column("F_m_z_N"))
    # at 100 Hz (every 10th sample of the 1 kHz log), in batches of any size
    simulate(scn, live=LiveStream(every_s=0.0))
    chunks = read_chunks(sink)
    for path in ("/signals/force/measured/z", "/signals/force/error/z", body_path(mujoco.MjModel.from_xml_path(
            str(DEFAULT_MODEL)), 1)):
        t = np.concatenate([np.array(ch.to_record_batch().column(TIMELINE).to_pylist(), dtype="timedelta64[ns]")
                            for ch in chunks[path][1]]).astype(float) * 1e-9
        np.testing.assert_allclose(np.sort(t), res.log.column("t_s")[::10], atol=1e-9, err_msg=path)


def test_a_position_controlled_devices_recording_has_the_tracking_panels(tmp_path):
    """The S.L.O.T.H.'s run.rrd opens on the panels of its report.png (tracking figure):
    platform vs reference, tracking error, motor speeds, closure and tilt."""
    from haptic_sim.config.scenario import load_scenario
    from haptic_sim.paths import SCENARIOS_DIR
    from haptic_sim.run import run_scenario

    run_scenario(load_scenario(SCENARIOS_DIR / "sloth" / "pick_place.yaml", ["duration=0.02"]), tmp_path)
    bp = read_blueprint(tmp_path / "run.rrd")
    views = bp["views"]
    assert {"platform x", "tracking error z", "motor 3 speed", "closure and tilt", "motor 1 torque"} <= set(views)
    chunks = read_chunks(tmp_path / "run.rrd")
    for name in ("platform x", "tracking error z", "motor 3 speed", "closure and tilt"):
        for line in views[name]:
            entity = line.lstrip("+ ").strip()
            assert temporal_rows(chunks[entity]) == 21, (name, entity)


def test_zwidth_runs_recordings_open_laid_out(tmp_path):
    """haptic-sim zwidth --rrd: each (K, B) run's recording, with the layout."""
    from haptic_sim.batch.zwidth.search import ZWidthSpec, run_zwidth
    from haptic_sim.paths import SCENARIOS_DIR

    spec = ZWidthSpec(B=(0.0,), K_min=3000.0, K_max=5000.0, K_points=2, rel_tol=0.9)  # K_max = 4000 N/m
    doc = run_zwidth(SCENARIOS_DIR / "one_dof" / "wall.yaml", tmp_path, spec, overrides=["duration=0.6"], workers=1,
                     rrd=True)
    files = sorted((tmp_path / "runs").glob("*/run.rrd"))
    assert len(files) == doc["runs"] >= 2
    for f in files:
        views = read_blueprint(f)["views"]
        assert {"mechanism", "force z", "motor 1 torque"} <= set(views), f
