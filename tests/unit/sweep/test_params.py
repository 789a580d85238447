"""`--param KEY=VALUES` (`vkvol.sweep.params`): lists of TOML values and start:stop:count ranges,
and the malformed ones refused."""

from __future__ import annotations

import pytest
from support.paths import SCENES
from vkvol.scene import SceneError
from vkvol.sweep import (
    Param,
    parse_param,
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
