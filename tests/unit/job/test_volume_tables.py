"""The tables and volume keys of each kind's job: the explosion's ramp and shape, the flame's
baked profile and noise, a texture's staged file and ramp, the geometry's surfaces and staged
images; every file named relative to the job's folder."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from support.images import exr_of_size, write_exr
from support.jobs import (
    EXPLOSION,
    FLAME,
    STAGED_FILE,
    TEXTURE,
    VOLUME_DEFAULTS,
    job_dict,
)
from support.luts import lut_of
from support.paths import REPO_ROOT, SCENES
from support.scenes import (
    ORIGIN,
    TEXTURE_BOUNDS,
    TEXTURE_RAMP,
    box_raw,
    flame_raw,
    texture_raw,
)
from vkvol.bake import NOISE_SIZE, noise_texture
from vkvol.job.build import (
    TEXTURE_NAME,
    build_job,
    shader_defines,
)
from vkvol.job.stage import Stager
from vkvol.runner import RunnerNotFoundError
from vkvol.scene import (
    Explosion,
    Flame,
    load_scene,
    parse_scene,
)

SMOKE = SCENES / "smoke-texture.toml"
BOUNDS, RAMP = TEXTURE_BOUNDS, TEXTURE_RAMP


def write_profile(path: Path, rgba: np.ndarray) -> Path:
    return write_exr(path, rgba)


def with_geometry(geometry: dict[str, Any], **render: Any) -> dict[str, Any]:
    raw = box_raw()  # 32 x 16
    raw["geometry"] = geometry
    raw["render"].update(render)
    return raw


def test_explosion_job(tmp_path: Path) -> None:
    scene = load_scene(SCENES / "explosion.toml")
    volume = scene.volume
    assert isinstance(volume, Explosion)
    job = job_dict(scene, "explosion", tmp_path, root=REPO_ROOT)
    assert set(job) == {"version", "luts", "textures", "pictures", "images"}
    assert list(job["luts"]) == ["gradient"] and (job["textures"], job["pictures"]) == ({}, {})
    np.testing.assert_allclose(
        np.array(job["luts"]["gradient"]), lut_of(volume.gradient), rtol=0, atol=1e-12
    )
    (image,) = job["images"]
    assert image["shader"]["defines"] == {
        "VKVOL_VOLUME_KIND": EXPLOSION,
        "VKVOL_FEATURE_NOISE_EARLY_OUT": "1",
    }
    assert image["volume"] == {
        **VOLUME_DEFAULTS,
        "bounds_min": volume.bounds[0],
        "bounds_max": volume.bounds[1],
        "density": volume.density,
        "lut": "gradient",
        "noise_freq": volume.noise_freq,
        "noise_amp": volume.noise_amp,
        "octaves": volume.octaves,
        "time": volume.time,
        "time_scale": volume.time_scale,
        "explosion": {
            "start_radius": volume.start_radius, "final_radius": volume.final_radius,
            "expansion_time": volume.expansion_time, "thickness": volume.thickness,
            "cooling_time": volume.cooling_time, "fade_time": volume.fade_time,
        },
    }  # fmt: skip


def test_flame_job(tmp_path: Path) -> None:
    scene = load_scene(SCENES / "flame.toml")
    volume = scene.volume
    assert isinstance(volume, Flame) and volume.profile is None
    assets = tmp_path / "assets"
    job = job_dict(scene, "flame", tmp_path, root=REPO_ROOT, assets_dir=assets)
    assert set(job) == {"version", "luts", "pictures", "textures", "images"}
    assert job["luts"] == {}, "no ramp: the profile"
    profile = Path(job["pictures"]["profile"])
    assert set(job["pictures"]) == {"profile"}
    # Inside the job's folder: named relative to it.
    assert not profile.is_absolute() and profile.parent == Path("assets")
    assert profile.name.startswith("profile-") and profile.suffix == ".exr"
    (noise,) = job["textures"].values()
    assert set(job["textures"]) == {"noise"}
    assert noise["dims"] == [64, 64, 64] and noise["type"] == "f32"
    assert Path(noise["path"]).parent == Path("assets")
    assert (tmp_path / noise["path"]).stat().st_size == 64**3 * 4
    (image,) = job["images"]
    assert image["shader"]["defines"] == {"VKVOL_VOLUME_KIND": FLAME}
    assert image["volume"] == {
        **VOLUME_DEFAULTS,
        "bounds_min": volume.bounds[0],
        "bounds_max": volume.bounds[1],
        "density": volume.density,
        "profile": "profile",
        "noise_texture": "noise",
        "noise_freq": volume.noise_freq,
        "noise_amp": volume.noise_amp,
        "octaves": volume.octaves,
        "time": volume.time,
        "time_scale": volume.time_scale,
    }
    assert sorted(p.name for p in assets.iterdir()) == sorted(
        ["bake.json", profile.name, Path(noise["path"]).name]
    )


def test_a_flame_with_its_own_profile_bakes_only_the_noise(tmp_path: Path) -> None:
    mine = write_profile(tmp_path / "mine.exr", np.ones((8, 4, 4)))
    scene = parse_scene(flame_raw(profile=str(mine), noise_cells=2), ORIGIN)
    job_dir = tmp_path / "job"
    job = job_dict(scene, "x", job_dir, root=REPO_ROOT, assets_dir=job_dir / "assets")
    # The user's own profile, outside the job's folder: staged into it.
    assert set(job["pictures"]) == {"profile"}
    assert STAGED_FILE.fullmatch(job["pictures"]["profile"]), job["pictures"]
    assert job["pictures"]["profile"].endswith("/mine.exr")
    assert (job_dir / job["pictures"]["profile"]).read_bytes() == mine.read_bytes()
    (asset,) = [p for p in (job_dir / "assets").iterdir() if p.suffix == ".raw"]
    assert job["textures"]["noise"]["path"] == f"assets/{asset.name}"
    data = np.fromfile(asset, dtype="<f4").reshape(64, 64, 64)
    np.testing.assert_array_equal(data, noise_texture(NOISE_SIZE, 2))
    assert not list((job_dir / "assets").glob("profile-*"))


def test_a_flame_job_needs_an_assets_folder(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="assets_dir"):
        build_job(parse_scene(flame_raw()), "x", Stager(tmp_path), root=REPO_ROOT)


def test_smoke_scene_job(tmp_path: Path) -> None:
    scene = load_scene(SMOKE)
    job = job_dict(scene, "smoke-texture", tmp_path, root=REPO_ROOT)
    assert set(job) == {"version", "luts", "textures", "pictures", "images"}
    assert (job["luts"], job["pictures"]) == ({}, {}), "no LUT without a ramp"
    assert TEXTURE_NAME == "volume"
    staged = job["textures"]["volume"]["path"]
    assert STAGED_FILE.fullmatch(staged) and staged.endswith("/smoke64.raw"), staged
    assert (tmp_path / staged).read_bytes() == (SCENES / "data" / "smoke64.raw").read_bytes()
    assert job["textures"] == {
        "volume": {"path": staged, "dims": [64, 64, 64], "type": "u8", "channels": 1}
    }
    (image,) = job["images"]
    assert image["volume"] == {
        **VOLUME_DEFAULTS,
        "bounds_min": [-1.0, -1.0, -1.0],
        "bounds_max": [1.0, 1.0, 1.0],
        "density": scene.volume.density,
        "texture": "volume",
        "color": [0.0, 0.0, 0.0],
    }
    assert image["shader"]["defines"] == {
        "VKVOL_VOLUME_KIND": TEXTURE,
        "VKVOL_FEATURE_LIGHTING": "1",
        "VKVOL_FEATURE_SHADOWS": "1",
    }
    assert image["lighting"]["shadow_steps"] == 24
    assert (image["lighting"]["ambient"], image["lighting"]["albedo"]) == (0.15, 0.9)
    assert image["render"]["mode"] == "emission-absorption"
    assert json.loads(json.dumps(job, allow_nan=False)) == job


def test_ramp_job(volume_files: Path, tmp_path: Path) -> None:
    scene = parse_scene(texture_raw(ramp=RAMP), ORIGIN, base_dir=volume_files)
    job = job_dict(scene, "t", tmp_path, root=REPO_ROOT)
    assert list(job) == ["version", "luts", "textures", "pictures", "images"]
    np.testing.assert_allclose(np.array(job["luts"]["ramp"]), lut_of(RAMP), rtol=0, atol=1e-12)
    assert len(job["luts"]["ramp"]) == 256
    (image,) = job["images"]
    # The ramp gives the colour: volume.color stays at its default, unread.
    assert image["volume"] == {
        **VOLUME_DEFAULTS,
        "bounds_min": BOUNDS[0],
        "bounds_max": BOUNDS[1],
        "density": 3.0,
        "lut": "ramp",
        "texture": "volume",
    }
    assert image["shader"]["defines"] == {"VKVOL_VOLUME_KIND": TEXTURE, "VKVOL_TEXTURE_RAMP": "1"}
    assert shader_defines(scene) == image["shader"]["defines"]


def test_default_colour_without_ramp(volume_files: Path, tmp_path: Path) -> None:
    job = job_dict(parse_scene(texture_raw(), ORIGIN, base_dir=volume_files), "t", tmp_path)
    assert job["images"][0]["volume"]["color"] == [1.0, 1.0, 1.0]
    assert job["images"][0]["shader"]["defines"] == {"VKVOL_VOLUME_KIND": TEXTURE}


def test_tiff_job_has_only_the_path(volume_files: Path, tmp_path: Path) -> None:
    scene = parse_scene(texture_raw("v.tif", bounds=BOUNDS), ORIGIN, base_dir=volume_files)
    job = job_dict(scene, "t", tmp_path, root=REPO_ROOT)
    staged = job["textures"]["volume"]["path"]
    assert STAGED_FILE.fullmatch(staged) and staged.endswith("/v.tif"), staged
    assert (tmp_path / staged).read_bytes() == (volume_files / "v.tif").read_bytes()
    assert job["textures"] == {"volume": {"path": staged, "channels": 1}}


def test_explicit_vdb_bounds_need_no_runner(volume_files: Path, tmp_path: Path) -> None:
    scene = parse_scene(texture_raw("v.vdb", bounds=BOUNDS), ORIGIN, base_dir=volume_files)
    job = job_dict(scene, "t", tmp_path, root=REPO_ROOT, runner=volume_files / "no-such-runner")
    assert job["images"][0]["volume"]["bounds_max"] == BOUNDS[1]


def test_vdb_bounds_without_a_runner(
    volume_files: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("VKVOL_RUNNER", str(volume_files / "no-such-runner"))
    scene = parse_scene(texture_raw("v.vdb"), ORIGIN, base_dir=volume_files)
    with pytest.raises(RunnerNotFoundError, match=r"volume\.file = .*v\.vdb.*need the runner"):
        build_job(scene, "t", Stager(tmp_path), root=REPO_ROOT)


def test_geometry_job_keys(tmp_path: Path) -> None:
    depth = exr_of_size(tmp_path / "depth.exr", 32, 16)
    back = exr_of_size(tmp_path / "back.exr", 32, 16)
    raw = with_geometry(
        {
            "planes": [[0, 2, 0, 0.5]],
            "boxes": [[[0, 0, 0], [1, 1, 1]]],
            "depth_image": "depth.exr",
            "background_image": "back.exr",
        }
    )
    job_dir = tmp_path / "job"
    (image,) = job_dict(parse_scene(raw, ORIGIN, base_dir=tmp_path), "x", job_dir, root=REPO_ROOT)[
        "images"
    ]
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
    (image,) = job_dict(parse_scene(box_raw()), "x", tmp_path, root=REPO_ROOT)["images"]
    assert not {"surfaces", "depth_image", "background_image"} & set(image)
    (image,) = job_dict(parse_scene(with_geometry({})), "x", tmp_path, root=REPO_ROOT)["images"]
    assert not {"surfaces", "depth_image", "background_image"} & set(image)
    boxed = parse_scene(with_geometry({"boxes": [[[0, 0, 0], [1, 1, 1]]]}))
    (image,) = job_dict(boxed, "x", tmp_path)["images"]
    assert image["surfaces"] == {"planes": [], "boxes": [[[0.0] * 3, [1.0] * 3]]}
    assert not {"depth_image", "background_image"} & set(image)
