"""The shipped scenes load, and what a scene leaves out takes its documented default: the
camera, the render table, each volume kind's keys and the fire ramp."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from support.paths import SCENES
from support.scenes import (
    ORIGIN,
    box_raw,
    fireball_raw,
)
from vkvol.lut import bake_gradient
from vkvol.scene import (
    DEFAULT_FIRE_GRADIENT,
    Fireball,
    HomogeneousBox,
    load_scene,
    parse_scene,
)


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
