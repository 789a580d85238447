"""Sweep expansion and the Pareto front."""

from __future__ import annotations

from pathlib import Path

import pytest
from support import SCENES
from vkvol.job.build import build_job
from vkvol.job.stage import Stager
from vkvol.scene import SceneError, load_scene
from vkvol.sweep import (
    Param,
    cheapest_within,
    expand,
    merge_jobs,
    pareto_front,
    parse_param,
    reference_scene,
)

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


def test_grid_points_that_conflict_are_skipped_and_listed() -> None:
    skipped: list[str] = []
    points = expand(
        FIREBALL,
        [parse_param("render.technique=compute,slices"), parse_param("render.jitter=false,true")],
        skipped=skipped,
    )
    assert [(p.scene.render.technique, p.scene.render.jitter) for p in points] == [
        ("compute", False),
        ("compute", True),
        ("slices", False),
    ]
    assert [p.index for p in points] == [0, 1, 2]
    assert len(skipped) == 1 and 'render.technique = "slices", render.jitter = true' in skipped[0]
    assert "not with technique" in skipped[0]
    # Zipped values are asked for one by one: a conflict there is an error.
    with pytest.raises(SceneError, match="not with technique"):
        expand(
            FIREBALL,
            [parse_param("render.technique=slices"), parse_param("render.jitter=true")],
            zip_values=True,
            skipped=[],
        )


def test_no_early_exit_is_a_value_beside_thresholds(tmp_path: Path) -> None:
    points = expand(FIREBALL, [parse_param("render.early_exit=false,0.99")])
    assert [p.scene.render.early_exit for p in points] == [None, 0.99]
    jobs = [build_job(p.scene, "p", Stager(tmp_path), origin=str(FIREBALL)) for p in points]
    defines = [job.images[0].shader.defines for job in jobs]
    assert "VKVOL_FEATURE_EARLY_EXIT" not in defines[0]
    assert defines[1]["VKVOL_FEATURE_EARLY_EXIT"] == "1"
    with pytest.raises(SceneError, match="true is not a threshold"):
        expand(FIREBALL, [parse_param("render.early_exit=true")])


def test_merged_jobs_share_equal_ramps_and_keep_different_ones_apart(tmp_path: Path) -> None:
    stager = Stager(tmp_path)
    plain = build_job(load_scene(FIREBALL), "a", stager)
    same = build_job(load_scene(FIREBALL, ["volume.density=2.0"]), "b", stager)
    other = build_job(
        load_scene(FIREBALL, ["volume.gradient=[[0, 1, 1, 1, 1], [1, 0, 0, 0, 0]]"]), "c", stager
    )
    merged = merge_jobs([plain, same, other])
    assert [image.name for image in merged.images] == ["a", "b", "c"]
    luts = [image.volume.lut for image in merged.images]
    assert luts[0] == luts[1] != luts[2]
    assert set(merged.luts) == set(luts)
    assert merged.luts[luts[0]] == plain.luts["gradient"]
    assert merged.luts[luts[2]] == other.luts["gradient"]


def test_the_reference_scene_drops_only_the_approximations() -> None:
    point = load_scene(
        FIREBALL,
        ["render.jitter=true", "render.early_exit=0.9", "render.steps=16", "volume.density=2.5"],
    )
    reference = reference_scene(point, 512, str(FIREBALL))
    assert reference.render.technique == "compute" and reference.render.steps == 512
    assert not reference.render.jitter and reference.render.early_exit is None
    assert reference.volume.density == 2.5  # what the image depends on stays
    assert reference.camera == point.camera and reference.volume.gradient == point.volume.gradient


def test_a_shadowed_reference_has_converged_shadow_rays() -> None:
    smoke = SCENES / "smoke-texture.toml"
    point = load_scene(smoke, ["lighting.shadow_steps=1"])
    reference = reference_scene(point, 256, str(smoke), shadow_steps=64)
    assert reference.lighting is not None and reference.lighting.shadow_steps == 64
    assert reference_scene(point, 256, str(smoke)).lighting.shadow_steps == 1  # type: ignore[union-attr]
