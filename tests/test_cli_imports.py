"""What each command loads (time to result): a command imports only what it needs,
when it needs it. Checked in a fresh interpreter through sys.modules (no timing here: the
times are printed by ``haptic-sim bench e2e``)."""
import subprocess
import sys

from haptic_sim.paths import REPO_ROOT

#: libraries a command that never simulates must not pay for (numba, mujoco and scipy
#: cost 0.2-0.8 s each to import, numpy 0.1-0.2 s; matplotlib, rerun and pandas are for
#: the outputs)
HEAVY = ("numpy", "numba", "mujoco", "scipy", "matplotlib", "rerun", "pandas", "pyarrow")


def _loaded_after(code: str) -> set[str]:
    """The modules loaded once ``code`` has run in a fresh interpreter (full dotted names)."""
    probe = f"{code}\nimport sys\nprint('MODULES', *sorted(sys.modules), file=sys.stderr)"
    res = subprocess.run([sys.executable, "-c", probe], cwd=REPO_ROOT, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    return set(res.stderr.rsplit("MODULES", 1)[1].split())


def _packages(modules: set[str]) -> set[str]:
    return {m.split(".")[0] for m in modules}


def test_validating_a_scenario_loads_no_simulation_or_output_library(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\nduration: -1\n")
    loaded = _loaded_after(
        "from haptic_sim.cli import main\n"
        f"assert main(['run', {str(bad)!r}]) == 2\n"
        "assert main(['schema']) == 0")
    assert not _packages(loaded) & set(HEAVY), sorted(_packages(loaded) & set(HEAVY))


def test_the_simulation_needs_neither_scipy_nor_pandas():
    """The filter and PI designs are NumPy (engine/lti.py); the parquet file is written
    from Arrow buffers (pyarrow would otherwise import pandas); numba starts without its
    BLAS check and no kernel calls BLAS (engine/jit.py), so scipy.linalg (0.35-0.4 s) is not
    loaded either, with every block of the full controller (inverse dynamics, observer,
    internal motion) running."""
    code = ("from haptic_sim.config.scenario import full_controller_overrides, load_scenario\n"
            "from haptic_sim.cosim import simulate\n"
            "from haptic_sim.outputs.metrics import compute\n"
            "scn = load_scenario('scenarios/default.yaml', ['duration=0.05', *full_controller_overrides()])\n"
            "res = simulate(scn)\n"
            "compute(res, scn)\n"
            "import tempfile, pathlib\n"
            "res.log.write_parquet(pathlib.Path(tempfile.mkdtemp()) / 't.parquet')")
    loaded = _loaded_after(code)
    assert "pandas" not in _packages(loaded)
    assert not {"scipy.signal", "scipy.linalg"} & loaded, sorted({"scipy.signal", "scipy.linalg"} & loaded)
