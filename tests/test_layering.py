"""The layers of docs/architecture.md import one way, and nothing imports in a cycle.

Two checks: the static import graph of every module (top-level and inside functions, but
not under ``if TYPE_CHECKING:``) against the layer rules, with no cycle; and each layer
imported in a fresh interpreter, whose ``sys.modules`` shows what importing it really
loads (e.g. reading a scenario file loads neither numba nor MuJoCo).
"""
from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: where each package's sources are (haptic_sim/controllers is a link to controllers/)
SOURCES = {"haptic_sim": ROOT / "haptic_sim", "haptic_sim.controllers": ROOT / "controllers"}

#: the log schema: every logged signal's name, unit and shape (pure Python, read by every layer)
SCHEMA = "haptic_sim.signals"
#: the loop's modules (haptic_sim/cosim.py and its kernels)
LOOP = ("haptic_sim.cosim", "haptic_sim.loop_state", "haptic_sim.loop_parts", "haptic_sim.loop_kernels",
        "haptic_sim.compiled_loop")
#: the entry points: the command line, the benchmarks
ENTRY = ("haptic_sim.cli", "haptic_sim.bench", "haptic_sim.bench_e2e")
#: ``haptic-sim run`` and the entry points
TOP = ("haptic_sim.run", *ENTRY)
#: the kinds of run: one plant (the loop, ``haptic-sim run``), the dm_env and FMU views of it,
#: two plants (teleoperation), many runs (batch)
RUN_KINDS = (*LOOP, "haptic_sim.run", "haptic_sim.interfaces", "haptic_sim.teleop", "haptic_sim.batch")
#: what sits above the device models: the controllers, configuration, outputs, every kind of run
#: with the loop's own helpers, the entry points
ABOVE_DEVICES = ("haptic_sim.controllers", "haptic_sim.config", "haptic_sim.outputs", *RUN_KINDS, *TOP,
                 "haptic_sim.mujoco_log", "haptic_sim.mujoco_c", "haptic_sim.phases")
#: compiled code and what loads it: configuration imports none of it
COMPILED = ("numba", "llvmlite", "mujoco", "dm_control", "scipy")
#: layer -> the packages/modules it may not import (prefixes of module names)
FORBIDDEN = {
    SCHEMA: ("haptic_sim", "numpy", *COMPILED),
    "haptic_sim.engine": ("haptic_sim.devices", "haptic_sim.controllers", "haptic_sim.config", "haptic_sim.outputs",
                          *RUN_KINDS, *TOP, "mujoco"),
    "haptic_sim.devices": ABOVE_DEVICES,
    "haptic_sim.controllers": ("mujoco", "haptic_sim.config", "haptic_sim.outputs", *RUN_KINDS, *TOP,
                               "haptic_sim.devices.simulated", "haptic_sim.devices.checks",
                               "haptic_sim.devices.haptic_interface.plant", "haptic_sim.devices.haptic_interface.mjcf",
                               "haptic_sim.devices.haptic_interface.simulated",
                               "haptic_sim.devices.haptic_interface.checks"),
    "haptic_sim.config": ("haptic_sim.devices", "haptic_sim.controllers", "haptic_sim.engine", "haptic_sim.outputs",
                          *RUN_KINDS, *TOP, *COMPILED),
    "haptic_sim.outputs": (*RUN_KINDS, *TOP),
    "haptic_sim.teleop": ("haptic_sim.batch", "haptic_sim.interfaces", *ENTRY),
    "haptic_sim.batch": ENTRY,
}
#: the modules a layer may read inside a package it may not import: configuration reads the
#: table of the terms of eq. 8.2 (pure data) and the engine's pure modules (the motors' data,
#: the trajectories and environments it builds)
ALLOWED = {"haptic_sim.config": ("haptic_sim.controllers.terms", "haptic_sim.engine.motors",
                                 "haptic_sim.engine.trajectories", "haptic_sim.engine.environments")}


