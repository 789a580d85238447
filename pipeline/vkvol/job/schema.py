"""The JSON Schemas of the job, the manifest and the runner's events, generated from their models
into `docs/schema/`, and the key tables of `docs/job-format.md` generated from the schemas.

`python -m vkvol.job.schema --write` regenerates them; `--check` exits 1 when a committed copy is
stale. `leaves(schema)` walks a schema's keys for the docs and for the test that holds the
runner's parser to the job schema.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydantic import TypeAdapter

from ..paths import repo_root
from .manifest import Event, Manifest
from .model import Job

__all__ = ["SCHEMAS", "Leaf", "key_table", "leaves", "resolve", "schemas", "write_docs"]

SCHEMA_DIR = Path("docs") / "schema"
JOB_FORMAT = Path("docs") / "job-format.md"
SCHEMAS = {"job": Job, "manifest": Manifest, "events": Event}


def schemas() -> dict[str, dict[str, Any]]:
    """Each contract's JSON Schema (2020-12, as pydantic writes it)."""
    out = {}
    for name, model in SCHEMAS.items():
        schema = TypeAdapter(model).json_schema()
        schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
        schema["$id"] = f"https://vkvol.invalid/schema/{name}.schema.json"
        out[name] = schema
    return out


def resolve(node: Mapping[str, Any], root: Mapping[str, Any]) -> Mapping[str, Any]:
    """A node with its `$ref` (into `$defs`) followed."""
    while "$ref" in node:
        node = root["$defs"][node["$ref"].rsplit("/", 1)[-1]]
    return node


def _without_null(node: Mapping[str, Any], root: Mapping[str, Any]) -> Mapping[str, Any]:
    """An optional key's schema (`anyOf: [X, {type: null}]`) as X."""
    options = [o for o in node.get("anyOf", []) if o.get("type") != "null"]
    if len(options) == 1 and "anyOf" in node:
        merged = {**resolve(options[0], root)}
        for key in ("default", "description"):
            if key in node:
                merged[key] = node[key]
        return merged
    return resolve(node, root)


@dataclass(frozen=True)
class Leaf:
    path: str  # e.g. images[].volume.density, luts.NAME
    node: Mapping[str, Any]  # its schema, refs followed, null option dropped
    required: bool


def leaves(schema: Mapping[str, Any], root: Mapping[str, Any] | None = None, path: str = ""):
    """Every key below `schema` that is not itself an object of keys: `images[]` for arrays of
    objects, `NAME` for the keys of a dictionary."""
    root = schema if root is None else root
    node = _without_null(schema, root)
    yield from _walk(node, root, path)


def _walk(node: Mapping[str, Any], root: Mapping[str, Any], path: str) -> Iterator[Leaf]:
    for key, child in node.get("properties", {}).items():
        child_node = _without_null(child, root)
        child_path = f"{path}.{key}" if path else key
        required = key in node.get("required", [])
        yield from _child(child_node, root, child_path, required)


def _child(node: Mapping[str, Any], root: Mapping[str, Any], path: str, required: bool):
    if "properties" in node:
        yield from _walk(node, root, path)
        return
    items = node.get("items")
    if node.get("type") == "array" and items is not None:
        item = _without_null(items, root)
        if "properties" in item:
            yield from _walk(item, root, f"{path}[]")
            return
    extra = node.get("additionalProperties")
    if node.get("type") == "object" and isinstance(extra, Mapping):
        value = _without_null(extra, root)
        if "properties" in value:
            yield from _walk(value, root, f"{path}.NAME")
            return
    yield Leaf(path, node, required)


def describe_type(node: Mapping[str, Any], root: Mapping[str, Any]) -> str:
    """A schema node's type in a few words: `integer in [1, 1000000]`, `3 numbers`, ..."""
    if "const" in node:
        return f"`{json.dumps(node['const'])}`"
    if "enum" in node:
        return " or ".join(f"`{json.dumps(v)}`" for v in node["enum"])
    if "anyOf" in node:
        return " or ".join(describe_type(_without_null(o, root), root) for o in node["anyOf"])
    kind = node.get("type")
    if kind == "array":
        item = _without_null(node.get("items", {}), root)
        count = node.get("minItems"), node.get("maxItems")
        inner = describe_type(item, root)
        if count[0] == count[1] and count[0] is not None:
            return f"{count[0]} x {inner}"
        return f"array of {inner}" + _count(count)
    if kind == "object":
        value = node.get("additionalProperties")
        inner = (
            describe_type(_without_null(value, root), root) if isinstance(value, Mapping) else ""
        )
        return f"object of {inner}" if inner else "object"
    text = {"number": "number", "integer": "integer", "string": "string", "boolean": "boolean"}.get(
        kind, str(kind)
    )
    return text + _bounds(node)


