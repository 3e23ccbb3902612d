"""Each defect class found by the fuzzing of scenario and sweep files answers as
docs/robustness.md says (exit 2 with one short message naming the field, nothing written;
exit 3 with the status and outputs kept; exit 0 only with finite metrics; never a
traceback). The messages asserted are this project's, never a dependency's wording. The
CLI runs in-process (tests/cli_harness.py); its time limit is the hang guard."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from cli_harness import call, violations
from haptic_sim.paths import REPO_ROOT

SCENARIO = """\
name: t
duration: 0.02
operator: {trajectory: {type: hold}}
environment: {type: spring, K: 100.0}
logging: {rrd: false}
"""


def _write(folder: Path, name: str, data) -> Path:
    p = folder / name
    p.write_bytes(data if isinstance(data, bytes) else data.encode())
    return p


def _bad(tmp_path, argv, *fragments, limit=120.0):
    """The call exits 2 (cut off after ``limit`` s: a hang guard, not a timing), keeps the contract (no
    traceback, a short message, nothing written), and its message holds each fragment."""
    a = call(argv, tmp_path, time_limit_s=limit)
    assert violations(a) == [], violations(a)
    assert a.rc == 2, (a.rc, a.err)
    for f in fragments:
        assert f in a.err, (f, a.err)
    return a


# ----------------------------------------------------------------------------- files the loader does not survive
@pytest.mark.parametrize("data, fragment", [
    (b"name: t\xff\n", "is not UTF-8 text: byte 0xff at offset 7 (line 1)"),
    ("name: t\n".encode("utf-16"), "is UTF-16 text"),
    (("a: " + "[" * 5000 + "]" * 5000).encode(), "nested deeper than 32 levels"),
    (b"a: &a [1, 2, 3, 4, 5, 6, 7, 8, 9]\nb: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a]\n"
     b"c: &c [*b, *b, *b, *b, *b, *b, *b, *b, *b]\nd: [*c, *c, *c, *c, *c, *c, *c, *c, *c]\n",
     "anchors and aliases (&name, *name) are not accepted"),
    (b"name: a\nname: b\n", "key 'name' is given twice (first (line 1, column 1)); keep one"),
    (b"duration: " + b"1" * 5000 + b"\n", "a value cannot be read"),
])
def test_hostile_scenario_files_are_refused_with_the_reason(tmp_path, data, fragment):
    f = _write(tmp_path, "s.yaml", data)
    _bad(tmp_path, ["run", f], fragment, "s.yaml")


def test_a_10_MB_file_is_refused_at_once(tmp_path):
    # the size bound answers before reading it all
    f = _write(tmp_path, "big.yaml", SCENARIO + "description: '" + "x" * 10_000_000 + "'\n")
    _bad(tmp_path, ["run", f], "larger than 1024 kB")


class _ShallowLibyaml:
    """A libyaml whose parser stops nesting at 8 levels with an error of its own, as some
    libyaml versions do (at 1000): the loader's own limit must still be what is said."""

    def __init__(self, base):
        self.base = base

    def __call__(self, text):
        loader, depth = self.base(text), [0]
        get_event = loader.get_event

        def shallow():
            import yaml

            event = get_event()
            depth[0] += isinstance(event, (yaml.SequenceStartEvent, yaml.MappingStartEvent))
            depth[0] -= isinstance(event, (yaml.SequenceEndEvent, yaml.MappingEndEvent))
            if depth[0] > 8:
                raise yaml.parser.ParserError(None, None, "exceeded maximum nesting depth", event.start_mark)
            return event

        loader.get_event = shallow
        return loader


