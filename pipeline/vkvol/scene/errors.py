"""Scene errors: one readable line per problem, each naming the dotted key at fault and the
value it had, rewritten from pydantic's errors."""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from typing import Any

from pydantic import ValidationError

from .volumes import VOLUME_KINDS

__all__ = ["SceneError", "format_errors", "is_conflict"]


class SceneError(Exception):
    """A scene that cannot be used; one readable line per problem, each naming the key at fault."""

    def __init__(self, problems: Sequence[str], conflict: bool = False) -> None:
        self.problems = list(problems)
        # Every problem is a combination of valid values the scene cannot have ("not with ..."):
        # a sweep's grid skips such points instead of failing.
        self.conflict = conflict
        super().__init__("\n".join(self.problems))


def _format_value(value: Any) -> str:
    """A value the way it would be written in TOML, for error messages."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_format_value(v) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k} = {_format_value(v)}" for k, v in value.items()) + "}"
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _dotted(loc: tuple[int | str, ...]) -> str:
    """('volume', 'fireball', 'gradient', 2) -> 'volume.gradient[2]'."""
    parts = list(loc)
    # A discriminated union puts the tag into the location; the user never wrote it.
    if len(parts) >= 2 and parts[0] == "volume" and parts[1] in VOLUME_KINDS:
        del parts[1]
    text = ""
    for part in parts:
        if isinstance(part, int):
            text += f"[{part}]"
        else:
            text += f".{part}" if text else str(part)
    return text


def _describe(error: Mapping[str, Any]) -> tuple[str, bool]:
    """A short message for one pydantic error, and whether to show the offending value."""
    kind = error["type"]
    ctx = error.get("ctx", {})
    simple: dict[str, str] = {
        "extra_forbidden": "unknown key",
        "missing": "missing (required)",
        "int_type": "must be an integer",
        "float_type": "must be a number",
        "string_type": "must be a string",
        "bool_type": "must be true or false",
        "finite_number": "must be a finite number",
        "list_type": "must be an array",
        "model_type": "must be a table",
        "model_attributes_type": "must be a table",
        "dict_type": "must be a table",
    }
    if kind in simple:
        return simple[kind], kind not in ("extra_forbidden", "missing")
    if kind in ("required_for", "keyed"):
        return str(error["msg"]), False
    comparisons = {
        "greater_than_equal": (">=", "ge"),
        "greater_than": (">", "gt"),
        "less_than_equal": ("<=", "le"),
        "less_than": ("<", "lt"),
    }
    if kind in comparisons:
        op, name = comparisons[kind]
        limit = ctx[name]
        if isinstance(limit, float) and limit.is_integer():
            limit = int(limit)
        return f"must be {op} {limit}", True
    if kind == "literal_error":
        return f"must be {ctx['expected']}".replace("'", '"'), True
    if kind == "too_short":
        return f"needs at least {ctx['min_length']} items, has {ctx['actual_length']}", True
    if kind == "too_long":
        return f"takes at most {ctx['max_length']} items, has {ctx['actual_length']}", True
    if kind == "union_tag_not_found":
        return f"missing key kind (one of {', '.join(map(json.dumps, VOLUME_KINDS))})", False
    if kind == "union_tag_invalid":
        return f"unknown kind; must be one of {', '.join(map(json.dumps, VOLUME_KINDS))}", False
    return str(error["msg"]), True


def _overlaps(key: str, other: str) -> bool:
    """Whether one dotted key is the other or lies inside it ("camera" and "camera.eye")."""
    short, long = sorted((key, other), key=len)
    return long == short or long.startswith((short + ".", short + "["))


def format_errors(error: ValidationError, origin: str, overridden: Mapping[str, str]) -> list[str]:
    """One line per pydantic error; a key given on the command line is marked with the option
    it came from (`overridden`: dotted key -> "--set" or "--param")."""
    problems = []
    for item in error.errors(include_url=False):
        key = _dotted(item["loc"])
        message, show_value = _describe(item)
        if item["type"] == "keyed":
            key = item["ctx"]["key"]
            head = f"{key} = {_format_value(item['ctx']['value'])}"
        elif item["type"] == "union_tag_invalid":
            key, value = f"{key}.kind", item["input"].get("kind")
            head = f"{key} = {_format_value(value)}"
        elif show_value and not isinstance(item["input"], Mapping):
            head = (
                f"{key} = {_format_value(item['input'])}" if key else _format_value(item["input"])
            )
        else:
            head = key
        line = f"{origin}: {head}: {message}" if head else f"{origin}: {message}"
        sources = [flag for k, flag in overridden.items() if _overlaps(key, k)]
        if sources:
            line += f" (from {sources[-1]})"
        problems.append(line)
    return problems


def is_conflict(item: Mapping[str, Any]) -> bool:
    return item["type"] == "conflict" or (
        item["type"] == "keyed" and str(item["msg"]).startswith("not with")
    )
