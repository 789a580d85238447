"""The scene schema's error messages: one line per problem, naming the file, the dotted key
and the value as TOML, for unknown keys and tables, bad values, bounds, gradients, kinds, missing
keys and degenerate cameras."""

from __future__ import annotations

from typing import Any

import pytest
from support.scenes import (
    ORIGIN,
    assert_refused,
    box_raw,
    fireball_raw,
    only_problem,
    problems,
)
from vkvol.scene import (
    parse_scene,
)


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
    assert_refused(raw, f"{table}.{key}", message)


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
