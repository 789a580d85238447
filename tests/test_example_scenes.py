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
    assert {
        "fireball", "fireball-fast", "fireball-fragment", "fireball-slices", "classic",
        "smoke-texture", "homogeneous-box", "user-volume", "flame", "explosion",
        "box-cut-by-plane",
    } <= names  # fmt: skip
    assert "fireball-lit" not in names, "renamed fireball-fast: it has no lighting"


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


SMALLER = {"image": {"width": 384, "height": 384}}


@pytest.mark.parametrize(
    ("name", "changes"),
    [
        ("fireball-fast", {"render": {"early_exit": 0.99, "jitter": True}}),
        ("classic", {"render": {"compositing": "classic", "opacity_correction": True}}),
        ("fireball-fragment", {**SMALLER, "render": {"technique": "fragment"}}),
        ("fireball-slices", {**SMALLER, "render": {"technique": "slices", "steps": 256}}),
    ],
)
def test_fireball_variants_change_only_their_keys(
    name: str, changes: dict[str, dict[str, object]]
) -> None:
    variant, fireball = raw(name), raw("fireball")
    fireball.pop("sweep")  # the demo's sweep of the fireball, not part of its look
    for table, keys in changes.items():
        assert isinstance(fireball[table], dict)
        fireball[table] = {**fireball[table], **keys}
    assert variant == fireball


def test_the_plane_cut_box_is_the_homogeneous_box_and_a_plane() -> None:
    cut, box = raw("box-cut-by-plane"), raw("homogeneous-box")
    geometry = cut.pop("geometry")
    assert isinstance(geometry, dict) and list(geometry) == ["planes"]
    assert cut.pop("image") == {"width": 320, "height": 256}
    box.pop("image")
    assert cut == box
    assert load_scene(SCENES / "box-cut-by-plane.toml").render.mode == "absorption"
