"""The fp64 references hold far from the world origin: the procedural volumes evaluate their
noise in the box's own coordinates, so the reference of a fireball, an explosion or a flame
moved by 1e5 is the one at the origin (to fp64's rounding of the move), as the renders are
(tests/device/render/test_far_from_origin.py)."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest
from support.paths import SCENES
from support.scenes import moved_raw
from vkvol.cpu.assets import volume_assets
from vkvol.cpu.reference import march_scene
from vkvol.scene import parse_scene

OFFSET = np.array([98765.4321, -99999.123, 61234.5678])


@pytest.mark.parametrize("name", ["fireball", "explosion", "flame"])
def test_a_reference_moved_by_1e5_is_the_one_at_the_origin(name: str, tmp_path: Path) -> None:
    with open(SCENES / f"{name}.toml", "rb") as file:
        raw = tomllib.load(file)
    raw.pop("sweep", None)
    raw["image"] = {"width": 24, "height": 24}
    images = []
    for offset in (np.zeros(3), OFFSET):
        scene = parse_scene(moved_raw(raw, offset), name, base_dir=SCENES)
        images.append(march_scene(scene, 48, volume_assets(scene, tmp_path / "assets")))
    assert images[0][..., 3].max() > 0.2
    np.testing.assert_allclose(images[1], images[0], rtol=0, atol=1e-8)
