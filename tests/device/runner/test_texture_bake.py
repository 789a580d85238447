"""A texture volume's bake (`vkvol.bake` with the runner converting the file's voxels to f32 as
it reads them): the voxels, gradients and max grid are content addressed (same inputs, same
names, nothing rewritten; each input changes only its assets), `bake.json` describes each file,
u8 voxels read as the runner reads them, an OpenVDB grid with its world bounds, a 128^3 volume in
seconds, and a scene's baked features named by its job."""

from __future__ import annotations

import json
import re
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from support.jobs import job_dict
from support.luts import lut_of
from support.paths import SCENES
from support.runner import run_runner
from support.volumes import write_fog_sphere_vdb
from vkvol.bake import (
    MANIFEST_NAME,
    BakeResult,
    asset_file_name,
    bake_scene,
    gradients,
    max_grid,
)
from vkvol.job.build import GRADIENTS_NAME, SKIP_GRID_NAME, shader_defines
from vkvol.scene import (
    load_scene,
    parse_scene,
)

SMOKE = SCENES / "smoke-texture.toml"
ASSET_NAME = re.compile(r"(ramp|volume|gradient|maxgrid|noise)-[0-9a-f]{16}\.raw")


def texture_scene(tmp_path: Path, values: np.ndarray, **volume: Any) -> Any:
    raw = tmp_path / "v.raw"
    values.astype("<f4").tofile(raw)
    entry = {
        "kind": "texture",
        "file": str(raw),
        "dims": list(values.shape[::-1]),
        "type": "f32",
        "bounds": [[-1, -1, -1], [1, 1, 1]],
        "density": 2.0,
        **volume,
    }
    return parse_scene(
        {
            "camera": {"eye": [0, 0, 4], "target": [0, 0, 0], "fov_y_deg": 40},
            "image": {"width": 8, "height": 8},
            "volume": entry,
        }
    )


def snapshot(folder: Path) -> dict[str, int]:
    return {p.name: p.stat().st_mtime_ns for p in folder.iterdir()}


def files_of(result: BakeResult) -> dict[str, str]:
    return {asset.kind: asset.file for asset in result.assets}


def test_bake_is_content_addressed(runner: Path, tmp_path: Path) -> None:
    values = np.random.default_rng(0).random((12, 10, 9), dtype=np.float32)
    ramp = [[0, 0, 0, 0, 0], [1, 1, 0.5, 0.25, 1]]
    out = tmp_path / "out"
    first = bake_scene(texture_scene(tmp_path, values, ramp=ramp), out, runner=runner)
    assert [a.kind for a in first.assets] == ["ramp", "volume", "gradient", "maxgrid"]
    assert not any(a.cached for a in first.assets) and first.manifest_written
    assert all(ASSET_NAME.fullmatch(a.file) for a in first.assets)
    for asset in first.assets:
        assert asset.file == asset_file_name(asset.kind, asset.digest)
    before = snapshot(out)
    assert sorted(before) == sorted([*files_of(first).values(), MANIFEST_NAME]), "no temporaries"
    time.sleep(0.01)

    again = bake_scene(texture_scene(tmp_path, values, ramp=ramp), out, runner=runner)
    assert files_of(again) == files_of(first)
    assert all(a.cached for a in again.assets) and not again.manifest_written
    assert snapshot(out) == before, "nothing rewritten"
    assert again.manifest == first.manifest

    # A render-time parameter (density) is no input of any asset.
    denser = bake_scene(texture_scene(tmp_path, values, ramp=ramp, density=9.0), out, runner=runner)
    assert files_of(denser) == files_of(first)
    # Other bounds: other gradients (world units), the same voxels and max grid.
    wider = bake_scene(
        texture_scene(tmp_path, values, ramp=ramp, bounds=[[-2, -1, -1], [2, 1, 1]]),
        out,
        runner=runner,
    )
    changed = {k for k in files_of(first) if files_of(wider)[k] != files_of(first)[k]}
    assert changed == {"gradient"}
    # Other voxels: everything but the ramp; another ramp: only the ramp.
    other = bake_scene(texture_scene(tmp_path, values * 0.5, ramp=ramp), out, runner=runner)
    changed = {k for k in files_of(first) if files_of(other)[k] != files_of(first)[k]}
    assert changed == {"volume", "gradient", "maxgrid"}
    recoloured = bake_scene(
        texture_scene(tmp_path, values, ramp=[[0, 0, 0, 0, 0], [1, 1, 1, 1, 1]]), out, runner=runner
    )
    changed = {k for k in files_of(first) if files_of(recoloured)[k] != files_of(first)[k]}
    assert changed == {"ramp"}


def test_baked_assets_hold_what_bake_json_says(runner: Path, tmp_path: Path) -> None:
    values = np.random.default_rng(1).random((12, 10, 9), dtype=np.float32)
    ramp = [[0, 0, 0, 0, 0], [0.5, 2, 1, 0, 0.5], [1, 1, 1, 1, 1]]
    scene = texture_scene(tmp_path, values, ramp=ramp)
    out = tmp_path / "out"
    result = bake_scene(scene, out, runner=runner)
    manifest = json.loads((out / MANIFEST_NAME).read_text())["scenes"][result.key]
    assert manifest == result.manifest
    entries = {entry["kind"]: entry for entry in manifest["assets"]}

    def load(kind: str) -> np.ndarray:
        entry = entries[kind]
        assert entry["dtype"] == "f32" and ASSET_NAME.fullmatch(entry["file"])
        data = np.fromfile(out / entry["file"], dtype="<f4")
        shape = [*entry["dims"][::-1], entry["channels"]]
        return data.reshape(shape)

    np.testing.assert_array_equal(load("ramp")[..., :], lut_of(ramp).astype(np.float32))
    assert entries["ramp"]["dims"] == [256] and entries["ramp"]["from"]["stops"] == ramp
    np.testing.assert_array_equal(load("volume")[..., 0], values)
    assert entries["volume"]["dims"] == [9, 10, 12]
    assert entries["volume"]["voxel_size"] == [2 / 9, 2 / 10, 2 / 12]
    assert entries["volume"]["from"]["file"] == str(tmp_path / "v.raw")
    np.testing.assert_array_equal(load("gradient"), gradients(values, [2 / 9, 2 / 10, 2 / 12]))
    assert entries["gradient"]["from"]["volume"] == entries["volume"]["file"]
    np.testing.assert_array_equal(load("maxgrid")[..., 0], max_grid(values))
    assert entries["maxgrid"]["dims"] == [2, 2, 2]
    assert (entries["maxgrid"]["from"]["block"], entries["maxgrid"]["from"]["apron"]) == (8, 1)
    for entry in manifest["assets"]:
        assert entry["inputs_sha256"].startswith(entry["file"].split("-")[1][:16])