def _count(count: tuple[Any, Any]) -> str:
    low, high = count
    if low and high:
        return f" ({low} to {high})"
    if high:
        return f" (at most {high})"
    if low:
        return f" (at least {low})"
    return ""


def _bounds(node: Mapping[str, Any]) -> str:
    low = node.get("minimum", node.get("exclusiveMinimum"))
    high = node.get("maximum", node.get("exclusiveMaximum"))
    if high is None:
        if low is None:
            return ""
        return f" {'>' if 'exclusiveMinimum' in node else '>='} {_number(low, '')}"
    left = "(" if "exclusiveMinimum" in node else "["
    right = ")" if "exclusiveMaximum" in node else "]"
    return f" in {left}{_number(low, '-inf')}, {_number(high, 'inf')}{right}"


def _number(value: Any, missing: str) -> str:
    if value is None:
        return missing
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
        value = int(value)
    return f"{value:,}" if isinstance(value, int) else f"{value:g}"


def key_table(schema: Mapping[str, Any]) -> str:
    """The markdown table of a schema's keys: key, type, required or default, meaning."""
    rows = ["| key | type | required / default | meaning |", "| --- | --- | --- | --- |"]
    for leaf in leaves(schema):
        if leaf.required:
            need = "required"
        elif leaf.node.get("default") is not None:
            need = f"`{json.dumps(leaf.node['default'])}`"
        else:
            need = "optional"
        meaning = " ".join(str(leaf.node.get("description", "")).split()).replace("|", "\\|")
        kind = describe_type(leaf.node, schema).replace("|", "\\|")
        rows.append(f"| `{leaf.path}` | {kind} | {need} | {meaning} |")
    return "\n".join(rows) + "\n"


def _replace_between(text: str, name: str, body: str) -> str:
    start, end = f"<!-- generated: {name} -->", f"<!-- end generated: {name} -->"
    head, found, rest = text.partition(start)
    if not found or end not in rest:
        raise ValueError(f"{JOB_FORMAT}: no {start} ... {end} section")
    return head + start + "\n" + body + end + rest.partition(end)[2]


def rendered(root: Path) -> dict[Path, str]:
    """Every generated file's path (under `root`) and its content."""
    generated = {}
    all_schemas = schemas()
    for name, schema in all_schemas.items():
        text = json.dumps(schema, indent=2, sort_keys=True) + "\n"
        generated[root / SCHEMA_DIR / f"{name}.schema.json"] = text
    doc = (root / JOB_FORMAT).read_text(encoding="utf-8")
    for name in ("job", "manifest"):
        doc = _replace_between(doc, f"{name} keys", key_table(all_schemas[name]))
    generated[root / JOB_FORMAT] = doc
    return generated


def write_docs(root: Path | None = None, check: bool = False) -> list[Path]:
    """Write the generated files (or with `check`, only list those that are stale)."""
    from ..files import write_text

    stale = []
    for path, text in rendered(repo_root() if root is None else root).items():
        current = path.read_text(encoding="utf-8") if path.exists() else None
        if current != text:
            stale.append(path)
            if not check:
                write_text(path, text)
    return stale


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m vkvol.job.schema", description=__doc__)
    parser.add_argument("--check", action="store_true", help="exit 1 when a file is stale")
    parser.add_argument("--write", action="store_true", help="write the generated files")
    args = parser.parse_args(argv)
    stale = write_docs(check=not args.write)
    for path in stale:
        print(f"{'wrote' if args.write else 'stale'}: {path}")
    return 1 if stale and not args.write else 0


if __name__ == "__main__":
    sys.exit(main())
