"""The base of every configuration model (scenario and sweep files): unknown keys are
errors, models are immutable, and every number must be one a simulation can use.

- floats: finite everywhere (``.inf``, ``1e999``, ``.nan`` are refused: JSON cannot even
  write them back, and a crash or a silent ``ok`` follows from one); a field
  that means "no limit" says so with null, never with infinity;
- integers: within int64, the range NumPy, the results table (Parquet) and the random
  generators take; a seed of 10^30 used to finish a sweep and then break its table.
"""
from __future__ import annotations

from pydantic import BaseModel, ConfigDict, field_validator

INT64 = (-(2**63), 2**63 - 1)


class InputError(Exception):
    """Bad input of any command (a scenario, a sweep, an option, an output folder): the CLI
    prints its message, one short paragraph naming the field and the fix, and exits 2."""


def _out_of_int64(value) -> bool:
    if isinstance(value, bool):
        return False
    if isinstance(value, int):
        return not INT64[0] <= value <= INT64[1]
    if isinstance(value, (tuple, list)):
        return any(_out_of_int64(v) for v in value)
    if isinstance(value, dict):
        return any(_out_of_int64(v) for v in value.values())
    return False


class StrictModel(BaseModel):
    """Unknown keys refused, immutable, finite floats, int64 integers."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    @field_validator("*", mode="after")
    @classmethod
    def _int64(cls, value):
        if _out_of_int64(value):
            raise ValueError(f"integers must lie within int64 ({INT64[0]} to {INT64[1]})")
        return value
