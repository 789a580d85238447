"""The job `build_job` makes of a scene (docs/job-format.md, version 2): its tables, the image's
keys for the box, the fireball and a user function, the technique's shaders from the staged tree,
the render and lighting keys, image names, and `write_job`."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from support.jobs import (
    BOX,
    FIREBALL,
    USER,
    VOLUME_DEFAULTS,
    image_of,
    job_dict,
    staged_shader_tree,
)
from support.luts import lut_of
from support.paths import REPO_ROOT, SCENES
from support.scenes import (
    ORIGIN,
    box_raw,
    kind_raw,
)
from vkvol.job.build import (
    USER_VOLUME_INCLUDE,
    build_job,
    job_json,
    write_job,
)
from vkvol.job.stage import Stager
from vkvol.scene import (
    SceneError,
    UserVolume,
    load_scene,
    parse_scene,
)

IMAGE_KEYS = {
    "name", "technique", "shader", "width", "height", "camera", "volume", "render", "metadata",
}  # fmt: skip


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
        "defines": {"VKVOL_VOLUME_KIND": BOX},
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
        "octave_limit": 1.0,
        "optical_step": 0.1,
    }
    assert image["metadata"] == scene.model_dump(mode="json", exclude_none=True)
    assert "lighting" not in image["metadata"] and "early_exit" not in image["metadata"]["render"]


def test_fireball_job(tmp_path: Path) -> None:
    scene = load_scene(SCENES / "fireball.toml")
    job = job_dict(scene, "fireball", tmp_path, root=REPO_ROOT)
    assert set(job) == {"version", "luts", "textures", "pictures", "images"}
    assert list(job["luts"]) == ["gradient"] and (job["textures"], job["pictures"]) == ({}, {})
    (image,) = job["images"]
    # Stopping transparent samples' turbulence changes no pixel: on by default.
    assert image["shader"]["defines"] == {
        "VKVOL_VOLUME_KIND": FIREBALL,
        "VKVOL_FEATURE_NOISE_EARLY_OUT": "1",
    }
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
    np.testing.assert_allclose(np.array(lut), lut_of(scene.volume.gradient), rtol=0, atol=1e-12)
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


def test_render_keys_of_the_features() -> None:
    image = image_of(
        kind_raw(), "render.step_mode=length", "render.step_length=0.02", "render.seed=4294967295",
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
        "octave_limit": 1.0,
        "optical_step": 0.1,
    }
    assert isinstance(image["render"]["seed"], int)


def test_render_keys_without_the_features() -> None:
    render = image_of(kind_raw())["render"]
    assert render["early_exit"] == 1.0, "early exit off: the threshold 1.0, no define"
    assert render["octave_limit"] == 1.0, "octave limit off: 1.0, no define"
    assert (render["step_length"], render["seed"], render["reference_step"]) == (0.01, 0, 0.01)
    # Compile-time choices travel as defines only, never as job keys the runner would reject.
    classic = image_of(kind_raw(), "render.compositing=classic", "render.fp16=true")["render"]
    assert set(classic) == {
        "steps", "mode", "background", "step_length", "early_exit", "seed", "reference_step",
        "octave_limit", "optical_step",
    }  # fmt: skip


def test_lighting_object() -> None:
    image = image_of(kind_raw(), "lighting.direction=[0.3, 1, 0.2]", "lighting.ambient=0.1",
                     "lighting.albedo=0.8", "lighting.shadow_steps=16")  # fmt: skip
    assert image["lighting"] == {
        "direction": [0.3, 1.0, 0.2],
        "color": [1.0, 1.0, 1.0],
        "ambient": 0.1,
        "albedo": 0.8,
        "shadow_steps": 16,
        "light_volume": 0,
    }
    assert image["shader"]["source"].endswith("march.comp.glsl")
    assert isinstance(image["lighting"]["shadow_steps"], int)
    assert image["metadata"]["lighting"]["direction"] == [0.3, 1.0, 0.2]
    assert "lighting" not in image_of(kind_raw())


def test_a_light_volume_adds_the_light_pass_to_every_technique() -> None:
    for technique in ("compute", "fragment", "slices"):
        image = image_of(kind_raw(), f"render.technique={technique}",
                         "lighting.direction=[0, 1, 0]", "lighting.light_volume=48")  # fmt: skip
        sources = image["shader"]["source"]
        assert isinstance(sources, list) and sources[-1].endswith("light_volume.comp.glsl")
        assert image["lighting"]["light_volume"] == 48
        assert image["shader"]["defines"]["VKVOL_FEATURE_LIGHT_VOLUME"] == "1"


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
        "defines": {"VKVOL_VOLUME_KIND": USER},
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
    volume = image_of(kind_raw("user"))["volume"]
    assert (volume["params"], volume["color"]) == ([], [1.0, 1.0, 1.0])
    params = [0.5, 1, 2, 3, 4, 5, 6, 7]
    volume = image_of(kind_raw("user"), f"volume.params={params}")["volume"]
    assert volume["params"] == [float(x) for x in params]


def test_include_map_only_for_user_volumes(tmp_path: Path) -> None:
    for name in ("fireball", "homogeneous-box"):
        job = job_dict(load_scene(SCENES / f"{name}.toml"), name, tmp_path)
        assert job["images"][0]["shader"]["include_map"] == {}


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
    scene = parse_scene(box_raw(), ORIGIN, [f"render.technique={technique}", "render.steps=300"])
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
    assert image["shader"]["defines"] == {"VKVOL_VOLUME_KIND": BOX}
