"""Sweeps: sweep files, expansion and validation, resumability and failure rows in this
process; the process pool and Dask executors, kill -9 of the parent and determinism across
executors under ``-m slow`` (they start processes)."""
import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from haptic_sim import cli
from haptic_sim.paths import REPO_ROOT, SCENARIOS_DIR
from haptic_sim.config.scenario import load_scenario, validate_scenario
from haptic_sim.batch.sweep import (TIMING_COLUMNS, SweepError, expand_axes, load_results, load_sweep, plan_sweep,
                              read_rows, run_sweep, run_sweeps, Axes)
from haptic_sim.batch.worker import run_task
from haptic_sim.batch.sweep.backends import expected_steps, longest_first
from serial_backend import InThisProcess

DEFAULT = str(SCENARIOS_DIR / "default.yaml")
#: the tiny sweep of the determinism and resume tests: 4 runs of a 0.2 s scenario
TINY = {"name": "tiny", "base": DEFAULT, "set": {"duration": 0.2},
        "axes": {"grid": {"controller.Kp": [1.0, 3.0], "environment.K": [150.0, 300.0]}}}


def quiet(msg):
    pass


def metric_frame(out_dir) -> pd.DataFrame:
    """The table without its timing columns, in run-id order."""
    df = pd.read_parquet(Path(out_dir) / "results.parquet")
    return df.drop(columns=[c for c in TIMING_COLUMNS if c in df]).sort_values("run_id").reset_index(drop=True)


def row_stats(out_dir) -> dict:
    return {f.stem: (f.stat().st_ino, f.stat().st_mtime_ns) for f in (Path(out_dir) / "rows").glob("*.json")}


def here(sweep, out, **kw):
    """run_sweep in this process, quietly."""
    return run_sweep(plan_sweep(sweep), out, backend=InThisProcess(), progress=False, log=quiet, **kw)


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """The tiny sweep run once in this process (shared, read-only: copy it to change it)."""
    out = tmp_path_factory.mktemp("tiny") / "here"
    res = here(TINY, out)
    assert res.complete and res.ran == 4 and res.counts == {"ok": 4}
    return out


@pytest.fixture(scope="module")
def tiny_pool2(tmp_path_factory):
    """The tiny sweep run once on a pool of 2 workers (shared, read-only)."""
    out = tmp_path_factory.mktemp("tiny") / "pool2"
    res = run_sweep(plan_sweep(TINY), out, workers=2, progress=False, log=quiet)
    assert res.complete and res.ran == 4 and res.counts == {"ok": 4}
    return out


# ----------------------------------------------------------------------------- expansion
def test_sweeps_run_as_one_batch_share_a_common_run_and_keep_their_own_tables(tmp_path):
    """run_sweeps: two sweeps in one batch; the run both contain (same resolved scenario,
    same id) runs once, with its row and files in both folders; each table has its own runs."""
    calls = []

    def counted(task):
        calls.append(task["run_id"])
        return run_task(task)

    a = {**TINY, "axes": {"grid": {"controller.Kp": [1.0, 2.0]}}}
    b = {**TINY, "axes": {"grid": {"controller.Kp": [2.0, 3.0]}}}
    outs = run_sweeps([(plan_sweep(a), tmp_path / "a", True), (plan_sweep(b), tmp_path / "b", True)],
                      backend=InThisProcess(task_fn=counted), progress=False, log=quiet)
    assert [o.ran for o in outs] == [2, 2] and all(o.counts == {"ok": 2} for o in outs)
    assert len(calls) == len(set(calls)) == 3
    shared = set(read_rows(tmp_path / "a")) & set(read_rows(tmp_path / "b"))
    assert len(shared) == 1
    rid = shared.pop()
    assert (tmp_path / "a" / "runs" / rid / "metrics.json").is_file()
    assert (tmp_path / "b" / "runs" / rid / "metrics.json").is_file()
    assert len(load_results(tmp_path / "a")) == len(load_results(tmp_path / "b")) == 2


