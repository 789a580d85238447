"""Every example scene in scenes/*.toml renders at its own size with the validation layers on and
no messages, to a plausible picture: finite, alpha in [0, 1], absorption images T x background,
and something to see that does not cover the whole frame."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from support.images import assert_plausible
from support.paths import SCENES
from support.runner import RenderScene
from vkvol.scene import load_scene

EXAMPLES = sorted(SCENES.glob("*.toml"))


@pytest.mark.parametrize("scene", EXAMPLES, ids=[path.stem for path in EXAMPLES])
def test_example_renders(render_scene: RenderScene, scene: Path) -> None:
    loaded = load_scene(scene)
    pixels = render_scene(scene).pixels()
    shape = (loaded.image.height, loaded.image.width)
    rgb, alpha = pixels[..., :3], pixels[..., 3]
    if loaded.render.mode == "absorption":
        background = loaded.render.background
        assert_plausible(pixels, shape=shape, background=background)
        below = rgb < np.array(background[:3], dtype=np.float32) - 0.05
        assert np.any(np.all(below, axis=-1)), "the volume absorbs somewhere"
    else:
        assert_plausible(pixels, shape=shape)
        assert rgb.max() > 0.05, "the volume sends light"
        assert alpha.min() < 0.01, "and does not cover the whole image"
