"""Reading scene files (TOML errors name the file) and `--set KEY=VALUE` overrides: parsing
them, applying them, and their errors marked "(from --set)"."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from support.paths import SCENES
from support.scenes import (
    ORIGIN,
    box_raw,
    only_problem,
)
from vkvol.scene import (
    SceneError,
    apply_overrides,
    load_scene,
    parse_override,
    parse_scene,
)


def test_toml_syntax_error_names_file(tmp_path: Path) -> None:
    path = tmp_path / "broken.toml"
    path.write_text('[camera]\neye = [0, 0, 4\ntarget = "x"\n')
    with pytest.raises(SceneError) as caught:
        load_scene(path)
    message = str(caught.value)
    assert message.startswith(f"{path}: invalid TOML: "), message
    assert "line" in message
    assert "\n" not in message


def test_missing_file_names_file(tmp_path: Path) -> None:
    path = tmp_path / "absent.toml"
    with pytest.raises(SceneError, match=r"absent\.toml: cannot read"):
        load_scene(path)


def test_load_scene_applies_overrides_and_names_file(tmp_path: Path) -> None:
    path = tmp_path / "s.toml"
    path.write_bytes((SCENES / "homogeneous-box.toml").read_bytes())
    scene = load_scene(path, ["volume.density=0.25", "image.width=17"])
    assert scene.volume.density == 0.25
    assert scene.image.width == 17
    with pytest.raises(SceneError) as caught:
        load_scene(path, ["render.stepz=3"])
    assert str(caught.value) == f"{path}: render.stepz: unknown key (from --set)"


# ---------------------------------------------------------------------------------------------
# --set


@pytest.mark.parametrize(
    ("text", "path", "value"),
    [
        ("render.steps=64", ["render", "steps"], 64),
        ("volume.density=2.5", ["volume", "density"], 2.5),
        ("volume.density=1e-3", ["volume", "density"], 1e-3),
        ("render.mode=absorption", ["render", "mode"], "absorption"),
        ('render.mode="absorption"', ["render", "mode"], "absorption"),
        ("camera.eye=[0, 1, 2.5]", ["camera", "eye"], [0, 1, 2.5]),
        ("flag=true", ["flag"], True),
        (" image.width = 128 ", ["image", "width"], 128),
        ("render.mode=a=b", ["render", "mode"], "a=b"),
        ("render.mode=", ["render", "mode"], ""),
        ("render.steps=1\nx = 2", ["render", "steps"], "1\nx = 2"),
        (
            "volume.gradient=[[0, 1, 1, 1, 1], [1, 0, 0, 0, 0]]",
            ["volume", "gradient"],
            [[0, 1, 1, 1, 1], [1, 0, 0, 0, 0]],
        ),
    ],
)
def test_parse_override(text: str, path: list[str], value: Any) -> None:
    assert parse_override(text) == (path, value)


@pytest.mark.parametrize("text", ["render.steps", "=3", "render..steps=3", ".steps=1", "a.=1"])
def test_parse_override_rejects_malformed(text: str) -> None:
    with pytest.raises(SceneError, match="expected KEY=VALUE"):
        parse_override(text)


def test_apply_overrides_creates_tables() -> None:
    raw: dict[str, Any] = {"camera": {"eye": [0, 0, 1]}}
    keys = apply_overrides(raw, ["render.steps=8", "camera.eye=[1, 2, 3]", "a.b.c=x"])
    assert keys == ["render.steps", "camera.eye", "a.b.c"]
    assert raw == {"camera": {"eye": [1, 2, 3]}, "render": {"steps": 8}, "a": {"b": {"c": "x"}}}


def test_override_into_a_value_is_an_error() -> None:
    line = only_problem(box_raw(), "camera.eye.x=1")
    assert line == f"{ORIGIN}: --set camera.eye.x=1: camera.eye is not a table"


def test_override_changes_the_scene() -> None:
    scene = parse_scene(box_raw(), ORIGIN, ["volume.density=0.5", "render.steps=7"])
    assert scene.volume.density == 0.5
    assert scene.render.steps == 7


def test_override_to_unknown_key_fails_naming_it() -> None:
    line = only_problem(box_raw(), "volume.densty=2")
    assert line == f"{ORIGIN}: volume.densty: unknown key (from --set)"


def test_override_bad_value_fails_naming_it() -> None:
    line = only_problem(box_raw(), "render.steps=-3")
    assert line == f"{ORIGIN}: render.steps = -3: must be >= 1 (from --set)"


def test_override_can_switch_volume_kind_and_then_checks_keys() -> None:
    line = only_problem(box_raw(), "volume.kind=fireball", "volume.color=[1, 1, 1]")
    assert line == f"{ORIGIN}: volume.color: unknown key (from --set)"


@pytest.mark.parametrize("bad", ["steps64", "=64", "render..steps=64"])
def test_the_example_a_bad_set_gives_is_itself_a_dotted_key_that_works(bad: str) -> None:
    with pytest.raises(SceneError) as caught:
        parse_override(bad)
    (line,) = caught.value.problems
    assert line.startswith(f"--set {bad}: expected KEY=VALUE with a dotted KEY, e.g. ")
    example = line.rsplit("e.g. ", 1)[1]
    assert "." in example.partition("=")[0], example
    assert load_scene(SCENES / "fireball.toml", [example]).render.steps == 64
