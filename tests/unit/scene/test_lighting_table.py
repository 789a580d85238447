"""`[lighting]`: the directional light's keys, defaults, bounds and errors."""

from __future__ import annotations

from typing import Any

import pytest
from support.scenes import (
    ORIGIN,
    assert_refused,
    box_raw,
    only_problem,
)
from vkvol.scene import (
    Lighting,
    parse_scene,
)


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
    assert_refused(raw, f"lighting.{key}", message)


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