def test_backends_hand_out_the_longest_runs_first_and_keep_ties_in_order():
    """The longest-processing-time rule (backends.longest_first): a task's cost is its
    physics steps, duration / rates.dt; tasks without a scenario cost 0 and go last."""
    def task(i, duration, dt):
        return {"run_id": i, "scenario": {"duration": duration, "rates": {"dt": dt}}}

    tasks = [task(0, 1.0, 1e-3), task(1, 1.0, 2.5e-4), task(2, 2.0, 1e-3), {"run_id": 3}, task(4, 2.0, 1e-3)]
    assert expected_steps(tasks[1]) == pytest.approx(4000.0)
    assert [t["run_id"] for t in longest_first(tasks)] == [1, 2, 4, 0, 3]


def test_grid_expands_in_product_order_with_lists_and_ranges():
    axes = Axes.model_validate({"grid": {"controller.Kp": [1.0, 2.0],
                                         "environment.K": {"range": {"start": 100, "stop": 300, "num": 3}}}})
    pts = expand_axes(axes)
    assert pts == [{"controller.Kp": kp, "environment.K": k} for kp in (1.0, 2.0) for k in (100.0, 200.0, 300.0)]


def test_range_step_includes_stop_rounds_and_keeps_integers():
    step = Axes.model_validate({"grid": {"a.b": {"range": {"start": 0.1, "stop": 0.5, "step": 0.1}},
                                         "sensors.resolver_bits": {"range": {"start": 12, "stop": 16, "step": 2}}}})
    pts = expand_axes(step)
    assert sorted({p["a.b"] for p in pts}) == [0.1, 0.2, 0.3, 0.4, 0.5]  # 0.3, not 0.30000000000000004
    bits = sorted({p["sensors.resolver_bits"] for p in pts})
    assert bits == [12, 14, 16] and all(type(b) is int for b in bits)
    down = Axes.model_validate({"grid": {"x": {"range": {"start": 3, "stop": 0, "step": -1.5}}}})
    assert [p["x"] for p in expand_axes(down)] == [3.0, 1.5, 0.0]


def test_zip_groups_vary_together_and_multiply_the_grid():
    axes = Axes.model_validate({"grid": {"controller.Kp": [1.0, 2.0]},
                                "zip": [{"rates.Tc": [0.001, 0.002, 0.004], "rates.dt": [0.0005, 0.001, 0.002]}]})
    pts = expand_axes(axes)
    assert len(pts) == 6
    assert all(p["rates.Tc"] == 2 * p["rates.dt"] for p in pts)
    assert [p["controller.Kp"] for p in pts] == [1.0, 1.0, 1.0, 2.0, 2.0, 2.0]


def test_latin_hypercube_is_stratified_within_bounds_and_seeded():
    spec = {"sample": {"method": "lhs", "n": 10, "seed": 3,
                       "bounds": {"controller.Ki": [50, 150], "operator.R_T": {"low": 1, "high": 100, "log": True}}}}
    pts = expand_axes(Axes.model_validate(spec))
    assert len(pts) == 10
    ki = np.array([p["controller.Ki"] for p in pts])
    rt = np.array([p["operator.R_T"] for p in pts])
    # one point in each tenth of each axis (in log space for the log axis)
    assert sorted(np.floor((ki - 50) / 10).astype(int)) == list(range(10))
    assert sorted(np.floor(np.log10(rt) / 0.2).astype(int)) == list(range(10))
    assert pts == expand_axes(Axes.model_validate(spec))
    spec["sample"]["seed"] = 4
    assert pts != expand_axes(Axes.model_validate(spec))


def test_random_samples_are_seeded_and_in_bounds():
    spec = {"sample": {"method": "random", "n": 50, "seed": 1, "bounds": {"controller.Kp": [0.5, 4.0]}}}
    a = [p["controller.Kp"] for p in expand_axes(Axes.model_validate(spec))]
    assert a == [p["controller.Kp"] for p in expand_axes(Axes.model_validate(spec))]
    assert min(a) >= 0.5 and max(a) <= 4.0 and len(set(a)) == 50