@pytest.mark.parametrize("loader", ["libyaml", "pure-python", "shallow-libyaml"])
@pytest.mark.parametrize("style", ["flow", "map", "block", "indent"])
def test_deep_nesting_is_refused_by_the_loaders_own_limit(tmp_path, monkeypatch, loader, style):
    # whatever the PyYAML and libyaml versions: the scan's limit speaks, not the parser's
    import yaml

    from haptic_sim.config import yaml_io

    base = getattr(yaml, "CSafeLoader", yaml.SafeLoader) if loader != "pure-python" else yaml.SafeLoader
    monkeypatch.setattr(yaml_io, "_Loader", _ShallowLibyaml(base) if loader == "shallow-libyaml" else base)
    depth = 5000
    nest = {"flow": "[" * depth + "]" * depth, "map": "{a: " * depth + "1" + "}" * depth,
            "block": "\n" + "- " * depth + "1",
            "indent": "".join(f"\n{'  ' * (i + 1)}a:" for i in range(200)) + " 1"}[style]
    f = _write(tmp_path, "s.yaml", SCENARIO + f"extra: {nest}\n")
    _bad(tmp_path, ["run", f], f"nested deeper than {yaml_io.MAX_DEPTH} levels", "s.yaml")
    # within the limit, a parser's own error is the answer, and the file is named
    f = _write(tmp_path, "s.yaml", SCENARIO + "extra: " + "[" * 10 + "]" * 10 + "\n")
    if loader == "shallow-libyaml":
        _bad(tmp_path, ["run", f], "is not valid YAML", "s.yaml")
    else:
        _bad(tmp_path, ["run", f], "extra: unknown field")


def test_deep_nesting_in_a_set_value_and_a_long_set_path(tmp_path):
    f = _write(tmp_path, "s.yaml", SCENARIO)
    _bad(tmp_path, ["run", f, "--set", "environment.K=" + "[" * 3000 + "]" * 3000], "nested deeper than 32")
    a = _bad(tmp_path, ["run", f, "--set", "x" * 10_000 + "=1"], "override")
    assert len(a.err) < 1000  # was a 20 kB message


def test_a_sweep_file_goes_through_the_same_loader(tmp_path):
    f = _write(tmp_path, "sw.yaml", "base: s.yaml\nbase: t.yaml\n")
    _bad(tmp_path, ["sweep", f, "--dry-run"], "key 'base' is given twice")
    f = _write(tmp_path, "sw.yaml", b"base: s.yaml\nset: [\"environment.K=\xff\"]\n")
    _bad(tmp_path, ["sweep", f, "--dry-run"], "not UTF-8")


# ----------------------------------------------------------------------------- numbers the schema let through
@pytest.mark.parametrize("override, fragment", [
    ("duration=.inf", "duration: "),
    ("rates.Tc=.inf", "rates.Tc: "),
    ("environment.K=.nan", "environment.K: "),
    ("environment.K=1e999", "environment.K: "),  # YAML 1.1 reads 1e999 as text
    ("controller.Kp=.inf", "controller.Kp: "),
    ("sensors.force.bias_N=[0, 0, .inf]", "sensors.force.bias_N.2: "),
    ("seed=1000000000000000000000000000000", "seed: integers must lie within int64"),
    ("rates.dt=1e-300", "rates.Tc / rates.dt = 1e+297: at most 10^6 physics steps"),
    ("duration=20000", "limits.max_steps"),
    ("duration=1e300", "limits.max_steps"),
    ("duration=5000", "limits.max_memory_MB"),
    ("controller.internal_motion_params.n_p=1048576", "controller.internal_motion_params.n_p"),  # O(n_p) a sample
])
def test_numbers_a_run_cannot_use_are_refused_naming_the_field(tmp_path, override, fragment):
    f = _write(tmp_path, "s.yaml", SCENARIO)
    _bad(tmp_path, ["run", f, "--set", override], fragment)  # refused before anything is allocated


def test_the_size_limits_can_be_raised(tmp_path):
    from haptic_sim.config.limits import LOG_BYTES_PER_SAMPLE
    from haptic_sim.config.scenario import load_scenario

    f = _write(tmp_path, "s.yaml", SCENARIO)
    scn = load_scenario(f, ["duration=5000", "limits.max_memory_MB=40000"])
    steps, mb = scn.size_estimate()
    assert steps == pytest.approx(5000 / 5e-4) and mb == pytest.approx(5000 / 1e-3 * LOG_BYTES_PER_SAMPLE / 1e6)


def test_a_normal_that_underflows_is_refused(tmp_path):
    f = _write(tmp_path, "s.yaml", SCENARIO.replace("{type: spring, K: 100.0}",
                                                    "{type: obstacle, point: [0, 0, 0.6], normal: [0, 0, 1.0e-300]}"))
    _bad(tmp_path, ["run", f], "environment.normal", "norm between 1e-9 and 1e9")


