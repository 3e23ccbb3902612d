"""Vectors of the scenario files: points and offsets in frame O (m), directions, axes."""
from __future__ import annotations

import math
from typing import Annotated, Literal, Union

from pydantic import AfterValidator, BeforeValidator


def _non_zero(v: tuple[float, float, float]) -> tuple[float, float, float]:
    """A direction (normalised where it is used): its norm must survive squaring, which
    [0, 0, 1e-300] does not (it passed a non-zero test and divided by zero later)."""
    norm = math.hypot(*v)
    if not 1e-9 <= norm <= 1e9:
        raise ValueError(f"must be a direction 3-vector with a norm between 1e-9 and 1e9 (its norm is {norm:.3g}): "
                         "write it with components of order 1, e.g. [0, 0, 1]")
    return v


def _axis_letter(v):
    if not isinstance(v, str):
        return v
    if v not in ("x", "y", "z"):
        raise ValueError('must be "x", "y", "z" or a 3-vector')
    return tuple(float(v == c) for c in "xyz")


Vec3 = tuple[float, float, float]
Direction = Annotated[Vec3, AfterValidator(_non_zero)]
Axis = Annotated[Direction, BeforeValidator(_axis_letter, json_schema_input_type=Union[Literal["x", "y", "z"], Vec3])]

