"""Sweep expansion and the Pareto front (issue #5's first tests)."""

from __future__ import annotations

import pytest
from support import SCENES
from vkvol.scene import SceneError
from vkvol.sweep import Param, cheapest_within, expand, pareto_front, parse_param

FIREBALL = SCENES / "fireball.toml"


def test_parameter_lists_and_ranges() -> None:
    assert parse_param("render.steps=32,64,128") == Param("render.steps", (32, 64, 128))
    assert parse_param("render.steps=16:64:4") == Param("render.steps", (16, 32, 48, 64))
    assert parse_param("volume.time=0:1:3") == Param("volume.time", (0.0, 0.5, 1.0))
    assert parse_param('render.technique="compute","slices"').values == ("compute", "slices")
    assert parse_param("render.technique=compute,fragment").values == ("compute", "fragment")
    assert parse_param("render.jitter=true,false").values == (True, False)
    eyes = parse_param("camera.eye=[0, 0, 3.5],[1, 0, 3]").values
    assert eyes == ([0, 0, 3.5], [1, 0, 3])
    for bad in ("render.steps", "=1,2", "render.steps=", "render.steps=1:2:0", "k=a:b:3"):
        with pytest.raises(SceneError):
            parse_param(bad)
    assert parse_param("render.steps=1:3:5").values == (1.0, 1.5, 2.0, 2.5, 3.0)


def test_grid_and_zip_expansion() -> None:
    steps = parse_param("render.steps=32,64")
    techniques = parse_param("render.technique=compute,fragment,slices")
    grid = expand(FIREBALL, [steps, techniques])
    assert len(grid) == 6
    assert {(p.scene.render.steps, p.scene.render.technique) for p in grid} == {
        (s, t) for s in (32, 64) for t in ("compute", "fragment", "slices")
    }
    zipped = expand(FIREBALL, [steps, parse_param("volume.time=0,2.5")], zip_values=True)
    assert [(p.scene.render.steps, p.scene.volume.time) for p in zipped] == [(32, 0.0), (64, 2.5)]
    with pytest.raises(SceneError, match="every --param needs as many"):
        expand(FIREBALL, [steps, techniques], zip_values=True)


def test_bad_keys_and_values_are_named() -> None:
    with pytest.raises(SceneError) as error:
        expand(FIREBALL, [parse_param("render.stepz=1,2")])
    assert "sweep point 0 (render.stepz = 1)" in str(error.value)
    assert "render.stepz: unknown key" in str(error.value)
    with pytest.raises(SceneError) as error:
        expand(FIREBALL, [parse_param("render.steps=64,0")])
    assert "sweep point 1 (render.steps = 0)" in str(error.value)
    assert "render.steps = 0: must be >= 1" in str(error.value)
    with pytest.raises(SceneError) as error:
        expand(FIREBALL, [parse_param("render.steps=1:3:5")])
    assert "render.steps = 1.0: must be an integer" in str(error.value)
    with pytest.raises(SceneError, match="swept twice"):
        expand(FIREBALL, [parse_param("render.steps=1"), parse_param("render.steps=2")])


def test_pareto_front_on_a_fixture() -> None:
    points = [
        {"gpu_ms": 10, "flip": 0.20},  # 0: fastest
        {"gpu_ms": 20, "flip": 0.10},  # 1: front
        {"gpu_ms": 25, "flip": 0.15},  # 2: beaten by 1
        {"gpu_ms": 40, "flip": 0.01},  # 3: front
        {"gpu_ms": 50, "flip": 0.01},  # 4: as good as 3, slower
        {"gpu_ms": 80, "flip": 0.005},  # 5: the most accurate
    ]
    assert pareto_front(points) == [0, 1, 3, 5]
    assert cheapest_within(points, 0.01) == 3
    assert cheapest_within(points, 0.5) == 0
    assert cheapest_within(points, 0.001) is None
