"""Parameter sweeps (issue #5, first part): expanding `--param KEY=V1,V2,...` and
`KEY=START:STOP:COUNT` into sweep points (the grid product, or paired with zip), each checked
against the scene schema so that a bad key or value is named before anything renders, and the
Pareto front of time against error. `vkvol.sweep_run` renders and scores them."""

from __future__ import annotations

import itertools
import json
import tomllib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .scene import Scene, SceneError, load_scene


@dataclass(frozen=True)
class Param:
    key: str  # dotted scene key, e.g. render.steps
    values: tuple[Any, ...]


def _value(text: str) -> Any:
    """A TOML value, else the plain string (as --set reads values)."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def parse_param(text: str) -> Param:
    """`KEY=V1,V2,...` (TOML values; arrays keep their commas) or `KEY=START:STOP:COUNT`
    (COUNT evenly spaced numbers from START to STOP inclusive; integers when both ends are
    integers and so is every value)."""
    key, sep, spec = text.partition("=")
    key = key.strip()
    if not sep or not key or not spec.strip():
        raise SceneError([f"--param {text}: expected KEY=V1,V2,... or KEY=START:STOP:COUNT"])
    spec = spec.strip()
    parts = spec.split(":")
    if len(parts) == 3 and not spec.startswith(("[", '"')):
        start, stop, count = (_value(p.strip()) for p in parts)
        numbers = all(isinstance(v, int | float) and not isinstance(v, bool) for v in (start, stop))
        if not numbers or not isinstance(count, int) or isinstance(count, bool) or count < 1:
            raise SceneError(
                [f"--param {text}: a range is START:STOP:COUNT, numbers and a count >= 1"]
            )
        values = np.linspace(float(start), float(stop), count)
        # Integer ends whose steps land on integers give integers (render.steps=16:64:4).
        if isinstance(start, int) and isinstance(stop, int) and np.all(values == np.round(values)):
            return Param(key, tuple(int(v) for v in values))
        # 12 significant digits: 1.8, not linspace's 1.7999999999999998.
        return Param(key, tuple(float(f"{v:.12g}") for v in values))
    # Split on top-level commas only: [1, 2, 3] and "a,b" stay one value.
    values, depth, quoted, current = [], 0, False, ""
    for char in spec:
        if char == '"':
            quoted = not quoted
        elif not quoted and char == "[":
            depth += 1
        elif not quoted and char == "]":
            depth -= 1
        if char == "," and depth == 0 and not quoted:
            values.append(current.strip())
            current = ""
        else:
            current += char
    values.append(current.strip())
    if any(v == "" for v in values):
        raise SceneError([f"--param {text}: an empty value"])
    return Param(key, tuple(_value(v) for v in values))


def _override(key: str, value: Any) -> str:
    """`key=value` with the value written as TOML (what --set reads back)."""
    if isinstance(value, str):
        return f"{key}={json.dumps(value)}"  # a JSON string is a TOML basic string
    if isinstance(value, bool):
        return f"{key}={'true' if value else 'false'}"
    if isinstance(value, list):
        return f"{key}=[{', '.join(_override('x', v)[2:] for v in value)}]"
    if isinstance(value, dict):
        items = ", ".join(f"{json.dumps(k)} = {_override('x', v)[2:]}" for k, v in value.items())
        return f"{key}={{{items}}}"
    return f"{key}={value!r}"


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
        sets = [_override(k, v) for k, v in values.items()]
        try:
            scene = load_scene(scene_path, [*base, *sets])
        except SceneError as error:
            where = ", ".join(f"{k} = {_override('v', v)[2:]}" for k, v in values.items())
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


def pareto_front(
    points: Sequence[Mapping[str, float]], time: str = "gpu_ms", error: str = "flip"
) -> list[int]:
    """Indices of the points no other point beats on both time and error (ties keep both),
    sorted by time."""
    order = sorted(range(len(points)), key=lambda i: (points[i][time], points[i][error]))
    front, best_error = [], float("inf")
    for i in order:
        if points[i][error] < best_error or (
            front and points[i][error] == best_error and points[i][time] == points[front[-1]][time]
        ):
            front.append(i)
            best_error = min(best_error, points[i][error])
    return front


def cheapest_within(
    points: Sequence[Mapping[str, float]], budget: float, time: str = "gpu_ms", error: str = "flip"
) -> int | None:
    """The fastest point whose error is within the budget, or None."""
    ok = [i for i, p in enumerate(points) if p[error] <= budget]
    return min(ok, key=lambda i: (points[i][time], points[i][error])) if ok else None
