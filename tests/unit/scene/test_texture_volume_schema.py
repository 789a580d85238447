"""The 3D-texture volume kind in the scene schema: its keys, what a `.raw` file needs (dims,
type, bounds) and other files may not give, the bounds rules, the baked features' conflicts, and
errors naming the key."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

import pytest
from support.paths import SCENES
from support.scenes import (
    ORIGIN,
    assert_refused,
    problems,
    texture_raw,
)
from support.scenes import TEXTURE_BOUNDS as BOUNDS
from support.scenes import TEXTURE_RAMP as RAMP
from vkvol.scene import (
    SceneError,
    TextureVolume,
    load_scene,
    parse_scene,
)

SMOKE = SCENES / "smoke-texture.toml"


def parse_texture(raw: dict[str, Any], base: Path, *overrides: str) -> TextureVolume:
    volume = parse_scene(raw, ORIGIN, overrides, base_dir=base).volume
    assert isinstance(volume, TextureVolume)
    return volume


def test_raw_volume_accepted_and_resolved(volume_files: Path) -> None:
    volume = parse_texture(texture_raw(), volume_files)
    assert volume.file == (volume_files / "v.raw").resolve() and volume.file.is_absolute()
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
def test_other_files_take_neither_dims_nor_type(volume_files: Path, file: str) -> None:
    suffix = Path(file).suffix
    bounds = BOUNDS if suffix == ".tif" else None
    raw = texture_raw(file, dims=[4, 3, 2], type="f32", bounds=bounds)
    assert problems(raw, base=volume_files) == [
        f"{ORIGIN}: volume.dims = [4, 3, 2]: only for a .raw file (a {suffix} file has its own)",
        f'{ORIGIN}: volume.type = "f32": only for a .raw file (a {suffix} file has its own)',
    ]


def test_raw_needs_dims_type_and_bounds(volume_files: Path) -> None:
    raw = texture_raw()
    for key in ("dims", "type", "bounds"):
        del raw["volume"][key]
    assert problems(raw, base=volume_files) == [
        f"{ORIGIN}: volume.dims: missing (required for a .raw file)",
        f"{ORIGIN}: volume.type: missing (required for a .raw file)",
        f"{ORIGIN}: volume.bounds: missing (required for a .raw file, which has no world bounds)",
    ]


def test_bounds_rules(volume_files: Path) -> None:
    assert problems(texture_raw("v.tif"), base=volume_files) == [
        f"{ORIGIN}: volume.bounds: missing (required for a .tif file, which has no world bounds)"
    ]
    assert parse_texture(texture_raw("v.tif", bounds=BOUNDS), volume_files).bounds == BOUNDS
    # An OpenVDB file knows its world bounds; explicit ones win.
    assert parse_texture(texture_raw("v.vdb"), volume_files).bounds is None
    assert parse_texture(texture_raw("v.vdb", bounds=BOUNDS), volume_files).bounds == BOUNDS
    line = problems(texture_raw("v.vdb", bounds=[[0, 0, 0], [1, 0, 1]]), base=volume_files)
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
def test_bad_files_name_volume_file(volume_files: Path, file: str, message: str) -> None:
    raw = texture_raw("v.vdb")
    raw["volume"]["file"] = file
    expected = message.format(base=volume_files.resolve())
    assert problems(raw, base=volume_files) == [f'{ORIGIN}: volume.file = "{file}": {expected}']


def test_suffix_case_does_not_matter(volume_files: Path) -> None:
    (volume_files / "V.RAW").write_bytes((volume_files / "v.raw").read_bytes())
    assert (
        parse_texture(texture_raw("V.RAW"), volume_files).file == (volume_files / "V.RAW").resolve()
    )
    line = problems(texture_raw("V.RAW", dims=None), base=volume_files)
    assert line == [f"{ORIGIN}: volume.dims: missing (required for a .raw file)"]


def test_file_is_required(volume_files: Path) -> None:
    raw = texture_raw("v.vdb")
    del raw["volume"]["file"]
    assert problems(raw, base=volume_files) == [f"{ORIGIN}: volume.file: missing (required)"]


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
def test_bad_values_name_their_key(volume_files: Path, key: str, value: Any, message: str) -> None:
    raw = texture_raw()
    name, _, index = key.partition("[")
    if index:
        raw["volume"][name][int(index[:-1])] = value
    else:
        raw["volume"][name] = value
    assert_refused(raw, f"volume.{key}", message, base=volume_files)


def test_ramp_is_checked_like_the_fireball_gradient(volume_files: Path) -> None:
    raw = texture_raw(ramp=[[0, 0, 0, 0, 0], [0, 1, 1, 1, 1]])
    assert problems(raw, base=volume_files) == [
        f"{ORIGIN}: volume.ramp = [[0, 0, 0, 0, 0], [0, 1, 1, 1, 1]]: stop 1: pos 0.0 does not "
        "increase strictly"
    ]
    assert parse_texture(texture_raw(ramp=RAMP), volume_files).ramp == RAMP


def test_color_and_ramp_conflict(volume_files: Path) -> None:
    assert problems(texture_raw(ramp=RAMP, color=[1, 0, 0]), base=volume_files) == [
        f"{ORIGIN}: volume.color = [1, 0, 0]: not with volume.ramp, which gives the colour"
    ]


def test_texture_rejects_keys_of_other_kinds(volume_files: Path) -> None:
    assert problems(texture_raw(noise_freq=2.0, source="x.glsl"), base=volume_files) == [
        f"{ORIGIN}: volume.noise_freq: unknown key",
        f"{ORIGIN}: volume.source: unknown key",
    ]


def test_set_file_is_relative_to_the_scene_folder(tmp_path: Path, volume_files: Path) -> None:
    scene = tmp_path / "s.toml"
    scene.write_text(SMOKE.read_text().replace("data/smoke64.raw", str(volume_files / "v.raw")))
    volume = load_scene(scene).volume
    assert isinstance(volume, TextureVolume) and volume.file == volume_files / "v.raw"
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "w.vdb").write_bytes(b" BDV\0\0\0\0")  # OpenVDB's magic number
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


def test_dump_round_trips(volume_files: Path) -> None:
    raw = texture_raw(ramp=RAMP)
    dumped = parse_scene(raw, ORIGIN, base_dir=volume_files).model_dump(
        mode="json", exclude_none=True
    )
    assert dumped["volume"]["file"] == str((volume_files / "v.raw").resolve())
    assert "color" not in dumped["volume"]
    assert parse_scene(dumped, ORIGIN, base_dir="/nonexistent") == parse_scene(
        raw, ORIGIN, base_dir=volume_files
    )


@pytest.mark.parametrize(
    "overrides,message",
    [
        (
            ["volume.empty_space_skipping=true", 'render.technique="slices"'],
            'volume.empty_space_skipping = true: not with render.technique = "slices"',
        ),
        (
            ["volume.empty_space_skipping=true", 'render.compositing="classic"'],
            'volume.empty_space_skipping = true: not with render.compositing = "classic"',
        ),
        (
            ['render.step_mode="majorant"'],
            'render.step_mode = "majorant": reads the texture\'s max grid: set '
            "volume.empty_space_skipping = true",
        ),
        (
            ['render.step_mode="majorant"', 'render.technique="slices"'],
            'render.step_mode = "majorant": not with technique = "slices"',
        ),
        (
            ['render.step_mode="majorant"', "volume.empty_space_skipping=true",
             "render.optical_step=65"],
            "render.optical_step = 65",
        ),
    ],
)  # fmt: skip
def test_feature_conflicts_are_named(overrides: list[str], message: str) -> None:
    with pytest.raises(SceneError) as error:
        load_scene(SMOKE, overrides)
    assert message in str(error.value)


def test_gradients_need_lighting() -> None:
    raw = tomllib.loads(SMOKE.read_text())
    del raw["lighting"]
    with pytest.raises(SceneError) as error:
        parse_scene(raw, "unlit", ["volume.gradients=true"], base_dir=SMOKE.parent)
    assert "volume.gradients = true: shades the light: it needs a [lighting] table" in str(
        error.value
    )


@pytest.mark.parametrize(
    ("name", "content", "why"),
    [
        ("notes.vdb", b"a text file\n", "not an OpenVDB file (it does not begin with OpenVDB's "
         "magic number, 20 42 44 56 00 00 00 00)"),
        ("empty.vdb", b"", "is empty, not an OpenVDB file"),
        ("notes.tif", b"a text file\n", "not a TIFF file (it does not begin with a TIFF header, "
         "II*\\0 or MM\\0*)"),
        ("notes.TIFF", b"P6 3 2 255\n", "not a TIFF file (it does not begin with a TIFF header, "
         "II*\\0 or MM\\0*)"),
    ],
)  # fmt: skip
def test_a_file_that_is_not_the_format_its_name_says_is_named(
    tmp_path: Path, name: str, content: bytes, why: str
) -> None:
    (tmp_path / name).write_bytes(content)
    bounds = BOUNDS if ".tif" in name.lower() else None
    assert problems(texture_raw(name, bounds=bounds), base=tmp_path) == [
        f'{ORIGIN}: volume.file = "{name}": {why}'
    ]


def test_the_formats_signatures_are_enough_for_the_schema(tmp_path: Path) -> None:
    # The schema reads only the first bytes; whether the rest is a volume is the runner's word.
    (tmp_path / "head.vdb").write_bytes(b" BDV\0\0\0\0" + b"\0" * 8)
    (tmp_path / "head.tif").write_bytes(b"MM\0*" + b"\0" * 8)
    (tmp_path / "big.tiff").write_bytes(b"II+\0" + b"\0" * 8)
    parse_texture(texture_raw("head.vdb"), tmp_path)
    parse_texture(texture_raw("head.tif", bounds=BOUNDS), tmp_path)
    parse_texture(texture_raw("big.tiff", bounds=BOUNDS), tmp_path)


@pytest.mark.parametrize(
    ("alphas", "refused"), [((0.0, 0.0, 0.5, 0.5), False), ((0.0, 0.0, 0.8, 0.2), True)]
)
def test_majorant_steps_take_only_a_ramp_whose_opacity_never_falls(
    volume_files: Path, alphas: tuple[float, ...], refused: bool
) -> None:
    stops = (0.0, 0.01, 0.5, 1.0)  # transparent up to 0.01, as skipping needs
    ramp = [[pos, 1.0, 1.0, 1.0, a] for pos, a in zip(stops, alphas, strict=True)]
    raw = texture_raw(ramp=ramp, empty_space_skipping=True)
    raw["render"] = {"step_mode": "majorant"}
    if not refused:
        assert parse_scene(raw, ORIGIN, base_dir=volume_files).render.step_mode == "majorant"
        return
    assert problems(raw, base=volume_files) == [
        f'{ORIGIN}: render.step_mode = "majorant": the ramp\'s opacity falls somewhere as the '
        "value rises, so a cell's largest value does not bound its extinction"
    ]


@pytest.mark.parametrize(
    "ramp",
    [
        [[0.1, 1.0, 1.0, 1.0, 0.5], [1.0, 1.0, 1.0, 1.0, 1.0]],  # held below its first stop
        [[0.0, 1.0, 1.0, 1.0, 0.0], [0.001, 1.0, 1.0, 1.0, 1.0]],  # opaque in the first texel
    ],
)
def test_skipping_refuses_a_ramp_that_is_not_transparent_at_value_0(
    volume_files: Path, ramp: list[list[float]]
) -> None:
    raw = texture_raw(ramp=ramp, empty_space_skipping=True)
    (problem,) = problems(raw, base=volume_files)
    assert problem.startswith(
        f"{ORIGIN}: volume.empty_space_skipping = true: the ramp is not transparent at value 0 "
        "(a value of 0 reads its first entry, the ramp at 0.00195312: alpha "
    )
    assert problem.endswith("empty cells are not empty; make the ramp transparent up to 0.00390625")
