"""The sweep file: its schema (pydantic, every model forbids unknown keys), the names of the
table's reserved columns, and SweepError."""
from __future__ import annotations

import math
import re
from typing import Annotated, Any, Literal

from pydantic import BeforeValidator, Field, model_validator

from haptic_sim import signals as S
from haptic_sim.config import yaml_io
from haptic_sim.config.base import InputError, Line, StrictModel, Text


#: columns of results.parquet that are not swept values nor metrics
ID_COLUMN = "run_id"
STATUS_COLUMNS = ("status", "reason")
#: timing columns: they differ from run to run of the same scenario (everything else is
#: deterministic, whatever the executor)
TIMING_COLUMNS = ("wall_time_s", "realtime_factor", "run_wall_time_s",
                  *(f"{S.CONTROLLER_STEP.column()}.{p}" for p in ("p50", "p99")))
RESERVED_COLUMNS = (ID_COLUMN, *STATUS_COLUMNS, "run_wall_time_s")


_PATH_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.([A-Za-z_][A-Za-z0-9_]*|[0-9]+))*$")


class SweepError(InputError):
    """An invalid sweep: unreadable file, bad YAML, failed validation, an invalid run, or an
    output folder in use.  The CLI prints it and exits 2."""


class _Model(StrictModel):
    """Unknown keys refused, immutable, finite floats, int64 integers (config/base.py)."""


def _check_path(p: str) -> str:
    if not isinstance(p, str) or not _PATH_RE.match(p):
        raise ValueError(f"{p!r} is not a dotted path into the scenario (e.g. controller.Kp, "
                         "operator.trajectory.amplitude, sensors.force.bias_N.2)")
    return p


DottedPath = Annotated[str, BeforeValidator(_check_path)]


def _round(v: float) -> float:
    """12 significant digits: 0.1 + 2 * 0.1 is 0.3 in the table and in the scenario."""
    return float(f"{v:.12g}")


class RangeSpec(_Model):
    """Evenly spaced values from ``start`` to ``stop`` (included): ``num`` of them, or one
    every ``step`` (``stop`` is included when it falls on the step, within 1e-9 of a step;
    integer start/stop/step give integers)."""

    start: float | int
    stop: float | int
    num: int | None = Field(None, ge=1, description="number of values (1: start alone)")
    step: float | int | None = Field(None, description="spacing; its sign must go from start to stop")

    @model_validator(mode="after")
    def _one_of_num_step(self):
        if (self.num is None) == (self.step is None):
            raise ValueError("give exactly one of num (how many values) or step (their spacing)")
        if self.step is not None:
            if self.step == 0 or (self.stop - self.start) * self.step < 0:
                raise ValueError(f"step = {self.step!r} does not go from start = {self.start!r} to "
                                 f"stop = {self.stop!r}: use a non-zero step with the sign of stop - start")
            if (self.stop - self.start) / self.step > 1e6:
                raise ValueError("more than a million values: use a larger step")
        elif self.num > 1 and self.start == self.stop:
            raise ValueError("start == stop with num > 1 gives the same value num times: use num: 1")
        return self

    def count(self) -> int:
        """len(self.values()), without listing them."""
        if self.num is not None:
            return self.num
        return int(math.floor((self.stop - self.start) / self.step + 1e-9)) + 1

    def values(self) -> list:
        if self.num is not None:
            if self.num == 1:
                return [self.start]
            return [_round(self.start + (self.stop - self.start) * k / (self.num - 1)) for k in range(self.num)]
        n = int(math.floor((self.stop - self.start) / self.step + 1e-9)) + 1
        if all(isinstance(x, int) and not isinstance(x, bool) for x in (self.start, self.stop, self.step)):
            return [self.start + k * self.step for k in range(n)]
        return [_round(self.start + k * self.step) for k in range(n)]


def _list_to_values(v):
    return {"values": v} if isinstance(v, list) else v


class GridAxis(_Model):
    """One grid axis: a list of values, or a range."""

    values: list[Any] | None = Field(None, min_length=1, description="the values (any YAML value)")
    range: RangeSpec | None = None

    @model_validator(mode="after")
    def _one_of(self):
        if (self.values is None) == (self.range is None):
            raise ValueError("give a list of values, {values: [...]} or {range: {start, stop, num | step}}")
        return self

    def expand(self) -> list:
        return list(self.values) if self.values is not None else self.range.values()

    def count(self) -> int:
        return len(self.values) if self.values is not None else self.range.count()


def _pair_to_bounds(v):
    if isinstance(v, (list, tuple)):
        if len(v) != 2:
            raise ValueError(f"bounds must be [low, high] or {{low, high, log}} (got {len(v)} entries)")
        return {"low": v[0], "high": v[1]}
    return v


class Bounds(_Model):
    low: float
    high: float
    log: bool = Field(False, description="uniform in log(value) (low must be > 0)")

    @model_validator(mode="after")
    def _ordered(self):
        if not self.high > self.low:
            raise ValueError(f"high = {self.high!r} must be greater than low = {self.low!r}")
        if self.log and self.low <= 0:
            raise ValueError(f"log: true needs low > 0 (got low = {self.low!r})")
        return self

    def scale(self, u: float) -> float:
        if self.log:
            return math.exp(math.log(self.low) + u * (math.log(self.high) - math.log(self.low)))
        return self.low + u * (self.high - self.low)


