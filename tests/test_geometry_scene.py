"""Pure-Python tests of `[render] technique` and `[geometry]`: the schema, its conflicts (what
slices and the fragment technique cannot do), the shader defines and the job keys."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np
import OpenEXR
import pytest
from support import REPO_ROOT, SCENES, job_dict, staged_shader_tree
from test_scene import ORIGIN, box_raw, only_problem, problems
from vkvol.job.build import TECHNIQUE_SOURCES, shader_defines
from vkvol.scene import TECHNIQUES, Geometry, load_scene, parse_scene

TECHNIQUE_DIR = REPO_ROOT / "shaders" / "techniques"


def write_exr(path: Path, width: int, height: int) -> Path:
    pixels = np.ones((height, width, 4), dtype=np.float32)
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, {"RGBA": pixels}) as exr:
        exr.write(str(path))
    return path


def write_png_header(path: Path, width: int, height: int) -> Path:
    """Enough of a PNG for its size to be read (the schema reads only the IHDR chunk)."""
    ihdr = width.to_bytes(4, "big") + height.to_bytes(4, "big") + bytes([8, 6, 0, 0, 0])
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + (13).to_bytes(4, "big") + b"IHDR" + ihdr + b"\0" * 4)
    return path


def with_geometry(geometry: dict[str, Any], **render: Any) -> dict[str, Any]:
    raw = box_raw()  # 32 x 16
    raw["geometry"] = geometry
    raw["render"].update(render)
    return raw


def parse(raw: dict[str, Any], *overrides: str, base: Path | None = None) -> Any:
    return parse_scene(raw, ORIGIN, overrides, base_dir=base)


# ---------------------------------------------------------------------------------------------
# [render] technique


def test_techniques() -> None:
    assert TECHNIQUES == ("compute", "fragment", "slices")
    assert set(TECHNIQUE_SOURCES) == set(TECHNIQUES)
    for files in TECHNIQUE_SOURCES.values():
        assert all((TECHNIQUE_DIR / name).is_file() for name in files), files


@pytest.mark.parametrize("technique", TECHNIQUES)
def test_each_technique_is_accepted(technique: str) -> None:
    raw = box_raw()
    raw["render"]["technique"] = technique
    assert parse(raw).render.technique == technique


@pytest.mark.parametrize(
    ("technique", "source"),
    [
        ("compute", "techniques/march.comp.glsl"),
        ("fragment", ["techniques/box_proxy.vert.glsl", "techniques/box_proxy.frag.glsl"]),
        ("slices", ["techniques/slices.vert.glsl", "techniques/slices.frag.glsl"]),
    ],
)
def test_the_job_names_the_technique_and_its_shaders(
    tmp_path: Path, technique: str, source: Any
) -> None:
    scene = parse(box_raw(), f"render.technique={technique}", "render.steps=300")
    (image,) = job_dict(scene, "x", tmp_path, root=REPO_ROOT)["images"]
    assert image["technique"] == technique
    tree = staged_shader_tree(image["shader"])
    staged = f"{tree}/{source}" if isinstance(source, str) else [f"{tree}/{s}" for s in source]
    assert image["shader"]["source"] == staged
    for name in [staged] if isinstance(staged, str) else staged:
        assert (tmp_path / name).read_bytes() == (
            REPO_ROOT / "shaders" / name[len(tree) + 1 :]
        ).read_bytes()
    assert image["render"]["steps"] == 300  # for slices, the slice count
    # The technique is no feature of the marcher: the defines do not change.
    assert image["shader"]["defines"] == {"VKVOL_VOLUME_KIND": "1"}


@pytest.mark.parametrize(
    ("settings", "line"),
    [
        ({"early_exit": 0.99},
         'render.early_exit = 0.99: not with technique = "slices", which blends every slice'),
        ({"early_exit": 1},
         'render.early_exit = 1: not with technique = "slices", which blends every slice'),
        ({"jitter": True},
         'render.jitter = true: not with technique = "slices", whose samples lie on fixed planes'),
        ({"compositing": "classic"},
         'render.compositing = "classic": not with technique = "slices", which composites by '
         "blending the slices"),
        ({"step_mode": "length"},
         'render.step_mode = "length": not with technique = "slices", whose steps are the slice '
         "count"),
    ],
)  # fmt: skip
def test_what_slices_cannot_do_is_named(settings: dict[str, Any], line: str) -> None:
    raw = box_raw()
    raw["render"].update(technique="slices", **settings)
    assert only_problem(raw) == f"{ORIGIN}: {line}"


def test_the_slice_conflicts_are_all_reported_and_marked_from_set() -> None:
    raw = box_raw()
    raw["render"].update(technique="slices", early_exit=0.9, step_mode="length")
    lines = problems(raw, "render.jitter=true")
    assert [line.split(":")[1].strip() for line in lines] == [
        'render.step_mode = "length"',
        "render.jitter = true",
        "render.early_exit = 0.9",
    ]
    assert lines[1].endswith("(from --set)") and not lines[0].endswith("(from --set)")


def test_what_slices_can_do() -> None:
    raw = box_raw()
    raw["render"].update(
        technique="slices", steps=1000, jitter=False, compositing="front-to-back",
        step_mode="count", step_length=0.5, seed=3,
    )  # fmt: skip
    raw["lighting"] = {"direction": [0, 1, 0], "shadow_steps": 4}
    parse(raw)
    # The fragment technique runs the same marcher as compute: every feature is fine.
    raw["render"].update(
        technique="fragment", jitter=True, step_mode="length", early_exit=0.99,
    )  # fmt: skip
    parse(raw)
    raw["render"].pop("early_exit")
    raw["render"]["compositing"] = "classic"
    parse(raw)


# ---------------------------------------------------------------------------------------------
# [geometry]


def test_geometry_defaults() -> None:
    assert parse(box_raw()).geometry is None
    geometry = parse(with_geometry({})).geometry
    assert isinstance(geometry, Geometry)
    assert (geometry.planes, geometry.boxes) == ([], [])
    assert geometry.depth_image is None and geometry.background_image is None
    assert not geometry.has_surfaces


def test_geometry_accepted(tmp_path: Path) -> None:
    write_exr(tmp_path / "depth.exr", 32, 16)
    write_png_header(tmp_path / "back.png", 32, 16)
    raw = with_geometry(
        {
            "planes": [[0, 1, 0, 0.5], [0.2, 0.0, -1.0, 3]],
            "boxes": [[[-0.5, -0.5, -0.5], [0.5, 0, 1]]],
            "depth_image": "depth.exr",
            "background_image": "back.png",
        }
    )
    geometry = parse(raw, base=tmp_path).geometry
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
    write_exr(scene_dir / "images" / "x.exr", 32, 16)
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
    (write_exr if kind == "exr" else write_png_header)(path, 20, 16)
    line = only_problem_at(with_geometry({key: path.name}), tmp_path)
    assert line == f'{ORIGIN}: geometry.{key} = "{path.resolve()}": is 20x16, the image is 32x16'


def test_other_image_formats_are_left_to_the_runner(tmp_path: Path) -> None:
    (tmp_path / "x.tif").write_bytes(b"not read by the schema")
    parse(with_geometry({"depth_image": "x.tif"}), base=tmp_path)


def only_problem_at(raw: dict[str, Any], base: Path) -> str:
    with pytest.raises(Exception) as caught:
        parse_scene(raw, ORIGIN, base_dir=base)
    lines = caught.value.problems  # type: ignore[attr-defined]
    assert len(lines) == 1, lines
    return lines[0]


@pytest.mark.parametrize(
    ("technique", "why"),
    [
        ("slices", "which draws nothing where no slice covers a pixel"),
        ("fragment", "which draws only the pixels the box covers"),
    ],
)
def test_a_background_image_only_with_compute(tmp_path: Path, technique: str, why: str) -> None:
    path = write_exr(tmp_path / "back.exr", 32, 16)
    raw = with_geometry({"background_image": "back.exr"}, technique=technique)
    assert only_problem_at(raw, tmp_path) == (
        f'{ORIGIN}: geometry.background_image = "{path.resolve()}": not with '
        f'render.technique = "{technique}", {why}'
    )
    # A depth image and surfaces are fine with every technique.
    raw["geometry"] = {"depth_image": "back.exr", "planes": [[0, 1, 0, 0]]}
    parse(raw, base=tmp_path)


# ---------------------------------------------------------------------------------------------
# Defines and job keys


def defines(raw: dict[str, Any], job_dir: Path, base: Path | None = None) -> dict[str, str]:
    scene = parse(raw, base=base)
    (image,) = job_dict(scene, "x", job_dir, root=REPO_ROOT)["images"]
    assert image["shader"]["defines"] == shader_defines(scene)
    return image["shader"]["defines"]


@pytest.mark.parametrize(
    ("geometry", "extra"),
    [
        ({}, {}),
        ({"planes": [], "boxes": []}, {}),
        ({"planes": [[0, 1, 0, 0]]}, {"VKVOL_FEATURE_SURFACES": "1"}),
        ({"boxes": [[[0, 0, 0], [1, 1, 1]]]}, {"VKVOL_FEATURE_SURFACES": "1"}),
        ({"planes": [[0, 1, 0, 0]], "boxes": [[[0, 0, 0], [1, 1, 1]]]},
         {"VKVOL_FEATURE_SURFACES": "1"}),
        ({"depth_image": "i.exr"}, {"VKVOL_FEATURE_DEPTH_IMAGE": "1"}),
        ({"background_image": "i.exr"}, {"VKVOL_FEATURE_BACKGROUND_IMAGE": "1"}),
        ({"planes": [[0, 1, 0, 0]], "depth_image": "i.exr", "background_image": "i.exr"},
         {"VKVOL_FEATURE_SURFACES": "1", "VKVOL_FEATURE_DEPTH_IMAGE": "1",
          "VKVOL_FEATURE_BACKGROUND_IMAGE": "1"}),
    ],
)  # fmt: skip
def test_geometry_defines(tmp_path: Path, geometry: dict[str, Any], extra: dict[str, str]) -> None:
    write_exr(tmp_path / "i.exr", 32, 16)
    assert defines(with_geometry(geometry), tmp_path / "job", tmp_path) == {
        "VKVOL_VOLUME_KIND": "1",
        **extra,
    }


def test_geometry_defines_with_the_other_features(tmp_path: Path) -> None:
    write_exr(tmp_path / "i.exr", 32, 16)
    raw = with_geometry({"boxes": [[[0, 0, 0], [1, 1, 1]]], "depth_image": "i.exr"})
    raw["render"].update(technique="slices", mode="emission-absorption")
    raw["lighting"] = {"direction": [0, 1, 0], "shadow_steps": 2}
    assert defines(raw, tmp_path / "job", tmp_path) == {
        "VKVOL_VOLUME_KIND": "1", "VKVOL_FEATURE_LIGHTING": "1", "VKVOL_FEATURE_SHADOWS": "1",
        "VKVOL_FEATURE_SURFACES": "1", "VKVOL_FEATURE_DEPTH_IMAGE": "1",
    }  # fmt: skip


def test_geometry_job_keys(tmp_path: Path) -> None:
    depth = write_exr(tmp_path / "depth.exr", 32, 16)
    back = write_exr(tmp_path / "back.exr", 32, 16)
    raw = with_geometry(
        {
            "planes": [[0, 2, 0, 0.5]],
            "boxes": [[[0, 0, 0], [1, 1, 1]]],
            "depth_image": "depth.exr",
            "background_image": "back.exr",
        }
    )
    job_dir = tmp_path / "job"
    (image,) = job_dict(parse(raw, base=tmp_path), "x", job_dir, root=REPO_ROOT)["images"]
    # Not normalised: the runner normalises the normal.
    assert image["surfaces"] == {
        "planes": [[0.0, 2.0, 0.0, 0.5]],
        "boxes": [[[0.0] * 3, [1.0] * 3]],
    }
    # Staged into the job's folder as inputs/HASH/NAME, named relative to it.
    assert re.fullmatch(r"inputs/[0-9a-f]{16}/depth\.exr", image["depth_image"])
    assert re.fullmatch(r"inputs/[0-9a-f]{16}/back\.exr", image["background_image"])
    assert (job_dir / image["depth_image"]).read_bytes() == depth.read_bytes()
    assert (job_dir / image["background_image"]).read_bytes() == back.read_bytes()
    assert not Path(image["depth_image"]).is_absolute()
    assert image["metadata"]["geometry"]["planes"] == [[0.0, 2.0, 0.0, 0.5]]


def test_only_what_the_geometry_has_reaches_the_job(tmp_path: Path) -> None:
    (image,) = job_dict(parse(box_raw()), "x", tmp_path, root=REPO_ROOT)["images"]
    assert not {"surfaces", "depth_image", "background_image"} & set(image)
    (image,) = job_dict(parse(with_geometry({})), "x", tmp_path, root=REPO_ROOT)["images"]
    assert not {"surfaces", "depth_image", "background_image"} & set(image)
    boxed = parse(with_geometry({"boxes": [[[0, 0, 0], [1, 1, 1]]]}))
    (image,) = job_dict(boxed, "x", tmp_path)["images"]
    assert image["surfaces"] == {"planes": [], "boxes": [[[0.0] * 3, [1.0] * 3]]}
    assert not {"depth_image", "background_image"} & set(image)


def test_the_plane_cut_box_scene() -> None:
    scene = load_scene(SCENES / "box-cut-by-plane.toml")
    assert scene.geometry is not None and len(scene.geometry.planes) == 1
    assert shader_defines(scene) == {"VKVOL_VOLUME_KIND": "1", "VKVOL_FEATURE_SURFACES": "1"}
    normal = np.array(scene.geometry.planes[0][:3])
    assert abs(normal[1]) < np.linalg.norm(normal), "the plane is tilted"
