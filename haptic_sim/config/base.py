"""The base of every configuration model (scenario and sweep files): unknown keys are
errors, models are immutable, and every number must be one a simulation can use.

- floats: finite everywhere (``.inf``, ``1e999``, ``.nan`` are refused: JSON cannot even
  write them back, and a crash or a silent ``ok`` follows from one); a field
  that means "no limit" says so with null, never with infinity;
- integers: within int64, the range NumPy, the results table (Parquet) and the random
  generators take; a seed of 10^30 used to finish a sweep and then break its table;
- text that reaches an output (a name titles report.png, names the recording and the
  run's folder; a description goes into the FMU's XML): :data:`Line` is one line of
  printable text, :data:`Text` may also break lines. Length and script are free: the
  outputs truncate and sanitise what they draw.
"""
from __future__ import annotations

import unicodedata
from typing import Annotated

from pydantic import AfterValidator, BaseModel, ConfigDict, field_validator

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


#: Unicode categories no output text may hold: controls, lone surrogates (no UTF-8 file can
#: hold one), line and paragraph separators
_UNPRINTABLE = ("Cc", "Cs", "Zl", "Zp")


def _refuse(v: str, allowed: str, what: str) -> str:
    for i, c in enumerate(v):
        if c not in allowed and unicodedata.category(c) in _UNPRINTABLE:
            name = unicodedata.name(c, f"U+{ord(c):04X}")
            raise ValueError(f"must be {what}: character {i} is {name} ({c!r}); remove it or replace it by "
                             "a space")
    return v


def _line(v: str) -> str:
    return _refuse(v, "", "one line of printable text (it titles report.png and names the run's folder "
                          "and recording)")


def _text(v: str) -> str:
    return _refuse(v, "\n\t", "printable text (line breaks and tabs allowed)")


#: one line of printable text: no control character (newline, tab, NUL, escape ...), no line
#: separator, no lone surrogate
Line = Annotated[str, AfterValidator(_line)]
#: printable text that may break lines (newline and tab allowed)
Text = Annotated[str, AfterValidator(_text)]