class SampleSpec(_Model):
    """``n`` points in the box ``bounds``: independent uniform draws (``random``) or a
    Latin hypercube (``lhs``: each axis' range cut into n equal strata, one point in each),
    reproducible from ``seed``."""

    method: Literal["lhs", "random"] = "lhs"
    n: int = Field(ge=1, le=1_000_000)
    seed: int = Field(0, ge=0)
    bounds: dict[DottedPath, Annotated[Bounds, BeforeValidator(_pair_to_bounds)]] = Field(min_length=1)

    def expand(self) -> list[dict]:
        import numpy as np

        paths = list(self.bounds)
        if self.method == "random":
            u = np.random.default_rng(self.seed).random((self.n, len(paths)))
        else:
            from scipy.stats import qmc

            try:
                lhs = qmc.LatinHypercube(d=len(paths), rng=np.random.default_rng(self.seed))
            except TypeError:  # SciPy < 1.15
                lhs = qmc.LatinHypercube(d=len(paths), seed=np.random.default_rng(self.seed))
            u = lhs.random(self.n)
        return [{p: float(self.bounds[p].scale(float(u[i, j]))) for j, p in enumerate(paths)}
                for i in range(self.n)]


class Axes(_Model):
    grid: dict[DottedPath, Annotated[GridAxis, BeforeValidator(_list_to_values)]] = Field(
        default_factory=dict, description="full-factorial axes, the first one varying slowest")
    zip: list[dict[DottedPath, Annotated[list[Any], Field(min_length=1)]]] = Field(
        default_factory=list, description="groups of equal-length lists varied together")
    sample: SampleSpec | None = None

    @model_validator(mode="after")
    def _zip_lengths(self):
        for g, group in enumerate(self.zip):
            if not group:
                raise ValueError(f"zip group {g} is empty: give at least one path with its list of values")
            lengths = {p: len(v) for p, v in group.items()}
            if len(set(lengths.values())) > 1:
                raise ValueError(f"zip group {g}: the lists must have equal lengths (got "
                                 f"{', '.join(f'{p}: {n}' for p, n in lengths.items())})")
        return self

    def count(self) -> int:
        """The number of points (the product of the axes' lengths), without expanding them."""
        n = math.prod(ax.count() for ax in self.grid.values())
        n *= math.prod(len(next(iter(group.values()))) for group in self.zip if group)
        return n * (self.sample.n if self.sample is not None else 1)

    def paths(self) -> list[str]:
        out = list(self.grid)
        for group in self.zip:
            out.extend(group)
        if self.sample is not None:
            out.extend(self.sample.bounds)
        return out


def _set_mapping(v):
    """``set`` as a mapping {path: value} or a list of "path=value" strings."""
    if isinstance(v, list):
        out = {}
        for item in v:
            if not isinstance(item, str) or "=" not in item:
                raise ValueError(f"list entries must be 'dotted.path=value' strings (got {item!r})")
            path, _, text = item.partition("=")
            try:
                out[path.strip()] = yaml_io.load_text(text, f"{yaml_io.clipped(repr(item), 120)}: the value")
            except yaml_io.YamlInputError as exc:
                raise ValueError(str(exc)) from None
        return out
    return v


class SweepSpec(_Model):
    """A sweep file."""

    name: Line | None = Field(None, min_length=1, description="default: the file's stem")
    description: Text = ""
    base: str | dict[str, Any] = Field(description="scenario file (relative to the sweep file, else to the "
                                       "repository root) or an inline scenario mapping")
    set: Annotated[dict[DottedPath, Any], BeforeValidator(_set_mapping)] = Field(
        default_factory=dict, description="fixed overrides applied to every run, before the axes")
    axes: Axes = Field(default_factory=Axes)
    max_runs: int = Field(10_000, ge=1, description="most points a sweep may have (every one is validated "
                          "before anything runs); raise it for a larger sweep")

    @model_validator(mode="after")
    def _bounded(self):
        n = self.axes.count()
        if n > self.max_runs:
            raise ValueError(f"the axes give {n:.4g} points, more than max_runs = {self.max_runs}: use fewer or "
                             "shorter axes, or raise max_runs")
        return self

    @model_validator(mode="after")
    def _distinct_paths(self):
        seen, dup = set(), []
        for p in self.axes.paths():
            (dup.append(p) if p in seen else seen.add(p))
        if dup:
            raise ValueError(f"paths swept by more than one axis: {', '.join(sorted(set(dup)))} (each path "
                             "may appear once in grid, zip and sample together)")
        both = sorted(seen & set(self.set))
        if both:
            raise ValueError(f"paths both fixed in set and swept: {', '.join(both)} (remove them from set)")
        reserved = sorted(seen & set(RESERVED_COLUMNS))
        if reserved:
            raise ValueError(f"{', '.join(reserved)}: reserved column names, not scenario paths")
        return self


def sweep_json_schema() -> dict:
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", **SweepSpec.model_json_schema()}