def test_grid_zip_and_samples_multiply():
    spec = {**TINY, "axes": {"grid": {"controller.Kp": [1.0, 2.0]},
                             "zip": [{"environment.K": [100.0, 200.0, 300.0], "operator.K_T": [1e3, 2e3, 3e3]}],
                             "sample": {"n": 4, "seed": 0, "bounds": {"controller.Ki": [50, 150]}}}}
    plan = plan_sweep(spec)
    assert len(plan.runs) == plan.points == 2 * 3 * 4
    assert plan.paths == ["controller.Kp", "environment.K", "operator.K_T", "controller.Ki"]
    assert len({r.run_id for r in plan.runs}) == 24


def test_run_values_reach_the_scenario_and_the_id_hashes_it():
    plan = plan_sweep({**TINY, "axes": {"grid": {"controller.Kp": [2.5], "rates.compute_delay": [False, True],
                                                 "operator.trajectory": [{"type": "hold"}]}}})
    assert len(plan.runs) == 2
    for r in plan.runs:
        want = load_scenario(DEFAULT, ["duration=0.2", "controller.type=impedance", "controller.Kp=2.5",
                                       f"rates.compute_delay={str(r.values['rates.compute_delay']).lower()}",
                                       "operator.trajectory={type: hold}"]).resolved_dict()
        assert r.scenario == want
        canonical = json.dumps(want, sort_keys=True, separators=(",", ":"), ensure_ascii=True)
        assert r.run_id == hashlib.sha256(canonical.encode()).hexdigest()[:16]
        assert validate_scenario(r.scenario).resolved_dict() == r.scenario  # what a worker rebuilds


def test_points_with_the_same_resolved_scenario_are_one_run():
    # Kp = 3 is the default; 3 and 3.0 resolve to the same scenario
    plan = plan_sweep({**TINY, "axes": {"grid": {"controller.Kp": [3, 3.0, 4.0]}}})
    assert plan.points == 3 and len(plan.runs) == 2


def test_base_is_found_next_to_the_sweep_file_then_in_the_repo(tmp_path):
    (tmp_path / "mine.yaml").write_text(yaml.safe_dump({**yaml.safe_load(Path(DEFAULT).read_text()), "name": "mine"}))
    (tmp_path / "a.yaml").write_text(yaml.safe_dump({"base": "mine.yaml"}))
    (tmp_path / "b.yaml").write_text(yaml.safe_dump({"base": "scenarios/default.yaml"}))
    assert load_sweep(tmp_path / "a.yaml").runs[0].scenario["name"] == "mine"
    assert load_sweep(tmp_path / "b.yaml").runs[0].scenario["name"] == "default"
    inline = plan_sweep({"base": {"name": "inl", "duration": 0.1, "operator": {"trajectory": {"type": "hold"}},
                                  "environment": {"type": "none"}}})
    assert len(inline.runs) == 1 and inline.runs[0].scenario["duration"] == 0.1


def test_the_shipped_example_is_a_valid_2x2_grid():
    plan = load_sweep(SCENARIOS_DIR / "sweeps" / "example.yaml")
    assert len(plan.runs) == 4 and plan.paths == ["controller.Kp", "environment.K"]
    assert all(r.scenario["duration"] <= 1.0 for r in plan.runs)


