"""The user volume kind in the scene schema: its keys, defaults and errors, and its `source`
resolved against the scene file's folder (or the working directory) to an absolute path."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from support.paths import DATA, SCENES
from support.scenes import (
    ORIGIN,
    assert_refused,
    box_raw,
    only_problem,
    user_raw,
)
from vkvol.scene import (
    SceneError,
    UserVolume,
    load_scene,
    parse_scene,
)


def test_shipped_user_volume_scene_loads() -> None:
    scene = load_scene(SCENES / "user-volume.toml")
    volume = scene.volume
    assert isinstance(volume, UserVolume)
    assert volume.source == (SCENES / "user" / "soft_sphere.glsl").resolve()
    assert volume.source.is_absolute() and volume.source.is_file()
    assert len(volume.params) >= 1 and volume.params[0] > 0, "params[0] is the sphere's size"
    text = volume.source.read_text()
    assert "VolumeSample vkvol_volume(vec3 position)" in text
    assert text.startswith("//"), "the file says what it is"


def test_user_volume_defaults() -> None:
    volume = parse_scene(user_raw()).volume
    assert isinstance(volume, UserVolume)
    assert volume.params == []
    assert volume.color == [1.0, 1.0, 1.0]
    assert volume.source == (DATA / "user_volume_error.glsl").resolve()


def test_user_volume_accepted() -> None:
    raw = user_raw()
    raw["volume"].update(params=[1, 2.5, -3, 0, 0, 0, 0, 1e-3], color=[0.2, 0.4, 8])
    volume = parse_scene(raw).volume
    assert isinstance(volume, UserVolume)
    assert volume.params == [1.0, 2.5, -3.0, 0.0, 0.0, 0.0, 0.0, 1e-3]
    assert all(isinstance(x, float) for x in volume.params)
    assert volume.color == [0.2, 0.4, 8.0]


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("density", -1, "must be >= 0"),
        ("params", [0] * 9, "takes at most 8 items, has 9"),
        ("params", 0.5, "must be an array"),
        ("color", [1, 1], "must be a list of 3 finite numbers"),
        ("source", 3, "must be a string"),
        ("source", ["a.glsl"], "must be a string"),
    ],
)
def test_bad_user_volume_values(key: str, value: Any, message: str) -> None:
    raw = user_raw()
    raw["volume"][key] = value
    assert_refused(raw, f"volume.{key}", message)


@pytest.mark.parametrize(
    ("value", "message"),
    [
        (float("nan"), "must be a finite number"),
        (True, "must be a number"),
        ("1", "must be a number"),
    ],
)
def test_bad_user_param_names_its_index(value: Any, message: str) -> None:
    raw = user_raw()
    raw["volume"]["params"] = [1.0, value]
    assert_refused(raw, "volume.params[1]", message)


def test_user_volume_needs_a_source() -> None:
    raw = user_raw()
    del raw["volume"]["source"]
    assert only_problem(raw) == f"{ORIGIN}: volume.source: missing (required)"


def test_user_volume_rejects_keys_of_other_kinds() -> None:
    raw = user_raw()
    raw["volume"]["noise_freq"] = 2.0
    assert only_problem(raw) == f"{ORIGIN}: volume.noise_freq: unknown key"


def test_missing_source_names_key_and_path(tmp_path: Path) -> None:
    raw = user_raw("user/absent.glsl")
    with pytest.raises(SceneError) as caught:
        parse_scene(raw, ORIGIN, base_dir=tmp_path)
    expected = tmp_path.resolve() / "user" / "absent.glsl"
    assert caught.value.problems == [
        f'{ORIGIN}: volume.source = "user/absent.glsl": file not found: {expected}'
    ]


def test_source_that_is_a_folder(tmp_path: Path) -> None:
    (tmp_path / "shaders").mkdir()
    with pytest.raises(SceneError) as caught:
        parse_scene(user_raw("shaders"), ORIGIN, base_dir=tmp_path)
    assert caught.value.problems == [
        f'{ORIGIN}: volume.source = "shaders": not a file: {tmp_path.resolve() / "shaders"}'
    ]


def test_source_with_a_nul_is_an_error_not_a_crash() -> None:
    line = only_problem(user_raw("a\0b.glsl"))
    assert line.startswith(f"{ORIGIN}: volume.source = "), line
    assert "cannot use this path" in line


def test_relative_source_is_relative_to_the_scene_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    folder = tmp_path / "scenes"
    (folder / "fx").mkdir(parents=True)
    (folder / "fx" / "smoke.glsl").write_text("// smoke\n")
    (tmp_path / "elsewhere").mkdir()
    scene_path = folder / "smoke.toml"
    scene_path.write_text(
        (SCENES / "user-volume.toml").read_text().replace("user/soft_sphere.glsl", "fx/smoke.glsl")
    )
    monkeypatch.chdir(tmp_path / "elsewhere")  # not the scene's folder
    for path in (scene_path, Path("../scenes/smoke.toml")):
        volume = load_scene(path).volume
        assert isinstance(volume, UserVolume)
        assert volume.source == (folder / "fx" / "smoke.glsl").resolve()
        assert volume.source.is_absolute()
    # A --set path is relative to the scene file's folder too.
    (folder / "fx" / "fire.glsl").write_text("// fire\n")
    volume = load_scene(scene_path, ['volume.source="fx/fire.glsl"']).volume
    assert isinstance(volume, UserVolume)
    assert volume.source == (folder / "fx" / "fire.glsl").resolve()
    with pytest.raises(SceneError) as caught:
        load_scene(scene_path, ["volume.source=nope.glsl"])
    assert str(caught.value) == (
        f'{scene_path}: volume.source = "nope.glsl": file not found: '
        f"{folder.resolve() / 'nope.glsl'} (from --set)"
    )


def test_relative_source_without_a_file_is_relative_to_the_working_directory(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "v.glsl").write_text("// v\n")
    monkeypatch.chdir(tmp_path)
    volume = parse_scene(user_raw("v.glsl")).volume
    assert isinstance(volume, UserVolume)
    assert volume.source == (tmp_path / "v.glsl").resolve()


def test_absolute_source_is_kept() -> None:
    source = (DATA / "user_volume_error.glsl").resolve()
    volume = parse_scene(user_raw(source), ORIGIN, base_dir="/nonexistent").volume
    assert isinstance(volume, UserVolume)
    assert volume.source == source


def test_user_scene_dump_is_json_with_the_absolute_source() -> None:
    raw = user_raw()
    raw["volume"]["params"] = [0.25, 2]
    dumped = parse_scene(raw).model_dump(mode="json")
    assert json.loads(json.dumps(dumped, allow_nan=False)) == dumped
    assert dumped["volume"]["source"] == str((DATA / "user_volume_error.glsl").resolve())
    assert dumped["volume"]["params"] == [0.25, 2.0]
    # The dump validates again, to the same scene: the path is absolute now.
    assert parse_scene(dumped, ORIGIN, base_dir="/nonexistent") == parse_scene(raw)


def test_override_switches_to_user_kind() -> None:
    source = DATA / "user_volume_error.glsl"
    scene = parse_scene(
        box_raw(), ORIGIN, ["volume.kind=user", f"volume.source={json.dumps(str(source))}"]
    )
    assert isinstance(scene.volume, UserVolume)
    assert scene.volume.color == [1.0, 1.0, 1.0]
