"""Pure-Python tests of the scene schema, `--set` overrides, error messages and the LUT bake."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from support import DATA, SCENES
from vkvol.lut import LUT_SIZE, bake_gradient
from vkvol.scene import (
    DEFAULT_FIRE_GRADIENT,
    Fireball,
    HomogeneousBox,
    Lighting,
    SceneError,
    UserVolume,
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


def user_raw(source: str | Path = DATA / "user_volume_error.glsl") -> dict[str, Any]:
    raw = box_raw()
    raw["volume"] = {
        "kind": "user",
        "bounds": [[-1, -1, -1], [1, 1, 1]],
        "density": 2,
        "source": str(source),
    }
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
        '"fireball", "user", "texture", "flame", "explosion", "analytic"'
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
# [render] features: technique, stepping, jitter, early exit, compositing


def test_render_feature_defaults() -> None:
    render = parse_scene(box_raw()).render
    assert render.technique == "compute"
    assert render.step_mode == "count"
    assert render.step_length == 0.01
    assert render.jitter is False
    assert render.seed == 0
    assert render.early_exit is None, "early exit is off unless set"
    assert render.compositing == "front-to-back"
    assert render.opacity_correction is True
    assert render.fp16 is False
    assert render.reference_step == 0.01
    assert parse_scene(box_raw()).lighting is None


def test_render_features_accepted() -> None:
    raw = box_raw()
    raw["render"].update(
        technique="compute", step_mode="length", step_length=0.05, steps=4096, jitter=True,
        seed=2**32 - 1, early_exit=1, reference_step=0.02,
    )  # fmt: skip
    render = parse_scene(raw).render
    assert (render.step_mode, render.step_length, render.steps) == ("length", 0.05, 4096)
    assert (render.jitter, render.seed) == (True, 2**32 - 1)
    assert render.early_exit == 1.0 and isinstance(render.early_exit, float)
    assert render.reference_step == 0.02


def test_classic_compositing_accepted() -> None:
    raw = box_raw()
    raw["render"].update(compositing="classic", opacity_correction=False, fp16=True)
    render = parse_scene(raw).render
    assert (render.compositing, render.opacity_correction, render.fp16) == ("classic", False, True)


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("technique", "raster", 'must be "compute", "fragment" or "slices"'),
        ("technique", 1, 'must be "compute", "fragment" or "slices"'),
        ("step_mode", "fixed", 'must be "count" or "length"'),
        ("step_length", 0, "must be > 0"),
        ("step_length", -0.01, "must be > 0"),
        ("step_length", float("inf"), "must be a finite number"),
        ("step_length", "0.01", "must be a number"),
        ("jitter", 1, "must be true or false"),
        ("jitter", "yes", "must be true or false"),
        ("seed", -1, "must be >= 0"),
        ("seed", 2**32, "must be <= 4294967295"),
        ("seed", 1.0, "must be an integer"),
        ("early_exit", 0, "must be > 0"),
        ("early_exit", 1.01, "must be <= 1"),
        ("early_exit", True, "true is not a threshold: give one in (0, 1], or false for none"),
        ("early_exit", float("nan"), "must be a finite number"),
        ("compositing", "back-to-front", 'must be "front-to-back" or "classic"'),
        ("opacity_correction", 0, "must be true or false"),
        ("fp16", "true", "must be true or false"),
        ("reference_step", 0, "must be > 0"),
        ("reference_step", -1, "must be > 0"),
    ],
)
def test_bad_render_feature_values(key: str, value: Any, message: str) -> None:
    raw = box_raw()
    raw["render"][key] = value
    line = only_problem(raw)
    assert line.startswith(f"{ORIGIN}: render.{key} = "), line
    assert line.endswith(f": {message}"), line


@pytest.mark.parametrize(
    ("settings", "line"),
    [
        (
            {"compositing": "classic", "early_exit": 0.99},
            'render.early_exit = 0.99: not with compositing = "classic", which has no early exit',
        ),
        ({"fp16": True}, 'render.fp16 = true: only with compositing = "classic"'),
        (
            {"compositing": "front-to-back", "fp16": True},
            'render.fp16 = true: only with compositing = "classic"',
        ),
        (
            {"opacity_correction": False},
            'render.opacity_correction = false: only with compositing = "classic"',
        ),
    ],
)
def test_render_conflicts_name_the_key(settings: dict[str, Any], line: str) -> None:
    raw = box_raw()
    raw["render"].update(settings)
    assert only_problem(raw) == f"{ORIGIN}: {line}"


def test_render_settings_that_do_not_conflict() -> None:
    raw = box_raw()
    # The defaults, written out, are fine with front-to-back compositing.
    raw["render"].update(opacity_correction=True, fp16=False, early_exit=0.5)
    parse_scene(raw)
    # step_length and reference_step are harmless without the features that read them.
    raw["render"].update(step_length=0.2, reference_step=0.3)
    parse_scene(raw)


def test_render_conflicts_are_all_reported() -> None:
    raw = box_raw()
    raw["render"].update(early_exit=0.9, fp16=True)
    lines = problems(raw, "render.compositing=classic", "render.opacity_correction=false")
    assert lines == [
        f'{ORIGIN}: render.early_exit = 0.9: not with compositing = "classic", which has no '
        "early exit"
    ]
    lines = problems(raw, "render.opacity_correction=false")
    assert lines == [
        f'{ORIGIN}: render.opacity_correction = false: only with compositing = "classic" '
        "(from --set)",
        f'{ORIGIN}: render.fp16 = true: only with compositing = "classic"',
    ]


def test_bad_compositing_hides_no_error_of_its_own() -> None:
    raw = box_raw()
    raw["render"].update(compositing="clasic", fp16=True)
    assert only_problem(raw) == (
        f'{ORIGIN}: render.compositing = "clasic": must be "front-to-back" or "classic"'
    )


def test_conflict_from_set_is_marked() -> None:
    line = only_problem(box_raw(), "render.fp16=true")
    assert line == f'{ORIGIN}: render.fp16 = true: only with compositing = "classic" (from --set)'


# ---------------------------------------------------------------------------------------------
# [lighting]


def test_lighting_defaults() -> None:
    raw = box_raw()
    raw["lighting"] = {"direction": [0, 1, 0]}
    lighting = parse_scene(raw).lighting
    assert isinstance(lighting, Lighting)
    assert lighting.direction == [0.0, 1.0, 0.0]
    assert lighting.color == [1.0, 1.0, 1.0]
    assert (lighting.ambient, lighting.albedo, lighting.shadow_steps) == (0.0, 1.0, 0)


def test_lighting_accepted() -> None:
    raw = box_raw()
    raw["lighting"] = {
        "direction": [0.3, 1, 0.2], "color": [4, 3.5, 0], "ambient": 0.1, "albedo": 0,
        "shadow_steps": 4096,
    }  # fmt: skip
    lighting = parse_scene(raw).lighting
    assert lighting is not None
    assert lighting.color == [4.0, 3.5, 0.0], "HDR light and zero channels are fine"
    assert (lighting.ambient, lighting.albedo, lighting.shadow_steps) == (0.1, 0.0, 4096)


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("direction", [0, 0, 0], "must not be zero (it is a direction)"),
        ("direction", [0.0, -0.0, 0.0], "must not be zero (it is a direction)"),
        ("direction", [0, 1], "must be a list of 3 finite numbers"),
        ("direction", [0, float("inf"), 0], "must be a list of 3 finite numbers"),
        ("color", [1, -0.5, 1], "every component must be >= 0"),
        ("color", [1, 1, 1, 1], "must be a list of 3 finite numbers"),
        ("ambient", -0.1, "must be >= 0"),
        ("ambient", "0", "must be a number"),
        ("albedo", -0.1, "must be >= 0"),
        ("albedo", 1.5, "must be <= 1"),
        ("shadow_steps", -1, "must be >= 0"),
        ("shadow_steps", 4097, "must be <= 4096"),
        ("shadow_steps", 16.0, "must be an integer"),
    ],
)
def test_bad_lighting_values(key: str, value: Any, message: str) -> None:
    raw = box_raw()
    raw["lighting"] = {"direction": [0, 1, 0], key: value}
    line = only_problem(raw)
    assert line.startswith(f"{ORIGIN}: lighting.{key} = "), line
    assert line.endswith(f": {message}"), line


def test_lighting_needs_a_direction() -> None:
    raw = box_raw()
    raw["lighting"] = {"ambient": 0.2}
    assert only_problem(raw) == f"{ORIGIN}: lighting.direction: missing (required)"


def test_lighting_unknown_key_and_not_a_table() -> None:
    raw = box_raw()
    raw["lighting"] = {"direction": [0, 1, 0], "shadows": 8}
    assert only_problem(raw) == f"{ORIGIN}: lighting.shadows: unknown key"
    raw["lighting"] = [0, 1, 0]
    assert only_problem(raw) == f"{ORIGIN}: lighting = [0, 1, 0]: must be a table"


def test_lighting_from_set() -> None:
    scene = parse_scene(box_raw(), ORIGIN, ["lighting.direction=[1, 1, 0]"])
    assert scene.lighting is not None and scene.lighting.direction == [1.0, 1.0, 0.0]
    line = only_problem(box_raw(), "lighting.shadow_steps=8")
    assert line == f"{ORIGIN}: lighting.direction: missing (required)"


# ---------------------------------------------------------------------------------------------
# The user volume kind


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
    line = only_problem(raw)
    assert line.startswith(f"{ORIGIN}: volume.{key} = "), line
    assert line.endswith(f": {message}"), line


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
    line = only_problem(raw)
    assert line.startswith(f"{ORIGIN}: volume.params[1] = "), line
    assert line.endswith(f": {message}"), line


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
