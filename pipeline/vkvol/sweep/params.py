"""Swept parameters: `--param KEY=V1,V2,...` (TOML values) and `KEY=START:STOP:COUNT`."""

from __future__ import annotations

import json
import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ..scene import SceneError

__all__ = ["Param", "ValueRange", "as_override", "parse_param"]


@dataclass(frozen=True, eq=False)
class ValueRange(Sequence[Any]):
    """START:STOP:COUNT, COUNT evenly spaced numbers from START to STOP inclusive, each made only
    when asked for: a sweep counts its points (and refuses too many) before any value exists.
    Integers when both ends are integers and COUNT - 1 divides STOP - START (16:64:4), else
    floats rounded to 12 significant digits (1.8, not 1.7999999999999998)."""

    start: int | float
    stop: int | float
    size: int  # COUNT (not `count`, which a Sequence has as a method)

    @property
    def integral(self) -> bool:
        ends = isinstance(self.start, int) and isinstance(self.stop, int)
        return ends and (self.size == 1 or (self.stop - self.start) % (self.size - 1) == 0)

    def __len__(self) -> int:
        return self.size  # OverflowError past sys.maxsize: Param.count is the number itself

    def __getitem__(self, index: Any) -> Any:
        if isinstance(index, slice):
            return tuple(self[i] for i in range(self.size)[index])
        if not -self.size <= index < self.size:
            raise IndexError(index)
        index %= self.size
        if self.integral:
            step = 0 if self.size == 1 else (self.stop - self.start) // (self.size - 1)
            return self.start + index * step
        if index == self.size - 1 and self.size > 1:
            return float(f"{float(self.stop):.12g}")
        # As numpy.linspace computes it: start + index * step.
        step = (float(self.stop) - float(self.start)) / max(self.size - 1, 1)
        return float(f"{index * step + float(self.start):.12g}")

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Sequence) or isinstance(other, str):
            return NotImplemented
        return self.size == len(other) and all(a == b for a, b in zip(self, other, strict=True))

    __hash__ = None  # type: ignore[assignment]

    def integer_hint(self) -> str:
        """What range of the same ends would give integers ("" when this one does)."""
        if self.integral:
            return ""
        if not (isinstance(self.start, int) and isinstance(self.stop, int)):
            return "for integers write START and STOP as integers"
        span = abs(self.stop - self.start)
        # Divisors up to twice COUNT, the ones nearest to COUNT - 1 (1 always divides).
        divisors = [d for d in range(1, min(span, 2 * self.size) + 1) if span % d == 0]
        near = sorted(divisors, key=lambda d: (abs(d + 1 - self.size), d))[:2]
        ranges = " or ".join(f"{self.start}:{self.stop}:{d + 1}" for d in sorted(near))
        return (
            f"integers need COUNT - 1 to divide STOP - START ({self.stop} - {self.start} = "
            f"{self.stop - self.start}): {ranges} would give integers"
        )


@dataclass(frozen=True)
class Param:
    key: str  # dotted scene key, e.g. render.steps
    values: Sequence[Any]  # a tuple, or a ValueRange made value by value

    @property
    def count(self) -> int:
        """How many values, without making them (a range's count can pass sys.maxsize)."""
        return self.values.size if isinstance(self.values, ValueRange) else len(self.values)


def _value(text: str) -> Any:
    """A TOML value, else the plain string (as --set reads values)."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def parse_param(text: str) -> Param:
    """`KEY=V1,V2,...` (TOML values; arrays keep their commas) or `KEY=START:STOP:COUNT`
    (a ValueRange)."""
    key, sep, spec = text.partition("=")
    key = key.strip()
    if not sep or not key or not spec.strip():
        raise SceneError([f"--param {text}: expected KEY=V1,V2,... or KEY=START:STOP:COUNT"])
    spec = spec.strip()
    parts = spec.split(":")
    if len(parts) == 3 and not spec.startswith(("[", '"')):
        start, stop, count = (_value(p.strip()) for p in parts)
        numbers = _is_number(start) and _is_number(stop)
        if not numbers or not isinstance(count, int) or isinstance(count, bool) or count < 1:
            raise SceneError(
                [f"--param {text}: a range is START:STOP:COUNT, numbers and a count >= 1"]
            )
        return Param(key, ValueRange(start, stop, count))
    return Param(key, tuple(_value(v) for v in _split_values(spec, text)))


def table_params(params: Mapping[str, Any], where: str) -> list[Param]:
    """The parameters of a TOML table's `params` ({KEY: [V1, ...] or "START:STOP:COUNT"}), a
    SceneError naming `where` (e.g. `scene.toml: sweep.params`) for a key with no values."""
    parsed = []
    for key, spec in params.items():
        if isinstance(spec, str):
            parsed.append(parse_param(f"{key}={spec}"))
        elif not spec:
            raise SceneError([f"{where}.{key}: needs at least one value"])
        else:
            parsed.append(Param(key, tuple(spec)))
    return parsed


def _split_values(spec: str, text: str) -> list[str]:
    """The values of `V1,V2,...`, split on top-level commas only: [1, 2, 3] and "a,b" stay one
    value."""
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
    return values


def as_override(key: str, value: Any) -> str:
    """`key=value` with the value written as TOML (what --set reads back)."""
    if isinstance(value, str):
        return f"{key}={json.dumps(value)}"  # a JSON string is a TOML basic string
    if isinstance(value, bool):
        return f"{key}={'true' if value else 'false'}"
    if isinstance(value, list):
        return f"{key}=[{', '.join(as_override('x', v)[2:] for v in value)}]"
    if isinstance(value, dict):
        items = ", ".join(f"{json.dumps(k)} = {as_override('x', v)[2:]}" for k, v in value.items())
        return f"{key}={{{items}}}"
    return f"{key}={value!r}"
