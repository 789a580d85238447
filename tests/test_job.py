"""The job file the pipeline writes, checked against docs/job-format.md (version 1)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from support import REPO_ROOT, SCENES
from vkvol.job import VOLUME_KIND_DEFINES, build_job, repo_root, write_job
from vkvol.lut import bake_gradient
from vkvol.scene import VOLUME_KINDS, SceneError, load_scene

IMAGE_KEYS = {"name", "shader", "width", "height", "camera", "volume", "render", "params"}


def test_repo_root_is_the_checkout(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("VKVOL_ROOT", raising=False)
    assert repo_root() == REPO_ROOT
    assert (repo_root() / "shaders" / "techniques" / "march.comp.glsl").is_file()


def test_repo_root_override(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("VKVOL_ROOT", str(tmp_path))
    assert repo_root() == tmp_path.resolve()
    job = build_job(load_scene(SCENES / "fireball.toml"), "fireball")
    shader = job["images"][0]["shader"]
    assert shader["source"] == str(tmp_path / "shaders" / "techniques" / "march.comp.glsl")
    assert shader["include_dirs"] == [
        str(tmp_path / "shaders" / "include"),
        str(tmp_path / "shaders"),
    ]


def test_homogeneous_box_job() -> None:
    scene = load_scene(SCENES / "homogeneous-box.toml")
    job = build_job(scene, "homogeneous-box", root=REPO_ROOT)
    assert set(job) == {"version", "images"}, "no LUT for the box"
    assert job["version"] == 1
    (image,) = job["images"]
    assert set(image) == IMAGE_KEYS
    assert image["name"] == "homogeneous-box"
    assert image["shader"] == {
        "source": str(REPO_ROOT / "shaders" / "techniques" / "march.comp.glsl"),
        "include_dirs": [str(REPO_ROOT / "shaders" / "include"), str(REPO_ROOT / "shaders")],
        "defines": {"VKVOL_VOLUME_KIND": "1"},
    }
    assert (image["width"], image["height"]) == (scene.image.width, scene.image.height)
    assert image["camera"] == {
        "eye": scene.camera.eye,
        "target": scene.camera.target,
        "up": scene.camera.up,
        "fov_y_deg": scene.camera.fov_y_deg,
    }
    assert image["volume"] == {
        "bounds_min": scene.volume.bounds[0],
        "bounds_max": scene.volume.bounds[1],
        "density": scene.volume.density,
        "color": [1.0, 1.0, 1.0],
    }
    assert image["render"] == {
        "steps": scene.render.steps,
        "mode": "absorption",
        "background": scene.render.background,
    }
    assert image["params"] == scene.model_dump(mode="json")


def test_fireball_job() -> None:
    scene = load_scene(SCENES / "fireball.toml")
    job = build_job(scene, "fireball", root=REPO_ROOT)
    assert set(job) == {"version", "luts", "images"}
    (image,) = job["images"]
    assert image["shader"]["defines"] == {"VKVOL_VOLUME_KIND": "2"}
    volume = image["volume"]
    assert set(volume) == {
        "bounds_min", "bounds_max", "density", "lut", "noise_freq", "noise_amp",
        "distance_scale", "octaves", "time", "time_scale",
    }  # fmt: skip
    assert volume["lut"] == "gradient"
    assert volume["octaves"] == scene.volume.octaves
    assert isinstance(volume["octaves"], int)
    assert volume["time_scale"] == scene.volume.time_scale
    lut = job["luts"]["gradient"]
    assert len(lut) == 256 and all(len(entry) == 4 for entry in lut)
    np.testing.assert_array_equal(np.array(lut), bake_gradient(scene.volume.gradient))
    assert image["params"]["volume"]["gradient"] == scene.volume.gradient


def test_job_is_plain_json() -> None:
    job = build_job(load_scene(SCENES / "fireball.toml"), "fireball")
    text = json.dumps(job, allow_nan=False)
    assert json.loads(text) == job


@pytest.mark.parametrize("name", ["my scene", "a/b", "", "fire*ball", "ünï"])
def test_image_name_must_be_a_plain_stem(name: str) -> None:
    with pytest.raises(SceneError, match="image name"):
        build_job(load_scene(SCENES / "fireball.toml"), name)


def test_write_job_is_atomic_and_replaces(tmp_path: Path) -> None:
    out = tmp_path / "new" / "dir"
    job = build_job(load_scene(SCENES / "homogeneous-box.toml"), "homogeneous-box")
    path = write_job(job, out)
    assert path == out / "job.json"
    assert json.loads(path.read_text()) == job
    job["images"][0]["width"] = 7
    write_job(job, out)
    assert json.loads(path.read_text())["images"][0]["width"] == 7
    assert sorted(p.name for p in out.iterdir()) == ["job.json"], "no temporary files left"


def test_write_job_leaves_nothing_on_failure(tmp_path: Path) -> None:
    with pytest.raises(ValueError):
        write_job({"version": 1, "bad": float("nan")}, tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_every_volume_kind_has_a_define() -> None:
    assert set(VOLUME_KIND_DEFINES) == set(VOLUME_KINDS)
