"""The 3D-texture volume kind: its scene schema (keys, `.raw` requirements, bounds rules, errors
naming the key) and its job (defines, `textures`, the ramp's LUT, an OpenVDB file's bounds)."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tifffile
from support import REPO_ROOT, SCENES, STAGED_FILE, VOLUME_DEFAULTS, job_dict, run_cli
from vkvol.job.build import TEXTURE_NAME, build_job, shader_defines
from vkvol.job.stage import Stager
from vkvol.lut import bake_gradient
from vkvol.runner import RunnerNotFoundError
from vkvol.scene import SceneError, TextureVolume, load_scene, parse_scene

ORIGIN = "scenes/t.toml"
SYSTEM_PYTHON = "/usr/bin/python3"  # python3-openvdb imports under Debian's Python only
SMOKE = SCENES / "smoke-texture.toml"
RAMP = [[0.0, 0.0, 0.0, 0.0, 0.0], [0.5, 1.0, 0.5, 0.1, 0.5], [1.0, 1.0, 1.0, 1.0, 1.0]]
BOUNDS = [[-1.0, -1.0, -1.0], [1.0, 1.0, 1.0]]


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder with a small volume of every kind the runner reads (a VDB, a TIFF, a raw)."""
    folder = tmp_path_factory.mktemp("volumes")
    np.arange(4 * 3 * 2, dtype=np.uint8).tofile(folder / "v.raw")
    tifffile.imwrite(folder / "v.tif", np.ones((2, 3, 4), np.float32), photometric="minisblack")
    writer = REPO_ROOT / "tests" / "tools" / "write_fog_sphere_vdb.py"
    subprocess.run([SYSTEM_PYTHON, str(writer), str(folder / "v.vdb"), "16", "0.8"], check=True)
    (folder / "broken.vdb").write_bytes(b"not an OpenVDB file")
    (folder / "folder.raw").mkdir()
    return folder


def texture_raw(file: str = "v.raw", **volume: Any) -> dict[str, Any]:
    entry: dict[str, Any] = {"kind": "texture", "file": file, "density": 3}
    if file.lower().endswith(".raw"):
        entry.update(dims=[4, 3, 2], type="u8", bounds=BOUNDS)
    entry.update(volume)
    return {
        "camera": {"eye": [0, 0, 4], "target": [0, 0, 0], "fov_y_deg": 40},
        "image": {"width": 8, "height": 8},
        "volume": {k: v for k, v in entry.items() if v is not None},
    }


def parse(raw: dict[str, Any], base: Path, *overrides: str) -> TextureVolume:
    volume = parse_scene(raw, ORIGIN, overrides, base_dir=base).volume
    assert isinstance(volume, TextureVolume)
    return volume


def problems(raw: dict[str, Any], base: Path, *overrides: str) -> list[str]:
    with pytest.raises(SceneError) as caught:
        parse_scene(raw, ORIGIN, overrides, base_dir=base)
    for line in caught.value.problems:
        assert line.startswith(f"{ORIGIN}: "), line
        assert "\n" not in line and "pydantic" not in line, line
    return caught.value.problems


# ---------------------------------------------------------------------------------------------
# Schema


def test_raw_volume_accepted_and_resolved(files: Path) -> None:
    volume = parse(texture_raw(), files)
    assert volume.file == (files / "v.raw").resolve() and volume.file.is_absolute()
    assert (volume.dims, volume.type, volume.bounds) == ([4, 3, 2], "u8", BOUNDS)
    assert volume.density == 3.0 and isinstance(volume.density, float)
    assert (volume.ramp, volume.color, volume.emission) == (None, None, [1.0, 1.0, 1.0])


def test_shipped_smoke_scene_loads() -> None:
    volume = load_scene(SMOKE).volume
    assert isinstance(volume, TextureVolume)
    assert volume.file == (SCENES / "data" / "smoke64.raw").resolve()
    assert volume.file.stat().st_size == 64**3, "64^3 u8 voxels"
    assert (volume.dims, volume.type) == ([64, 64, 64], "u8")


