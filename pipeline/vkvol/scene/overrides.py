"""`--set KEY=VALUE` overrides of a scene's values, applied to its raw TOML before validation,
and values set by key on a copy of it (a sweep's points)."""

from __future__ import annotations

import tomllib
from collections.abc import Iterable, Mapping
from typing import Any

from .errors import SceneError

__all__ = ["apply_overrides", "parse_override", "with_values"]


def parse_override(text: str) -> tuple[list[str], Any]:
    """`volume.density=2.5` -> (["volume", "density"], 2.5).

    The value is read as a TOML value (numbers, booleans, strings in quotes, arrays); anything
    that is not one is taken as a plain string, so `render.mode=absorption` works unquoted.
    """
    key, sep, raw = text.partition("=")
    path = key.strip().split(".")
    if not sep or not all(part.strip() for part in path):
        raise SceneError(
            [f"--set {text}: expected KEY=VALUE with a dotted KEY, e.g. render.steps=64"]
        )
    path = [part.strip() for part in path]
    raw = raw.strip()
    try:
        parsed = tomllib.loads(f"v = {raw}")
    except tomllib.TOMLDecodeError:
        return path, raw
    if list(parsed) != ["v"]:
        return path, raw
    return path, parsed["v"]


def _set(raw: dict[str, Any], path: list[str], value: Any, copy: bool) -> str | None:
    """Set `path` to `value` in `raw`, making the tables on the way; with `copy`, each table on
    the way is a copy (the caller's `raw` holds a copy at the top), so that the tables the path
    leaves are shared, not changed. Returns the dotted prefix that is not a table, or None."""
    table = raw
    for depth, part in enumerate(path[:-1]):
        child = table.get(part, {})
        if not isinstance(child, dict):
            return ".".join(path[: depth + 1])
        table[part] = child = dict(child) if copy else child
        table = child
    table[path[-1]] = value
    return None


def apply_overrides(raw: dict[str, Any], overrides: Iterable[str]) -> list[str]:
    """Apply `--set` overrides to the raw TOML dict in place; returns the dotted keys set."""
    keys = []
    for text in overrides:
        path, value = parse_override(text)
        where = _set(raw, path, value, copy=False)
        if where is not None:
            raise SceneError([f"--set {text}: {where} is not a table"])
        keys.append(".".join(path))
    return keys


def with_values(raw: Mapping[str, Any], values: Mapping[str, Any], flag: str) -> dict[str, Any]:
    """A copy of `raw` with each dotted key of `values` set to its value, copying only the tables
    on the keys' paths (`raw` is not changed, and what it shares stays unchanged); errors name
    `flag`, the option the values came from."""
    data = dict(raw)
    for key, value in values.items():
        path = [part.strip() for part in key.split(".")]
        if not all(path):
            raise SceneError([f"{flag} {key}: expected a dotted KEY, e.g. render.steps"])
        where = _set(data, path, value, copy=True)
        if where is not None:
            raise SceneError([f"{flag} {key}: {where} is not a table"])
    return data
