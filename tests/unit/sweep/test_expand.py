"""A sweep's points (`vkvol.sweep.expand`): the grid or the zip of the swept values over a scene,
a bad point named by its index and values, conflicting grid points skipped and listed, and no
early exit as one value beside thresholds."""

from __future__ import annotations

from pathlib import Path

import pytest
from support.paths import SCENES
from vkvol.job.build import build_job
from vkvol.job.stage import Stager
from vkvol.scene import SceneError
from vkvol.sweep import (
    expand,
    parse_param,
)

FIREBALL = SCENES / "fireball.toml"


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


def test_a_bad_value_from_param_is_marked_from_param_not_from_set() -> None:
    with pytest.raises(SceneError) as error:
        expand(FIREBALL, [parse_param("render.steps=64,0")], overrides=["volume.density=2"])
    (line,) = error.value.problems
    assert line.endswith("render.steps = 0: must be >= 1 (from --param)"), line
    with pytest.raises(SceneError) as error:
        expand(FIREBALL, [parse_param("render.steps=64")], overrides=["volume.density=-2"])
    assert str(error.value).endswith("volume.density = -2: must be >= 0 (from --set)")


def test_a_range_that_misses_integers_names_the_ranges_that_hit_them() -> None:
    with pytest.raises(SceneError) as error:
        expand(FIREBALL, [parse_param("render.steps=8:64:4")])
    (line,) = error.value.problems
    assert line == (
        f"sweep point 0 (render.steps = 8.0): {FIREBALL}: render.steps = 8.0: must be an integer "
        "(from --param); integers need COUNT - 1 to divide STOP - START (64 - 8 = 56): 8:64:3 "
        "or 8:64:5 would give integers"
    )
    with pytest.raises(SceneError, match="for integers write START and STOP as integers"):
        expand(FIREBALL, [parse_param("render.steps=1:1e12:1")])
