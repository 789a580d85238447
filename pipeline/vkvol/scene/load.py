"""Reading a scene: a TOML file (or a raw dict), `--set` overrides applied, validated, every
failure a SceneError naming the file and the key. `SceneFile` reads a file once for the many
variants of a sweep."""

from __future__ import annotations

import copy
import tomllib
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from .errors import SceneError, format_errors, is_conflict
from .model import Scene
from .overrides import apply_overrides, with_values

__all__ = ["SceneFile", "load_scene", "parse_scene", "read_scene"]


def _validate(
    data: dict[str, Any], origin: str, base_dir: Path, overridden: Mapping[str, str]
) -> Scene:
    try:
        return Scene.model_validate(data, context={"base_dir": base_dir})
    except ValidationError as error:
        conflicting = all(is_conflict(item) for item in error.errors(include_url=False))
        raise SceneError(format_errors(error, origin, overridden), conflicting) from None


def _apply(data: dict[str, Any], overrides: Iterable[str], origin: str) -> dict[str, str]:
    """`--set` applied in place; the keys set, each marked as from --set."""
    try:
        return dict.fromkeys(apply_overrides(data, overrides), "--set")
    except SceneError as error:
        raise SceneError([f"{origin}: {p}" for p in error.problems]) from None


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
    overridden = _apply(data, overrides, origin)
    base = Path.cwd() if base_dir is None else Path(base_dir).absolute()
    return _validate(data, origin, base, overridden)


def read_scene(path: str | Path) -> dict[str, Any]:
    """A scene file's raw TOML; a file that cannot be read or parsed is a SceneError."""
    origin = str(path)
    try:
        with open(path, "rb") as file:
            return tomllib.load(file)
    except OSError as error:
        raise SceneError([f"{origin}: cannot read: {error.strerror or error}"]) from None
    except tomllib.TOMLDecodeError as error:
        raise SceneError([f"{origin}: invalid TOML: {error}"]) from None
    except UnicodeDecodeError as error:
        raise SceneError([f"{origin}: invalid TOML: not UTF-8 ({error.reason})"]) from None


def load_scene(path: str | Path, overrides: Iterable[str] = ()) -> Scene:
    """Read and validate a TOML scene file; every failure is a SceneError naming the file.

    Relative paths in it, `--set` ones included, are relative to the file's folder.
    """
    return parse_scene(read_scene(path), str(path), overrides, Path(path).absolute().parent)


class SceneFile:
    """A scene file read once with its `--set` overrides applied, and its variants (a sweep's
    points): each validated in full, without reading the file again or copying more of it than
    the tables a variant's keys change."""

    def __init__(self, path: str | Path, overrides: Iterable[str] = ()) -> None:
        self.origin = str(path)
        self.base_dir = Path(path).absolute().parent
        self.raw = read_scene(path)
        self.overridden = _apply(self.raw, overrides, self.origin)

    def scene(self) -> Scene:
        return _validate(self.raw, self.origin, self.base_dir, self.overridden)

    def variant(self, values: Mapping[str, Any], flag: str = "--param") -> Scene:
        """The scene with each dotted key of `values` set; errors mark those keys as from
        `flag`."""
        try:
            data = with_values(self.raw, values, flag)
        except SceneError as error:
            raise SceneError([f"{self.origin}: {p}" for p in error.problems]) from None
        overridden = {**self.overridden, **dict.fromkeys(values, flag)}
        return _validate(data, self.origin, self.base_dir, overridden)
