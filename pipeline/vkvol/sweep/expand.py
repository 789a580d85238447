"""A sweep's points: the grid product of the parameters' values (or their zip), each point a scene
checked by the schema, so that a bad key or value is named before anything renders. The points
are counted from the parameters' value counts, and too many refused, before any is made."""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..scene import Scene, SceneError, SceneFile
from .params import Param, ValueRange, as_override

__all__ = ["MAX_SWEEP_POINTS", "SweepPoint", "expand", "sweep_size"]

# Each point is a scene checked here, a job planned and an image rendered and scored: past this
# a sweep is more likely a mistyped range than a plan (`vkvol sweep --max-points N` raises it).
MAX_SWEEP_POINTS = 10_000


@dataclass
class SweepPoint:
    index: int
    values: dict[str, Any]  # key -> value of this point
    overrides: list[str]  # the --set form of values
    scene: Scene


def sweep_size(params: Sequence[Param], zip_values: bool = False) -> int:
    """How many points the parameters make, from their value counts alone."""
    if zip_values:
        counts = {p.key: p.count for p in params}
        if len(set(counts.values())) != 1:
            listed = ", ".join(f"{k} has {n}" for k, n in counts.items())
            raise SceneError([f"--zip pairs values, so every --param needs as many: {listed}"])
        return params[0].count
    return math.prod(p.count for p in params)


def check_size(params: Sequence[Param], zip_values: bool, max_points: int) -> None:
    """A SceneError naming the count, the limit and how to raise it, when over the limit."""
    size = sweep_size(params, zip_values)
    if size <= max_points:
        return
    counts = ", ".join(
        f"{p.key} has {p.count}" + (" values" if i == 0 else "") for i, p in enumerate(params)
    )
    limit = "MAX_SWEEP_POINTS" if max_points == MAX_SWEEP_POINTS else f"--max-points {max_points}"
    raise SceneError(
        [
            f"the sweep has {size} points ({counts}), over the limit of {max_points} ({limit}); "
            "sweep fewer values, or raise the limit with --max-points N"
        ]
    )


def _check_keys(params: Sequence[Param]) -> None:
    if not params:
        raise SceneError(["a sweep needs at least one --param (or [sweep] params)"])
    keys = [p.key for p in params]
    for key in keys:
        if key == "sweep" or key.startswith("sweep."):
            raise SceneError([f"--param {key}: the [sweep] table itself cannot be swept"])
    if len(set(keys)) != len(keys):
        raise SceneError([f"--param: {k} is swept twice" for k in keys if keys.count(k) > 1][:1])


def expand(
    scene_path: Path,
    params: Sequence[Param],
    zip_values: bool = False,
    overrides: Iterable[str] = (),
    skipped: list[str] | None = None,
    max_points: int = MAX_SWEEP_POINTS,
) -> list[SweepPoint]:
    """Every point of the sweep, validated: the grid product of the parameters' values, or with
    `zip_values` their i-th values together (then every parameter needs as many values). More
    than `max_points` points are refused before any is made.

    Given a `skipped` list, grid points whose values are each valid but not together (the
    schema's "not with ..." conflicts, such as jitter with slices) are described there and left
    out; any other bad key or value is a SceneError naming the point."""
    _check_keys(params)
    check_size(params, zip_values, max_points)
    keys = [p.key for p in params]
    combos: Iterable[tuple[Any, ...]]
    if zip_values:
        combos = zip(*(p.values for p in params), strict=True)
    else:
        combos = itertools.product(*(p.values for p in params))
    scene_file = SceneFile(scene_path, overrides)  # read once, each point a copy of its tables
    points = []
    for index, combo in enumerate(combos):
        values = dict(zip(keys, combo, strict=True))
        try:
            scene = scene_file.variant(values)
        except SceneError as error:
            where = ", ".join(f"{k} = {as_override('v', v)[2:]}" for k, v in values.items())
            if error.conflict and skipped is not None and not zip_values:
                skipped.append(f"{where}: " + "; ".join(_short(p) for p in error.problems))
                continue
            raise SceneError(
                [f"sweep point {index} ({where}): {_hinted(p, params)}" for p in error.problems]
            ) from None
        sets = [as_override(k, v) for k, v in values.items()]
        points.append(SweepPoint(len(points), values, sets, scene))
    if not points:
        raise SceneError(["every point of the sweep is a conflict: " + "; ".join(skipped or [])])
    return points


def _hinted(problem: str, params: Sequence[Param]) -> str:
    """A problem that a range's values are not integers, with the ranges that would give them."""
    if "must be an integer" not in problem:
        return problem
    for p in params:
        if isinstance(p.values, ValueRange) and f": {p.key} = " in problem:
            hint = p.values.integer_hint()
            return f"{problem}; {hint}" if hint else problem
    return problem


def _short(problem: str) -> str:
    """A problem without its `scene.toml: ` prefix and `(from --set)` or `(from --param)`
    suffix."""
    text = problem.removesuffix(" (from --set)").removesuffix(" (from --param)")
    head, sep, rest = text.partition(": ")
    return rest if sep and head.endswith(".toml") else text