# ----------------------------------------------------------------------------- validation
@pytest.mark.parametrize("sweep, names", [
    ({"axes": {"grid": {"controller.Kp": [1.0, -1.0]}}},
     ["controller.Kp", "greater than or equal to 0", "axes.grid['controller.Kp']", "controller.Kp=-1.0"]),
    ({"axes": {"grid": {"controller.Kpp": [1.0]}}}, ["controller.Kpp", "unknown field", "allowed: type, Kp"]),
    ({"axes": {"gird": {"controller.Kp": [1.0]}}}, ["axes.gird", "unknown field; allowed: grid, zip, sample"]),
    ({"axes": {"grid": {"controller.Kp": {"range": {"start": 1, "stop": 2}}}}},
     ["axes.grid['controller.Kp'].range", "exactly one of num"]),
    ({"axes": {"zip": [{"environment.K": [1.0, 2.0], "controller.Kp": [1.0]}]}},
     ["zip group 0", "equal lengths", "environment.K: 2", "controller.Kp: 1"]),
    ({"axes": {"sample": {"n": 3, "bounds": {"controller.Kp": [3, 1]}}}},
     ["axes.sample.bounds['controller.Kp']", "must be greater than low"]),
    ({"axes": {"grid": {"controller..Kp": [1.0]}}}, ["'controller..Kp' is not a dotted path"]),
    ({"set": {"rates.Tc": 0.0007}}, ["rates.Tc", "integer multiple", "base", "or in set"]),
    ({"set": {"controller.Kp": 1.0}, "axes": {"grid": {"controller.Kp": [2.0]}}}, ["both fixed in set and swept"]),
    ({"base": "no/such/scenario.yaml"}, ["base", "not found", "no/such/scenario.yaml"]),
])
def test_bad_sweeps_exit_2_naming_the_path_before_anything_runs(tmp_path, capsys, sweep, names):
    f = tmp_path / "bad.yaml"
    f.write_text(yaml.safe_dump({**TINY, **sweep}, sort_keys=False))
    out = tmp_path / "out"
    assert cli.main(["sweep", str(f), "--out", str(out), "--workers", "1"]) == 2
    err = capsys.readouterr().err
    for name in names:
        assert name in err, err
    assert not out.exists(), "nothing may run (or be written) for an invalid sweep"


def test_only_the_first_invalid_run_is_shown_with_the_count(tmp_path):
    with pytest.raises(SweepError) as e:
        plan_sweep({**TINY, "axes": {"grid": {"controller.Kp": [-1.0, -2.0, 1.0], "environment.K": [1.0, 2.0]}}})
    assert "4 of the 6 runs are invalid" in str(e.value) and "nothing was run" in str(e.value)


