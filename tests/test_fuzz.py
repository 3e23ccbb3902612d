"""The project's fuzz suite (the contract is docs/robustness.md).

Generated scenario files, sweep files, ``--set`` overrides and options are fed to the
``haptic-sim`` entry point in-process (tests/cli_harness.py), each case in a fresh folder
with a time limit.  A case breaks the contract if it ends in a traceback, runs past the
limit (a hang), exits with a code outside {0, 1, 2, 3}, answers bad input with an overlong
message or with files written, writes MUJOCO_LOG.TXT outside its output folder, or exits 0
with a non-finite metric.  Every case is counted by class and outcome, and all of them
must keep the contract.

Classes (one strategy each): ``schema`` (hypothesis-jsonschema on ``haptic-sim schema``,
run for real with a short duration), ``numbers`` (a shipped scenario with one numeric leaf
set to a non-finite, extreme or ill-typed value, in the file or by ``--set``), ``encoding``,
``nesting``, ``aliases``, ``duplicates``, ``size``, ``model_path``, ``out_path``,
``set_syntax``, ``sweep`` (sweep files, planned with --dry-run), ``options`` (the other
commands' options), ``text`` (names and descriptions with line breaks, controls, long,
non-Latin and right-to-left text, in runs that draw every output).

    python -m pytest tests/test_fuzz.py                      # the fast subset (default suite)
    python -m pytest -m slow tests/test_fuzz.py -s           # >= 1000 cases, prints the counts

HAPTIC_FUZZ_SEED and HAPTIC_FUZZ_CASES change the seed and the number of cases of the slow
run; HAPTIC_FUZZ_REPORT=path.json writes its counts there.
"""
from __future__ import annotations

import collections
import json
import os
import shutil
import tempfile
import unicodedata
from pathlib import Path

import pytest
import yaml

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, Phase, given, seed, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from hypothesis_jsonschema import from_schema  # noqa: E402

from cli_harness import call, violations  # noqa: E402
from haptic_sim.config.scenario import scenario_json_schema, validate_scenario  # noqa: E402
from haptic_sim.paths import SCENARIOS_DIR  # noqa: E402

SEED = int(os.environ.get("HAPTIC_FUZZ_SEED", "20261215"))
#: seconds a case may take (the issue's hangs ran > 30 s); a short run takes about 1 s
TIME_LIMIT_S = 30.0
#: simulated time of the scenarios that are valid and run
SHORT_DURATIONS = (0.004, 0.01)
#: stands for the case's folder in generated files and arguments
CASE_DIR = "/__fuzz_case__"
BASES = {name: validate_scenario(yaml.safe_load((SCENARIOS_DIR / name).read_text())).resolved_dict()
         for name in ("default.yaml", "one_dof/wall.yaml", "thesis/obstacle_traj3_v005.yaml", "sloth/pick_place.yaml",
                      "friction/transparency_friction.yaml")}
#: YAML spellings of values a field may not expect
ODD_VALUES = (".inf", "-.inf", ".nan", "1e999", "1.0e+300", "-1.0e+300", "1.0e-300", "5.0e-324", "0", "-0.0",
              "-1", "9223372036854775808", "1000000000000000000000000000000", "''", "[]", "{}", "null", "true",
              "'abc'", "[1, 2, 3]", "[.nan, 0, 0]", "{a: 1}", "2.0e-6", "1.0e+6")


#: physics steps a generated run may take (its own limits.max_steps): a valid run stays well
#: inside the time limit, a longer one is refused by the mechanism under test
MAX_STEPS = 5_000


def clipped(doc: dict, duration) -> dict:
    limits = doc.get("limits") if isinstance(doc.get("limits"), dict) else {}
    steps = limits.get("max_steps")
    steps = steps if isinstance(steps, int) and not isinstance(steps, bool) and steps < MAX_STEPS else MAX_STEPS
    return {**doc, "duration": duration, "logging": {**doc.get("logging", {}), "rrd": False},
            "limits": {**limits, "max_steps": steps}}


def _dump(doc) -> bytes:
    return yaml.safe_dump(doc, sort_keys=False, allow_unicode=True).encode()


def _run(files: dict, *extra, out="o") -> dict:
    """``haptic-sim run s.yaml`` without report.png (seconds of matplotlib a case; the
    regression tests of tests/test_bad_input.py draw it on wild states)."""
    return {"files": files, "argv": ["run", "s.yaml", "--out", out, "--no-rrd", "--no-report", *extra],
            "out_dirs": [out]}