@pytest.mark.parametrize("override, field", [
    ("controller.velocity_filter_hz=1e-300", "controller.velocity_filter_hz"),
    ("controller.velocity_filter_hz=1e300", "controller.velocity_filter_hz"),
    ("controller.velocity_filter_hz=501", "the Nyquist frequency 500 Hz"),
    ("sensors.force.bandwidth_hz=1e-300", "sensors.force.bandwidth_hz"),
    ("actuators.amplifier_time_constant_s=1e-300", "actuators.amplifier_time_constant_s"),
    ("actuators.amplifier_time_constant_s=1e300", "actuators.amplifier_time_constant_s"),
])
def test_values_a_filter_or_PI_design_cannot_use_are_refused_naming_the_field(tmp_path, override, field):
    # the filter and PI designs raised scipy's ValueError, ZeroDivisionError, OverflowError
    f = _write(tmp_path, "s.yaml", SCENARIO)
    _bad(tmp_path, ["run", f, "--set", override, "--out", "o"], field)
    assert not (tmp_path / "o").exists()


def test_a_block_that_cannot_be_built_is_bad_input_naming_the_section(tmp_path, monkeypatch):
    # the net under the field bounds: any design failure while the run is built names its section
    from haptic_sim.engine import sensors

    def no_filter(*a, **k):
        raise ValueError("the block has a pole at z = 1 (an integrator): no steady state")

    monkeypatch.setattr(sensors.ForceSensor, "reset", no_filter)
    f = _write(tmp_path, "s.yaml", SCENARIO)
    _bad(tmp_path, ["run", f, "--out", "o"], "sensors.force: cannot be simulated with these values: ValueError")
    assert not (tmp_path / "o").exists()


# ----------------------------------------------------------------------------- results that are not numbers
def _diverged(tmp_path, *overrides, fragment):
    f = _write(tmp_path, "s.yaml", SCENARIO)
    argv = ["run", f, "--out", "o", *[x for o in overrides for x in ("--set", o)]]
    a = call(argv, tmp_path, time_limit_s=60.0, out_dirs=["o"])
    assert violations(a) == [], violations(a)
    assert a.rc == 3, (a.rc, a.err, a.out)
    m = json.loads((tmp_path / "o" / "metrics.json").read_text())
    fragments = (fragment,) if isinstance(fragment, str) else fragment
    # exit 3: diverged, or unstable where the stability monitor (wild contact force) stops it first
    assert m["status"] in ("diverged", "unstable") and any(f in m["reason"] for f in fragments), m["reason"]
    assert {"timeseries.parquet", "report.png"} <= {p.name for p in (tmp_path / "o").iterdir()}  # outputs kept
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
    return m


@pytest.mark.parametrize("override", ["environment.K=1e300", "sensors.force.bias_N=[0, 0, 1e300]",
                                      "sensors.force.noise_std_N=1e300"])
def test_overflowing_results_end_diverged_not_ok(tmp_path, override):
    # these ran to exit 0 with null in metrics.json
    _diverged(tmp_path, override, fragment=("non-finite metrics", "contact force"))


def test_a_wild_payload_ends_diverged_with_the_mujoco_warning_kept_in_the_run(tmp_path):
    # a payload MuJoCo cannot invert beside the mechanism's masses: its mjWARN_INERTIA ends the run
    m = _diverged(tmp_path, "device.overrides.payload_mass_kg=1e300", fragment="MuJoCo warning")
    assert m["mujoco_warnings"], "MuJoCo's text goes into the run's metrics.json, not MUJOCO_LOG.TXT in the cwd"


def test_non_finite_controls_end_diverged_with_BADCTRL(monkeypatch):
    # controller.Kp: .inf made every current reference NaN; MuJoCo zeroed the controls with a
    # BADCTRL warning the loop did not check, and the run said ok
    import numpy as np

    from haptic_sim import cosim
    from haptic_sim.config.scenario import validate_scenario

    build = cosim.build_controller

    def nan_controller(*args):
        c = build(*args)
        step = c.step
        c.step = lambda reading: np.full_like(step(reading), np.nan)
        return c

    monkeypatch.setattr(cosim, "build_controller", nan_controller)
    import yaml
    scn = validate_scenario(yaml.safe_load(SCENARIO))
    res = cosim.simulate(scn)
    assert res.status == "diverged" and "CTRL" in res.reason, res.reason
    assert res.sim_time_s < 0.02 and any("CTRL" in w for w in res.mujoco_warnings)


