"""`[geometry]`: opaque planes and boxes, a depth image and a background image; their schema,
the files resolved against the scene and checked for the image's size, and what the raster
techniques cannot composite."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from support.images import exr_of_size, write_png_header
from support.scenes import (
    ORIGIN,
    box_raw,
    only_problem,
)
from vkvol.scene import (
    Geometry,
    load_scene,
    parse_scene,
)


def with_geometry(geometry: dict[str, Any], **render: Any) -> dict[str, Any]:
    raw = box_raw()  # 32 x 16
    raw["geometry"] = geometry
    raw["render"].update(render)
    return raw


def test_geometry_defaults() -> None:
    assert parse_scene(box_raw()).geometry is None
    geometry = parse_scene(with_geometry({})).geometry
    assert isinstance(geometry, Geometry)
    assert (geometry.planes, geometry.boxes) == ([], [])
    assert geometry.depth_image is None and geometry.background_image is None
    assert not geometry.has_surfaces


def test_geometry_accepted(tmp_path: Path) -> None:
    exr_of_size(tmp_path / "depth.exr", 32, 16)
    write_png_header(tmp_path / "back.png", 32, 16)
    raw = with_geometry(
        {
            "planes": [[0, 1, 0, 0.5], [0.2, 0.0, -1.0, 3]],
            "boxes": [[[-0.5, -0.5, -0.5], [0.5, 0, 1]]],
            "depth_image": "depth.exr",
            "background_image": "back.png",
        }
    )
    geometry = parse_scene(raw, ORIGIN, base_dir=tmp_path).geometry
    assert geometry is not None and geometry.has_surfaces
    assert geometry.planes == [[0.0, 1.0, 0.0, 0.5], [0.2, 0.0, -1.0, 3.0]]
    assert geometry.boxes == [[[-0.5, -0.5, -0.5], [0.5, 0.0, 1.0]]]
    assert geometry.depth_image == (tmp_path / "depth.exr").resolve()
    assert geometry.background_image == (tmp_path / "back.png").resolve()


@pytest.mark.parametrize(
    ("geometry", "line"),
    [
        ({"planes": [[0, 0, 0, 1]]},
         "geometry.planes[0] = [0, 0, 0, 1]: the normal (the first three numbers) must not be "
         "zero"),
        ({"planes": [[0, 1, 0]]}, "geometry.planes[0] = [0, 1, 0]: must be a list of 4 finite "
         "numbers"),
        ({"planes": [[0, 1, 0, 0]] * 3},
         "geometry.planes = [[0, 1, 0, 0], [0, 1, 0, 0], [0, 1, 0, 0]]: takes at most 2 items, "
         "has 3"),
        ({"planes": [5]}, "geometry.planes[0] = 5: must be a list of 4 finite numbers"),
        ({"boxes": [[[1, 0, 0], [0, 1, 1]]]},
         "geometry.boxes[0] = [[1, 0, 0], [0, 1, 1]]: min must be < max on every axis (x: 1.0 "
         ">= 0.0)"),
        ({"boxes": [[[0, 0, 0], [1, 1, 1]]] * 2},
         "geometry.boxes = [[[0, 0, 0], [1, 1, 1]], [[0, 0, 0], [1, 1, 1]]]: takes at most 1 "
         "items, has 2"),
        ({"boxes": [[[0, 0, 0]]]},
         "geometry.boxes[0] = [[0, 0, 0]]: needs at least 2 items, has 1"),
        ({"depth_image": 3}, "geometry.depth_image = 3: must be a string"),
        ({"shadows": True}, "geometry.shadows: unknown key"),
    ],
)  # fmt: skip
def test_bad_geometry(geometry: dict[str, Any], line: str) -> None:
    assert only_problem(with_geometry(geometry)) == f"{ORIGIN}: {line}"


def test_geometry_must_be_a_table() -> None:
    raw = box_raw()
    raw["geometry"] = [1]
    assert only_problem(raw) == f"{ORIGIN}: geometry = [1]: must be a table"


@pytest.mark.parametrize("key", ["depth_image", "background_image"])
def test_geometry_images_are_relative_to_the_scene_and_must_exist(tmp_path: Path, key: str) -> None:
    scene_dir = tmp_path / "scenes"
    (scene_dir / "images").mkdir(parents=True)
    exr_of_size(scene_dir / "images" / "x.exr", 32, 16)
    scene_file = scene_dir / "s.toml"
    scene_file.write_text(
        "[camera]\neye = [0, 0, 4]\ntarget = [0, 0, 0]\nfov_y_deg = 40\n"
        "[image]\nwidth = 32\nheight = 16\n"
        '[volume]\nkind = "homogeneous-box"\nbounds = [[-1, -1, -1], [1, 1, 1]]\ndensity = 1\n'
        f'[geometry]\n{key} = "images/x.exr"\n'
    )
    scene = load_scene(scene_file)
    assert getattr(scene.geometry, key) == (scene_dir / "images" / "x.exr").resolve()
    with pytest.raises(Exception) as caught:
        load_scene(scene_file, [f'geometry.{key}="images/y.exr"'])
    missing = (scene_dir / "images" / "y.exr").resolve()
    assert str(caught.value) == (
        f'{scene_file}: geometry.{key} = "images/y.exr": file not found: {missing} (from --set)'
    )


@pytest.mark.parametrize("key", ["depth_image", "background_image"])
@pytest.mark.parametrize("kind", ["exr", "png"])
def test_geometry_images_must_be_the_image_size(tmp_path: Path, key: str, kind: str) -> None:
    path = tmp_path / f"x.{kind}"
    (exr_of_size if kind == "exr" else write_png_header)(path, 20, 16)
    line = only_problem(with_geometry({key: path.name}), base=tmp_path)
    assert line == f'{ORIGIN}: geometry.{key} = "{path.resolve()}": is 20x16, the image is 32x16'


def test_other_image_formats_are_left_to_the_runner(tmp_path: Path) -> None:
    (tmp_path / "x.tif").write_bytes(b"not read by the schema")
    parse_scene(with_geometry({"depth_image": "x.tif"}), ORIGIN, base_dir=tmp_path)


@pytest.mark.parametrize(
    ("technique", "why"),
    [
        ("slices", "which draws nothing where no slice covers a pixel"),
        ("fragment", "which draws only the pixels the box covers"),
    ],
)
def test_a_background_image_only_with_compute(tmp_path: Path, technique: str, why: str) -> None:
    path = exr_of_size(tmp_path / "back.exr", 32, 16)
    raw = with_geometry({"background_image": "back.exr"}, technique=technique)
    assert only_problem(raw, base=tmp_path) == (
        f'{ORIGIN}: geometry.background_image = "{path.resolve()}": not with '
        f'render.technique = "{technique}", {why}'
    )
    # A depth image and surfaces are fine with every technique.
    raw["geometry"] = {"depth_image": "back.exr", "planes": [[0, 1, 0, 0]]}
    parse_scene(raw, ORIGIN, base_dir=tmp_path)