def _leaves(data, prefix=()):
    """Paths of the numeric leaves of a resolved scenario."""
    if isinstance(data, dict):
        for k, v in data.items():
            yield from _leaves(v, (*prefix, k))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            yield from _leaves(v, (*prefix, str(i)))
    elif isinstance(data, (int, float)) and not isinstance(data, bool):
        yield prefix


def _set_in(doc, path, value):
    node = doc
    for k in path[:-1]:
        node = node[int(k)] if isinstance(node, list) else node[k]
    if isinstance(node, list):
        node[int(path[-1])] = value
    else:
        node[path[-1]] = value


# ----------------------------------------------------------------------------- generators by class
def _schema_strategy(schema: dict):
    """hypothesis-jsonschema on each leaf; objects (all additionalProperties: false) as fixed
    dictionaries, unions as one_of, pydantic's prefixItems as tuples: drawing the whole
    schema through from_schema merged sub-schemas on every draw (2.5 s a case)."""
    defs, built = schema.get("$defs", {}), {}

    def go(s):
        if "$ref" in s:
            name = s["$ref"].rsplit("/", 1)[-1]
            if name not in built:
                built[name] = None
                built[name] = go(defs[name])
            return st.deferred(lambda: built[name])
        for key in ("anyOf", "oneOf"):
            if key in s:
                return st.one_of([go(x) for x in s[key]])
        if s.get("type") == "object" and "properties" in s:
            req = set(s.get("required", ()))
            props = {k: go(v) for k, v in s["properties"].items()}
            return st.fixed_dictionaries({k: v for k, v in props.items() if k in req},
                                         optional={k: v for k, v in props.items() if k not in req})
        if s.get("type") == "array" and "prefixItems" in s:
            return st.tuples(*[go(x) for x in s["prefixItems"]]).map(list)
        return from_schema({k: v for k, v in s.items() if k not in ("description", "title", "default")})

    return go({k: v for k, v in schema.items() if k != "$defs"})


_SCENARIO_DOCS = _schema_strategy(scenario_json_schema())


@st.composite
def schema_cases(draw):
    doc = draw(_SCENARIO_DOCS)
    device = doc.get("device")
    if isinstance(device, dict):  # model paths have their own class; a random keyframe name only loads a model
        device.pop("model", None)
        if draw(st.booleans()):
            device.pop("keyframe", None)
    return _run({"s.yaml": _dump(clipped(doc, draw(st.sampled_from(SHORT_DURATIONS))))})


@st.composite
def number_cases(draw):
    base = draw(st.sampled_from(sorted(BASES)))
    doc = clipped(json.loads(json.dumps(BASES[base])), draw(st.sampled_from(SHORT_DURATIONS)))
    path = draw(st.sampled_from(sorted(_leaves(doc))))
    value = draw(st.sampled_from(ODD_VALUES) | st.floats(allow_nan=False, allow_infinity=False).map(repr)
                 | st.integers(min_value=-(2**70), max_value=2**70).map(str))
    if draw(st.booleans()):
        return _run({"s.yaml": _dump(doc)}, "--set", f"{'.'.join(path)}={value}")
    _set_in(doc, path, "__FUZZ__")
    return _run({"s.yaml": _dump(doc).replace(b"__FUZZ__", value.encode())})


def _valid_text() -> bytes:
    return _dump(clipped(BASES["default.yaml"], SHORT_DURATIONS[0]))


@st.composite
def encoding_cases(draw):
    text = _valid_text().decode().replace("description: ", "description: caffè ", 1)
    how = draw(st.sampled_from(["byte", "utf-16", "utf-16-le", "utf-32", "latin-1", "utf-8-sig", "cut", "ctrl"]))
    if how == "byte":
        raw = text.encode()
        i = draw(st.integers(0, len(raw)))
        raw = raw[:i] + bytes([draw(st.sampled_from([0xFF, 0xFE, 0x80, 0xC3, 0xED]))]) + raw[i:]
    elif how == "cut":
        raw = text.encode()
        i = raw.index("è".encode())
        raw = raw[:i + 1] + raw[i + 2:]  # half a two-byte character
    elif how == "ctrl":
        i = draw(st.integers(0, len(text)))
        raw = (text[:i] + draw(st.sampled_from(["\x00", "\x1b", "\x7f", "\ufeff", "\u2028", "\x85"])) + text[i:]).encode()
    else:
        raw = text.encode(how)
    return _run({"s.yaml": raw})