@pytest.mark.parametrize("file", ["v.tif", "v.vdb"])
def test_other_files_take_neither_dims_nor_type(files: Path, file: str) -> None:
    suffix = Path(file).suffix
    bounds = BOUNDS if suffix == ".tif" else None
    raw = texture_raw(file, dims=[4, 3, 2], type="f32", bounds=bounds)
    assert problems(raw, files) == [
        f"{ORIGIN}: volume.dims = [4, 3, 2]: only for a .raw file (a {suffix} file has its own)",
        f'{ORIGIN}: volume.type = "f32": only for a .raw file (a {suffix} file has its own)',
    ]


def test_raw_needs_dims_type_and_bounds(files: Path) -> None:
    raw = texture_raw()
    for key in ("dims", "type", "bounds"):
        del raw["volume"][key]
    assert problems(raw, files) == [
        f"{ORIGIN}: volume.dims: missing (required for a .raw file)",
        f"{ORIGIN}: volume.type: missing (required for a .raw file)",
        f"{ORIGIN}: volume.bounds: missing (required for a .raw file, which has no world bounds)",
    ]


def test_bounds_rules(files: Path) -> None:
    assert problems(texture_raw("v.tif"), files) == [
        f"{ORIGIN}: volume.bounds: missing (required for a .tif file, which has no world bounds)"
    ]
    assert parse(texture_raw("v.tif", bounds=BOUNDS), files).bounds == BOUNDS
    # An OpenVDB file knows its world bounds; explicit ones win.
    assert parse(texture_raw("v.vdb"), files).bounds is None
    assert parse(texture_raw("v.vdb", bounds=BOUNDS), files).bounds == BOUNDS
    line = problems(texture_raw("v.vdb", bounds=[[0, 0, 0], [1, 0, 1]]), files)
    assert line == [f"{ORIGIN}: volume.bounds = [[0, 0, 0], [1, 0, 1]]: min must be < max on "
                    "every axis (y: 0.0 >= 0.0)"]  # fmt: skip


@pytest.mark.parametrize(
    ("file", "message"),
    [
        ("absent.raw", "file not found: {base}/absent.raw"),
        ("folder.raw", "not a file: {base}/folder.raw"),
        ("notes.txt", "must be a .vdb, .tif, .tiff or .raw file"),
        ("v.dat", "must be a .vdb, .tif, .tiff or .raw file"),
    ],
)
def test_bad_files_name_volume_file(files: Path, file: str, message: str) -> None:
    raw = texture_raw("v.vdb")
    raw["volume"]["file"] = file
    expected = message.format(base=files.resolve())
    assert problems(raw, files) == [f'{ORIGIN}: volume.file = "{file}": {expected}']


def test_suffix_case_does_not_matter(files: Path) -> None:
    (files / "V.RAW").write_bytes((files / "v.raw").read_bytes())
    assert parse(texture_raw("V.RAW"), files).file == (files / "V.RAW").resolve()
    line = problems(texture_raw("V.RAW", dims=None), files)
    assert line == [f"{ORIGIN}: volume.dims: missing (required for a .raw file)"]


def test_file_is_required(files: Path) -> None:
    raw = texture_raw("v.vdb")
    del raw["volume"]["file"]
    assert problems(raw, files) == [f"{ORIGIN}: volume.file: missing (required)"]


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("density", -1, "must be >= 0"),
        ("dims", [4, 3], "needs at least 3 items, has 2"),
        ("dims", "4x3x2", "must be an array"),
        ("dims[1]", 0, "must be >= 1"),
        ("dims[0]", 2.0, "must be an integer"),
        ("type", "u32", 'must be "u8", "u16" or "f32"'),
        ("color", [1, -1, 0], "every component must be >= 0"),
        ("ramp", [[0, 1, 1, 1, 1]], "needs at least 2 items, has 1"),
    ],
)
def test_bad_values_name_their_key(files: Path, key: str, value: Any, message: str) -> None:
    raw = texture_raw()
    name, _, index = key.partition("[")
    if index:
        raw["volume"][name][int(index[:-1])] = value
    else:
        raw["volume"][name] = value
    (line,) = problems(raw, files)
    assert line.startswith(f"{ORIGIN}: volume.{key} = "), line
    assert line.endswith(f": {message}"), line


