"""Pure-Python tests of the scene schema, `--set` overrides, error messages and the LUT bake."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from support import SCENES
from vkvol.lut import LUT_SIZE, bake_gradient
from vkvol.scene import (
    DEFAULT_FIRE_GRADIENT,
    Fireball,
    HomogeneousBox,
    SceneError,
    apply_overrides,
    load_scene,
    parse_override,
    parse_scene,
)

ORIGIN = "scenes/x.toml"


def box_raw() -> dict[str, Any]:
    return {
        "camera": {"eye": [0, 0, 4], "target": [0, 0, 0], "fov_y_deg": 40},
        "image": {"width": 32, "height": 16},
        "volume": {
            "kind": "homogeneous-box",
            "bounds": [[-1, -1, -1], [1, 1, 1]],
            "density": 1.5,
        },
        "render": {"mode": "absorption"},
    }


def fireball_raw() -> dict[str, Any]:
    raw = box_raw()
    raw["volume"] = {"kind": "fireball", "bounds": [[-1, -1, -1], [1, 1, 1]], "density": 8}
    del raw["render"]
    return raw


def problems(raw: dict[str, Any], *overrides: str) -> list[str]:
    with pytest.raises(SceneError) as caught:
        parse_scene(raw, ORIGIN, overrides)
    lines = caught.value.problems
    assert str(caught.value) == "\n".join(lines)
    for line in lines:
        assert line.startswith(f"{ORIGIN}: "), line
        assert "\n" not in line
        assert "pydantic" not in line and "https://" not in line, line
    return lines


def only_problem(raw: dict[str, Any], *overrides: str) -> str:
    lines = problems(raw, *overrides)
    assert len(lines) == 1, lines
    return lines[0]


# ---------------------------------------------------------------------------------------------
# The shipped scenes and the defaults


@pytest.mark.parametrize("name", ["fireball", "homogeneous-box"])
def test_shipped_scenes_load(name: str) -> None:
    scene = load_scene(SCENES / f"{name}.toml")
    assert scene.volume.kind == name


def test_shipped_box_scene_is_oblique_and_not_square() -> None:
    scene = load_scene(SCENES / "homogeneous-box.toml")
    assert scene.render.mode == "absorption"
    assert scene.image.width != scene.image.height
    assert len({abs(x) for x in scene.camera.eye}) == 3, "camera should look from an oblique angle"
    low, high = np.array(scene.volume.bounds)
    assert not np.allclose((low + high) / 2, scene.camera.target), "box must be off the view axis"


def test_defaults() -> None:
    scene = parse_scene(fireball_raw())
    assert scene.camera.up == [0.0, 1.0, 0.0]
    assert scene.render.steps == 128
    assert scene.render.mode == "emission-absorption"
    assert scene.render.background == [1.0, 1.0, 1.0, 1.0]
    volume = scene.volume
    assert isinstance(volume, Fireball)
    assert (volume.noise_freq, volume.noise_amp, volume.distance_scale) == (2.0, 0.5, 1.0)
    assert (volume.octaves, volume.time, volume.time_scale) == (4, 0.0, [0.0, 0.7, 0.0])
    assert volume.gradient == DEFAULT_FIRE_GRADIENT
    box = parse_scene(box_raw()).volume
    assert isinstance(box, HomogeneousBox)
    assert box.color == [1.0, 1.0, 1.0]


def test_default_fire_gradient_is_a_fire() -> None:
    stops = np.array(DEFAULT_FIRE_GRADIENT)
    assert len(stops) >= 2
    assert np.all(np.diff(stops[:, 0]) > 0)
    assert stops[0, 0] == 0.0 and stops[-1, 0] == 1.0
    assert stops[0, 1:4].max() > 1.0, "the core is HDR bright"
    assert stops[0, 1] >= stops[0, 2] >= stops[0, 3], (
        "the core is white-yellow, red >= green >= blue"
    )
    assert stops[-1, 4] == 0.0, "alpha goes to 0 at the end of the ramp"
    assert np.all(np.diff(stops[:, 1]) <= 0), "brightness falls off outwards"
    assert bake_gradient(DEFAULT_FIRE_GRADIENT)[-1, 3] == 0.0, "the clamped end leaks nothing"


def test_shipped_fireball_ramp_ends_transparent() -> None:
    scene = load_scene(SCENES / "fireball.toml")
    assert isinstance(scene.volume, Fireball)
    assert bake_gradient(scene.volume.gradient)[-1, 3] == 0.0


def test_integers_are_accepted_for_floats_and_become_floats() -> None:
    scene = parse_scene(box_raw())
    assert scene.camera.eye == [0.0, 0.0, 4.0]
    assert all(isinstance(x, float) for x in scene.camera.eye)
    assert isinstance(scene.camera.fov_y_deg, float)
    dumped = scene.model_dump(mode="json")
    assert dumped["volume"]["bounds"] == [[-1.0, -1.0, -1.0], [1.0, 1.0, 1.0]]


def test_parse_scene_does_not_change_its_input() -> None:
    raw = box_raw()
    before = copy.deepcopy(raw)
    parse_scene(raw, ORIGIN, ["volume.density=3", "camera.up=[0, 1, 1]"])
    assert raw == before


# ---------------------------------------------------------------------------------------------
# Error messages: one line per problem naming the dotted key (and the value)


def test_unknown_key() -> None:
    raw = box_raw()
    raw["volume"]["densty"] = 2
    assert only_problem(raw) == f"{ORIGIN}: volume.densty: unknown key"


def test_unknown_table() -> None:
    raw = box_raw()
    raw["lights"] = {}
    assert only_problem(raw) == f"{ORIGIN}: lights: unknown key"


def test_key_of_another_kind_is_unknown() -> None:
    raw = box_raw()
    raw["volume"]["noise_freq"] = 2.0
    assert only_problem(raw) == f"{ORIGIN}: volume.noise_freq: unknown key"
    raw = fireball_raw()
    raw["volume"]["color"] = [1, 0, 0]
    assert only_problem(raw) == f"{ORIGIN}: volume.color: unknown key"


def test_bad_value_names_key_and_value() -> None:
    raw = box_raw()
    raw["render"]["steps"] = -3
    assert only_problem(raw) == f"{ORIGIN}: render.steps = -3: must be >= 1"


@pytest.mark.parametrize(
    ("table", "key", "value", "message"),
    [
        ("render", "steps", 0, "must be >= 1"),
        ("render", "steps", 1_000_001, "must be <= 1000000"),
        ("render", "steps", 1.5, "must be an integer"),
        ("render", "steps", "128", "must be an integer"),
        ("render", "steps", True, "must be an integer"),
        ("render", "mode", "emission", 'must be "absorption" or "emission-absorption"'),
        ("render", "background", [1, 1, 1], "must be a list of 4 finite numbers"),
        ("image", "width", 0, "must be >= 1"),
        ("image", "height", 16385, "must be <= 16384"),
        ("camera", "fov_y_deg", 0, "must be > 0"),
        ("camera", "fov_y_deg", 180, "must be < 180"),
        ("camera", "eye", [0, 0], "must be a list of 3 finite numbers"),
        ("camera", "eye", [0, 0, "4"], "must be a list of 3 finite numbers"),
        ("camera", "eye", [0, 0, float("nan")], "must be a list of 3 finite numbers"),
        ("volume", "density", -0.5, "must be >= 0"),
        ("volume", "density", float("inf"), "must be a finite number"),
        ("volume", "density", float("nan"), "must be a finite number"),
        ("volume", "density", True, "must be a number"),
    ],
)
def test_bad_values(table: str, key: str, value: Any, message: str) -> None:
    raw = box_raw()
    raw[table][key] = value
    line = only_problem(raw)
    assert line.startswith(f"{ORIGIN}: {table}.{key} = "), line
    assert line.endswith(f": {message}"), line


def test_value_is_shown_as_toml() -> None:
    raw = box_raw()
    raw["render"]["mode"] = "fast"
    assert only_problem(raw) == (
        f'{ORIGIN}: render.mode = "fast": must be "absorption" or "emission-absorption"'
    )


@pytest.mark.parametrize(
    "bounds", [[[0, 0, 0], [1, 0, 1]], [[0, 0, 0], [1, 1, -1]], [[1, 0, 0], [0, 1, 1]]]
)
def test_bounds_must_be_min_below_max(bounds: list[list[float]]) -> None:
    raw = box_raw()
    raw["volume"]["bounds"] = bounds
    line = only_problem(raw)
    assert line.startswith(f"{ORIGIN}: volume.bounds = "), line
    assert "min must be < max" in line


def test_bounds_shape() -> None:
    raw = box_raw()
    raw["volume"]["bounds"] = [[0, 0, 0]]
    assert "volume.bounds" in only_problem(raw)
    raw["volume"]["bounds"] = [[0, 0, 0], [1, 1]]
    assert only_problem(raw).startswith(f"{ORIGIN}: volume.bounds[1] = [1, 1]: must be a list of 3")


@pytest.mark.parametrize(
    ("gradient", "fragment"),
    [
        ([[0, 1, 1, 1, 1]], "needs at least 2 items"),
        ([[0, 1, 1, 1, 1], [0, 1, 1, 1, 0]], "does not increase strictly"),
        ([[0.5, 1, 1, 1, 1], [0.2, 1, 1, 1, 0]], "does not increase strictly"),
        ([[-0.1, 1, 1, 1, 1], [1, 1, 1, 1, 0]], "outside [0, 1]"),
        ([[0, 1, 1, 1, 1], [1.5, 1, 1, 1, 0]], "outside [0, 1]"),
        ([[0, 1, 1, 1, 1.5], [1, 1, 1, 1, 0]], "alpha 1.5 is outside [0, 1]"),
        ([[0, -1, 1, 1, 1], [1, 1, 1, 1, 0]], "rgb must be >= 0"),
    ],
)
def test_bad_gradient(gradient: list[list[float]], fragment: str) -> None:
    raw = fireball_raw()
    raw["volume"]["gradient"] = gradient
    line = only_problem(raw)
    assert line.startswith(f"{ORIGIN}: volume.gradient = "), line
    assert fragment in line


def test_gradient_stop_needs_five_numbers() -> None:
    raw = fireball_raw()
    raw["volume"]["gradient"] = [[0, 1, 1, 1, 1], [1, 1, 1, 0]]
    assert only_problem(raw).startswith(f"{ORIGIN}: volume.gradient[1] = [1, 1, 1, 0]: must be")


def test_hdr_gradient_is_fine() -> None:
    raw = fireball_raw()
    raw["volume"]["gradient"] = [[0, 8, 4, 2, 1], [1, 0, 0, 0, 0]]
    parse_scene(raw)


@pytest.mark.parametrize("octaves", [0, 9])
def test_octaves_range(octaves: int) -> None:
    raw = fireball_raw()
    raw["volume"]["octaves"] = octaves
    assert only_problem(raw).startswith(f"{ORIGIN}: volume.octaves = {octaves}: must be")


def test_unknown_volume_kind() -> None:
    raw = box_raw()
    raw["volume"]["kind"] = "cloud"
    assert only_problem(raw) == (
        f'{ORIGIN}: volume.kind = "cloud": unknown kind; must be one of "homogeneous-box", '
        '"fireball"'
    )


def test_missing_volume_kind() -> None:
    raw = box_raw()
    del raw["volume"]["kind"]
    line = only_problem(raw)
    assert line.startswith(f"{ORIGIN}: volume: missing key kind"), line


def test_missing_required_keys_are_all_named() -> None:
    raw = box_raw()
    del raw["camera"]["eye"]
    del raw["image"]
    lines = problems(raw)
    assert f"{ORIGIN}: camera.eye: missing (required)" in lines
    assert f"{ORIGIN}: image: missing (required)" in lines
    assert len(lines) == 2


def test_several_problems_one_line_each() -> None:
    raw = box_raw()
    raw["volume"]["densty"] = 2
    raw["render"]["steps"] = 0
    raw["image"]["width"] = -1
    lines = problems(raw)
    assert len(lines) == 3
    assert any("volume.densty" in line for line in lines)
    assert any("render.steps = 0" in line for line in lines)
    assert any("image.width = -1" in line for line in lines)


def test_table_expected() -> None:
    raw = box_raw()
    raw["render"] = 3
    assert only_problem(raw) == f"{ORIGIN}: render = 3: must be a table"


@pytest.mark.parametrize(
    ("camera", "message"),
    [
        ({"eye": [1, 2, 3], "target": [1, 2, 3]}, "eye and target coincide"),
        ({"eye": [0, 5, 0], "target": [0, 0, 0]}, "up is parallel to the view direction"),
        ({"up": [0, 0, 0]}, "up is parallel to the view direction"),
    ],
)
def test_degenerate_camera(camera: dict[str, Any], message: str) -> None:
    raw = box_raw()
    raw["camera"].update(camera)
    assert only_problem(raw) == f"{ORIGIN}: camera: {message}"


def test_up_need_not_be_orthogonal() -> None:
    raw = box_raw()
    raw["camera"]["up"] = [0.3, 1, 0.5]
    parse_scene(raw)


# ---------------------------------------------------------------------------------------------
# Reading files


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


# ---------------------------------------------------------------------------------------------
# LUT bake


def test_lut_two_stops_is_linear_in_u() -> None:
    lut = bake_gradient([[0, 0, 0, 0, 0], [1, 1, 2, 3, 1]])
    assert lut.shape == (LUT_SIZE, 4)
    u = (np.arange(LUT_SIZE) + 0.5) / LUT_SIZE
    np.testing.assert_allclose(lut, u[:, None] * np.array([1, 2, 3, 1]), rtol=0, atol=1e-15)


def test_lut_known_entries() -> None:
    stops = [[0.25, 1, 0, 0, 1], [0.5, 0, 1, 0, 0.5], [0.75, 0, 0, 4, 0]]
    lut = bake_gradient(stops)
    # Entry 0 (u = 0.5/256) and 63 (u = 63.5/256 < 0.25) clamp to the first stop.
    np.testing.assert_array_equal(lut[0], [1, 0, 0, 1])
    np.testing.assert_array_equal(lut[63], [1, 0, 0, 1])
    # Entry 64: u = 64.5/256, 0.5/64 of the way from the first stop to the second.
    w = (64.5 / 256 - 0.25) / 0.25
    np.testing.assert_allclose(lut[64], [1 - w, w, 0, 1 - 0.5 * w], atol=1e-15)
    # Entry 128: u = 128.5/256, just past the middle stop towards the last.
    w = (128.5 / 256 - 0.5) / 0.25
    np.testing.assert_allclose(lut[128], [0, 1 - w, 4 * w, 0.5 * (1 - w)], atol=1e-15)
    # Entry 160: u = 160.5/256 = 0.626953125, w = 0.5078125 exactly.
    np.testing.assert_allclose(lut[160], [0, 0.4921875, 2.03125, 0.24609375], atol=1e-15)
    # Past the last stop: clamped.
    np.testing.assert_array_equal(lut[192], [0, 0, 4, 0])
    np.testing.assert_array_equal(lut[255], [0, 0, 4, 0])


def test_lut_size_and_dtype() -> None:
    lut = bake_gradient(DEFAULT_FIRE_GRADIENT, size=16)
    assert lut.shape == (16, 4)
    assert lut.dtype == np.float64
    assert np.all(np.isfinite(lut))


def test_lut_rejects_bad_stops() -> None:
    with pytest.raises(ValueError, match="increase strictly"):
        bake_gradient([[0.5, 1, 1, 1, 1], [0.5, 0, 0, 0, 0]])
    with pytest.raises(ValueError, match="rows"):
        bake_gradient([[0, 1, 1, 1]])
    with pytest.raises(ValueError, match="at least 2"):
        bake_gradient(DEFAULT_FIRE_GRADIENT, size=1)
