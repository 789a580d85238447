"""The example scenes in scenes/: which there are, and that each variant of the fireball (and the
plane-cut box) differs from its original in only the keys it is named for."""

from __future__ import annotations

import tomllib

import pytest
from support.paths import SCENES
from vkvol.scene import (
    load_scene,
)

EXAMPLES = sorted(SCENES.glob("*.toml"))


def test_the_examples_are_there() -> None:
    names = {path.stem for path in EXAMPLES}
    # Exactly these: a new example is rendered, compared across techniques and shown in the
    # gallery by the tests that glob scenes/*.toml, and belongs in this list too.
    assert names == {
        "fireball", "fireball-fast", "fireball-fragment", "fireball-slices", "classic",
        "smoke-texture", "homogeneous-box", "user-volume", "flame", "explosion",
        "box-cut-by-plane",
    }  # fmt: skip
    assert "fireball-lit" not in names, "renamed fireball-fast: it has no lighting"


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
