"""A sweep's points: the grid product of the parameters' values (or their zip), each point a scene
checked by the schema, so that a bad key or value is named before anything renders."""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..scene import Scene, SceneError, load_scene
from .params import Param, as_override

__all__ = ["SweepPoint", "expand"]


@dataclass
class SweepPoint:
    index: int
    values: dict[str, Any]  # key -> value of this point
    overrides: list[str]  # the --set form of values
    scene: Scene


def expand(
    scene_path: Path,
    params: Sequence[Param],
    zip_values: bool = False,
    overrides: Iterable[str] = (),
    skipped: list[str] | None = None,
) -> list[SweepPoint]:
    """Every point of the sweep, validated: the grid product of the parameters' values, or with
    `zip_values` their i-th values together (then every parameter needs as many values).

    Given a `skipped` list, grid points whose values are each valid but not together (the
    schema's "not with ..." conflicts, such as jitter with slices) are described there and left
    out; any other bad key or value is a SceneError naming the point."""
    if not params:
        raise SceneError(["a sweep needs at least one --param (or [sweep] params)"])
    keys = [p.key for p in params]
    for key in keys:
        if key == "sweep" or key.startswith("sweep."):
            raise SceneError([f"--param {key}: the [sweep] table itself cannot be swept"])
    if len(set(keys)) != len(keys):
        raise SceneError([f"--param: {k} is swept twice" for k in keys if keys.count(k) > 1][:1])
    if zip_values:
        lengths = {p.key: len(p.values) for p in params}
        if len(set(lengths.values())) != 1:
            listed = ", ".join(f"{k} has {n}" for k, n in lengths.items())
            raise SceneError([f"--zip pairs values, so every --param needs as many: {listed}"])
        combos: Iterable[tuple[Any, ...]] = zip(*(p.values for p in params), strict=True)
    else:
        combos = itertools.product(*(p.values for p in params))
    base = list(overrides)
    points = []
    for index, combo in enumerate(combos):
        values = dict(zip(keys, combo, strict=True))
        sets = [as_override(k, v) for k, v in values.items()]
        try:
            scene = load_scene(scene_path, [*base, *sets])
        except SceneError as error:
            where = ", ".join(f"{k} = {as_override('v', v)[2:]}" for k, v in values.items())
            if error.conflict and skipped is not None and not zip_values:
                skipped.append(f"{where}: " + "; ".join(_short(p) for p in error.problems))
                continue
            raise SceneError(
                [f"sweep point {index} ({where}): {p}" for p in error.problems]
            ) from None
        points.append(SweepPoint(len(points), values, sets, scene))
    if not points:
        raise SceneError(["every point of the sweep is a conflict: " + "; ".join(skipped or [])])
    return points


def _short(problem: str) -> str:
    """A problem without its `scene.toml: ` prefix and `(from --set)` suffix."""
    text = problem.removesuffix(" (from --set)")
    head, sep, rest = text.partition(": ")
    return rest if sep and head.endswith(".toml") else text
