"""Where the repository's shipped files live (models, scenarios), whatever the cwd."""
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]
MODELS_DIR = REPO_ROOT / "models"
SCENARIOS_DIR = REPO_ROOT / "scenarios"
DEFAULT_MODEL = MODELS_DIR / "haptic_interface" / "scene.xml"
