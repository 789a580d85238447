"""The preprocessor defines of a scene's module (docs/job-format.md, "Features"): the volume
kind's id from the interface header, one define per feature that is on and none for a feature
that is off or a continuous parameter, and the geometry's features."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from support.images import exr_of_size
from support.jobs import (
    BOX,
    USER,
    image_of,
    job_dict,
    kind_id,
)
from support.paths import REPO_ROOT, SCENES
from support.scenes import (
    ORIGIN,
    box_raw,
    explosion_raw,
    flame_raw,
    kind_raw,
)
from vkvol.interface import interface
from vkvol.job.build import (
    shader_defines,
)
from vkvol.scene import (
    VOLUME_KINDS,
    SceneError,
    load_scene,
    parse_scene,
)


def test_every_volume_kind_has_a_define() -> None:
    assert set(interface().volume_kinds) == set(VOLUME_KINDS)


def defines_of(*overrides: str, kind: str = "homogeneous-box") -> dict[str, str]:
    defines = image_of(kind_raw(kind), *overrides)["shader"]["defines"]
    assert defines == shader_defines(parse_scene(kind_raw(kind), "<test>", overrides))
    assert all(isinstance(v, str) for v in defines.values())
    return defines


@pytest.mark.parametrize("kind", ["homogeneous-box", "fireball", "user"])
def test_volume_kind_define(kind: str) -> None:
    # The turbulent kinds stop a transparent sample's turbulence unless told not to.
    early_out = {"VKVOL_FEATURE_NOISE_EARLY_OUT": "1"} if kind == "fireball" else {}
    assert defines_of(kind=kind) == {"VKVOL_VOLUME_KIND": str(kind_id(kind)), **early_out}
    off = defines_of("render.noise_early_out=false", kind=kind)
    assert off == {"VKVOL_VOLUME_KIND": str(kind_id(kind))}


@pytest.mark.parametrize(
    ("overrides", "extra"),
    [
        # Features that are off, written out explicitly: still no define at all.
        (["render.step_mode=count", "render.jitter=false", "render.compositing=front-to-back",
          "render.opacity_correction=true", "render.fp16=false"], {}),
        # Continuous parameters alone never add a define.
        (["render.step_length=0.5", "render.seed=7", "render.reference_step=0.2"], {}),
        (["render.step_mode=length"], {"VKVOL_STEP_BY_LENGTH": "1"}),
        (["render.jitter=true"], {"VKVOL_FEATURE_JITTER": "1"}),
        (["render.early_exit=0.99"], {"VKVOL_FEATURE_EARLY_EXIT": "1"}),
        (["render.early_exit=1"], {"VKVOL_FEATURE_EARLY_EXIT": "1"}),
        (["lighting.direction=[0, 1, 0]"], {"VKVOL_FEATURE_LIGHTING": "1"}),
        (["lighting.direction=[0, 1, 0]", "lighting.shadow_steps=0"],
         {"VKVOL_FEATURE_LIGHTING": "1"}),
        (["lighting.direction=[0, 1, 0]", "lighting.shadow_steps=16"],
         {"VKVOL_FEATURE_LIGHTING": "1", "VKVOL_FEATURE_SHADOWS": "1"}),
        (["render.compositing=classic"],
         {"VKVOL_COMPOSITING_CLASSIC": "1", "VKVOL_FEATURE_OPACITY_CORRECTION": "1"}),
        (["render.compositing=classic", "render.opacity_correction=false"],
         {"VKVOL_COMPOSITING_CLASSIC": "1"}),
        (["render.compositing=classic", "render.fp16=true"],
         {"VKVOL_COMPOSITING_CLASSIC": "1", "VKVOL_FEATURE_OPACITY_CORRECTION": "1",
          "VKVOL_CLASSIC_FP16": "1"}),
        (["render.compositing=classic", "render.fp16=true", "render.opacity_correction=false"],
         {"VKVOL_COMPOSITING_CLASSIC": "1", "VKVOL_CLASSIC_FP16": "1"}),
        (["render.step_mode=length", "render.jitter=true", "render.early_exit=0.95",
          "lighting.direction=[1, 1, 1]", "lighting.shadow_steps=8"],
         {"VKVOL_STEP_BY_LENGTH": "1", "VKVOL_FEATURE_JITTER": "1",
          "VKVOL_FEATURE_EARLY_EXIT": "1", "VKVOL_FEATURE_LIGHTING": "1",
          "VKVOL_FEATURE_SHADOWS": "1"}),
    ],
)  # fmt: skip
def test_feature_defines(overrides: list[str], extra: dict[str, str]) -> None:
    assert defines_of(*overrides) == {"VKVOL_VOLUME_KIND": BOX, **extra}


def test_every_feature_at_once_on_a_user_volume() -> None:
    assert defines_of(
        "render.step_mode=length", "render.jitter=true", "render.compositing=classic",
        "render.fp16=true", "lighting.direction=[0, 0, 1]", "lighting.shadow_steps=1",
        kind="user",
    ) == {
        "VKVOL_VOLUME_KIND": USER, "VKVOL_STEP_BY_LENGTH": "1", "VKVOL_FEATURE_JITTER": "1",
        "VKVOL_FEATURE_LIGHTING": "1", "VKVOL_FEATURE_SHADOWS": "1",
        "VKVOL_COMPOSITING_CLASSIC": "1", "VKVOL_FEATURE_OPACITY_CORRECTION": "1",
        "VKVOL_CLASSIC_FP16": "1",
    }  # fmt: skip


def with_geometry(geometry: dict[str, Any], **render: Any) -> dict[str, Any]:
    raw = box_raw()  # 32 x 16
    raw["geometry"] = geometry
    raw["render"].update(render)
    return raw


def defines(raw: dict[str, Any], job_dir: Path, base: Path | None = None) -> dict[str, str]:
    scene = parse_scene(raw, ORIGIN, base_dir=base)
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
    exr_of_size(tmp_path / "i.exr", 32, 16)
    assert defines(with_geometry(geometry), tmp_path / "job", tmp_path) == {
        "VKVOL_VOLUME_KIND": BOX,
        **extra,
    }


def test_geometry_defines_with_the_other_features(tmp_path: Path) -> None:
    exr_of_size(tmp_path / "i.exr", 32, 16)
    raw = with_geometry({"boxes": [[[0, 0, 0], [1, 1, 1]]], "depth_image": "i.exr"})
    raw["render"].update(technique="slices", mode="emission-absorption")
    raw["lighting"] = {"direction": [0, 1, 0], "shadow_steps": 2}
    assert defines(raw, tmp_path / "job", tmp_path) == {
        "VKVOL_VOLUME_KIND": BOX, "VKVOL_FEATURE_LIGHTING": "1", "VKVOL_FEATURE_SHADOWS": "1",
        "VKVOL_FEATURE_SURFACES": "1", "VKVOL_FEATURE_DEPTH_IMAGE": "1",
    }  # fmt: skip


def test_the_plane_cut_box_scene() -> None:
    scene = load_scene(SCENES / "box-cut-by-plane.toml")
    assert scene.geometry is not None and len(scene.geometry.planes) == 1
    assert shader_defines(scene) == {"VKVOL_VOLUME_KIND": BOX, "VKVOL_FEATURE_SURFACES": "1"}
    normal = np.array(scene.geometry.planes[0][:3])
    assert abs(normal[1]) < np.linalg.norm(normal), "the plane is tilted"


def test_the_new_kinds_have_their_defines() -> None:
    header = (REPO_ROOT / "shaders" / "include" / "vkvol_interface.h").read_text()
    for kind, raw in (("flame", flame_raw()), ("explosion", explosion_raw())):
        define = f"VKVOL_VOLUME_{kind.upper()}"
        (value,) = re.findall(rf"#define {define} (\d+)", header)
        early_out = {"VKVOL_FEATURE_NOISE_EARLY_OUT": "1"} if kind == "explosion" else {}
        assert shader_defines(parse_scene(raw)) == {"VKVOL_VOLUME_KIND": value, **early_out}


def test_majorant_steps_have_their_define_and_none_when_off() -> None:
    smoke = SCENES / "smoke-texture.toml"
    skipping = ["volume.empty_space_skipping=true"]
    off = shader_defines(load_scene(smoke, [*skipping, "render.optical_step=0.3"]))
    on = shader_defines(load_scene(smoke, [*skipping, 'render.step_mode="majorant"']))
    assert "VKVOL_STEP_BY_MAJORANT" not in off
    assert on == {**off, "VKVOL_STEP_BY_MAJORANT": "1"}


def test_majorant_steps_need_a_texture() -> None:
    with pytest.raises(SceneError) as error:
        load_scene(SCENES / "fireball.toml", ['render.step_mode="majorant"'])
    assert (
        'render.step_mode = "majorant": sizes steps by a texture\'s max grid; volume.kind = '
        "'fireball' has none"
    ) in str(error.value)
