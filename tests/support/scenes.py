"""Raw scenes (the dictionaries a TOML file reads as) that the schema and job tests start from,
and the schema's problems, one line each, as a test reads them."""

from __future__ import annotations

import copy
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from vkvol.scene import SceneError, parse_scene

from .paths import DATA

ORIGIN = "scenes/x.toml"


def box_raw() -> dict[str, Any]:
    """A homogeneous box in absorption mode, 32 x 16 pixels, seen from the front."""
    return {
        "camera": {"eye": [0, 0, 4], "target": [0, 0, 0], "fov_y_deg": 40},
        "image": {"width": 32, "height": 16},
        "volume": {
            "kind": "homogeneous-box",
            "bounds": [[-1, -1, -1], [1, 1, 1]],
            "density": 1.5,
        },
        "render": {"mode": "absorption"},
    }


def fireball_raw() -> dict[str, Any]:
    raw = box_raw()
    raw["volume"] = {"kind": "fireball", "bounds": [[-1, -1, -1], [1, 1, 1]], "density": 8}
    del raw["render"]
    return raw


def user_raw(source: str | Path = DATA / "user_volume_error.glsl") -> dict[str, Any]:
    raw = box_raw()
    raw["volume"] = {
        "kind": "user",
        "bounds": [[-1, -1, -1], [1, 1, 1]],
        "density": 2,
        "source": str(source),
    }
    return raw


def flame_raw(**volume: Any) -> dict[str, Any]:
    raw = box_raw()
    raw["render"] = {}
    bounds = [[-0.5, -1.0, -0.5], [0.5, 1.0, 0.5]]
    raw["volume"] = {"kind": "flame", "bounds": bounds, "density": 10, **volume}
    return raw


def explosion_raw(**volume: Any) -> dict[str, Any]:
    raw = box_raw()
    raw["render"] = {}
    raw["volume"] = {"kind": "explosion", "bounds": [[-1, -1, -1], [1, 1, 1]], "density": 5}
    raw["volume"].update(volume)
    return raw


def problems(raw: dict[str, Any], *overrides: str, base: Path | None = None) -> list[str]:
    """The schema's problems with a raw scene: one line each, naming ORIGIN and the key, with
    no pydantic wording."""
    with pytest.raises(SceneError) as caught:
        parse_scene(raw, ORIGIN, overrides, base_dir=base)
    lines = caught.value.problems
    assert str(caught.value) == "\n".join(lines)
    for line in lines:
        assert line.startswith(f"{ORIGIN}: "), line
        assert "\n" not in line
        assert "pydantic" not in line and "https://" not in line, line
    return lines


def only_problem(raw: dict[str, Any], *overrides: str, base: Path | None = None) -> str:
    lines = problems(raw, *overrides, base=base)
    assert len(lines) == 1, lines
    return lines[0]


def assert_refused(raw: dict[str, Any], key: str, message: str, base: Path | None = None) -> None:
    """The raw scene has one problem, the value of the dotted `key`, refused with `message`."""
    line = only_problem(raw, base=base)
    assert line.startswith(f"{ORIGIN}: {key} = "), line
    assert line.endswith(f": {message}"), line


# The texture volume of `texture_raw`: a 4 x 3 x 2 u8 .raw file in the unit box.
TEXTURE_BOUNDS = [[-1.0, -1.0, -1.0], [1.0, 1.0, 1.0]]
TEXTURE_RAMP = [[0.0, 0.0, 0.0, 0.0, 0.0], [0.5, 1.0, 0.5, 0.1, 0.5], [1.0, 1.0, 1.0, 1.0, 1.0]]


def texture_raw(file: str = "v.raw", **volume: Any) -> dict[str, Any]:
    """A texture volume of one of the `volume_files` fixture's files (a key given as None is
    left out)."""
    entry: dict[str, Any] = {"kind": "texture", "file": file, "density": 3}
    if file.lower().endswith(".raw"):
        entry.update(dims=[4, 3, 2], type="u8", bounds=TEXTURE_BOUNDS)
    entry.update(volume)
    return {
        "camera": {"eye": [0, 0, 4], "target": [0, 0, 0], "fov_y_deg": 40},
        "image": {"width": 8, "height": 8},
        "volume": {k: v for k, v in entry.items() if v is not None},
    }


def kind_raw(kind: str = "homogeneous-box") -> dict[str, Any]:
    """The smallest scene of a volume kind that needs no file but a user function's source:
    8 x 8 pixels, the unit box, density 2."""
    volume: dict[str, Any] = {"kind": kind, "bounds": [[-1, -1, -1], [1, 1, 1]], "density": 2}
    if kind == "user":
        volume["source"] = str(DATA / "user_volume_error.glsl")
    return {
        "camera": {"eye": [0, 0, 4], "target": [0, 0, 0], "fov_y_deg": 40},
        "image": {"width": 8, "height": 8},
        "volume": volume,
    }


def moved_raw(raw: dict[str, Any], offset: Sequence[float]) -> dict[str, Any]:
    """A copy of a raw scene with everything in it moved by `offset`: the camera's eye and
    target, the volume's bounds and the opaque planes (n.(p - offset) + d = 0) and boxes."""
    moved = copy.deepcopy(raw)
    shift = np.asarray(offset, dtype=np.float64)

    def at(point: Sequence[float]) -> list[float]:
        return (np.asarray(point, dtype=np.float64) + shift).tolist()

    moved["camera"]["eye"] = at(moved["camera"]["eye"])
    moved["camera"]["target"] = at(moved["camera"]["target"])
    moved["volume"]["bounds"] = [at(corner) for corner in moved["volume"]["bounds"]]
    geometry = moved.get("geometry", {})
    for plane in geometry.get("planes", []):
        plane[3] = plane[3] - float(np.dot(plane[:3], shift))
    if "boxes" in geometry:
        geometry["boxes"] = [[at(corner) for corner in box] for box in geometry["boxes"]]
    return moved
