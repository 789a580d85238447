"""The sweep's bound (`MAX_SWEEP_POINTS`, `--max-points`): counted from the parameters' value
counts before any point is made, a range's values made only when asked for, and the scene file
read once however many points there are."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from support.paths import SCENES
from vkvol.scene import SceneError
from vkvol.sweep import MAX_SWEEP_POINTS, expand, parse_param

FIREBALL = SCENES / "fireball.toml"


def test_a_sweep_over_the_limit_is_refused_before_any_point_is_checked() -> None:
    # Point 0 (render.steps = 0) is invalid: the count is refused before it is looked at.
    params = [parse_param("render.steps=0:10000:10001"), parse_param("render.jitter=false,true")]
    with pytest.raises(SceneError) as caught:
        expand(FIREBALL, params)
    (line,) = caught.value.problems
    assert line == (
        "the sweep has 20002 points (render.steps has 10001 values, render.jitter has 2), over "
        f"the limit of {MAX_SWEEP_POINTS} (MAX_SWEEP_POINTS); sweep fewer values, or raise the "
        "limit with --max-points N"
    )


def test_the_limit_is_overridable_and_names_the_override() -> None:
    params = [parse_param("render.steps=8,16,32")]
    with pytest.raises(SceneError, match=r"over the limit of 2 \(--max-points 2\)"):
        expand(FIREBALL, params, max_points=2)
    assert len(expand(FIREBALL, params, max_points=3)) == 3
    zipped = [parse_param("render.steps=8,16,32"), parse_param("volume.time=0,1,2")]
    with pytest.raises(SceneError, match="the sweep has 3 points "):
        expand(FIREBALL, zipped, zip_values=True, max_points=2)


def test_a_range_of_a_trillion_values_is_counted_not_built() -> None:
    param = parse_param("render.steps=1:64:1000000000000")
    assert param.count == 10**12
    assert param.values[1] == pytest.approx(1 + 63 / (10**12 - 1))
    with pytest.raises(SceneError, match="the sweep has 1000000000000 points"):
        expand(FIREBALL, [param])
    # More values than a Python sequence can have: still a count.
    huge = parse_param(f"volume.time=0:1:{sys.maxsize * 4}")
    assert huge.count == sys.maxsize * 4
    with pytest.raises(SceneError, match=f"the sweep has {sys.maxsize * 4} points"):
        expand(FIREBALL, [huge])


def test_the_scene_file_is_read_once_for_every_point(tmp_path: Path) -> None:
    scene = tmp_path / "fireball.toml"
    scene.write_text(FIREBALL.read_text())
    opened: list[str] = []
    counting = [True]

    def count_opens(event: str, args: tuple[object, ...]) -> None:
        if counting[0] and event == "open" and str(args[0]) == str(scene):
            opened.append(event)

    sys.addaudithook(count_opens)  # audit hooks cannot be removed; this one is switched off
    try:
        params = [parse_param("render.steps=1:50:50"), parse_param("volume.time=0,1")]
        points = expand(scene, params)
    finally:
        counting[0] = False
    assert len(points) == 100
    assert len(opened) == 1