@st.composite
def nesting_cases(draw):
    depth = draw(st.sampled_from([5, 31, 32, 33, 100, 1000, 5000, 100_000]))
    style = draw(st.sampled_from(["flow", "map", "block"]))
    if style == "flow":
        value = "[" * depth + "]" * depth
    elif style == "map":
        value = "{a: " * depth + "1" + "}" * depth
    else:
        value = None
    if value is not None and draw(st.booleans()):
        where = draw(st.sampled_from(["environment.K", "description", "operator.trajectory", "new.path"]))
        return _run({"s.yaml": _valid_text()}, "--set", f"{where}={value}")
    if value is None:
        depth = min(depth, 2000)
        value = "".join(f"\n{'  ' * (i + 1)}a:" for i in range(depth)) + " 1"
    return _run({"s.yaml": _valid_text() + f"extra: {value}\n".encode()})


@st.composite
def alias_cases(draw):
    kind = draw(st.sampled_from(["bomb", "reuse", "merge", "set"]))
    if kind == "bomb":
        levels, width = draw(st.integers(2, 9)), draw(st.integers(2, 10))
        lines = ["l0: &l0 [" + ", ".join(["x"] * width) + "]"]
        lines += [f"l{i}: &l{i} [" + ", ".join([f"*l{i - 1}"] * width) + "]" for i in range(1, levels)]
        return _run({"s.yaml": _valid_text() + ("\n".join(lines) + "\n").encode()})
    if kind == "reuse":
        text = _valid_text().decode().replace("environment:", "environment: &env", 1) + "spare: *env\n"
        return _run({"s.yaml": text.encode()})
    if kind == "merge":
        return _run({"s.yaml": b"common: &c {K: 100.0}\n" + _valid_text().replace(
            b"environment:\n", b"environment:\n  <<: *c\n", 1)})
    return _run({"s.yaml": _valid_text()}, "--set", "environment=&a {type: spring, K: *a}")


def _mappings(data, prefix=()):
    """Paths of the mappings of a resolved scenario."""
    if isinstance(data, dict):
        yield prefix
        for k, v in data.items():
            yield from _mappings(v, (*prefix, k))


@st.composite
def duplicate_cases(draw):
    """A key of one of the scenario's mappings given twice (block style, the second with a
    value of its own), or a near-duplicate that is an unknown field."""
    doc = clipped(json.loads(json.dumps(BASES[draw(st.sampled_from(sorted(BASES)))])), SHORT_DURATIONS[0])
    path = draw(st.sampled_from(sorted(_mappings(doc))))
    node = doc
    for k in path:
        node = node[k]
    key = draw(st.sampled_from(sorted(node)))
    twin = key if draw(st.integers(0, 4)) else key.upper()  # upper case: not a duplicate, an unknown field
    marker = "__FUZZ_DUPLICATE__"
    node[marker] = draw(st.sampled_from(ODD_VALUES))
    text = _dump(doc).decode()
    line = next(ln for ln in text.splitlines() if marker in ln)
    text = text.replace(line, line.replace(marker, twin), 1)
    return _run({"s.yaml": text.encode()})


