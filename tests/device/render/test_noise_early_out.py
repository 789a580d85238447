"""A transparent sample's turbulence stops early (`render.noise_early_out`,
`VKVOL_FEATURE_NOISE_EARLY_OUT`): turbulence only pushes the fireball's look-up outwards and the
explosion's distance up, so once the octaves so far make a sample transparent the rest cannot
change it. The image is the same bit for bit, with and without the octave limit, and with a
ramp that is never transparent (nothing to stop)."""

from __future__ import annotations

import numpy as np
import pytest
from support.paths import SCENES
from support.runner import RenderScene

SMALL = ["image.width=48", "image.height=48", "render.steps=40"]
OPAQUE_END = "volume.gradient=[[0, 4, 2, 1, 1], [0.6, 1, 0.3, 0.1, 0.5], [1, 0.2, 0.1, 0.1, 0.2]]"


@pytest.mark.parametrize(
    ("scene", "extra"),
    [
        ("fireball", []),
        ("fireball", ["render.octave_limit=2", "render.jitter=true"]),
        ("fireball", [OPAQUE_END]),
        ("fireball", ['render.technique="slices"']),
        ("explosion", []),
    ],
    ids=["fireball", "octave-limit", "opaque-ramp-end", "slices", "explosion"],
)
def test_the_early_out_changes_no_pixel(
    render_scene: RenderScene, scene: str, extra: list[str]
) -> None:
    path = SCENES / f"{scene}.toml"
    on = render_scene(path, *SMALL, *extra)
    off = render_scene(path, *SMALL, *extra, "render.noise_early_out=false")
    assert on.entry().defines.get("VKVOL_FEATURE_NOISE_EARLY_OUT") == "1"
    assert "VKVOL_FEATURE_NOISE_EARLY_OUT" not in off.entry().defines
    pixels = on.pixels()
    assert pixels[..., 3].max() > 0.3
    if OPAQUE_END not in extra:  # corners the flame leaves transparent
        assert (pixels[..., 3] < 1e-3).mean() > 0.05
    assert np.array_equal(pixels, off.pixels())
