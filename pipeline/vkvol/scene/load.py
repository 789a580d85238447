"""Reading a scene: a TOML file (or a raw dict), `--set` overrides applied, validated, every
failure a SceneError naming the file and the key."""

from __future__ import annotations

import copy
import tomllib
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from .errors import SceneError, format_errors, is_conflict
from .model import Scene
from .overrides import apply_overrides

__all__ = ["load_scene", "parse_scene"]


def parse_scene(
    raw: Mapping[str, Any],
    origin: str = "<scene>",
    overrides: Iterable[str] = (),
    base_dir: str | Path | None = None,
) -> Scene:
    """Validate a raw TOML dict (after applying `overrides`); errors name `origin` and the key.

    Relative file paths in the scene (`volume.source`, `geometry.depth_image` ...) are resolved
    against `base_dir`, the scene file's folder; without one, against the working directory.
    """
    data = copy.deepcopy(dict(raw))  # overrides never change the caller's dict
    try:
        overridden = apply_overrides(data, overrides)
    except SceneError as error:
        raise SceneError([f"{origin}: {p}" for p in error.problems]) from None
    base = Path.cwd() if base_dir is None else Path(base_dir).absolute()
    try:
        return Scene.model_validate(data, context={"base_dir": base})
    except ValidationError as error:
        conflicting = all(is_conflict(item) for item in error.errors(include_url=False))
        raise SceneError(format_errors(error, origin, overridden), conflicting) from None


def load_scene(path: str | Path, overrides: Iterable[str] = ()) -> Scene:
    """Read and validate a TOML scene file; every failure is a SceneError naming the file.

    Relative paths in it, `--set` ones included, are relative to the file's folder.
    """
    origin = str(path)
    try:
        with open(path, "rb") as file:
            raw = tomllib.load(file)
    except OSError as error:
        raise SceneError([f"{origin}: cannot read: {error.strerror or error}"]) from None
    except tomllib.TOMLDecodeError as error:
        raise SceneError([f"{origin}: invalid TOML: {error}"]) from None
    except UnicodeDecodeError as error:
        raise SceneError([f"{origin}: invalid TOML: not UTF-8 ({error.reason})"]) from None
    return parse_scene(raw, origin, overrides, base_dir=Path(path).absolute().parent)
