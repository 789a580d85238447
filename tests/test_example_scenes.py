"""Every example scene in scenes/*.toml renders at its own size with the validation layers on and
no messages, to finite pixels and a picture that is not empty."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest
from conftest import RenderScene
from support import SCENES
from vkvol.scene import load_scene

EXAMPLES = sorted(SCENES.glob("*.toml"))


def test_the_examples_are_there() -> None:
    names = {path.stem for path in EXAMPLES}
    assert {"fireball", "fireball-lit", "classic", "smoke-texture", "homogeneous-box"} <= names


@pytest.mark.parametrize("scene", EXAMPLES, ids=[path.stem for path in EXAMPLES])
def test_example_renders(render_scene: RenderScene, scene: Path) -> None:
    loaded = load_scene(scene)
    rendered = render_scene(scene)
    pixels = rendered.pixels()
    assert pixels.shape == (loaded.image.height, loaded.image.width, 4)
    assert np.all(np.isfinite(pixels)), "NaN or Inf in the image"
    rgb, alpha = pixels[..., :3], pixels[..., 3]
    assert alpha.min() >= 0.0 and alpha.max() <= 1.0, (alpha.min(), alpha.max())
    if loaded.render.mode == "absorption":
        background = np.array(loaded.render.background[:3], dtype=np.float32)
        assert np.any(np.all(rgb < background - 0.05, axis=-1)), "the volume absorbs somewhere"
    else:
        assert alpha.max() > 0.1, "the volume is visible"
        assert rgb.max() > 0.05, "and sends light"
        assert alpha.min() < 0.01, "and does not cover the whole image"


def raw(name: str) -> dict[str, object]:
    with open(SCENES / f"{name}.toml", "rb") as file:
        return tomllib.load(file)


@pytest.mark.parametrize(
    ("name", "render_keys"),
    [
        ("fireball-lit", {"early_exit": 0.99, "jitter": True}),
        ("classic", {"compositing": "classic", "opacity_correction": True}),
    ],
)
def test_fireball_variants_change_only_their_keys(
    name: str, render_keys: dict[str, object]
) -> None:
    variant, fireball = raw(name), raw("fireball")
    assert isinstance(fireball["render"], dict)
    fireball["render"] = {**fireball["render"], **render_keys}
    assert variant == fireball
