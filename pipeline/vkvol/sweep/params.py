"""Swept parameters: `--param KEY=V1,V2,...` (TOML values) and `KEY=START:STOP:COUNT`."""

from __future__ import annotations

import json
import tomllib
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..scene import SceneError

__all__ = ["Param", "as_override", "parse_param"]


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