def _modules() -> dict[str, Path]:
    out = {}
    for pkg, root in SOURCES.items():
        for f in root.rglob("*.py"):
            rel = f.relative_to(root).with_suffix("")
            parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
            name = ".".join((pkg, *parts))
            if not name.startswith("haptic_sim.controllers") or pkg == "haptic_sim.controllers":
                out[name] = f
    return out


def _is_type_checking(node: ast.If) -> bool:
    t = node.test
    return (isinstance(t, ast.Name) and t.id == "TYPE_CHECKING") or (
        isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING")


def _imports(name: str, path: Path, modules) -> set[str]:
    """What ``name`` imports, anywhere in it but under ``if TYPE_CHECKING:``; a ``from X
    import y`` counts as X.y when that is a module."""
    tree = ast.parse(path.read_text())
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()

    def visit(node):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and _is_type_checking(child):
                for n in child.orelse:
                    visit(n)
                continue
            if isinstance(child, ast.Import):
                found.update(a.name for a in child.names)
            elif isinstance(child, ast.ImportFrom):
                if child.level:
                    base = package.split(".")
                    base = base[: len(base) - child.level + 1]
                    mod = ".".join(base + ([child.module] if child.module else []))
                else:
                    mod = child.module
                for a in child.names:
                    sub = f"{mod}.{a.name}"
                    found.add(sub if sub in modules else mod)
            visit(child)

    visit(tree)
    return found


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    modules = _modules()
    return {name: _imports(name, path, modules) for name, path in modules.items()}


def _under(name: str, prefix: str) -> bool:
    return name == prefix or name.startswith(prefix + ".")


def _against_the_layers(graph) -> list[str]:
    """The imports of ``graph`` (module -> what it imports) that FORBIDDEN forbids."""
    wrong = []
    for mod, deps in graph.items():
        for layer, forbidden in FORBIDDEN.items():
            if not _under(mod, layer):
                continue
            for dep in deps:
                if any(_under(dep, f) for f in forbidden) and not any(
                        _under(dep, a) for a in ALLOWED.get(layer, ())):
                    wrong.append(f"{mod} imports {dep}")
    return sorted(wrong)


def test_the_layers_import_one_way(graph):
    wrong = _against_the_layers(graph)
    assert not wrong, "imports against the layers of docs/architecture.md:\n" + "\n".join(wrong)


@pytest.mark.parametrize("mod, dep", [
    ("haptic_sim.devices.sloth.simulated", "haptic_sim.cosim"),  # a device model -> the loop
    ("haptic_sim.devices.haptic_interface.kinematics", "haptic_sim.controllers.impedance"),
    ("haptic_sim.devices.one_dof.simulated", "haptic_sim.teleop.loop"),
    ("haptic_sim.devices.simulated", "haptic_sim.config.scenario"),
    ("haptic_sim.config.scenario", "numba"),  # configuration -> compiled code
    ("haptic_sim.config.scenario", "mujoco"),
    ("haptic_sim.config.scenario", "haptic_sim.engine.jit"),
    ("haptic_sim.config.scenario", "haptic_sim.controllers.impedance"),
    ("haptic_sim.outputs.metrics", "haptic_sim.teleop.metrics"),  # outputs -> a run kind
    ("haptic_sim.outputs.recording", "haptic_sim.cosim"),
    ("haptic_sim.outputs.files", "haptic_sim.run"),
    ("haptic_sim.outputs.figures", "haptic_sim.batch.sweep"),
    ("haptic_sim.outputs.live", "haptic_sim.interfaces.dm_env"),
    ("haptic_sim.signals", "haptic_sim.outputs.runlog"),  # the log schema -> anything of the package
    ("haptic_sim.signals", "haptic_sim.engine.motors"),
    ("haptic_sim.signals", "numpy"),
])
def test_the_rules_catch_an_import_the_wrong_way(mod, dep):
    """Each arrow of the rules, drawn the wrong way in a graph of its own, is caught."""
    assert _against_the_layers({mod: {dep}}) == [f"{mod} imports {dep}"]


def test_the_allowed_reads_stay_allowed():
    assert _against_the_layers({"haptic_sim.config.scenario": {"haptic_sim.controllers.terms",
                                                               "haptic_sim.engine.motors"},
                                "haptic_sim.devices.sloth.simulated": {"haptic_sim.signals"},
                                "haptic_sim.controllers.impedance": {"haptic_sim.signals"}}) == []


def test_nothing_imports_the_top_level_controllers_name(graph):
    """controllers/ is installed as haptic_sim.controllers only."""
    wrong = [f"{m} imports {d}" for m, deps in graph.items() for d in deps if _under(d, "controllers")]
    assert not wrong, "\n".join(wrong)


def test_no_import_cycle(graph):
    """Depth-first search for a back edge in the graph of haptic_sim's own modules."""
    internal = {m: {d for d in deps if d in graph and d != m} for m, deps in graph.items()}
    state: dict[str, int] = {}
    stack: list[str] = []
    cycles = []

    def dfs(m):
        state[m] = 1
        stack.append(m)
        for d in sorted(internal[m]):
            if state.get(d) == 1:
                cycles.append(" -> ".join(stack[stack.index(d):] + [d]))
            elif d not in state:
                dfs(d)
        stack.pop()
        state[m] = 2

    for m in sorted(internal):
        if m not in state:
            dfs(m)
    assert not cycles, "import cycles:\n" + "\n".join(cycles)


LOADED = """
import importlib, json, sys
for m in sys.argv[1:]:
    importlib.import_module(m)
print(json.dumps(sorted(sys.modules)))
"""


def _loaded_by(modules) -> set[str]:
    """sys.modules of a fresh interpreter after importing ``modules``."""
    out = subprocess.run([sys.executable, "-c", LOADED, *modules], capture_output=True, text=True, cwd=ROOT,
                         check=True)
    return set(json.loads(out.stdout))


def _hits(loaded, prefixes):
    return sorted(m for m in loaded if any(_under(m, p) for p in prefixes))


def test_reading_a_scenario_loads_no_compiled_code():
    """The scenario schema (haptic_sim.config) loads no compiled code (numba, MuJoCo, scipy),
    no device, no output module and no kind of run."""
    loaded = _loaded_by(["haptic_sim.config.scenario"])
    assert not _hits(loaded, (*COMPILED, "haptic_sim.devices", "haptic_sim.outputs", *RUN_KINDS))


def test_the_controllers_never_load_mujoco():
    """A controller sees sampled readings only: importing every controller loads no MuJoCo
    (nor the loop, the outputs or the schema)."""
    names = [m for m in _modules() if _under(m, "haptic_sim.controllers")]
    loaded = _loaded_by(names)
    assert not _hits(loaded, ("mujoco", "dm_control", "haptic_sim.cosim", "haptic_sim.outputs", "haptic_sim.config",
                              "haptic_sim.batch"))


def test_the_log_schema_loads_nothing():
    """haptic_sim.signals is pure Python: importing it loads no other module of the package and
    no NumPy."""
    loaded = _loaded_by(["haptic_sim.signals"])
    assert _hits(loaded, ("haptic_sim",)) == ["haptic_sim", "haptic_sim.signals"]
    assert not _hits(loaded, ("numpy", *COMPILED))


def test_the_outputs_load_no_run_kind():
    """Importing every output module (the log, metrics, recording, report) loads no kind of
    run: not the loop, haptic-sim run, teleoperation, the interfaces or batch."""
    names = [m for m in _modules() if _under(m, "haptic_sim.outputs")]
    assert not _hits(_loaded_by(names), (*RUN_KINDS, *TOP))


def test_the_devices_load_nothing_above_them():
    names = [m for m in _modules() if _under(m, "haptic_sim.devices")]
    loaded = _loaded_by(names)
    assert not _hits(loaded, (*ABOVE_DEVICES, "pydantic", "rerun", "matplotlib"))
