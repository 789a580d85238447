"""The job file the pipeline writes, checked against docs/job-format.md (version 2)."""

from __future__ import annotations

import json
import re
import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from support import (
    DATA,
    REPO_ROOT,
    SCENES,
    VOLUME_DEFAULTS,
    job_dict,
    staged_shader_tree,
)
from vkvol.interface import interface
from vkvol.job.build import USER_VOLUME_INCLUDE, build_job, job_json, shader_defines, write_job
from vkvol.job.stage import Stager
from vkvol.lut import bake_gradient
from vkvol.paths import repo_root
from vkvol.scene import VOLUME_KINDS, SceneError, UserVolume, load_scene, parse_scene

IMAGE_KEYS = {
    "name", "technique", "shader", "width", "height", "camera", "volume", "render", "metadata",
}  # fmt: skip


def test_repo_root_is_the_checkout(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("VKVOL_ROOT", raising=False)
    assert repo_root() == REPO_ROOT
    assert (repo_root() / "shaders" / "techniques" / "march.comp.glsl").is_file()


def test_repo_root_override(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    root = tmp_path / "root"
    shutil.copytree(REPO_ROOT / "shaders", root / "shaders")
    march = root / "shaders" / "techniques" / "march.comp.glsl"
    march.write_text(march.read_text() + "// this checkout's own marcher\n")
    monkeypatch.setenv("VKVOL_ROOT", str(root))
    assert repo_root() == root.resolve()
    job = job_dict(load_scene(SCENES / "fireball.toml"), "fireball", tmp_path / "job")
    shader = job["images"][0]["shader"]
    tree = staged_shader_tree(shader)
    assert shader["source"] == f"{tree}/techniques/march.comp.glsl"
    assert shader["include_dirs"] == [f"{tree}/include", tree]
    # The staged tree is VKVOL_ROOT's shaders, not the checkout's.
    assert (tmp_path / "job" / shader["source"]).read_text() == march.read_text()


def test_homogeneous_box_job(tmp_path: Path) -> None:
    scene = load_scene(SCENES / "homogeneous-box.toml")
    job = job_dict(scene, "homogeneous-box", tmp_path, root=REPO_ROOT)
    assert set(job) == {"version", "luts", "textures", "pictures", "images"}
    assert (job["luts"], job["textures"], job["pictures"]) == ({}, {}, {}), "no LUT for the box"
    assert job["version"] == 2
    (image,) = job["images"]
    assert set(image) == IMAGE_KEYS
    assert image["name"] == "homogeneous-box"
    assert image["technique"] == "compute"
    tree = staged_shader_tree(image["shader"])
    assert image["shader"] == {
        "source": f"{tree}/techniques/march.comp.glsl",
        "include_dirs": [f"{tree}/include", tree],
        "defines": {"VKVOL_VOLUME_KIND": "1"},
        "include_map": {},
    }
    assert (image["width"], image["height"]) == (scene.image.width, scene.image.height)
    assert image["camera"] == {
        "eye": scene.camera.eye,
        "target": scene.camera.target,
        "up": scene.camera.up,
        "fov_y_deg": scene.camera.fov_y_deg,
    }
    assert image["volume"] == {
        **VOLUME_DEFAULTS,
        "bounds_min": scene.volume.bounds[0],
        "bounds_max": scene.volume.bounds[1],
        "density": scene.volume.density,
        "color": [1.0, 1.0, 1.0],
    }
    assert image["render"] == {
        "steps": scene.render.steps,
        "mode": "absorption",
        "background": scene.render.background,
        "step_length": 0.01,
        "early_exit": 1.0,
        "seed": 0,
        "reference_step": 0.01,
    }
    assert image["metadata"] == scene.model_dump(mode="json", exclude_none=True)
    assert "lighting" not in image["metadata"] and "early_exit" not in image["metadata"]["render"]


def test_fireball_job(tmp_path: Path) -> None:
    scene = load_scene(SCENES / "fireball.toml")
    job = job_dict(scene, "fireball", tmp_path, root=REPO_ROOT)
    assert set(job) == {"version", "luts", "textures", "pictures", "images"}
    assert list(job["luts"]) == ["gradient"] and (job["textures"], job["pictures"]) == ({}, {})
    (image,) = job["images"]
    assert image["shader"]["defines"] == {"VKVOL_VOLUME_KIND": "2"}
    volume = image["volume"]
    assert set(volume) == {
        "bounds_min", "bounds_max", "density", "lut", "noise_freq", "noise_amp",
        "distance_scale", "octaves", "time", "time_scale", "color", "width", "params",
    }  # fmt: skip
    assert volume["lut"] == "gradient"
    assert volume["octaves"] == scene.volume.octaves
    assert isinstance(volume["octaves"], int)
    assert volume["time_scale"] == scene.volume.time_scale
    lut = job["luts"]["gradient"]
    assert len(lut) == 256 and all(len(entry) == 4 for entry in lut)
    np.testing.assert_array_equal(np.array(lut), bake_gradient(scene.volume.gradient))
    assert image["metadata"]["volume"]["gradient"] == scene.volume.gradient


def test_job_is_plain_json(tmp_path: Path) -> None:
    job = job_dict(load_scene(SCENES / "fireball.toml"), "fireball", tmp_path)
    text = json.dumps(job, allow_nan=False)
    assert json.loads(text) == job


@pytest.mark.parametrize("name", ["my scene", "a/b", "", "fire*ball", "ünï"])
def test_image_name_must_be_a_plain_stem(tmp_path: Path, name: str) -> None:
    with pytest.raises(SceneError, match="image name"):
        build_job(load_scene(SCENES / "fireball.toml"), name, Stager(tmp_path))


def test_write_job_is_atomic_and_replaces(tmp_path: Path) -> None:
    out = tmp_path / "new" / "dir"
    job = build_job(load_scene(SCENES / "homogeneous-box.toml"), "homogeneous-box", Stager(out))
    path = write_job(job, out)
    assert path == out / "job.json"
    assert json.loads(path.read_text()) == job_json(job)
    job.images[0].width = 7
    write_job(job, out)
    assert json.loads(path.read_text())["images"][0]["width"] == 7
    assert sorted(p.name for p in out.iterdir()) == ["inputs", "job.json"], "no temporary files"


def test_write_job_leaves_nothing_on_failure(tmp_path: Path) -> None:
    job = build_job(load_scene(SCENES / "homogeneous-box.toml"), "box", Stager(tmp_path))
    shutil.rmtree(tmp_path / "inputs")
    job.images[0].volume.density = float("nan")  # not JSON: the write must fail
    with pytest.raises(ValueError):
        write_job(job, tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_every_volume_kind_has_a_define() -> None:
    assert set(interface().volume_kinds) == set(VOLUME_KINDS)


# ---------------------------------------------------------------------------------------------
# Features: defines and continuous parameters (docs/job-format.md, "Features")


def scene_raw(kind: str = "homogeneous-box") -> dict[str, Any]:
    volume: dict[str, Any] = {"kind": kind, "bounds": [[-1, -1, -1], [1, 1, 1]], "density": 2}
    if kind == "user":
        volume["source"] = str(DATA / "user_volume_error.glsl")
    return {
        "camera": {"eye": [0, 0, 4], "target": [0, 0, 0], "fov_y_deg": 40},
        "image": {"width": 8, "height": 8},
        "volume": volume,
    }


def image_of(raw: dict[str, Any], *overrides: str) -> dict[str, Any]:
    with tempfile.TemporaryDirectory() as job_dir:
        job = job_dict(parse_scene(raw, "<test>", overrides), "x", Path(job_dir), root=REPO_ROOT)
    (image,) = job["images"]
    return image


def defines_of(*overrides: str, kind: str = "homogeneous-box") -> dict[str, str]:
    defines = image_of(scene_raw(kind), *overrides)["shader"]["defines"]
    assert defines == shader_defines(parse_scene(scene_raw(kind), "<test>", overrides))
    assert all(isinstance(v, str) for v in defines.values())
    return defines


@pytest.mark.parametrize(
    ("kind", "value"), [("homogeneous-box", "1"), ("fireball", "2"), ("user", "3")]
)
def test_volume_kind_define(kind: str, value: str) -> None:
    assert defines_of(kind=kind) == {"VKVOL_VOLUME_KIND": value}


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
    assert defines_of(*overrides) == {"VKVOL_VOLUME_KIND": "1", **extra}


def test_every_feature_at_once_on_a_user_volume() -> None:
    assert defines_of(
        "render.step_mode=length", "render.jitter=true", "render.compositing=classic",
        "render.fp16=true", "lighting.direction=[0, 0, 1]", "lighting.shadow_steps=1",
        kind="user",
    ) == {
        "VKVOL_VOLUME_KIND": "3", "VKVOL_STEP_BY_LENGTH": "1", "VKVOL_FEATURE_JITTER": "1",
        "VKVOL_FEATURE_LIGHTING": "1", "VKVOL_FEATURE_SHADOWS": "1",
        "VKVOL_COMPOSITING_CLASSIC": "1", "VKVOL_FEATURE_OPACITY_CORRECTION": "1",
        "VKVOL_CLASSIC_FP16": "1",
    }  # fmt: skip


def test_render_keys_of_the_features() -> None:
    image = image_of(
        scene_raw(), "render.step_mode=length", "render.step_length=0.02", "render.seed=4294967295",
        "render.early_exit=0.9", "render.reference_step=0.05", "render.jitter=true",
    )  # fmt: skip
    assert image["render"] == {
        "steps": 128,
        "mode": "emission-absorption",
        "background": [1.0, 1.0, 1.0, 1.0],
        "step_length": 0.02,
        "early_exit": 0.9,
        "seed": 4294967295,
        "reference_step": 0.05,
    }
    assert isinstance(image["render"]["seed"], int)


def test_render_keys_without_the_features() -> None:
    render = image_of(scene_raw())["render"]
    assert render["early_exit"] == 1.0, "early exit off: the threshold 1.0, no define"
    assert (render["step_length"], render["seed"], render["reference_step"]) == (0.01, 0, 0.01)
    # Compile-time choices travel as defines only, never as job keys the runner would reject.
    classic = image_of(scene_raw(), "render.compositing=classic", "render.fp16=true")["render"]
    assert set(classic) == {
        "steps", "mode", "background", "step_length", "early_exit", "seed", "reference_step",
    }  # fmt: skip


def test_lighting_object() -> None:
    image = image_of(scene_raw(), "lighting.direction=[0.3, 1, 0.2]", "lighting.ambient=0.1",
                     "lighting.albedo=0.8", "lighting.shadow_steps=16")  # fmt: skip
    assert image["lighting"] == {
        "direction": [0.3, 1.0, 0.2],
        "color": [1.0, 1.0, 1.0],
        "ambient": 0.1,
        "albedo": 0.8,
        "shadow_steps": 16,
    }
    assert isinstance(image["lighting"]["shadow_steps"], int)
    assert image["metadata"]["lighting"]["direction"] == [0.3, 1.0, 0.2]
    assert "lighting" not in image_of(scene_raw())


def test_user_volume_job(tmp_path: Path) -> None:
    scene = load_scene(SCENES / "user-volume.toml")
    assert isinstance(scene.volume, UserVolume)
    job = job_dict(scene, "user-volume", tmp_path, root=REPO_ROOT)
    assert (job["luts"], job["textures"], job["pictures"]) == ({}, {}, {}), "no LUT"
    (image,) = job["images"]
    assert set(image) == IMAGE_KEYS
    source = SCENES.resolve() / "user" / "soft_sphere.glsl"
    tree = staged_shader_tree(image["shader"])
    staged_user = image["shader"]["include_map"]["vkvol_user_volume.glsl"]
    assert re.fullmatch(r"inputs/user-[0-9a-f]{16}/soft_sphere\.glsl", staged_user), staged_user
    assert (tmp_path / staged_user).read_bytes() == source.read_bytes()
    assert image["shader"] == {
        "source": f"{tree}/techniques/march.comp.glsl",
        "include_dirs": [f"{tree}/include", tree],
        "defines": {"VKVOL_VOLUME_KIND": "3"},
        "include_map": {"vkvol_user_volume.glsl": staged_user},
    }
    assert USER_VOLUME_INCLUDE == "vkvol_user_volume.glsl"
    assert image["volume"] == {
        **VOLUME_DEFAULTS,
        "bounds_min": scene.volume.bounds[0],
        "bounds_max": scene.volume.bounds[1],
        "density": scene.volume.density,
        "params": scene.volume.params,
        "color": scene.volume.color,
    }
    assert image["metadata"]["volume"]["source"] == str(source)
    text = json.dumps(job, allow_nan=False)
    assert json.loads(text) == job


def test_user_volume_job_defaults_and_full_params() -> None:
    volume = image_of(scene_raw("user"))["volume"]
    assert (volume["params"], volume["color"]) == ([], [1.0, 1.0, 1.0])
    params = [0.5, 1, 2, 3, 4, 5, 6, 7]
    volume = image_of(scene_raw("user"), f"volume.params={params}")["volume"]
    assert volume["params"] == [float(x) for x in params]


def test_include_map_only_for_user_volumes(tmp_path: Path) -> None:
    for name in ("fireball", "homogeneous-box"):
        job = job_dict(load_scene(SCENES / f"{name}.toml"), name, tmp_path)
        assert job["images"][0]["shader"]["include_map"] == {}
