"""The explosion rendered: fire inside smoke (told apart by the colour per unit opacity), hotter
at the centre than the rim; and over time it expands and cools."""

from __future__ import annotations

import numpy as np
from support.images import assert_plausible
from support.paths import SCENES
from support.runner import RenderScene

EXPLOSION = SCENES / "explosion.toml"


def test_the_explosion_shows_fire_and_smoke(render_scene: RenderScene) -> None:
    rendered = render_scene(EXPLOSION)
    pixels = rendered.pixels()
    assert_plausible(pixels, shape=(320, 320))
    rgb, alpha = pixels[..., :3], pixels[..., 3]
    assert alpha.max() > 0.9 and alpha[:10].max() < 0.01, "opaque, inside the frame"
    # Premultiplied: the colour per unit opacity tells fire from smoke.
    seen = alpha > 0.3
    colour = rgb[seen] / alpha[seen, None]
    fire = (colour[:, 0] > 1.0) & (colour[:, 0] > 3 * colour[:, 2])
    smoke = (colour.max(axis=1) < 0.4) & (np.ptp(colour, axis=1) < 0.1)
    assert fire.mean() > 0.1, fire.mean()
    assert smoke.mean() > 0.1, smoke.mean()
    # The fire is inside: the centre is hotter than the rim.
    centre = rgb[150:170, 150:170, 0].mean()
    assert centre > 4 * rgb[seen, 0].min() and centre > 1.0


def test_the_explosion_grows_and_cools(render_scene: RenderScene) -> None:
    small = ("image.width=64", "image.height=64", "render.steps=64")
    early = render_scene(EXPLOSION, *small, "volume.time=0.1").pixels()
    late = render_scene(EXPLOSION, *small, "volume.time=2.0").pixels()
    assert (late[..., 3] > 0.2).sum() > 1.5 * (early[..., 3] > 0.2).sum(), "it expands"
    hot_early = (early[..., 0] / np.maximum(early[..., 3], 1e-6))[early[..., 3] > 0.3].max()
    hot_late = (late[..., 0] / np.maximum(late[..., 3], 1e-6))[late[..., 3] > 0.3].max()
    assert hot_early > 3 * hot_late, (hot_early, hot_late)
