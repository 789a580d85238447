"""The flame rendered: tall, thin, on its axis and warm, brightest low down and fading to its
tip; scrolling with time; and a profile image read the way the contract says (x from the axis,
the top row the top of the flame)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import numpy.typing as npt
from support.images import assert_plausible, write_exr
from support.paths import SCENES
from support.runner import RenderScene

FLAME = SCENES / "flame.toml"


def extent(mask: npt.NDArray[np.bool_]) -> tuple[int, int, int, int]:
    """(top, bottom, left, right) rows and columns of the True pixels."""
    rows, columns = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    return int(rows[0]), int(rows[-1]), int(columns[0]), int(columns[-1])


def test_the_flame_renders_as_a_flame(render_scene: RenderScene) -> None:
    rendered = render_scene(FLAME)
    pixels = rendered.pixels()
    assert_plausible(pixels, shape=(384, 256))
    rgb, alpha = pixels[..., :3], pixels[..., 3]
    assert alpha.max() > 0.5 and rgb.max() > 2.0, "an opaque, HDR-bright core"
    top, bottom, left, right = extent(alpha > 0.05)
    height, width = bottom - top, right - left
    assert height > 2.0 * width, (height, width)  # tall and thin
    assert abs((left + right) / 2 - 128) < 12, "on the axis"
    assert alpha[:, :40].max() < 0.01 and alpha[:, -40:].max() < 0.01, "clear at the sides"
    # Brightest low down, fading to a tip at the top: the bright part is below the middle of
    # its extent, and the top quarter is dimmer than the bottom half.
    luminance = rgb @ np.array([0.2126, 0.7152, 0.0722])
    row = int(np.argmax(luminance.max(axis=1)))
    assert row > (top + bottom) / 2, (row, top, bottom)
    quarter = top + (bottom - top) // 4
    assert luminance[top:quarter].max() < 0.5 * luminance[(top + bottom) // 2 :].max()
    # Warm: red over green over blue where it glows.
    glow = alpha > 0.2
    mean = rgb[glow].mean(axis=0)
    assert mean[0] > mean[1] > mean[2], mean


def test_the_flame_scrolls_with_time(render_scene: RenderScene) -> None:
    small = ("image.width=64", "image.height=96", "render.steps=64")
    still = render_scene(FLAME, *small).pixels()
    later = render_scene(FLAME, *small, "volume.time=0.3").pixels()
    assert not np.array_equal(still, later)
    assert np.abs(still[..., 3] - later[..., 3]).max() > 0.05


def test_the_profile_is_read_as_the_contract_says(
    render_scene: RenderScene, tmp_path: Path
) -> None:
    # A profile opaque only near the axis (x < 1/2) and only in the top half of the image, seen
    # without turbulence straight from the front: a cylinder of half the box's radius, in the
    # upper half of the box only.
    profile = np.zeros((64, 32, 4), dtype=np.float32)
    profile[:32, :16] = [2.0, 1.0, 0.5, 1.0]
    path = write_exr(tmp_path / "upper.exr", profile)
    pixels = render_scene(
        FLAME, f'volume.profile="{path}"', "volume.noise_amp=0.0", "camera.eye=[0, 0, 6]",
        "camera.fov_y_deg=30", "image.width=96", "image.height=96", "render.steps=128",
    ).pixels()  # fmt: skip
    alpha = pixels[..., 3]
    assert alpha[:48].max() > 0.9, "the upper half shows"
    assert alpha[52:].max() < 1e-3, "the lower half is empty"
    top, bottom, left, right = extent(alpha > 0.5)
    assert bottom <= 48 and top > 2
    # The box is 1 wide, the cylinder 0.5; the whole box spans 2 / (2 * 6 * tan 15) = 62 % of
    # the image height at the front face (a little less towards the back): the cylinder is
    # about a sixth of the image wide.
    assert 0.12 * 96 < right - left < 0.22 * 96, (left, right)