def test_u8_voxels_are_baked_as_the_runner_reads_them(runner: Path, tmp_path: Path) -> None:
    result = bake_scene(load_scene(SMOKE), tmp_path, runner=runner)
    volume = next(a for a in result.assets if a.kind == "volume")
    baked = np.fromfile(tmp_path / volume.file, dtype="<f4")
    source = np.fromfile(SCENES / "data" / "smoke64.raw", dtype=np.uint8)
    np.testing.assert_allclose(baked, source / 255.0, rtol=0, atol=1e-7)


def test_openvdb_volumes_bake_with_their_world_bounds(runner: Path, tmp_path: Path) -> None:
    vdb = tmp_path / "sphere.vdb"
    write_fog_sphere_vdb(vdb, 16, 0.8)
    described = run_runner("volume-info", vdb, runner=runner)
    assert described.returncode == 0, described.describe()
    info = json.loads(described.stdout)
    scene = parse_scene(
        {
            "camera": {"eye": [0, 0, 4], "target": [0, 0, 0], "fov_y_deg": 40},
            "image": {"width": 8, "height": 8},
            "volume": {"kind": "texture", "file": str(vdb), "density": 1.0},
        }
    )
    result = bake_scene(scene, tmp_path / "out", runner=runner)
    volume, gradient, _ = (asset.entry for asset in result.assets)
    assert volume["dims"] == info["dims"] and volume["bounds"] == info["world_bounds"]
    assert volume["from"]["description"] == "openvdb grid density"
    size = np.subtract(info["world_bounds"][1], info["world_bounds"][0]) / info["dims"]
    np.testing.assert_allclose(gradient["from"]["voxel_size"], size, rtol=1e-15)
    voxels = np.fromfile(tmp_path / "out" / volume["file"], dtype="<f4")
    assert voxels.size == np.prod(info["dims"]) and 0.0 <= voxels.min() < voxels.max() <= 1.0


def test_a_128_cube_bakes_in_a_few_seconds(runner: Path, tmp_path: Path) -> None:
    values = np.random.default_rng(2).random((128, 128, 128), dtype=np.float32)
    scene = texture_scene(tmp_path, values)
    start = time.perf_counter()
    result = bake_scene(scene, tmp_path / "out", runner=runner, noise=True)
    elapsed = time.perf_counter() - start
    assert [a.kind for a in result.assets] == ["volume", "gradient", "maxgrid", "noise"]
    assert (tmp_path / "out" / result.assets[1].file).stat().st_size == 128**3 * 12
    assert elapsed < 10.0, f"{elapsed:.2f} s"  # about 1.5 s on 2 cores


def test_a_scenes_baked_features_are_named_by_its_job(runner: Path, tmp_path: Path) -> None:
    scene = load_scene(SMOKE, ["volume.empty_space_skipping=true", "volume.gradients=true"])
    defines = shader_defines(scene)
    assert defines["VKVOL_FEATURE_EMPTY_SPACE_SKIP"] == "1"
    assert defines["VKVOL_FEATURE_GRADIENTS"] == "1"
    job = job_dict(scene, "smoke", tmp_path, assets_dir=tmp_path, runner=runner)
    grid, gradients = job["textures"][SKIP_GRID_NAME], job["textures"][GRADIENTS_NAME]
    assert grid["dims"] == [8, 8, 8]  # 64^3 voxels in 8^3 blocks
    assert gradients["dims"] == [64, 64, 64] and gradients["channels"] == 3
    assert (tmp_path / gradients["path"]).stat().st_size == 64**3 * 12
    assert job["images"][0]["volume"]["skip_grid"] == SKIP_GRID_NAME
    assert job["images"][0]["volume"]["gradients"] == GRADIENTS_NAME
    plain = job_dict(load_scene(SMOKE), "smoke", tmp_path, assets_dir=tmp_path, runner=runner)
    assert set(plain["textures"]) == {"volume"}
    assert "VKVOL_FEATURE_EMPTY_SPACE_SKIP" not in shader_defines(load_scene(SMOKE))


def test_build_job_bakes_with_the_runner_it_is_given(
    runner: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """`build_job(runner=...)` is the runner a job's bake uses too, not only its bounds: with
    no runner to be found otherwise, the one given still bakes the max grid."""
    monkeypatch.setenv("VKVOL_RUNNER", str(tmp_path / "no-such-runner"))
    scene = load_scene(SMOKE, ["volume.empty_space_skipping=true"])
    job = job_dict(scene, "smoke", tmp_path, assets_dir=tmp_path / "assets", runner=runner)
    assert job["textures"][SKIP_GRID_NAME]["dims"] == [8, 8, 8]
