"""The JSON Schema that `haptic-sim schema` prints is a shipped copy
(haptic_sim/config/scenario.schema.json, so that printing it builds no pydantic model): it
must be what the scenario models generate now, and a valid draft 2020-12 schema."""
import json

import jsonschema

from haptic_sim.config.scenario import scenario_json_schema
from haptic_sim.paths import SCENARIO_SCHEMA


def test_the_shipped_schema_is_the_models_schema():
    shipped = SCENARIO_SCHEMA.read_text(encoding="utf-8")
    fresh = json.dumps(scenario_json_schema(), indent=2) + "\n"
    assert shipped == fresh, ("haptic_sim/config/scenario.schema.json is stale: regenerate it with "
                              "`haptic-sim schema --fresh > haptic_sim/config/scenario.schema.json`")
    jsonschema.Draft202012Validator.check_schema(json.loads(shipped))


def test_schema_prints_the_shipped_copy(run_cli):
    out = run_cli(["schema"])
    assert out.returncode == 0 and out.stdout == SCENARIO_SCHEMA.read_text(encoding="utf-8")
    fresh = run_cli(["schema", "--fresh"])
    assert fresh.returncode == 0 and json.loads(fresh.stdout) == json.loads(out.stdout)