def test_metrics_that_fail_on_a_wild_state_make_the_run_diverged(monkeypatch):
    import numpy as np
    import yaml

    from haptic_sim import cosim
    from haptic_sim.config.scenario import validate_scenario
    from haptic_sim.outputs import metrics

    scn = validate_scenario(yaml.safe_load(SCENARIO))
    res = cosim.simulate(scn)
    assert metrics.compute(res, scn)["status"] == "ok"

    def svd_fails(*a):
        raise np.linalg.LinAlgError("SVD did not converge")

    monkeypatch.setattr(metrics, "_compute", svd_fails)
    m = metrics.compute(res, scn)
    assert m["status"] == "diverged" and "LinAlgError: SVD did not converge" in m["reason"]


def test_non_finite_paths_of_metrics():
    from haptic_sim.outputs.metrics import non_finite

    assert non_finite({"a": 1.0, "b": {"c": float("nan")}, "d": [0.0, float("inf")], "e": None}) == ["b.c", "d.1"]


# ----------------------------------------------------------------------------- files the model loader does not survive
@pytest.mark.parametrize("content", [b"not xml at all", b"", b"<mujoco><worldbody>", b"\xff\xfe\x00garbage",
                                     b'<mujoco><include file="/etc/passwd"/></mujoco>'])
def test_a_model_mujoco_cannot_parse_is_bad_input(tmp_path, content):
    model = _write(tmp_path, "m.xml", content)
    f = _write(tmp_path, "s.yaml", SCENARIO + f"device: {{model: {str(model)!r}}}\n")
    _bad(tmp_path, ["run", f, "--out", "o"], "device.model: MuJoCo cannot load")
    assert not (tmp_path / "o").exists()
    _bad(tmp_path, ["check-model", model], "m.xml")
    _bad(tmp_path, ["bench", "physics", "--model", model], "MuJoCo cannot load")


# ----------------------------------------------------------------------------- outputs
def test_an_out_that_cannot_be_written_is_refused_before_the_run(tmp_path):
    f = _write(tmp_path, "s.yaml", SCENARIO.replace("duration: 0.02", "duration: 300"))  # would take minutes
    _write(tmp_path, "a_file", "x")
    for out in ["a_file", "a_file/below", "x" * 300, "/proc/no/such"]:
        _bad(tmp_path, ["run", f, "--out", out], "--out", "cannot write there")


def test_a_read_only_out_is_refused(tmp_path, monkeypatch):
    import tempfile

    def read_only(*a, **k):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(tempfile, "mkstemp", read_only)  # root writes anywhere: the check's probe file fails
    f = _write(tmp_path, "s.yaml", SCENARIO)
    _bad(tmp_path, ["run", f, "--out", "ro/sub"], "--out 'ro/sub': cannot write there (Permission denied)")
    assert not (tmp_path / "ro").exists()


@pytest.mark.parametrize("name, folder", [("../x", "_x"), ("../../x", "_.._x"), ("/etc/y", "_etc_y"), ("a b/c", "a_b_c"),
                                          ("." * 5, "run")])
def test_the_default_output_folder_stays_inside_out(tmp_path, name, folder):
    f = _write(tmp_path, "s.yaml", SCENARIO.replace("name: t", f"name: {json.dumps(name)}"))
    a = call(["run", f], tmp_path, time_limit_s=60.0, out_dirs=[f"out/{folder}"])
    assert violations(a) == [] and a.rc == 0, (a.err, violations(a))
    assert (tmp_path / "out" / folder / "metrics.json").is_file()
    assert all(p.startswith("out") or p == "s.yaml" for p in a.new_files), a.new_files


@pytest.mark.parametrize("name", ["two\nlines", "tab\there", "nul\x00", "\x1b[31mred", "sep\u2028x", "\x85next"])
def test_a_name_with_a_control_character_is_refused_naming_the_field(tmp_path, name):
    # the name titles report.png and names the recording and the folder: one printable line
    f = _write(tmp_path, "s.yaml", SCENARIO.replace("name: t", f"name: {json.dumps(name)}"))
    _bad(tmp_path, ["run", f, "--out", "o"], "- name: ", "one line of printable text")
    assert not (tmp_path / "o").exists()
    f = _write(tmp_path, "s.yaml", SCENARIO)
    _bad(tmp_path, ["run", f, "--set", f"name={json.dumps(name)}", "--out", "o"], "- name: ")