def test_ramp_is_checked_like_the_fireball_gradient(files: Path) -> None:
    raw = texture_raw(ramp=[[0, 0, 0, 0, 0], [0, 1, 1, 1, 1]])
    assert problems(raw, files) == [
        f"{ORIGIN}: volume.ramp = [[0, 0, 0, 0, 0], [0, 1, 1, 1, 1]]: stop 1: pos 0.0 does not "
        "increase strictly"
    ]
    assert parse(texture_raw(ramp=RAMP), files).ramp == RAMP


def test_color_and_ramp_conflict(files: Path) -> None:
    assert problems(texture_raw(ramp=RAMP, color=[1, 0, 0]), files) == [
        f"{ORIGIN}: volume.color = [1, 0, 0]: not with volume.ramp, which gives the colour"
    ]


def test_texture_rejects_keys_of_other_kinds(files: Path) -> None:
    assert problems(texture_raw(noise_freq=2.0, source="x.glsl"), files) == [
        f"{ORIGIN}: volume.noise_freq: unknown key",
        f"{ORIGIN}: volume.source: unknown key",
    ]


def test_set_file_is_relative_to_the_scene_folder(tmp_path: Path, files: Path) -> None:
    scene = tmp_path / "s.toml"
    scene.write_text(SMOKE.read_text().replace("data/smoke64.raw", str(files / "v.raw")))
    volume = load_scene(scene).volume
    assert isinstance(volume, TextureVolume) and volume.file == files / "v.raw"
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "w.vdb").write_bytes(b"")
    with pytest.raises(SceneError) as caught:
        load_scene(scene, ['volume.file="sub/w.vdb"'])
    assert caught.value.problems == [
        f"{scene}: volume.dims = [64, 64, 64]: only for a .raw file (a .vdb file has its own)",
        f'{scene}: volume.type = "u8": only for a .raw file (a .vdb file has its own)',
    ]
    with pytest.raises(SceneError) as caught:
        load_scene(scene, ["volume.file=nope.raw"])
    assert caught.value.problems == [
        f'{scene}: volume.file = "nope.raw": file not found: {tmp_path.resolve() / "nope.raw"} '
        "(from --set)"
    ]


def test_dump_round_trips(files: Path) -> None:
    raw = texture_raw(ramp=RAMP)
    dumped = parse_scene(raw, ORIGIN, base_dir=files).model_dump(mode="json", exclude_none=True)
    assert dumped["volume"]["file"] == str((files / "v.raw").resolve())
    assert "color" not in dumped["volume"]
    assert parse_scene(dumped, ORIGIN, base_dir="/nonexistent") == parse_scene(
        raw, ORIGIN, base_dir=files
    )


# ---------------------------------------------------------------------------------------------
# Job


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
        "VKVOL_VOLUME_KIND": "4",
        "VKVOL_FEATURE_LIGHTING": "1",
        "VKVOL_FEATURE_SHADOWS": "1",
    }
    assert image["lighting"]["shadow_steps"] == 24
    assert (image["lighting"]["ambient"], image["lighting"]["albedo"]) == (0.15, 0.9)
    assert image["render"]["mode"] == "emission-absorption"
    assert json.loads(json.dumps(job, allow_nan=False)) == job


def test_ramp_job(files: Path, tmp_path: Path) -> None:
    scene = parse_scene(texture_raw(ramp=RAMP), ORIGIN, base_dir=files)
    job = job_dict(scene, "t", tmp_path, root=REPO_ROOT)
    assert list(job) == ["version", "luts", "textures", "pictures", "images"]
    np.testing.assert_array_equal(np.array(job["luts"]["ramp"]), bake_gradient(RAMP))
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
    assert image["shader"]["defines"] == {"VKVOL_VOLUME_KIND": "4", "VKVOL_TEXTURE_RAMP": "1"}
    assert shader_defines(scene) == image["shader"]["defines"]