@st.composite
def size_cases(draw):
    size = draw(st.sampled_from([0, 1, 1 << 20, (1 << 20) + 1, 3 << 20, 11 << 20]) | st.integers(2, 12 << 20))
    shape = draw(st.sampled_from(["description", "list", "keys", "line"]))
    head = _valid_text()
    if size <= 1:
        return _run({"s.yaml": b"\n" * size})
    n = max(0, size - len(head) - 20)
    if shape == "description":
        raw = head + b"description: '" + b"x" * n + b"'\n"
    elif shape == "list":
        raw = head + b"extra: [" + b"1," * (n // 2) + b"1]\n"
    elif shape == "keys":
        raw = head + b"".join(b"k%d: 1\n" % i for i in range(n // 10))
    else:
        raw = b"x" * n
    return _run({"s.yaml": raw})


MODEL_FILES = {"text.xml": b"not xml at all", "empty.xml": b"", "open.xml": b"<mujoco><worldbody>",
               "include.xml": b'<mujoco><include file="/etc/passwd"/></mujoco>', "binary.xml": bytes(range(256)),
               "bare.xml": b"<mujoco/>", "utf16.xml": "<mujoco/>".encode("utf-16")}


@st.composite
def model_path_cases(draw):
    model = draw(st.sampled_from([*MODEL_FILES, "missing.xml", ".", "/dev/null", "models", "x" * 5000,
                                  "a\0b", "models/one_dof/scene.xml", "../../../../../etc/hostname",
                                  "models/haptic_interface/scene.xml"]))
    files = dict(MODEL_FILES)
    path = f"{CASE_DIR}/{model}" if model in MODEL_FILES else model
    doc = clipped(BASES["default.yaml"], SHORT_DURATIONS[0])
    doc = {**doc, "device": {**doc["device"], "model": path}}
    if draw(st.booleans()):
        doc["device"]["keyframe"] = draw(st.sampled_from(["work", "nope", "", "home"]))
    files["s.yaml"] = _dump(doc)
    if draw(st.integers(0, 3)) == 0 and model in MODEL_FILES:
        return {"files": files, "argv": ["check-model", model], "out_dirs": []}
    return _run(files)


@st.composite
def out_path_cases(draw):
    files = {"s.yaml": _valid_text(), "a_file": b"x"}
    if draw(st.booleans()):
        out = draw(st.sampled_from(["a_file", "a_file/below", "x" * 300, "/proc/none/x", "deep/" * 50 + "end",
                                    "with space/ü", ".", "o/./../o2"]))
        return {**_run(files, out=out)}
    name = draw(st.sampled_from(["../x", "/abs/y", "..", "a/b", "x" * 1000, "ü", "\t", "-", "NUL\0", "COM1",
                                 "." * 300]) | st.text(min_size=1, max_size=40))
    doc = {**clipped(BASES["default.yaml"], SHORT_DURATIONS[0]), "name": name}
    from haptic_sim.outputs.files import safe_name

    return {"files": {"s.yaml": _dump(doc)}, "argv": ["run", "s.yaml", "--no-rrd", "--no-report"],
            "out_dirs": [f"out/{safe_name(name)}"]}


#: strings a name or a description may hold: line breaks, controls, a lone surrogate, long,
#: non-Latin and right-to-left text, combining marks, bidirectional controls
ODD_TEXT = ("a\nb", "line\r\nbreak", "tab\there", "nul\x00", "esc\x1b[31m", "del\x7f", "\x85next", "sep\u2028x",
            "\ud800", "\ufeffbom", "漢字かな" * 125, "😀👩‍🔬" * 170, "שלום עולם " * 50, "مرحبا بالعالم " * 40,
            "\u202eevil.exe", "e\u0301" * 250, " ", "x" * 5000, "..", "a/b\\c")
#: the Unicode categories a name refuses (a description allows newline and tab)
UNPRINTABLE = ("Cc", "Cs", "Zl", "Zp")


def _yaml_string(value: str) -> str:
    """``value`` as a double-quoted YAML scalar that reads back exactly (every character
    outside printable ASCII, quote and backslash escaped)."""
    return '"' + "".join(c if " " <= c <= "~" and c not in '"\\' else
                         (f"\\u{ord(c):04x}" if ord(c) <= 0xFFFF else f"\\U{ord(c):08x}") for c in value) + '"'


@st.composite
def text_cases(draw):
    """A name or a description from :data:`ODD_TEXT` or any text, in the file or by --set, in a
    run that writes every output (the name titles report.png and names the recording). A
    name with a control character, a line break or a lone surrogate exits 2 naming the field;
    any other text runs (exit 0) and the report is drawn."""
    key = draw(st.sampled_from(["name", "description"]))
    value = draw(st.sampled_from(ODD_TEXT) | st.text(max_size=300))
    allowed = "\n\t" if key == "description" else ""
    refused = (key == "name" and not value) or any(
        c not in allowed and unicodedata.category(c) in UNPRINTABLE for c in value)
    doc = clipped(BASES["default.yaml"], SHORT_DURATIONS[0])
    doc["logging"] = {**doc["logging"], "rrd": True}
    argv = ["run", "s.yaml", "--out", "o"]
    if draw(st.booleans()):
        doc[key] = "__FUZZ_TEXT__"
    else:
        argv += ["--set", f"{key}={_yaml_string(value)}"]
    text = _dump(doc).replace(b"__FUZZ_TEXT__", _yaml_string(value).encode())

    def check(answer, folder: Path) -> list[str]:
        if refused:  # libyaml refuses a lone surrogate's escape itself: the file's line is named
            return [] if answer.rc == 2 and (f"{key}:" in answer.err or "not valid YAML (line" in answer.err) else [
                f"{key}={value[:40]!r}: exit {answer.rc}, expected 2 naming {key}: {answer.err[:200]}"]
        written = {p.name for p in (folder / "o").iterdir()} if (folder / "o").is_dir() else set()
        return [] if answer.rc == 0 and {"report.png", "run.rrd"} <= written else [
            f"{key}={value[:40]!r}: exit {answer.rc} with {sorted(written)}, expected 0 with report.png and "
            f"run.rrd: {answer.err[:200]}"]

    return {"files": {"s.yaml": text}, "argv": argv, "out_dirs": ["o"], "check": check}


SET_ITEMS = ("controller.Kp", "=1", ".=1", "a..b=1", "controller.Kp=", "controller.Kp=[", "controller.Kp=1=2",
             "controller.Kp=!!python/object/apply:os.system ['echo']", "sensors.force.bias_N.5=1",
             "sensors.force.bias_N.-1=1", "sensors.force.bias_N.0.x=1", "environment=3", "operator=null",
             "duration=0.004", "rates=null", " controller.Kp = 2", "controller.Kp=\t1", "x" * 10_000 + "=1",
             "controller.Kp=" + "9" * 5000, "seed=-1", "name=", "environment.type=wall",
             "operator.trajectory.points.0.0=1", "limits.max_steps=0", "logging.decimation=0")


@st.composite
def set_syntax_cases(draw):
    items = draw(st.lists(st.sampled_from(SET_ITEMS) | st.builds(
        lambda p, v: f"{p}={v}", st.text(max_size=25), st.text(max_size=25)), min_size=1, max_size=3))
    return _run({"s.yaml": _valid_text()}, *[x for i in items for x in ("--set", i)])


SWEEP_VALUES = st.sampled_from([yaml.safe_load(v) for v in ODD_VALUES]) | st.floats() | st.integers(-(2**70), 2**70)


@st.composite
def sweep_cases(draw):
    path = draw(st.sampled_from(["environment.K", "controller.Kp", "seed", "duration", "rates.dt", "name",
                                 "sensors.force.bias_N.2", "no.such", "controller..Kp", "run_id"]))
    kind = draw(st.sampled_from(["grid", "range", "zip", "sample", "set", "base"]))
    base: object = "s.yaml"
    sweep: dict = {"base": base}
    if kind == "grid":
        sweep["axes"] = {"grid": {path: draw(st.lists(SWEEP_VALUES, min_size=0, max_size=4))}}
    elif kind == "range":
        r = {"start": draw(SWEEP_VALUES), "stop": draw(SWEEP_VALUES)}
        r[draw(st.sampled_from(["num", "step"]))] = draw(SWEEP_VALUES)
        sweep["axes"] = {"grid": {path: {"range": r}, "controller.Ki": {"range": {"start": 0, "stop": 10**6,
                                                                                   "step": 1}}}}
    elif kind == "zip":
        sweep["axes"] = {"zip": [{path: draw(st.lists(SWEEP_VALUES, max_size=3)),
                                  "controller.Ki": draw(st.lists(SWEEP_VALUES, max_size=3))}]}
    elif kind == "sample":
        sweep["axes"] = {"sample": {"method": draw(st.sampled_from(["lhs", "random", "sobol"])),
                                    "n": draw(st.sampled_from([0, 1, 3, 10**6, 10**7, 2**63])),
                                    "seed": draw(st.sampled_from([0, 10**30, -1])),
                                    "bounds": {path: [draw(SWEEP_VALUES), draw(SWEEP_VALUES)]}}}
    elif kind == "set":
        sweep["set"] = draw(st.sampled_from([{path: yaml.safe_load(v)} for v in ODD_VALUES[:8]]
                                            + [[f"{path}=[["], [f"{path}"], [7]]))
    else:
        sweep["base"] = draw(st.sampled_from(["missing.yaml", "/etc/hostname", "a_file", "", {"name": "x"},
                                              clipped(BASES["default.yaml"], 0.004)]))
    files = {"s.yaml": _valid_text(), "a_file": b"x", "sw.yaml": json.dumps(sweep, allow_nan=True)
             .replace("NaN", ".nan").replace("-Infinity", "-.inf").replace("Infinity", ".inf").encode()}
    out = draw(st.sampled_from([None, "a_file", "a_file/o"]))
    argv = ["sweep", "sw.yaml", "--dry-run"] if out is None else ["sweep", "sw.yaml", "--out", out, "--workers", "1"]
    # a valid plan with a usable --out would start a real sweep: only folders that must be refused
    return {"files": files, "argv": argv, "out_dirs": []}


@st.composite
def option_cases(draw):
    files = {"w.yaml": _dump(clipped(BASES["one_dof/wall.yaml"], 0.004)), "a_file": b"x"}
    cmd = draw(st.sampled_from(["zwidth", "bench", "check-model", "sweep-summary", "report", "parse"]))
    if cmd == "zwidth":
        bad = draw(st.sampled_from([["--K-range", "nan,1"], ["--K-range", "1,inf"], ["--K-range", "5,1"],
                                    ["--K-range", "a,b"], ["--K-range", "1"], ["--K-points", "0"],
                                    ["--K-points", "1000000"], ["--rel-tol", "0"], ["--rel-tol", "nan"],
                                    ["--rel-tol", "1e-300"], ["--window", "nan"], ["--window", "inf"],
                                    ["--window", "-1"], ["--B", "nan"], ["--B", "-1"], ["--B", "1," * 100],
                                    ["--workers", "0"], ["--axis", "w"], ["--out", "a_file/x"]]))
        return {"files": files, "argv": ["zwidth", "w.yaml", "--out", "z", *bad], "out_dirs": []}
    if cmd == "bench":
        bad = draw(st.sampled_from([["--repeats", "0"], ["--repeats", "-3"], ["--cpu", "999"],
                                    ["--scenario", "missing.yaml"], ["--scenario", "a_file"],
                                    ["physics", "--model", "a_file"], ["physics", "--model", "missing.xml"]]))
        return {"files": files, "argv": ["bench", *bad], "out_dirs": []}
    if cmd == "check-model":
        return {"files": files, "argv": ["check-model", draw(st.sampled_from(["missing.xml", "a_file", "."]))],
                "out_dirs": []}
    if cmd == "sweep-summary":
        return {"files": files, "argv": ["sweep-summary", draw(st.sampled_from(["missing", "a_file", "."]))],
                "out_dirs": []}
    if cmd == "report":
        return {"files": files, "argv": ["report", "--workers", draw(st.sampled_from(["0", "-1"]))], "out_dirs": []}
    return {"files": files, "argv": draw(st.sampled_from([["run"], ["run", "--bogus"], ["nope"], [],
                                                           ["zwidth", "w.yaml"], ["run", "w.yaml", "--set"]])),
            "out_dirs": []}


CLASSES = {"schema": schema_cases(), "numbers": number_cases(), "encoding": encoding_cases(),
           "nesting": nesting_cases(), "aliases": alias_cases(), "duplicates": duplicate_cases(),
           "size": size_cases(), "model_path": model_path_cases(), "out_path": out_path_cases(),
           "set_syntax": set_syntax_cases(), "sweep": sweep_cases(), "options": option_cases(),
           "text": text_cases()}
CASES = st.one_of([s.map(lambda case, k=k: (k, case)) for k, s in CLASSES.items()])

OUTCOMES = {0: "ok", 1: "check failed", 2: "rejected", 3: "diverged"}


def _fuzz(n_cases: int, root: Path, seed_value: int) -> dict:
    """``n_cases`` cases: an equal share for each class (a class whose space is smaller gives
    what it has: hypothesis does not repeat a case), the rest from all classes together."""
    counts: dict = collections.defaultdict(collections.Counter)
    broken: list[str] = []
    slowest = [0.0, None]

    def one(klass, case):
        folder = Path(tempfile.mkdtemp(dir=root))
        try:
            for name, data in case["files"].items():
                (folder / name).write_bytes(data)
            argv = [a.replace(CASE_DIR, str(folder)) for a in case["argv"]]
            if (folder / "s.yaml").exists():  # model paths point into the case's folder
                (folder / "s.yaml").write_bytes((folder / "s.yaml").read_bytes().replace(CASE_DIR.encode(),
                                                                                          str(folder).encode()))
            answer = call(argv, folder, time_limit_s=TIME_LIMIT_S, out_dirs=case["out_dirs"])
            bad = violations(answer)
            if not bad and not answer.hung and "check" in case:
                bad = case["check"](answer, folder)
            outcome = "violation" if bad else ("hung" if answer.hung else OUTCOMES.get(answer.rc, f"exit {answer.rc}"))
            counts[klass][outcome] += 1
            if bad:  # kept for a rerun: python -m haptic_sim.cli --debug ARGV in that folder
                keep = root / "failed" / str(len(broken))
                shutil.copytree(folder, keep, dirs_exist_ok=True)
                bad = [f"{b} (kept in {keep})" for b in bad]
            broken.extend(f"[{klass}] {b}"[:1000] for b in bad)
            if answer.elapsed_s > slowest[0]:
                slowest[:] = [answer.elapsed_s, f"[{klass}] {argv[:4]}"]
        finally:
            shutil.rmtree(folder, ignore_errors=True)

    def explore(strategy, n, seed_offset):
        @seed(seed_value + seed_offset)
        @settings(max_examples=n, deadline=None, database=None, phases=[Phase.generate],
                  suppress_health_check=list(HealthCheck))
        @given(strategy)
        def run(klass_case):
            one(*klass_case)

        run()

    # what the cases may need, imported before the first time limit (an import cut short by
    # the alarm would leave a half-initialised module behind for every later case)
    import haptic_sim.batch.summary  # noqa: F401
    import haptic_sim.batch.sweep  # noqa: F401
    import haptic_sim.batch.zwidth.search  # noqa: F401
    import haptic_sim.bench  # noqa: F401
    import haptic_sim.devices.checks  # noqa: F401
    import haptic_sim.run  # noqa: F401
    import pandas  # noqa: F401
    import pyarrow.parquet  # noqa: F401

    share = n_cases // len(CLASSES)
    for i, (klass, strategy) in enumerate(CLASSES.items()):
        explore(strategy.map(lambda case, k=klass: (k, case)), share, i)
    done = sum(sum(c.values()) for c in counts.values())
    if done < n_cases:
        explore(CASES, n_cases - done, len(CLASSES))
    total = sum(sum(c.values()) for c in counts.values())
    return {"seed": seed_value, "cases": total, "by_class": {k: dict(v) for k, v in sorted(counts.items())},
            "outcomes": dict(sum(counts.values(), collections.Counter())), "violations": broken,
            "slowest_case_s": round(slowest[0], 2), "slowest_case": slowest[1]}


def _report(result: dict) -> None:
    print(f"\nfuzz seed {result['seed']}: {result['cases']} cases, outcomes {result['outcomes']}, "
          f"slowest case {result['slowest_case_s']} s {result['slowest_case']}")
    for klass, c in result["by_class"].items():
        print(f"  {klass:>11}: {sum(c.values()):4d}  {c}")
    if os.environ.get("HAPTIC_FUZZ_REPORT"):
        Path(os.environ["HAPTIC_FUZZ_REPORT"]).write_text(json.dumps(result, indent=1))


def test_fuzz_fast_subset(tmp_path):
    """Four cases of every class, in the default suite."""
    n = 4 * len(CLASSES)
    result = _fuzz(n, tmp_path, SEED)
    _report(result)
    assert result["violations"] == [], "\n".join(result["violations"][:20])
    assert result["cases"] >= n and len(result["by_class"]) == len(CLASSES)


@pytest.mark.slow
@pytest.mark.timeout(1800)  # HAPTIC_FUZZ_CASES may ask for more cases
def test_fuzz_thousand_cases(tmp_path):
    """>= 1000 generated cases, 0 tracebacks, 0 hangs, 0 exit 0 with non-finite metrics."""
    n = int(os.environ.get("HAPTIC_FUZZ_CASES", "1000"))
    result = _fuzz(n, tmp_path, SEED)
    _report(result)
    assert result["violations"] == [], "\n".join(result["violations"][:20])
    assert result["cases"] >= n and len(result["by_class"]) == len(CLASSES)