@pytest.mark.parametrize("name", ["漢字かな😀" * 100, "שלום עולם مرحبا " * 40, "\u202eevil" + "e\u0301" * 300])
def test_a_long_non_latin_name_is_drawn(tmp_path, name):
    # rendered safely: report.png's title is cut to fit, the recording takes the name as it is
    f = _write(tmp_path, "s.yaml", SCENARIO.replace("name: t", f"name: {json.dumps(name, ensure_ascii=False)}").replace(
        "logging: {rrd: false}", "logging: {rrd: true}"))
    a = call(["run", f, "--out", "o"], tmp_path, time_limit_s=60.0, out_dirs=["o"])
    assert violations(a) == [] and a.rc == 0, (a.err, violations(a))
    assert {"report.png", "run.rrd", "metrics.json"} <= {p.name for p in (tmp_path / "o").iterdir()}
    assert json.loads((tmp_path / "o" / "metrics.json").read_text())["scenario"] == name


def test_a_description_may_break_lines_but_holds_no_other_control(tmp_path):
    text = SCENARIO + 'description: "first line\\nsecond\\tline"\n'
    a = call(["run", _write(tmp_path, "s.yaml", text), "--out", "o"], tmp_path, time_limit_s=60.0, out_dirs=["o"])
    assert violations(a) == [] and a.rc == 0, (a.err, violations(a))
    _bad(tmp_path, ["run", _write(tmp_path, "s.yaml", SCENARIO + 'description: "bell\\a"\n')], "- description: ")


# ----------------------------------------------------------------------------- sweeps
@pytest.mark.parametrize("axes, fragment", [
    ("{grid: {environment.K: [.inf]}}", "environment.K"),
    ("{grid: {environment.K: {range: {start: 0.0, stop: .nan, num: 3}}}}", "stop: "),
    ("{grid: {environment.K: {range: {start: 0.0, stop: 1.0e+300, step: 1.0}}}}", "more than a million"),
    ("{grid: {seed: [1000000000000000000000000000000]}}", "within int64"),
    ("{sample: {n: 2, seed: 1000000000000000000000000000000, bounds: {environment.K: [1, 2]}}}", "within int64"),
])
def test_sweep_values_the_planner_or_table_cannot_take_are_refused(tmp_path, axes, fragment):
    # an axis value .inf crashed the planner; a seed of 10^30 broke results.parquet after every run
    _write(tmp_path, "s.yaml", SCENARIO)
    f = _write(tmp_path, "sw.yaml", f"base: s.yaml\naxes: {axes}\n")
    _bad(tmp_path, ["sweep", f, "--out", "o"], fragment)
    assert not (tmp_path / "o").exists()


def test_a_sweep_out_that_cannot_be_written_is_refused(tmp_path):
    _write(tmp_path, "s.yaml", SCENARIO)
    _write(tmp_path, "a_file", "x")
    f = _write(tmp_path, "sw.yaml", json.dumps({"base": "s.yaml", "axes": {"grid": {"environment.K": [1.0]}}}))
    _bad(tmp_path, ["sweep", f, "--out", "a_file/o"], "--out 'a_file/o': cannot write there")


# ----------------------------------------------------------------------------- internal errors
def test_an_internal_error_is_one_line_and_its_traceback_needs_debug(tmp_path, monkeypatch):
    from haptic_sim import cli

    def bug(args):
        raise KeyError("oops")

    monkeypatch.setattr(cli, "cmd_schema", bug)
    a = call(["schema"], tmp_path)
    assert a.rc == cli.EXIT_INTERNAL and a.exc is None
    assert a.err.count("\n") == 1 and "internal error: KeyError: 'oops'" in a.err and "--debug" in a.err
    with pytest.raises(KeyError):
        cli.main(["--debug", "schema"])


def test_a_divergence_between_decimated_samples_has_its_row(tmp_path):
    # found by the fuzz suite: logging.decimation beyond the run's samples left no row for the
    # sample a divergence stops at (IndexError in the loop)
    _diverged(tmp_path, "device.overrides.payload_mass_kg=1e300", "logging.decimation=1000000",
              fragment="MuJoCo warning")