def test_default_colour_without_ramp(files: Path, tmp_path: Path) -> None:
    job = job_dict(parse_scene(texture_raw(), ORIGIN, base_dir=files), "t", tmp_path)
    assert job["images"][0]["volume"]["color"] == [1.0, 1.0, 1.0]
    assert job["images"][0]["shader"]["defines"] == {"VKVOL_VOLUME_KIND": "4"}


def test_tiff_job_has_only_the_path(files: Path, tmp_path: Path) -> None:
    scene = parse_scene(texture_raw("v.tif", bounds=BOUNDS), ORIGIN, base_dir=files)
    job = job_dict(scene, "t", tmp_path, root=REPO_ROOT)
    staged = job["textures"]["volume"]["path"]
    assert STAGED_FILE.fullmatch(staged) and staged.endswith("/v.tif"), staged
    assert (tmp_path / staged).read_bytes() == (files / "v.tif").read_bytes()
    assert job["textures"] == {"volume": {"path": staged, "channels": 1}}


def test_vdb_bounds_come_from_the_runner(runner: Path, files: Path, tmp_path: Path) -> None:
    info = subprocess.run(
        [str(runner), "volume-info", str(files / "v.vdb")], capture_output=True, text=True
    )
    expected = json.loads(info.stdout)["world_bounds"]
    scene = parse_scene(texture_raw("v.vdb"), ORIGIN, base_dir=files)
    (image,) = job_dict(scene, "t", tmp_path, root=REPO_ROOT, runner=runner)["images"]
    assert [image["volume"]["bounds_min"], image["volume"]["bounds_max"]] == expected
    assert "bounds" not in image["metadata"]["volume"], "metadata is the scene as written"


def test_explicit_vdb_bounds_need_no_runner(files: Path, tmp_path: Path) -> None:
    scene = parse_scene(texture_raw("v.vdb", bounds=BOUNDS), ORIGIN, base_dir=files)
    job = job_dict(scene, "t", tmp_path, root=REPO_ROOT, runner=files / "no-such-runner")
    assert job["images"][0]["volume"]["bounds_max"] == BOUNDS[1]


def test_unreadable_vdb_names_volume_file(runner: Path, files: Path, tmp_path: Path) -> None:
    scene = parse_scene(texture_raw("broken.vdb"), ORIGIN, base_dir=files)
    with pytest.raises(SceneError) as caught:
        build_job(scene, "t", Stager(tmp_path), root=REPO_ROOT, origin=ORIGIN, runner=runner)
    (line,) = caught.value.problems
    path = (files / "broken.vdb").resolve()
    assert line.startswith(f'{ORIGIN}: volume.file = "{path}": cannot read its world bounds: ')
    assert "broken.vdb" in line.split("world bounds: ")[1], line


def test_vdb_bounds_without_a_runner(
    files: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("VKVOL_RUNNER", str(files / "no-such-runner"))
    scene = parse_scene(texture_raw("v.vdb"), ORIGIN, base_dir=files)
    with pytest.raises(RunnerNotFoundError, match=r"volume\.file = .*v\.vdb.*need the runner"):
        build_job(scene, "t", Stager(tmp_path), root=REPO_ROOT)


def test_cli_render_of_an_unreadable_vdb(runner: Path, files: Path, tmp_path: Path) -> None:
    scene = tmp_path / "broken.toml"
    scene.write_text(
        SMOKE.read_text()
        .replace('"data/smoke64.raw"', json.dumps(str(files / "broken.vdb")))
        .replace("dims = [64, 64, 64]\n", "")
        .replace('type = "u8"\n', "")
        .replace("bounds = [[-1.0, -1.0, -1.0], [1.0, 1.0, 1.0]]\n", "")
    )
    done = run_cli("render", scene, "--out", tmp_path / "out", runner=runner)
    assert done.returncode == 2, done.describe()
    assert f"vkvol: error: {scene}: volume.file = " in done.stderr, done.stderr
    assert not (tmp_path / "out").exists(), "nothing is written for a bad scene"