def test_dry_run_lists_the_runs_and_runs_nothing(tmp_path, capsys):
    f = tmp_path / "s.yaml"
    f.write_text(yaml.safe_dump(TINY))
    assert cli.main(["sweep", str(f), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert out.count("controller.Kp=") == 4 and "nothing was run" in out


# ----------------------------------------------------------------------------- running
def test_the_table_has_values_metrics_status_and_ids(tiny_run):
    df = pd.read_parquet(tiny_run / "results.parquet")
    plan = plan_sweep(TINY)
    assert list(df["run_id"]) == [r.run_id for r in plan.runs]  # sweep order
    assert list(df.columns[:5]) == ["run_id", "controller.Kp", "environment.K", "status", "reason"]
    assert list(zip(df["controller.Kp"], df["environment.K"])) == [(1.0, 150.0), (1.0, 300.0), (3.0, 150.0),
                                                                   (3.0, 300.0)]
    for col in ("wall_time_s", "force_error_max_N.z", "force_error_max_N.norm", "motor_torque_max_Nm.0",
                "motor_torque_max_Nm.3", "theta_m_range_deg.1", "ict_min", "samples"):
        assert col in df and df[col].notna().all(), col
    assert (df["status"] == "ok").all() and (df["sim_time_s"] == 0.2).all()
    # higher Kp tracks the desired force better (eq. 8.7-8.10): a real metric, not a placeholder
    e = df.set_index(["controller.Kp", "environment.K"])["force_error_rms_N.norm"]
    assert e[(3.0, 150.0)] < e[(1.0, 150.0)] and e[(3.0, 300.0)] < e[(1.0, 300.0)]


@pytest.mark.slow
def test_same_results_in_this_process_on_a_pool_and_on_dask(tiny_run, tiny_pool2, tmp_path):
    dask = run_sweep(plan_sweep(TINY), tmp_path / "dask", workers=2, local_cluster=True, progress=False, log=quiet)
    assert dask.counts == {"ok": 4}
    ref = metric_frame(tiny_run)
    pd.testing.assert_frame_equal(metric_frame(tiny_pool2), ref, check_exact=True)
    pd.testing.assert_frame_equal(metric_frame(tmp_path / "dask"), ref, check_exact=True)


@pytest.mark.slow
def test_a_scheduler_address_runs_the_sweep_on_that_cluster(tiny_run, tmp_path):
    from dask import distributed
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address="127.0.0.1:0") as c:
        res = run_sweep(plan_sweep(TINY), tmp_path / "sched", scheduler=c.scheduler_address, progress=False,
                        log=quiet)
    assert res.counts == {"ok": 4} and f"Dask scheduler at {c.scheduler_address}" in res.backend
    pd.testing.assert_frame_equal(metric_frame(tmp_path / "sched"), metric_frame(tiny_run), check_exact=True)


def test_resume_runs_only_the_missing_ids_and_never_rewrites_a_row(tiny_run, tmp_path):
    out = tmp_path / "resume"
    shutil.copytree(tiny_run, out)
    (out / "results.parquet").unlink()
    ids = sorted(row_stats(out))
    for rid in ids[:2]:
        (out / "rows" / f"{rid}.json").unlink()
    kept = row_stats(out)
    res = here(TINY, out)
    assert (res.already, res.ran, res.counts) == (2, 2, {"ok": 4})
    after = row_stats(out)
    assert sorted(after) == ids
    assert {k: after[k] for k in kept} == kept, "finished rows are never rewritten"
    df = pd.read_parquet(out / "results.parquet")
    assert sorted(df["run_id"]) == ids and df["run_id"].is_unique
    again = here(TINY, out)
    assert again.ran == 0 and row_stats(out) == after


def test_failed_and_diverged_runs_are_rows_and_retry_failed_reruns_them(tmp_path):
    sweep = {**TINY, "axes": {"zip": [{"device.model": ["models/haptic_interface/scene.xml", "models/none.xml",
                                                        "models/haptic_interface/scene.xml"],
                                       "operator.K_T": [2000.0, 2000.0, 1e8]}]}}
    out = tmp_path / "fail"
    res = here(sweep, out)
    # the 1e8 N/m contact is numerically unstable: the stability monitor stops it first (a
    # contact force beyond divergence.force_max_N), before the plant's numbers break down
    assert res.complete and res.counts == {"ok": 1, "failed": 1, "unstable": 1}
    by_status = pd.read_parquet(out / "results.parquet").set_index("status")
    assert len(by_status) == 3
    failed_reason = by_status.loc["failed", "reason"]
    assert "models/none.xml" in failed_reason and "device.model" in failed_reason
    assert by_status.loc["unstable", "reason"] and by_status.loc["unstable", "samples"] < 201
    assert np.isnan(by_status.loc["failed", "force_error_max_N.norm"])
    assert json.loads((out / "rows" / f"{by_status.loc['failed', 'run_id']}.json").read_text())["traceback"]
    before = row_stats(out)
    assert here(sweep, out).ran == 0
    res = here(sweep, out, retry_failed=True)
    assert res.ran == 2 and res.counts == {"ok": 1, "failed": 1, "unstable": 1}
    after = row_stats(out)
    ok_id = by_status.loc["ok", "run_id"]
    assert after[ok_id] == before[ok_id]
    assert all(after[k] != before[k] for k in before if k != ok_id)


def crash_when_kp_is_2(task):
    """A task that kills its worker process (as a segfault would) for Kp = 2."""
    if task["values"].get("controller.Kp") == 2.0:
        os._exit(7)
    return run_task(task)


@pytest.mark.slow
def test_a_run_that_kills_its_worker_is_a_failed_row_and_the_others_finish(tmp_path):
    sweep = {**TINY, "axes": {"grid": {"controller.Kp": [1.0, 2.0, 3.0, 4.0]}}}
    res = run_sweep(plan_sweep(sweep), tmp_path / "crash", workers=2, task_fn=crash_when_kp_is_2,
                    progress=False, log=quiet)
    assert res.complete and res.counts == {"ok": 3, "failed": 1}
    df = pd.read_parquet(tmp_path / "crash" / "results.parquet").set_index("controller.Kp")
    assert df.loc[2.0, "status"] == "failed" and "worker process died" in df.loc[2.0, "reason"]
    assert (df.drop(index=2.0)["status"] == "ok").all()


def _children(pid: int) -> set:
    try:
        return {int(c) for t in Path(f"/proc/{pid}/task").iterdir() for c in (t / "children").read_text().split()}
    except OSError:
        return set()


@pytest.mark.slow
def test_kill_9_of_the_parent_keeps_every_finished_row_and_resume_completes(tmp_path):
    sweep = {**TINY, "set": {"duration": 0.3}, "axes": {"grid": {"controller.Kp": [0.5 * k for k in range(1, 13)]}}}
    f = tmp_path / "s.yaml"
    f.write_text(yaml.safe_dump(sweep))
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "haptic_sim.cli", "sweep", str(f), "--out", str(out), "--workers", "1"]
    proc = subprocess.Popen(cmd, cwd=REPO_ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    while len(list((out / "rows").glob("*.json"))) < 3 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.01)
    workers = _children(proc.pid)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    done = row_stats(out)
    assert 3 <= len(done) < 12, "kill the sweep while it runs"
    assert all(json.loads((out / "rows" / f"{rid}.json").read_text())["status"] == "ok" for rid in done)
    assert pd.read_parquet(out / "results.parquet")["run_id"].isin(list(done)).all()  # readable, no ghost rows
    assert set(load_results(out)["run_id"]) == set(done)
    t = time.monotonic() + 5  # the orphaned pool worker notices and exits
    while any(Path(f"/proc/{w}").exists() for w in workers) and time.monotonic() < t:
        time.sleep(0.1)
    assert not any(Path(f"/proc/{w}").exists() and "zombie" not in Path(f"/proc/{w}/status").read_text()
                   for w in workers)
    res = subprocess.run(cmd, cwd=REPO_ROOT, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert f"{12 - len(done)} ran now, {len(done)} were done before" in res.stdout
    after = row_stats(out)
    assert len(after) == 12 and {k: after[k] for k in done} == done
    df = pd.read_parquet(out / "results.parquet")
    assert len(df) == 12 and df["run_id"].is_unique and set(df["run_id"]) == {r.run_id for r in load_sweep(f).runs}


def test_a_second_sweep_on_the_same_folder_is_refused(tmp_path):
    import fcntl

    out = tmp_path / "locked"
    out.mkdir()
    with open(out / ".lock", "a+") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        with pytest.raises(SweepError, match="another sweep is writing"):
            run_sweep(plan_sweep(TINY), out, workers=1, progress=False, log=quiet)


# ----------------------------------------------------------------------------- summary
def test_sweep_summary_rebuilds_the_table_prints_it_and_plots_each_headline_metric(tiny_run, tmp_path, capsys):
    out = tmp_path / "summary"
    shutil.copytree(tiny_run, out)
    (out / "results.parquet").unlink()
    assert cli.main(["sweep-summary", str(out)]) == 0
    text = capsys.readouterr().out
    assert (out / "results.parquet").is_file() and len(pd.read_parquet(out / "results.parquet")) == 4
    for rid in row_stats(out):
        assert rid in text
    assert "controller.Kp" in text and "force_error_max_N.norm" in text and "4 runs: 4 ok" in text
    pngs = sorted(p.name for p in (out / "plots").glob("*.png"))
    assert pngs == sorted(f"{m}.png" for m in ("force_error_max_N.norm", "force_error_rms_N.norm",
                                               "force_measured_max_N.norm", "constraint_violation_max_m", "ict_min"))
    assert all((out / "plots" / p).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in pngs)
    assert cli.main(["sweep-summary", str(tmp_path / "nothing")]) == 2
    assert cli.main(["sweep-summary", str(out), "--metric", "no_such_metric", "--no-plots"]) == 2
    assert "force_error_max_N.z" in capsys.readouterr().err