def test_tc_over_dt_that_overflows_is_refused(tmp_path):
    # found by the fuzz suite: rates.dt = 5e-324 made Tc/dt infinite (OverflowError in round)
    f = _write(tmp_path, "s.yaml", SCENARIO)
    _bad(tmp_path, ["run", f, "--set", "rates.dt=5.0e-324"], "rates.Tc / rates.dt = inf")


def test_a_sweep_too_large_to_plan_is_refused_before_expanding(tmp_path):
    # a range of 10^6 values against another axis planned 10^12 points (a hang)
    _write(tmp_path, "s.yaml", SCENARIO)
    f = _write(tmp_path, "sw.yaml", "base: s.yaml\naxes: {grid: {controller.Ki: {range: {start: 0, stop: 1000000, "
                                    "step: 1}}, environment.K: [1.0, 2.0]}}\n")
    _bad(tmp_path, ["sweep", f, "--dry-run"], "the axes give 2e+06 points, more than max_runs = 10000")


@pytest.mark.parametrize("model", ["x" * 5000, "a\\0b"], ids=["too-long", "nul-byte"])
def test_a_model_path_the_file_system_cannot_take_is_bad_input(tmp_path, model):
    # found by the fuzz suite: a 5000-character device.model raised OSError (name too long) from is_file()
    f = _write(tmp_path, "s.yaml", SCENARIO + f'device: {{model: "{model}"}}\n')
    a = _bad(tmp_path, ["run", f, "--out", "o"], "error: device.model: ")
    assert "does not exist" in a.err or len(model) > 200  # the line of a 5000-character path is cut at 300
    assert not (tmp_path / "o").exists()


def test_rejecting_a_scenario_loads_no_mujoco_numba_or_matplotlib(tmp_path):
    # cheap rejection: a bad file costs milliseconds, in every run of a fuzzer or a sweep planner
    import subprocess
    import sys

    duplicate = _write(tmp_path, "dup.yaml", SCENARIO + "duration: 1\n")
    invalid = _write(tmp_path, "neg.yaml", SCENARIO.replace("K: 100.0", "K: -1.0"))
    code = ("import sys; from haptic_sim import cli; rc = [cli.main(['run', f]) for f in sys.argv[1:]]; "
            "heavy = [m for m in ('mujoco', 'numba', 'matplotlib') if m in sys.modules]; "
            "print(rc, heavy); sys.exit(0 if rc == [2, 2] and not heavy else 1)")
    r = subprocess.run([sys.executable, "-c", code, str(duplicate), str(invalid)], capture_output=True, text=True,
                       timeout=120, cwd=tmp_path, env={**__import__("os").environ, "PYTHONPATH": str(REPO_ROOT)})
    assert r.returncode == 0, (r.stdout, r.stderr)


def test_a_file_with_thousands_of_errors_gets_a_short_message(tmp_path):
    # found by the fuzz suite: 45 000 unknown keys made a message of 30 lines x 170 characters
    f = _write(tmp_path, "s.yaml", SCENARIO + "".join(f"k{i}: 1\n" for i in range(5000)))
    a = _bad(tmp_path, ["run", f], "k0: unknown field", "more lines")
    assert len(a.err.splitlines()) <= 12 and len(a.err) < 4000


def test_a_sweep_run_with_non_finite_metrics_is_a_diverged_row():
    # a sweep's worker computes the same metrics: the row says diverged, and the table takes it
    import yaml

    from haptic_sim.batch.sweep.store import rows_to_frame
    from haptic_sim.batch.worker import run_task
    from haptic_sim.config.scenario import apply_overrides, validate_scenario

    base = validate_scenario(yaml.safe_load(SCENARIO)).resolved_dict()
    scn = validate_scenario(apply_overrides(base, ["environment.K=1e300"])).resolved_dict()
    row = run_task({"run_id": "r", "values": {"environment.K": 1e300}, "scenario": scn, "artifacts": None})
    assert row["status"] in ("diverged", "unstable") and row["reason"], row
    frame = rows_to_frame([row], ["environment.K"])
    assert frame["status"].tolist() == [row["status"]]
