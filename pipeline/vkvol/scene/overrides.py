"""`--set KEY=VALUE` overrides of a scene's values, applied to its raw TOML before validation."""

from __future__ import annotations

import tomllib
from collections.abc import Iterable
from typing import Any

from .errors import SceneError

__all__ = ["apply_overrides", "parse_override"]


def parse_override(text: str) -> tuple[list[str], Any]:
    """`volume.density=2.5` -> (["volume", "density"], 2.5).

    The value is read as a TOML value (numbers, booleans, strings in quotes, arrays); anything
    that is not one is taken as a plain string, so `render.mode=absorption` works unquoted.
    """
    key, sep, raw = text.partition("=")
    path = key.strip().split(".")
    if not sep or not all(part.strip() for part in path):
        raise SceneError([f"--set {text}: expected KEY=VALUE with a dotted KEY, e.g. steps=64"])
    path = [part.strip() for part in path]
    raw = raw.strip()
    try:
        parsed = tomllib.loads(f"v = {raw}")
    except tomllib.TOMLDecodeError:
        return path, raw
    if list(parsed) != ["v"]:
        return path, raw
    return path, parsed["v"]


def apply_overrides(raw: dict[str, Any], overrides: Iterable[str]) -> list[str]:
    """Apply `--set` overrides to the raw TOML dict in place; returns the dotted keys set."""
    keys = []
    for text in overrides:
        path, value = parse_override(text)
        table = raw
        for depth, part in enumerate(path[:-1]):
            child = table.setdefault(part, {})
            if not isinstance(child, dict):
                where = ".".join(path[: depth + 1])
                raise SceneError([f"--set {text}: {where} is not a table"])
            table = child
        table[path[-1]] = value
        keys.append(".".join(path))
    return keys
