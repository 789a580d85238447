"""`render.octave_limit`: a number of sample spacings in (0, VKVOL_MAX_OCTAVE_LIMIT], `false`
for none, only where there is turbulence to limit; each mistake one message naming the key."""

from __future__ import annotations

import pytest
from support.paths import SCENES
from vkvol.scene import SceneError, load_scene


def problems(scene: str, value: str) -> str:
    with pytest.raises(SceneError) as caught:
        load_scene(SCENES / scene, [f"render.octave_limit={value}"])
    return "\n".join(caught.value.problems)


def test_the_limit_is_read_and_false_is_none() -> None:
    assert (
        load_scene(SCENES / "fireball.toml", ["render.octave_limit=1.5"]).render.octave_limit == 1.5
    )
    assert (
        load_scene(SCENES / "explosion.toml", ["render.octave_limit=false"]).render.octave_limit
        is None
    )
    assert load_scene(SCENES / "fireball.toml").render.octave_limit is None


def test_mistakes_name_the_key() -> None:
    assert "render.octave_limit" in problems("fireball.toml", "0")
    assert "must be <= 64" in problems("fireball.toml", "65")
    assert "true is not a limit" in problems("fireball.toml", "true")
    texture = problems("smoke-texture.toml", "2")
    assert "volume.kind = 'texture' has no turbulence to limit" in texture
