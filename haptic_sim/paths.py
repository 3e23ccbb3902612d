"""Where the shipped files live, whatever the cwd and however haptic-sim is installed.

The models (``models/``) and the shipped scenarios (``scenarios/``) are package data of
``haptic_sim``, found through ``importlib.resources``: in a checkout ``haptic_sim/models``
and ``haptic_sim/scenarios`` are links to the repository's top-level folders, in an
installed package they are folders of it. A path in a scenario file (``device.model``) or
a sweep file (``base``) that is relative is looked up under DATA_ROOT.
"""
from importlib.resources import files
from pathlib import Path

DATA_ROOT = Path(str(files("haptic_sim")))
"""The folder that holds models/ and scenarios/ (the package's own folder)."""
MODELS_DIR = DATA_ROOT / "models"
SCENARIOS_DIR = DATA_ROOT / "scenarios"
DEFAULT_MODEL = MODELS_DIR / "haptic_interface" / "scene.xml"
SCENARIO_SCHEMA = DATA_ROOT / "config" / "scenario.schema.json"
"""The JSON Schema of scenario files as ``haptic-sim schema`` prints it, generated from the
schema's models (``haptic-sim schema --fresh > haptic_sim/config/scenario.schema.json``;
tests/test_schema_file.py fails when it is stale): printing it needs no pydantic models."""

REPO_ROOT = Path(__file__).resolve().parents[1]
"""The checkout (docs/, out/): meaningful in a source tree only, for the commands that
write the repository's pages (``haptic-sim report``, ``zwidth-report``)."""
